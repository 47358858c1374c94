"""Dask preload of the local cluster's workers (:func:`asecli.runner.cluster.dask_client`).

Ctrl-C at a terminal reaches the whole process group: the command alone handles it and
shuts its cluster down, so a worker ignores it rather than print a traceback of its own.
"""
import signal


def dask_setup(worker):
    signal.signal(signal.SIGINT, signal.SIG_IGN)
