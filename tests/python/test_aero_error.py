"""The aerodynamic-model error study (docs/aero-error.md) on case 1's bundled reduced
controller: the frequency route with the design model's transfer against today's
state-space limits, fits of Wagner's function converging on the exact-Theodorsen limits,
the margin verdict against the limits themselves, the subsonic refits converging on the
all-terms transfer, and the command line."""
import json

import numpy as np
import pytest

from asecli import _core
from asecli.closedloop import analysis as an
from asecli.io.cases import bundled_case, load_case
from asecli.io.controller import load_controller
from asecli.studies.aero_error import aero_error, fit_orders, required_range, table_lines

from conftest import ROOT

K1 = ROOT / "data" / "controllers" / "case01-K.reduced.json"
# A range holding both case-1 limits (design model: about -846 and 9463 Pa).
Q_RANGE = (-3000.0, 14000.0)
# Static pitch feedback u = G α_meas [A/rad] of the subsonic check, stable at Q0_SUBSONIC
# [Pa] at case 10's airspeed (about -4.6 to 24 kPa).
GAIN_A_PER_RAD = -5.0
Q0_SUBSONIC = 2000.0


@pytest.fixture(scope="module")
def case1():
    return load_case(bundled_case(1)), load_controller(K1)


@pytest.fixture(scope="module")
def study1(case1):
    case, K = case1
    return aero_error(case, K, q_range=Q_RANGE)


def test_frequency_route_with_the_design_transfer_gives_todays_limits(case1, study1):
    case, K = case1
    # Today's limits by the other route of the analyses (μ-method on the δq LFT).
    mu = an.instability_limits(case.model, K, case.design.speed, case.design.q, Q_RANGE)
    assert mu.upper and mu.lower and study1["design"]["q_upper"] is not None
    c = study1["route_check"]
    assert c["agree"] and c["max_dq"] <= 0.05
    assert c["q_upper"] == pytest.approx(mu.upper.q, abs=0.05)
    assert c["q_lower"] == pytest.approx(mu.lower.q, abs=0.05)


def test_wagner_fits_converge_on_the_exact_theodorsen_limits(study1):
    ex = study1["exact"]
    assert ex["q_upper"] is not None and ex["q_lower"] is not None
    fits = study1["fits"]
    assert [f["order"] for f in fits] == list(range(1, 9))
    err = [abs(f["q_upper"] - ex["q_upper"]) + abs(f["q_lower"] - ex["q_lower"]) for f in fits]
    # Shrinking with the order down to the searches' tolerance (0.01 Pa each route).
    for a, b in zip(err, err[1:]):
        assert b < a or b < 0.05
    assert err[-1] < 1e-5 * ex["q_upper"] < err[0]
    # Jones' two terms (the design model) sit further from exact than the 3-term fit.
    d = study1["design"]
    assert abs(d["q_upper"] - ex["q_upper"]) > err[2]
    for f in fits:
        assert f["shift_upper_pct"] == pytest.approx(
            100 * (f["q_upper"] - d["q_upper"]) / abs(d["q_upper"]), rel=1e-12)


def test_margin_verdict_follows_from_the_limits(case1, study1):
    case, _ = case1
    lo, hi = required_range(case)
    assert (lo, hi) == (0.0, case.design.q + case.q_dist)
    ex, m = study1["exact"], study1["margin"]
    held = ex["q_lower"] < lo and ex["q_upper"] > hi and not ex["unstable_at_design"]
    assert m["verdict"] == ("kept" if held else "lost")
    q0 = case.design.q
    assert m["upper_margin_kept_pct"] == pytest.approx(
        100 * (ex["q_upper"] - q0) / (study1["design"]["q_upper"] - q0))
    text = "\n".join(table_lines(study1))
    assert "exact Theodorsen" in text and "| fit, n = 8 |" in text and m["verdict"] in text


def test_subsonic_refits_converge_on_the_all_terms_transfer():
    # Model 2 at M 0.5 (case 10's fin and airspeed) with a static pitch feedback: the
    # exact route is the all-terms Mazelsky-Drischler transfer, the fits its refits.
    case = load_case(bundled_case(10))
    model = case.model
    assert fit_orders(model) == list(range(1, 9))
    K = _core.StateSpace(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((1, 0)),
                         np.array([[0.0, GAIN_A_PER_RAD]]), [], ["theta_cmd", "alpha_meas"],
                         ["u"])
    loop = _core.ControlLoop(model.engine, K, list(an.MEASUREMENTS), list(an.CONTROLS))
    U, q0 = case.design.speed, Q0_SUBSONIC
    rng = (-2e4, 1e5)
    ex = _core.loop_q_search_frequency(loop, U, q0, *rng, _core.FrequencyAero.exact)
    assert not ex.unstable_at_start and ex.upper is not None
    opts = _core.SearchOptions()
    opts.tolerance, opts.scan_points = 1e-3, 400
    err = []
    for n in (1, 2, 4, 8):
        data = _core.ModelData(model.data)
        data.aero.fit, data.aero.fit_terms = "reduced", n
        m = _core.AeroelasticModel(data)
        r = _core.loop_q_search_rebuild(_core.ControlLoop(m, K, list(an.MEASUREMENTS),
                                                          list(an.CONTROLS)), U, q0, *rng, opts)
        err.append(abs(r.upper.q - ex.upper.q))
    assert err[-1] < 1e-4 * ex.upper.q < err[0]
    assert err[-1] < err[1] < err[0]


def test_cli_aero_error(cli):
    r = cli("aero-error", "1", "--controller", K1, "--orders", "2", "4", "--q-range",
            *Q_RANGE, "--json")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert [f["order"] for f in d["fits"]] == [2, 4] and d["route_check"]["agree"]
    r = cli("aero-error", "1", "--controller", K1, "--orders", "2", "--q-range", *Q_RANGE)
    assert r.returncode == 0 and "| exact: exact Theodorsen |" in r.stdout
    bad = cli("aero-error", "1", "--controller", K1, "--q-range", "5000", "6000")
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "q range" in bad.stderr
