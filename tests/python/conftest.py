import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
MODELS = ROOT / "data" / "models"


@pytest.fixture(scope="session")
def case1_design():
    """Case 1 (Model 1, H∞ q-method) loaded and designed once for the whole session:
    ``(case, design)`` with ``design.full`` and ``design.reduced``. Tests must not
    modify either."""
    from asecli.io.cases import bundled_case, load_case
    from asecli.synthesis.design import design_controller

    case = load_case(bundled_case(1))
    return case, design_controller(case)


@pytest.fixture
def model1_path():
    return MODELS / "model1.toml"


@pytest.fixture
def model1(model1_path):
    import asecli

    return asecli.load_model(model1_path)


def run_cli(*args, cwd=None):
    """Run the installed ``asecli`` entry point; returns CompletedProcess."""
    env = dict(os.environ, PYTHONWARNINGS="ignore")
    return subprocess.run(["asecli", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, env=env, timeout=300)


@pytest.fixture
def cli():
    return run_cli


@pytest.fixture
def write_model(tmp_path, model1_path):
    """Write a copy of model1.toml with text substitutions; returns its path."""
    base = model1_path.read_text()

    def make(*replacements, text=None):
        t = base if text is None else text
        for old, new in replacements:
            assert old in t, old
            t = t.replace(old, new)
        p = tmp_path / "model.toml"
        p.write_text(t)
        return p

    return make


@pytest.fixture
def baseline():
    """The independent numpy implementation of bench/baseline.py, as a module."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("baseline", ROOT / "bench" / "baseline.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules["baseline"] = mod
    spec.loader.exec_module(mod)
    return mod
