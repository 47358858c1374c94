"""Helper of scripts/common.sh (run by the venv's Python): what the venv lacks.

    install_state.py missing ROOT   unsatisfied requirements of pyproject.toml (build
                                    system, dependencies, the test extra), one a line
    install_state.py state ROOT     the build state: SHA-256 of the sources that go into
                                    the installed package, and of the installed asecli's
                                    RECORD (changes whenever anyone reinstalls it)
    install_state.py editable       "editable" if asecli is installed in editable mode

Standard library and pip's vendored packaging only, so it runs before anything is
installed.
"""
from __future__ import annotations

import hashlib
import importlib.metadata as md
import json
import os
import subprocess
import sys
from pathlib import Path

try:
    import tomllib
except ImportError:  # Python 3.10
    from pip._vendor import tomli as tomllib
from pip._vendor.packaging.requirements import Requirement

# What the installed package is built from (CMakeLists.txt adds examples/sim_stepping;
# cpp/fmu compiles the FMI headers of third_party).
SOURCES = ("cpp", "bindings", "python", "data", "cmake", "examples", "third_party",
           "CMakeLists.txt", "pyproject.toml")


def requirements(root: Path) -> list[str]:
    meta = tomllib.loads((root / "pyproject.toml").read_text())
    reqs = list(meta["build-system"]["requires"])
    reqs += meta["project"].get("dependencies", [])
    reqs += meta["project"].get("optional-dependencies", {}).get("test", [])
    return reqs


def missing(root: Path) -> list[str]:
    out = []
    for text in requirements(root):
        req = Requirement(text)
        if req.marker is not None and not req.marker.evaluate({"extra": ""}):
            continue
        try:
            have = md.version(req.name)
        except md.PackageNotFoundError:
            out.append(text)
            continue
        if not req.specifier.contains(have, prereleases=True):
            out.append(text)
    return out


def source_files(root: Path) -> list[str]:
    """Tracked and untracked-but-not-ignored files under SOURCES (git), else a walk."""
    try:
        top = subprocess.run(["git", "-C", str(root), "rev-parse", "--show-toplevel"],
                             capture_output=True, text=True, check=True).stdout.strip()
        if Path(top).resolve() == root.resolve():
            listed = subprocess.run(
                ["git", "-C", str(root), "ls-files", "-z", "--cached", "--others",
                 "--exclude-standard", "--", *SOURCES],
                capture_output=True, check=True).stdout
            return sorted({p for p in listed.decode().split("\0") if p})
    except (OSError, subprocess.CalledProcessError):
        pass
    files = []
    for name in SOURCES:
        top = root / name
        if top.is_file():
            files.append(name)
            continue
        for dirpath, dirnames, filenames in os.walk(top):
            dirnames[:] = [d for d in dirnames if d != "__pycache__" and not d.endswith(".egg-info")]
            for f in filenames:
                if not f.endswith((".pyc", ".so")):
                    files.append(str(Path(dirpath, f).relative_to(root)))
    return sorted(files)


def source_hash(root: Path) -> str:
    h = hashlib.sha256()
    for rel in source_files(root):
        path = root / rel
        h.update(rel.encode() + b"\0")
        if path.is_file():  # a tracked file deleted in the work tree counts by name only
            h.update(hashlib.sha256(path.read_bytes()).digest())
    return h.hexdigest()


def installed_record() -> str:
    try:
        record = md.distribution("asecli").read_text("RECORD")
    except md.PackageNotFoundError:
        return "not-installed"
    return hashlib.sha256((record or "").encode()).hexdigest()


def editable() -> bool:
    try:
        text = md.distribution("asecli").read_text("direct_url.json")
    except md.PackageNotFoundError:
        return False
    return bool(text) and json.loads(text).get("dir_info", {}).get("editable", False)


def main(argv: list[str]) -> int:
    cmd = argv[1]
    if cmd == "missing":
        print("\n".join(missing(Path(argv[2]))))
    elif cmd == "state":
        print(f"sources {source_hash(Path(argv[2]))} installed {installed_record()}")
    elif cmd == "editable":
        print("editable" if editable() else "")
    else:
        raise SystemExit(f"unknown command {cmd}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
