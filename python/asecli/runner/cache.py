"""On-disk cache of the case runner's stages (``asecli case``/``reproduce``).

An entry is a directory named by the SHA-256 of everything the stage's result depends
on: the bytes of the case, model and aerodynamic-table files, the stage's settings, the
results of the stages it consumes, and a fingerprint of the code that computes it. The
fingerprint is taken by layout: every module of the package except the presentation
subpackages ``report/`` and ``cli/``, plus the engine's *sources and build options*
(hashed when the extension is built, ``_core.engine_sources_digest``), not its binary.
So a changed table header or plot, or a rebuild of an unchanged engine, reuses every
computed stage. Entries are written to a temporary directory and renamed, so a run
killed half-way leaves no partial entry behind.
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

__all__ = ["StageCache", "digest", "code_fingerprint", "modules_digest", "computing_modules",
           "engine_sources_digest", "default_cache_dir"]

# Subpackages (and modules) that only present results: editing them keeps the cache.
PRESENTATION = ("report", "cli", "__main__.py")
_PACKAGE = Path(__file__).resolve().parents[1]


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


def computing_modules(package: Path = _PACKAGE) -> list:
    """The package's modules that compute results (all but :data:`PRESENTATION`),
    as paths relative to ``package``, sorted."""
    return sorted(p.relative_to(package) for p in package.rglob("*.py")
                  if p.relative_to(package).parts[0] not in PRESENTATION)


def engine_sources_digest(root: Path) -> str:
    """The engine-sources digest of a source tree ``root``, by the recipe of
    ``cmake/engine_fingerprint.cmake`` (the build computes the same into ``_core``)."""
    root = Path(root)
    files = sorted([p.relative_to(root).as_posix() for d in ("cpp", "bindings")
                    for p in (root / d).rglob("*") if p.is_file() and p.suffix in (".cpp", ".hpp")]
                   + ["CMakeLists.txt", "cpp/ase/CMakeLists.txt", "cpp/sim/CMakeLists.txt",
                      "bindings/CMakeLists.txt"])
    text = "".join(f"{f}\n{file_digest(root / f)}\n" for f in files)
    return hashlib.sha256(text.encode()).hexdigest()


def modules_digest(package: Path = _PACKAGE) -> str:
    """Digest of the computing modules of ``package`` (by relative path and content)."""
    package = Path(package)
    return digest(*[(p.as_posix(), file_digest(package / p)) for p in computing_modules(package)])


@lru_cache(maxsize=1)
def code_fingerprint() -> str:
    """Digest of the package's computing modules and of the engine's sources and build
    options (not of the compiled binary)."""
    from .. import _core

    return digest(modules_digest(), _core.engine_sources_digest, _core.engine_build_options)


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
