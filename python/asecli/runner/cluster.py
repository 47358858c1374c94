"""The Dask engine every parallel run uses: a local cluster by default, an existing
scheduler when the user names one.

Each worker is a separate process running one task at a time with its BLAS/OpenMP pools
held to one thread: a threaded BLAS sums in a different order from run to run, and the
searches (scans, bisections) can amplify last-bit differences, so one thread per task
makes every result independent of the worker count. The caller's ``os.environ`` is
left as it was.
"""
from __future__ import annotations

import contextlib
import logging
import os
from typing import Iterator, Optional

from ..errors import InvalidInput

__all__ = ["dask_client", "WORKER_ENV", "default_workers"]

# One BLAS/OpenMP thread in every worker process (see the module docstring).
WORKER_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}

CONNECT_TIMEOUT_S = 10.0  # an unreachable scheduler is refused after this long


def default_workers() -> int:
    """One worker per core this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


@contextlib.contextmanager
def dask_client(workers: Optional[int] = None, scheduler: Optional[str] = None) -> Iterator:
    """A ``distributed.Client``: connected to ``scheduler`` (``tcp://host:port``) when
    given, else to a fresh ``LocalCluster`` of ``workers`` (default: the cores)
    single-threaded worker processes on 127.0.0.1 without a dashboard. The client is
    closed, and a local cluster shut down, on exit. Raises InvalidInput for a bad worker
    count or a scheduler that cannot be reached."""
    from distributed import Client, LocalCluster

    if scheduler is not None:
        if workers is not None:
            raise InvalidInput("--workers and --scheduler exclude each other: an existing "
                               "cluster has its own workers")
        try:
            client = Client(scheduler, timeout=CONNECT_TIMEOUT_S)
        except (OSError, TimeoutError, ValueError) as e:
            raise InvalidInput(f"cannot reach the Dask scheduler {scheduler!r}: {e}") from None
        with client:
            yield client
        return
    n = default_workers() if workers is None else workers
    if not (isinstance(n, int) and 1 <= n <= 256):
        raise InvalidInput(f"workers = {n!r}: must be an integer in [1, 256]")
    # The nannies live in this process and write their workers' settings into its
    # os.environ as they spawn them: it is put back as it was on the way out.
    saved = dict(os.environ)
    try:
        release = _hold_sigint()
        try:
            cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                   host="127.0.0.1", dashboard_address=None,
                                   silence_logs=logging.ERROR, env=dict(WORKER_ENV),
                                   # No dashboard, but the scheduler's HTTP (metrics) server
                                   # still binds a port: an ephemeral one, so that two
                                   # clusters never warn about a taken 8787.
                                   scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
                                   preload=["asecli.runner.worker_setup"])
        except BaseException:
            release()
            raise
        with cluster:
            release()  # a Ctrl-C during the start-up is raised here, where `with` stops it
            with Client(cluster) as client:
                yield client
    finally:
        if dict(os.environ) != saved:
            os.environ.clear()
            os.environ.update(saved)


def _hold_sigint():
    """Hold back Ctrl-C while a local cluster starts: interrupted half-way, the cluster
    is unreachable from here and Dask's exit hook fails on it with a traceback. Returns
    the function that restores the handler and raises a held interrupt through it.
    Outside the main thread (where Python runs no handler) nothing is held."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        return lambda: None
    if signal.getsignal(signal.SIGINT) is None:
        return lambda: None  # a handler not set from Python could not be put back
    held = []
    previous = signal.signal(signal.SIGINT, lambda signum, frame: held.append(signum))

    def release():
        signal.signal(signal.SIGINT, previous)
        if held and callable(previous):
            previous(signal.SIGINT, None)

    return release

