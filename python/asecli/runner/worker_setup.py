"""Dask preload of the local cluster's workers (:func:`asecli.runner.cluster.dask_client`).

Ctrl-C at a terminal reaches the whole process group: the command alone handles it and
shuts its cluster down, so a worker ignores it rather than print a traceback of its own.
A worker does not print validity warnings either: a task's warnings travel in its result
(the analysis stage collects them, a campaign reports its base model's at load) and the
command issues them once, where --strict and the JSON see them.
"""
import signal
import warnings


def dask_setup(worker):
    from asecli.errors import AsecliWarning

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    warnings.simplefilter("ignore", AsecliWarning)
