"""Durable files for the stage cache and the campaign checkpoints: written whole or not at
all, and checked on every read.

A write goes to a temporary file in the target's directory, is flushed to the disk
(``fsync``) and renamed over the target, and the directory is synced so that the rename
itself survives a power loss: a process killed at any point leaves either the old file or
the new one, never a part. A *sealed* JSON document carries the SHA-256 of its content, so
that a file damaged afterwards (a truncated copy, a full disk, a bit flip) is detected on
reading, refused and recomputed rather than used.
"""
from __future__ import annotations

import hashlib
import json
import os
import tempfile
from pathlib import Path

__all__ = ["write_atomic", "fsync_dir", "seal", "unseal", "sha256_hex", "Corrupt"]

SEAL_KEY = "sha256"


class Corrupt(ValueError):
    """A sealed file whose content does not match its checksum (or is not one)."""


def sha256_hex(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def fsync_dir(path) -> None:
    """Flush a directory entry (a rename or a new file in it) to the disk."""
    fd = os.open(path, os.O_RDONLY | os.O_DIRECTORY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def write_atomic(path, data, *, sync_dir: bool = True) -> None:
    """Write ``data`` (bytes or text, UTF-8) to ``path`` atomically and durably: a
    temporary file beside it, fsync, rename, and (``sync_dir``) fsync of the directory."""
    path = Path(path)
    raw = data.encode() if isinstance(data, str) else data
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(raw)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    if sync_dir:
        fsync_dir(path.parent)


def _canonical(obj) -> bytes:
    return json.dumps(obj, sort_keys=True, allow_nan=False, separators=(",", ":")).encode()


def seal(obj: dict) -> str:
    """``obj`` as a JSON document with the checksum of its canonical form beside it."""
    if SEAL_KEY in obj:
        raise ValueError(f"seal: {SEAL_KEY!r} is the checksum's key")
    return json.dumps({**obj, SEAL_KEY: sha256_hex(_canonical(obj))}, allow_nan=False) + "\n"


def unseal(text: str) -> dict:
    """The document :func:`seal` wrote; raises :class:`Corrupt` when it does not parse,
    has no checksum or does not match it."""
    try:
        doc = json.loads(text)
    except ValueError as e:
        raise Corrupt(f"not JSON ({e})") from None
    if not isinstance(doc, dict) or not isinstance(doc.get(SEAL_KEY), str):
        raise Corrupt("no checksum")
    want = doc.pop(SEAL_KEY)
    if sha256_hex(_canonical(doc)) != want:
        raise Corrupt("checksum mismatch")
    return doc
