"""The stage cache is keyed by what computes: the package's computing modules (by
layout) and the engine's sources and build options, not the compiled binary."""
import shutil
from pathlib import Path

import pytest

import asecli
from asecli import _core
from asecli.runner import cache
from conftest import ROOT


@pytest.fixture
def package_copy(tmp_path):
    src = Path(asecli.__file__).parent
    dst = tmp_path / "asecli"
    shutil.copytree(src, dst, ignore=shutil.ignore_patterns("__pycache__", "*.so", "data"))
    return dst


def test_layout_decides_what_counts_as_computing(package_copy):
    mods = {p.as_posix() for p in cache.computing_modules(package_copy)}
    assert "closedloop/standard.py" in mods and "engine/flutter.py" in mods
    assert "synthesis/riccati.py" in mods and "runner/cache.py" in mods
    assert not any(m.startswith(("report/", "cli/")) for m in mods)


def test_presentation_change_keeps_the_cache_and_a_computing_change_does_not(package_copy):
    before = cache.modules_digest(package_copy)
    md = package_copy / "report" / "loop_report.py"
    assert "| q upper [Pa] |" in md.read_text()     # a table header of the report
    md.write_text(md.read_text().replace("| q upper [Pa] |", "| upper limit q [Pa] |"))
    (package_copy / "cli" / "common.py").write_text("# changed\n")
    assert cache.modules_digest(package_copy) == before
    std = package_copy / "closedloop" / "standard.py"
    std.write_text(std.read_text().replace("SPAN_FACTOR = 20.0", "SPAN_FACTOR = 21.0"))
    assert cache.modules_digest(package_copy) != before


@pytest.mark.skipif(not (ROOT / "cpp").is_dir(), reason="needs the source tree")
def test_engine_fingerprint_is_of_sources_not_of_the_binary(tmp_path):
    # The digest compiled into _core equals the one recomputed from the source files: it
    # depends on nothing else, so a rebuild of unchanged sources keeps it (and the cache).
    assert cache.engine_sources_digest(ROOT) == _core.engine_sources_digest
    assert "Eigen" in _core.engine_build_options and "SUNDIALS" in _core.engine_build_options
    # ... and a changed engine source changes it.
    tree = tmp_path / "src"
    for d in ("cpp", "bindings"):
        shutil.copytree(ROOT / d, tree / d)
    shutil.copy(ROOT / "CMakeLists.txt", tree / "CMakeLists.txt")
    assert cache.engine_sources_digest(tree) == _core.engine_sources_digest
    f = tree / "cpp" / "ase" / "src" / "flutter.cpp"
    f.write_text(f.read_text() + "\n// changed\n")
    assert cache.engine_sources_digest(tree) != _core.engine_sources_digest


def test_code_fingerprint_combines_modules_and_engine():
    assert cache.code_fingerprint() == cache.digest(
        cache.modules_digest(), _core.engine_sources_digest, _core.engine_build_options)
