"""On-disk cache of the case runner's stages (``asecli case``/``reproduce``).

An entry is a directory named by the SHA-256 of everything the stage's result depends
on: the bytes of the case, model and aerodynamic-table files, the stage's settings, the
results of the stages it consumes, and a fingerprint of the code that computes it (the
package's computing modules and the compiled engine). Reports, plots and the CLI are
left out of the fingerprint on purpose, so that re-rendering after a change of a plot
reuses every computed stage. Entries are written to a temporary directory and renamed,
so a run killed half-way leaves no partial entry behind.
"""
from __future__ import annotations

import hashlib
import json
import os
import shutil
import tempfile
from functools import lru_cache
from pathlib import Path
from typing import Iterable, Optional

__all__ = ["StageCache", "digest", "code_fingerprint", "default_cache_dir"]

# Modules that only present results; editing them must not invalidate computed stages.
_PRESENTATION = {"plots.py", "report.py", "cli.py", "progress.py", "case_report.py",
                 "reproduce.py", "reference.py", "__main__.py"}


def digest(*parts) -> str:
    """SHA-256 of JSON-encoded ``parts`` (bytes are hashed as they are)."""
    h = hashlib.sha256()
    for p in parts:
        h.update(p if isinstance(p, bytes) else
                 json.dumps(p, sort_keys=True, default=str).encode())
        h.update(b"\0")
    return h.hexdigest()


def file_digest(path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


@lru_cache(maxsize=1)
def code_fingerprint() -> str:
    """Digest of the package's computing modules and of the compiled engine."""
    from . import _core

    pkg = Path(__file__).parent
    files = sorted(p for p in pkg.glob("*.py") if p.name not in _PRESENTATION)
    return digest(*[(p.name, file_digest(p)) for p in files], file_digest(_core.__file__))


def default_cache_dir() -> Path:
    """``$ASECLI_CACHE``, else ``$XDG_CACHE_HOME/asecli``, else ``~/.cache/asecli``."""
    if os.environ.get("ASECLI_CACHE"):
        return Path(os.environ["ASECLI_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "asecli"


class StageCache:
    """Stage results as ``<root>/<stage>/<key>/result.json`` plus any files the stage
    stores beside it (controller files)."""

    def __init__(self, root: Optional[Path] = None, *, force: bool = False):
        self.root = Path(root) if root is not None else default_cache_dir()
        self.force = force

    def key(self, stage: str, inputs) -> str:
        return digest(stage, code_fingerprint(), inputs)

    def _dir(self, stage: str, key: str) -> Path:
        return self.root / stage / key

    def load(self, stage: str, key: str) -> Optional[dict]:
        """The cached result, or None when absent (or when forcing recomputation)."""
        f = self._dir(stage, key) / "result.json"
        if self.force or not f.is_file():
            return None
        return json.loads(f.read_text())

    def path(self, stage: str, key: str, name: str) -> Path:
        return self._dir(stage, key) / name

    def store(self, stage: str, key: str, result: dict,
              files: Iterable[tuple] = ()) -> dict:
        """Store ``result`` and ``files`` ((name, text) pairs) atomically; returns result."""
        final = self._dir(stage, key)
        final.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(dir=final.parent, prefix=".tmp-"))
        try:
            for name, text in files:
                (tmp / name).write_text(text)
            (tmp / "result.json").write_text(json.dumps(result, allow_nan=False) + "\n")
            if final.exists():
                shutil.rmtree(final)
            os.replace(tmp, final)
        finally:
            if tmp.exists():
                shutil.rmtree(tmp, ignore_errors=True)
        return result
