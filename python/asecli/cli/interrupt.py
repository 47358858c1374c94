"""Ctrl-C for the command line: one line ``asecli CMD: interrupted`` on stderr, exit 130,
worker processes stopped.

Python runs a signal handler only between bytecodes of the main thread, so a SIGINT that
arrives while the engine computes (the GIL released, maybe for minutes) would wait for
the call to return. The C-level handler still writes the signal number to the wake-up fd
at once; a watchdog thread reads it and, if the main thread has not raised
KeyboardInterrupt within :data:`GRACE_S`, stops the children (the local Dask cluster's
worker processes are ``multiprocessing`` children of this one) and exits itself. When the
main thread does raise, the command's ``finally`` blocks stop the workers (the local Dask
cluster, the synthesis worker) and :func:`asecli.cli.common.run` prints the line.
Cache entries are written atomically, so either exit leaves the cache consistent.
"""
from __future__ import annotations

import os
import signal
import sys
import threading

__all__ = ["EXIT_INTERRUPTED", "install", "report"]

EXIT_INTERRUPTED = 130  # 128 + SIGINT, the shell's convention
GRACE_S = 1.0  # time the main thread has to notice the interrupt itself

_lock = threading.Lock()
_state = {"command": "asecli", "said": False, "raised": False, "armed": False}


def report(command: str) -> int:
    """Write the interrupt line once (from whichever thread gets there first); the exit
    code of an interrupted run."""
    with _lock:
        if not _state["said"]:
            _state["said"] = True
            sys.stderr.write(f"asecli {command}: interrupted\n")
            sys.stderr.flush()
    return EXIT_INTERRUPTED


def _on_sigint(signum, frame):
    _state["raised"] = True
    raise KeyboardInterrupt


def _watch(fd):
    while True:
        try:
            data = os.read(fd, 64)
        except OSError:
            return
        if not data:
            return
        if signal.SIGINT not in data:
            continue
        threading.Event().wait(GRACE_S)
        if _state["raised"]:
            continue  # the main thread is unwinding; run() reports
        report(_state["command"])
        import multiprocessing  # loaded already if there are any workers

        for child in multiprocessing.active_children():
            child.terminate()
        # The SLICOT worker dies with us (PR_SET_PDEATHSIG in asecli.lti.bounded._serve).
        os._exit(EXIT_INTERRUPTED)


def install(command: str) -> None:
    """Arm the interrupt handling for ``command`` (call from the main thread)."""
    _state["command"] = command
    if _state.get("armed") or threading.current_thread() is not threading.main_thread():
        return  # once per process (main() may be called repeatedly in one interpreter)
    _state["armed"] = True
    r, w = os.pipe()
    os.set_blocking(w, False)
    signal.signal(signal.SIGINT, _on_sigint)
    signal.set_wakeup_fd(w, warn_on_full_buffer=False)
    threading.Thread(target=_watch, args=(r,), daemon=True, name="asecli-sigint").start()
