"""Bounded numerics: every SLICOT routine runs in the time-limited worker
(asecli.lti.bounded) and gives there what it gives in-process; a call past its limit is
killed and reported (exit 3); non-finite inputs are refused naming the key (exit 2);
extreme but valid parameters give a result that an independent method confirms, or exit 3;
a nearly singular mass matrix is refused."""
import json
import math
import os
import re
from pathlib import Path

import numpy as np
import pytest

from asecli.errors import NumericalError
from asecli.lti import bounded

from conftest import MODELS, run_cli

BASE = (MODELS / "model1.toml").read_text()
# The routines called through the worker, and a module of the package that calls each.
ROUTINES = {"sb10ad": "synthesis/riccati.py", "sb10hd": "synthesis/riccati.py",
            "ab09ad": "lti/reduction.py", "ab13dd": "lti/norms.py",
            "ab13md": "synthesis/dk.py", "sb10yd": "synthesis/dk.py"}
# Model keys set to NaN/±Inf.
NONFINITE_KEYS = ("k_alpha", "I_alpha", "x_cg", "b")
# Scale factors of the extreme-parameter test (1e-6 to 1e6 times nominal).
FACTORS = (1e-6, 1e-3, 1e3, 1e6)
SCALED = ("k_alpha", "k_h", "I_alpha", "c_alpha", "c_h", "b")


# Functions that only the worker runs (targets of asecli.lti.bounded.run).
WORKER_SIDE = {("synthesis/riccati.py", "_hinf_worker"), ("synthesis/riccati.py", "_h2_worker"),
               ("lti/bounded.py", "_slicot_call")}


def test_no_slicot_routine_is_called_in_process():
    """Every call of a slycot routine (or of python-control's AB13DD wrappers) in the
    package sits in a function that only the worker runs."""
    import ast

    import asecli

    root = os.path.dirname(asecli.__file__)
    calls = []
    for dirpath, _, files in os.walk(root):
        for f in (f for f in files if f.endswith(".py")):
            rel = os.path.relpath(os.path.join(dirpath, f), root)
            tree = ast.parse(Path(dirpath, f).read_text())
            for fn in (n for n in tree.body if isinstance(n, ast.FunctionDef)):
                for c in (n for n in ast.walk(fn) if isinstance(n, ast.Call)):
                    func = c.func
                    if not (isinstance(func, ast.Attribute) and isinstance(func.value, ast.Name)):
                        continue
                    slycot = func.value.id == "slycot" and re.fullmatch(r"[a-z]{2}\d\d[a-z]{2}",
                                                                       func.attr)
                    control = func.value.id == "ct" and (func.attr == "linfnorm" or (
                        func.attr == "norm" and any(isinstance(a, ast.Constant) and a.value == "inf"
                                                    for a in c.args)))
                    if slycot or control:
                        calls.append((rel, fn.name, func.attr))
    assert calls     # the search sees the worker's own calls
    assert [c for c in calls if (c[0], c[1]) not in WORKER_SIDE] == []
    for routine, module in ROUTINES.items():
        assert routine in Path(root, module).read_text().lower()


def test_worker_results_equal_in_process_ones():
    """AB13DD in the worker and in this process (python-control) give the same bits."""
    import control as ct

    from asecli.lti.norms import linf_norm

    rng = np.random.default_rng(7)
    for n in (1, 5, 20):
        A = rng.standard_normal((n, n)) - (n + 1) * np.eye(n)
        sys = ct.ss(A, rng.standard_normal((n, 2)), rng.standard_normal((3, n)),
                    rng.standard_normal((3, 2)))
        assert linf_norm(sys) == tuple(float(x) for x in ct.linfnorm(sys))
        assert linf_norm(sys)[0] == ct.norm(sys, "inf", print_warning=False)
    assert bounded._worker is not None and bounded._worker.alive()


def test_call_past_its_limit_is_killed_and_reported():
    """A real AB13DD call on a large system with a limit far below its run time: the
    worker is killed, NumericalError (exit 3) names the routine and the limit, and the
    next call gets a fresh worker."""
    rng = np.random.default_rng(1)
    n = 300
    A = rng.standard_normal((n, n)) - 30 * np.eye(n)
    B, C = rng.standard_normal((n, 20)), rng.standard_normal((20, n))
    bounded.slicot("ab13dd", "C", "I", "S", "Z", 2, 1, 1, -np.eye(2), np.eye(2),
                   np.ones((2, 1)), np.ones((1, 2)), np.zeros((1, 1)), 1e-10)
    old = bounded._worker.proc
    with pytest.raises(NumericalError, match=r"AB13DD \(test\) did not return within its "
                                             r"time limit of 0.01 s"):
        bounded.slicot("ab13dd", "C", "I", "S", "Z", n, 20, 20, A, np.eye(n), B, C,
                       np.zeros((20, 20)), 1e-10, timeout=0.01, what="test")
    assert old.poll() is not None           # killed, not left running
    gpeak, _ = bounded.slicot("ab13dd", "C", "I", "S", "Z", 2, 1, 1, -np.eye(2), np.eye(2),
                              np.ones((2, 1)), np.ones((1, 2)), np.zeros((1, 1)), 1e-10)
    assert gpeak == pytest.approx(2.0)      # |C (sI - A)^-1 B| at s = 0: 2 × 1
    assert bounded._worker.proc is not old


