"""Time-limited calls of numerical code that cannot be interrupted: SLICOT's Fortran
routines (SB10AD, SB10HD, AB09AD, AB13DD, AB13MD, SB10YD) run in a worker process, which
is killed when a call exceeds its time limit — a Fortran loop ignores signals and holds
the interpreter, so no in-process limit can stop it.

One worker process serves the calls of this process one at a time (a lock orders callers
from several threads): it is started at the first call, kept for the next ones, since
starting an interpreter with numpy and slycot costs far more than most calls, and replaced
after it was killed or died. A request goes in as a pickle on its stdin; the called
function streams messages back (``emit``), one pickle at a time on a channel the Fortran
and C layers cannot print into, read by a thread so that the wait here can time out. The
worker dies with this process (``PR_SET_PDEATHSIG``); since that signal comes when the
*thread* that started the worker ends, workers are started by one thread that lives as long
as the process, not by the caller's (which may be a pool's, short-lived). A forked child
starts a worker of its own.

:func:`run` is the streaming form (the γ-iteration of H∞ synthesis reports each step, so a
timeout still leaves the bracket and the controllers found so far); :func:`slicot` calls
one slycot routine and returns its result, raising :class:`~asecli.errors.NumericalError`
(exit 3) on a timeout or a dead worker, and slycot's own exceptions and warnings as if the
routine had run here.
"""
from __future__ import annotations

import atexit
import importlib
import json
import os
import pickle
import queue
import subprocess
import sys
import tempfile
import threading
import time
import warnings

from ..defaults import SLICOT_TIMEOUT_S
from ..errors import NumericalError

__all__ = ["run", "slicot"]

_BOOT = ("import json, sys; sys.path[:] = json.loads(sys.argv[1]); "
         "from asecli.lti.bounded import _serve; _serve(int(sys.argv[2]))")
_END = "__end__"


class _Spawner:
    """Runs the worker starts on one daemon thread of this process (see the module
    docstring: the worker must not die with a caller's thread)."""

    def __init__(self):
        self.requests = queue.Queue()
        threading.Thread(target=self._loop, daemon=True, name="asecli-slicot-spawner").start()

    def _loop(self):
        while True:
            box = self.requests.get()
            try:
                box.put((_Worker(), None))
            except Exception as e:  # noqa: BLE001 - raised in the caller's thread
                box.put((None, e))

    def start(self) -> "_Worker":
        box = queue.Queue(maxsize=1)
        self.requests.put(box)
        worker, error = box.get()
        if error is not None:
            raise error
        return worker


class _Worker:
    """One worker process, its message reader and its stderr (kept for the messages)."""

    def __init__(self):
        self.pid = os.getpid()   # the process this worker belongs to
        self.err = tempfile.TemporaryFile()
        self.proc = subprocess.Popen([sys.executable, "-c", _BOOT, json.dumps(sys.path),
                                      str(os.getpid())], stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, stderr=self.err)
        self.inbox = queue.Queue()
        self.reader = threading.Thread(target=_read_messages, args=(self.proc.stdout, self.inbox),
                                       daemon=True)
        self.reader.start()

    def alive(self) -> bool:
        return self.proc.poll() is None

    def request(self, target: str, request, timeout: float):
        """(messages, status, detail): status ``"done"`` (the call returned),
        ``"timeout"`` or ``"crashed"`` (then the worker is gone)."""
        try:
            pickle.dump((target, request), self.proc.stdin)
            self.proc.stdin.flush()
        except (BrokenPipeError, OSError):
            return [], "crashed", self.close()
        deadline = time.monotonic() + timeout
        messages = []
        while True:
            try:
                msg = self.inbox.get(timeout=max(deadline - time.monotonic(), 0.0))
            except queue.Empty:
                return messages, "timeout", self.close()
            if msg is None:
                return messages, "crashed", self.close()
            if msg[0] == _END:
                if msg[1] is not None:   # the called function raised
                    return messages, "crashed", self.close(msg[1])
                return messages, "done", ""
            messages.append(msg)

    def close(self, why: str = "") -> str:
        """Kill the worker; returns what it said (exit code, last stderr lines)."""
        if self.proc.poll() is None:
            self.proc.kill()
        self.proc.wait()
        self.reader.join()
        for f in (self.proc.stdin, self.proc.stdout):
            try:
                f.close()
            except OSError:
                pass
        self.err.seek(0)
        tail = self.err.read().decode(errors="replace").strip().splitlines()[-5:]
        self.err.close()
        return (why or f"exit code {self.proc.returncode}") + (
            ": " + " | ".join(tail) if tail and not why else "")


_lock = threading.Lock()
_spawner = None  # started with the first worker
_worker = None   # the process's worker: started at the first call, replaced when it dies
_inherited = []  # a forked parent's worker: not ours to wait for or kill, kept from GC


def _after_fork_in_child():
    global _lock, _spawner, _worker
    if _worker is not None:
        _inherited.append(_worker)
    _lock, _spawner, _worker = threading.Lock(), None, None


