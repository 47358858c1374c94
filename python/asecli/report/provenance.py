"""Where a result came from: the asecli version, the git commit of the source tree, the
command line and the SHA-256 of every input file read.

Every JSON result of the command line and every written report carries this record as
``"provenance"``. It is presentation only: it lives beside results, never inside cached
stage data (the stage cache stays keyed by what computes, so two runs of different
command lines share their stages), which is also why this module sits in ``report/``,
outside the cache's code fingerprint.

The command line registers its run with :func:`recording`; a report writer called from
Python outside the command line records ``sys.argv`` and the files it names itself.
"""
from __future__ import annotations

import contextlib
import contextvars
import hashlib
import shlex
import sys
from pathlib import Path
from typing import Iterable, Optional, Sequence

__all__ = ["collect", "recording", "git_commit", "version_line", "markdown"]

_PACKAGE = Path(__file__).resolve().parents[1]

# (command line, input files) of the command being run, set by the command line.
_RUN = contextvars.ContextVar("asecli_run", default=None)


@contextlib.contextmanager
def recording(command: Sequence[str], inputs: Iterable = ()):
    """Within the block, :func:`collect` reports ``command`` and also hashes ``inputs``."""
    token = _RUN.set((list(command), list(inputs)))
    try:
        yield
    finally:
        _RUN.reset(token)


def collect(inputs: Iterable = ()) -> dict:
    """The provenance record: ``asecli_version``, ``git_commit`` (None outside a git
    checkout of the sources), ``command`` (argv) and ``inputs`` {absolute path: SHA-256}
    of ``inputs`` and of the files the running command registered."""
    from .. import __version__

    run = _RUN.get()
    command, registered = run if run is not None else (list(sys.argv), [])
    files = {}
    for p in [*registered, *inputs]:
        path = Path(p).resolve()
        if path.is_file() and str(path) not in files:
            files[str(path)] = hashlib.sha256(path.read_bytes()).hexdigest()
    return {"asecli_version": __version__, "git_commit": git_commit(), "command": command,
            "inputs": files}


def git_commit(package: Path = _PACKAGE) -> Optional[str]:
    """The commit checked out in the source tree that holds ``package`` (an editable
    install: ``<root>/python/asecli``), read from ``.git`` without running git; None
    for an installed wheel or when the commit cannot be read."""
    root = package.parent.parent
    if package.parent.name != "python" or not (root / ".git").exists():
        return None  # not our source tree: never report an enclosing repository's commit
    try:
        git = root / ".git"
        if git.is_file():  # a worktree: "gitdir: <path>"
            git = (root / git.read_text().split(":", 1)[1].strip()).resolve()
        head = (git / "HEAD").read_text().strip()
        if not head.startswith("ref:"):
            return head or None  # detached HEAD
        ref = head.split(":", 1)[1].strip()
        common = git / "commondir"
        common = (git / common.read_text().strip()).resolve() if common.is_file() else git
        for base in (git, common):
            if (base / ref).is_file():
                return (base / ref).read_text().strip() or None
            packed = base / "packed-refs"
            if packed.is_file():
                for line in packed.read_text().splitlines():
                    sha, _, name = line.partition(" ")
                    if name == ref:
                        return sha
    except (OSError, IndexError):
        pass
    return None  # an unborn branch, or a layout this reader does not know


def version_line() -> str:
    """``asecli X.Y.Z`` and, in a git checkout, ``(git <commit>)``: ``asecli --version``."""
    from .. import __version__

    commit = git_commit()
    return f"asecli {__version__}" + (f" (git {commit})" if commit else "")


def markdown(p: dict) -> list:
    """The "Provenance" section of a report, as Markdown lines."""
    lines = ["## Provenance", "",
             f"- asecli {p['asecli_version']}, git commit "
             + (f"`{p['git_commit']}`" if p["git_commit"] else "unknown (not a git checkout)"),
             "- command: `" + shlex.join(p["command"]) + "`"]
    lines += [f"- input `{path}`: SHA-256 `{sha}`" for path, sha in p["inputs"].items()]
    return lines + [""]
