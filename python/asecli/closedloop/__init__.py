"""Closed-loop analyses of a controller on its case's physical plant (computation only;
rendering lives in ``asecli.report``)."""
