"""Packaging contracts: one version everywhere, and an installed engine that does not
depend on the source or build tree (issue 12, items 6 and 8)."""
import importlib.metadata
import re
from pathlib import Path

import pytest

import asecli
from asecli import _core

ROOT = Path(__file__).resolve().parents[2]


def cmake_project_version() -> str:
    text = (ROOT / "CMakeLists.txt").read_text()
    m = re.search(r"project\(ase\s+VERSION\s+([0-9]+(?:\.[0-9]+)*)", text)
    assert m, "no project(ase VERSION ...) in CMakeLists.txt"
    return m.group(1)


def test_versions_agree():
    version = cmake_project_version()
    assert importlib.metadata.version("asecli") == version
    assert asecli.__version__ == version
    assert _core.__version__ == version


def test_extension_has_no_build_paths():
    # The aero tables are passed by the package (asecli/data/aero) or found beside the
    # module at run time; no absolute path of the tree it was built from is compiled in.
    so = Path(_core.__file__)
    data = so.read_bytes()
    for path in {ROOT, ROOT.resolve()}:
        assert str(path).encode() not in data, f"{so} contains {path}"


def test_engine_finds_the_tables_beside_the_module(monkeypatch):
    # No explicit folder, no ASE_DATA_DIR: the engine finds asecli/data/aero beside the
    # module it is compiled into (dladdr), wherever the package is installed.
    monkeypatch.delenv("ASE_DATA_DIR", raising=False)
    beside = Path(_core.__file__).parent / "data" / "aero"
    if not (beside / "mazelsky_drischler.toml").is_file():
        pytest.skip(f"no tables installed beside the module ({beside})")
    data = _core.load_model_data(str(ROOT / "data" / "models" / "model2.toml"))
    assert data.aero.data_dir == ""
    engine = _core.AeroelasticModel(data)
    assert engine.aero_selection.source == "mazelsky-drischler"