def _sleep(seconds, emit):
    """A call that hangs, run by the worker."""
    import time

    time.sleep(seconds)


def test_hanging_call_is_bounded_and_slycot_errors_keep_their_type():
    messages, status, _ = bounded.run("test_bounded_numerics:_sleep", 30, 0.2)
    assert status == "timeout" and messages == []
    from slycot.exceptions import SlycotArithmeticError

    # SB10HD on a degenerate plant: SLICOT's error, type and INFO, as raised in-process
    import slycot

    A, B = -np.eye(2), np.ones((2, 2))
    C, D = np.ones((2, 2)), np.zeros((2, 2))
    with pytest.raises(SlycotArithmeticError) as here:
        slycot.sb10hd(2, 2, 2, 1, 1, A, B, C, D)
    with pytest.raises(SlycotArithmeticError) as there:
        bounded.slicot("sb10hd", 2, 2, 2, 1, 1, A, B, C, D)
    assert there.value.info == here.value.info > 0
    assert str(there.value) == str(here.value)


@pytest.mark.parametrize("value", ["nan", "inf", "-inf"])
@pytest.mark.parametrize("key", NONFINITE_KEYS)
def test_non_finite_model_value_exits_2_naming_it(tmp_path, key, value):
    text, n = re.subn(rf"^{key} = [0-9.e-]+", f"{key} = {value}", BASE, flags=re.M)
    assert n == 1
    (tmp_path / "m.toml").write_text(text)
    r = run_cli("flutter", tmp_path / "m.toml", "--json")
    assert r.returncode == 2 and f"structure.{key}" in r.stderr and r.stdout == ""
    assert len(r.stderr.strip().splitlines()) == 1


@pytest.fixture(scope="module")
def controller_doc(case1_design, tmp_path_factory):
    path = tmp_path_factory.mktemp("K") / "K.json"
    case1_design[1].reduced.save(path)
    return json.loads(path.read_text())


def _poison(doc, part, matrix, value):
    """``doc`` with entry [0][0] of ``part``'s ``matrix`` set to ``value``."""
    doc = json.loads(json.dumps(doc))
    M = doc[part][matrix]
    assert isinstance(M, list) and M and isinstance(M[0], list) and M[0]
    M[0][0] = value
    return doc


@pytest.mark.parametrize("part", ["continuous", "discrete"])
@pytest.mark.parametrize("matrix", ["A", "B", "C", "D"])
@pytest.mark.parametrize("value", [float("nan"), float("inf"), float("-inf")])
def test_non_finite_controller_entry_is_refused_naming_it(controller_doc, tmp_path, part,
                                                          matrix, value):
    from asecli.errors import InvalidInput
    from asecli.io.controller import load_controller

    path = tmp_path / "K.json"
    # Python writes NaN/Infinity, as a careless tool would, and json reads them back
    path.write_text(json.dumps(_poison(controller_doc, part, matrix, value)))
    with pytest.raises(InvalidInput) as e:
        load_controller(path)
    assert str(path) in str(e.value) and matrix in str(e.value)


def test_non_finite_controller_file_exits_2_on_the_command_line(controller_doc, tmp_path):
    path = tmp_path / "K.json"
    path.write_text(json.dumps(_poison(controller_doc, "continuous", "B", float("nan"))))
    r = run_cli("simulate", "--case", "1", "--controller", path, "--t-end", "0.1", "--json")
    assert r.returncode == 2, r.stderr
    assert str(path) in r.stderr and "B" in r.stderr and r.stdout == ""
    assert len(r.stderr.strip().splitlines()) == 1


def _scaled(key, factor):
    m = re.search(rf"^{key} = ([0-9.e-]+)", BASE, flags=re.M)
    assert m
    return BASE.replace(m.group(0), f"{key} = {float(m.group(1)) * factor!r}")