def _shutdown():
    """At exit: the worker is stopped and waited for (it would outlive us only until its
    parent-death signal, but a running child at exit is reported as a leak)."""
    global _worker
    if _worker is not None and _worker.pid == os.getpid():
        _worker.close()
    _worker = None


os.register_at_fork(after_in_child=_after_fork_in_child)
atexit.register(_shutdown)


def run(target: str, request, timeout: float):
    """Run ``target`` (``"module:function"``, called as ``function(request, emit)``) in
    the worker with a wall-time limit of ``timeout`` [s]; returns (messages, status,
    detail) as :meth:`_Worker.request`."""
    global _spawner, _worker
    with _lock:
        if _worker is not None and not _worker.alive():
            _worker.close()
            _worker = None
        if _worker is None:
            _spawner = _spawner or _Spawner()
            _worker = _spawner.start()
        try:
            messages, status, detail = _worker.request(target, request, timeout)
        except BaseException:
            # interrupted (Ctrl-C) while the worker computes: its answer would reach
            # the next caller, so it goes
            _worker.close()
            _worker = None
            raise
        if status != "done":
            _worker = None
    return messages, status, detail


def slicot(routine: str, *args, timeout: float = SLICOT_TIMEOUT_S, what: str = "", **kwargs):
    """``slycot.<routine>(*args, **kwargs)`` in the worker, at most ``timeout`` [s].
    slycot's exceptions are raised here with their type and ``info``, its warnings issued
    here (so the caller's filters apply). Raises NumericalError when the call times out or
    the worker dies; ``what`` says what was computed, for the message."""
    messages, status, detail = run("asecli.lti.bounded:_slicot_call",
                                   (routine, args, kwargs), timeout)
    name = routine.upper() + (f" ({what})" if what else "")
    if status == "timeout":
        raise NumericalError(f"{name} did not return within its time limit of {timeout:g} s")
    if status != "done":
        raise NumericalError(f"{name}: worker process died ({detail})")
    for kind, *payload in messages:
        if kind == "warning":
            warnings.warn(_rebuild_warning(*payload), stacklevel=2)
        elif kind == "raise":
            raise _rebuild(*payload)
        elif kind == "result":
            return payload[0]
    raise NumericalError(f"{name}: the worker returned no result")


def _rebuild_warning(name, text, iwarn, info):
    """The warning the worker caught, rebuilt here: slycot's warnings take (message,
    iwarn, info), the built-in ones the message alone."""
    import builtins

    import slycot.exceptions as se

    cls = getattr(se, name, None)
    if isinstance(cls, type) and issubclass(cls, se.SlycotWarning):
        return cls(text, iwarn, info)
    cls = getattr(builtins, name, None)
    return (cls if isinstance(cls, type) and issubclass(cls, Warning)
            else RuntimeWarning)(text)


def _rebuild(module, name, message, info):
    """The exception the worker raised, rebuilt here (slycot's take (message, info))."""
    cls = getattr(importlib.import_module(module), name, None)
    if isinstance(cls, type) and issubclass(cls, Exception):
        try:
            return cls(message, info) if info is not None else cls(message)
        except TypeError:
            pass
    return NumericalError(f"{name}: {message}")


# ------------------------------------------------------------------- worker side

def _slicot_call(request, emit):
    import slycot

    routine, args, kwargs = request
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            out = getattr(slycot, routine)(*args, **kwargs)
        except Exception as e:  # noqa: BLE001 - sent back and raised there
            out, error = None, e
        else:
            error = None
    for w in caught:
        emit("warning", w.category.__name__, str(w.message),
             getattr(w.message, "iwarn", None), getattr(w.message, "info", None))
    if error is not None:
        emit("raise", type(error).__module__, type(error).__name__, str(error),
             getattr(error, "info", None))
    else:
        emit("result", out)


def _read_messages(stream, inbox):
    try:
        while True:
            inbox.put(pickle.load(stream))
    except (EOFError, pickle.UnpicklingError, ValueError, OSError):
        inbox.put(None)


def _serve(parent_pid):
    """Worker entry point: requests from stdin until it closes, messages to stdout."""
    if sys.platform.startswith("linux"):
        import ctypes
        import signal

        # A worker stuck in Fortran must not outlive a parent that dies without
        # killing it (PR_SET_PDEATHSIG = 1); the pid test covers a parent already gone.
        ctypes.CDLL(None).prctl(1, signal.SIGKILL)
        if os.getppid() != parent_pid:
            return
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle
    channel = os.fdopen(os.dup(1), "wb")
    os.dup2(2, 1)  # anything the Fortran or C layers print must not corrupt the channel

    def emit(*msg):
        pickle.dump(msg, channel)
        channel.flush()

    while True:
        try:
            target, request = pickle.load(sys.stdin.buffer)
        except EOFError:
            return
        module, name = target.split(":")
        try:
            getattr(importlib.import_module(module), name)(request, emit)
        except Exception as e:  # noqa: BLE001 - reported to the caller as a crash
            emit(_END, f"{type(e).__name__}: {e}")
        else:
            emit(_END, None)
