"""On-disk cache of the case runner's stages (``asecli case``/``reproduce``).

An entry is a directory named by the SHA-256 of everything the stage's result depends
on: the bytes of the case, model and aerodynamic-table files, the stage's settings, the
results of the stages it consumes, and a fingerprint of the code that computes it. The
fingerprint is taken by layout: every module of the package except the presentation
subpackages ``report/`` and ``cli/``, plus the engine's *sources and build options*
(hashed when the extension is built, ``_core.engine_sources_digest``), not its binary.
So a changed table header or plot, or a rebuild of an unchanged engine, reuses every
computed stage.

Crash safety and concurrency (docs/reliability.md): an entry is written into a temporary
directory, every file synced to the disk, and renamed into place, so a run killed at any
point leaves no partial entry behind. Its ``manifest.json`` (sealed,
:mod:`asecli.runner.durable`) holds the SHA-256 of every file of the entry; a load checks
them all, and an entry that fails (truncated, damaged, or from before manifests) is moved
aside and recomputed, never read. An entry in place is never replaced: two runs computing
the same stage at once compute the same result (a stage is a deterministic function of its
key), the first rename wins and the second discards its copy, so a reader of the first one
never sees it disappear.
"""
from __future__ import annotations

import errno
import hashlib
import json
import os
import shutil
import tempfile
import uuid
from functools import lru_cache
from pathlib import Path
from typing import Iterable, Optional

from .durable import Corrupt, fsync_dir, seal, sha256_hex, unseal, write_atomic

__all__ = ["StageCache", "verified_files", "digest", "code_fingerprint", "modules_digest",
           "computing_modules", "engine_sources_digest", "default_cache_dir"]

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


MANIFEST = "manifest.json"


class StageCache:
    """Stage results as ``<root>/<stage>/<key>/result.json`` plus any files the stage
    stores beside it (controller files) and the entry's checksummed ``manifest.json``."""

    def __init__(self, root: Optional[Path] = None, *, force: bool = False):
        self.root = Path(root) if root is not None else default_cache_dir()
        self.force = force

    def key(self, stage: str, inputs) -> str:
        return digest(stage, code_fingerprint(), inputs)

    def _dir(self, stage: str, key: str) -> Path:
        return self.root / stage / key

    def load(self, stage: str, key: str) -> Optional[dict]:
        """The cached result, or None when absent, damaged (then the entry is removed)
        or when forcing recomputation."""
        d = self._dir(stage, key)
        if self.force or not d.is_dir():
            return None
        try:
            return json.loads(verified_files(d)["result.json"])
        except Corrupt:
            _discard(d)
            return None

    def path(self, stage: str, key: str, name: str) -> Path:
        return self._dir(stage, key) / name

    def store(self, stage: str, key: str, result: dict,
              files: Iterable[tuple] = ()) -> dict:
        """Store ``result`` and ``files`` ((name, text) pairs) atomically; returns result.
        A valid entry already in place (another run's, or this one's under ``force``) is
        kept: it holds the same result."""
        final = self._dir(stage, key)
        final.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(dir=final.parent, prefix=".tmp-"))
        try:
            content = dict(files)
            content["result.json"] = json.dumps(result, allow_nan=False) + "\n"
            for name, text in content.items():
                write_atomic(tmp / name, text, sync_dir=False)
            write_atomic(tmp / MANIFEST, seal({"files": {
                n: sha256_hex(t.encode()) for n, t in sorted(content.items())}}))
            if final.is_dir():
                try:
                    verified_files(final)
                    return result
                except Corrupt:
                    _discard(final)
            try:
                os.rename(tmp, final)
            except OSError as e:
                if e.errno not in (errno.ENOTEMPTY, errno.EEXIST):
                    raise
                # another run stored the entry between the test above and the rename
            fsync_dir(final.parent)
        finally:
            if tmp.exists():
                shutil.rmtree(tmp, ignore_errors=True)
        return result


def verified_files(entry: Path) -> dict:
    """{name: text} of a cache entry, every file checked against the entry's manifest;
    raises :class:`~asecli.runner.durable.Corrupt` on any difference or missing file."""
    try:
        names = unseal((entry / MANIFEST).read_text())["files"]
        out = {}
        for name, want in names.items():
            raw = (entry / name).read_bytes()
            if sha256_hex(raw) != want:
                raise Corrupt(f"{entry / name}: checksum mismatch")
            out[name] = raw.decode()
    except (OSError, UnicodeDecodeError, KeyError, TypeError, AttributeError) as e:
        raise Corrupt(f"{entry}: {e}") from None
    if "result.json" not in out:
        raise Corrupt(f"{entry}: no result.json in the manifest")
    return out


def _discard(entry: Path) -> None:
    """Move a damaged entry out of the way (an atomic rename, so that a concurrent run sees
    it gone or whole), then delete it."""
    trash = entry.with_name(f".corrupt-{entry.name}-{uuid.uuid4().hex}")
    try:
        os.rename(entry, trash)
    except FileNotFoundError:
        return  # another run removed it first
    shutil.rmtree(trash, ignore_errors=True)