def _confirmed_limits(path, key, factor):
    """The flutter limits of model 1 with ``key`` scaled by ``factor``, by the μ-method and
    confirmed by the p-method on the rebuilt model (an independent search): both find the
    same limits, or one raises NumericalError (exit 3; returns "failed"), or the model is
    refused naming a key (exit 2; returns "refused"); never two different answers."""
    import asecli
    from asecli.engine.flutter import flutter
    from asecli.errors import InvalidInput

    path.write_text(_scaled(key, factor))
    try:
        model = asecli.load_model(path)
    except InvalidInput as e:
        assert "structure." in str(e)
        return "refused"
    got = {}
    for m in ("mu", "p"):
        try:
            got[m] = flutter(model, method=m)
        except NumericalError:
            return "failed"
    limits = []
    for side in ("upper", "lower"):
        a, b = getattr(got["mu"], side), getattr(got["p"], side)
        assert (a is None) == (b is None), (side, a, b)
        if a is not None:
            assert math.isfinite(a.q)
            assert a.q == pytest.approx(b.q, rel=1e-4, abs=0.05), (side, a, b)
            limits.append(a.q)
    return limits


@pytest.mark.parametrize("factor", FACTORS)
@pytest.mark.parametrize("key", SCALED)
def test_extreme_parameters_give_a_confirmed_result_or_a_reported_failure(tmp_path, key,
                                                                         factor):
    _confirmed_limits(tmp_path / "m.toml", key, factor)


def test_extreme_parameter_grid_is_not_vacuous(tmp_path):
    """The grid above confirms real limits, not only "none in range" or failures."""
    found = [(k, f) for k in SCALED for f in FACTORS
             if isinstance(r := _confirmed_limits(tmp_path / "m.toml", k, f), list) and r]
    assert len(found) >= len(SCALED)


@pytest.mark.parametrize("eps, refused", [(1e-9, False), (1e-15, True)])
def test_nearly_singular_mass_matrix_is_refused(tmp_path, eps, refused):
    """x_cg moved towards the singular mass matrix (plunge_mass I_alpha = (mass x_cg)^2):
    at a relative determinant of 2e-9 both methods agree, at 2e-15 the model is refused."""
    x = math.sqrt(28.7 * 0.098) / 9.83 * (1 - eps)
    text, n = re.subn(r"^x_cg = [0-9.e-]+", f"x_cg = {x!r}", BASE, flags=re.M)
    assert n == 1 and "plunge_mass = 28.7" in text and "I_alpha = 0.098" in text
    (tmp_path / "m.toml").write_text(text)
    r = run_cli("flutter", tmp_path / "m.toml", "--json")
    if refused:
        assert r.returncode == 2 and "structure.x_cg" in r.stderr and "nearly singular" in r.stderr
    else:
        p = run_cli("flutter", tmp_path / "m.toml", "--method", "p", "--json")
        assert r.returncode == 0 and p.returncode == 0
        assert json.loads(r.stdout)["upper"]["q"] == pytest.approx(
            json.loads(p.stdout)["upper"]["q"], rel=1e-8)


def test_campaign_whose_table_exceeds_memory_is_refused_before_computing(tmp_path):
    """10⁶ samples × 1000 flight points: exit 2 naming the option, the estimate and the
    limit, and nothing written; the estimate is rows × columns × TABLE_VALUE_BYTES."""
    from asecli.campaign import load_campaign
    from asecli.campaign.run import TABLE_VALUE_BYTES, _columns, table_bytes
    from asecli.defaults import CAMPAIGN_MAX_TABLE_BYTES

    points = ", ".join(f"{{ q = {300.0 + i} }}" for i in range(1000))
    path = tmp_path / "big.toml"
    path.write_text('[campaign]\nname = "big"\nsamples = 1000000\nseed = 1\n'
                    'analyses = ["flutter"]\n'
                    f'[base]\nmodel = "{MODELS / "model1.toml"}"\n'
                    '[disperse]\n"structure.k_alpha" = { normal = 0.05 }\n'
                    f'[flight]\npoints = [{points}]\n')
    spec = load_campaign(path)
    assert len(spec.flight_points) == 1000
    need = table_bytes(spec)
    assert need == 1e9 * len(_columns(spec)) * TABLE_VALUE_BYTES > CAMPAIGN_MAX_TABLE_BYTES
    out = tmp_path / "out"
    r = run_cli("campaign", path, "--report", out, "--json")
    assert r.returncode == 2 and r.stdout == ""
    assert "campaign.samples = 1000000" in r.stderr and "1e+09 result rows" in r.stderr
    assert f"{need / 1024**3:.3g} GiB" in r.stderr and "limit of 4 GiB" in r.stderr
    assert not out.exists()
