"""Loop margins (asecli.closedloop.margins) on case 1's reduced controller, checked against
python-control's stability_margins and disk_margins and an independent σ-based disk
margin computed here from the loop's frequency response."""
import json
import math

import numpy as np
import pytest

from conftest import run_cli

pytestmark = pytest.mark.slow  # the session's case-1 design


@pytest.fixture(scope="module")
def loop(case1_design):
    from asecli.closedloop.margins import loop_transfer

    case, d = case1_design
    U, q = case.design.speed, case.design.q
    return case, d.reduced, loop_transfer(case.model, d.reduced, U, q)


@pytest.fixture(scope="module")
def margins(loop):
    from asecli.closedloop.margins import loop_margins

    return loop_margins(loop[2], loop[0].design.q, "actuator_input")


def test_loop_sign_closes_to_the_engine_loop(loop):
    """S = 1/(1 + L) has the poles of the engine's closed loop (the positive
    interconnection u → current, alpha_meas → alpha_meas): the sign convention holds."""
    import control as ct

    from asecli.closedloop.analysis import controller_loop

    case, K, L = loop
    S = ct.feedback(ct.ss([], [], [], [[1.0]]), L)
    engine = np.linalg.eigvals(np.asarray(
        controller_loop(case.model, K, case.design.speed, case.design.q).close(0.0).A))
    ours = np.linalg.eigvals(np.asarray(S.A))
    assert len(ours) == len(engine) > 0
    for lam in engine:
        assert np.min(np.abs(ours - lam)) <= 1e-6 * max(1.0, abs(lam))


def test_classical_margins_match_stability_margins(loop, margins):
    _compare_with_stability_margins(loop[2], margins)


def test_margins_of_an_open_loop_unstable_plant(loop):
    """Above the open-loop flutter q (case 1: ≈ 650 Pa) the plant is unstable and the
    controller stabilises it: gain margins both ways, still equal to python-control's."""
    from asecli.closedloop.margins import loop_margins, loop_transfer

    case, K, _ = loop
    q = 10 * case.design.q
    L = loop_transfer(case.model, K, case.design.speed, q)
    m = loop_margins(L, q)
    assert m.open_loop_unstable_poles > 0
    _compare_with_stability_margins(L, m)


def _compare_with_stability_margins(L, margins):
    import control as ct

    gm, pm, _, wpc, wgc, _ = ct.stability_margins(L, returnall=True)
    gm, pm = np.asarray(gm), np.asarray(pm)
    assert margins.closed_loop_stable
    assert gm.size and pm.size  # there are crossings to compare
    up, down = gm[gm > 1], gm[gm < 1]
    assert margins.gm_up is not None and margins.gm_down is not None
    assert margins.gm_up == pytest.approx(up.min(), rel=1e-6)
    assert margins.gm_down == pytest.approx(down.max(), rel=1e-6)
    assert margins.gm_up_hz == pytest.approx(wpc[gm == up.min()][0] / (2 * math.pi), rel=1e-5)
    worst = pm[np.argmin(np.abs(pm))]
    assert margins.pm_deg == pytest.approx(worst, abs=1e-4)
    assert margins.pm_hz == pytest.approx(wgc[np.argmin(np.abs(pm))] / (2 * math.pi), rel=1e-5)


def _sigma_disk_margin(L):
    """Independent balanced disk margin: 1/max_ω |(1 − L)/(2(1 + L))| (= |S − 1/2|),
    from L(jω) = C (jωI − A)⁻¹ B + D by dense solves, on a grid and refined."""
    from scipy.optimize import minimize_scalar

    A, B, C, D = (np.asarray(M, dtype=float) for M in (L.A, L.B, L.C, L.D))
    n = A.shape[0]

    def f(w):
        ell = (C @ np.linalg.solve(1j * w * np.eye(n) - A, B) + D)[0, 0]
        return abs((1 - ell) / (2 * (1 + ell)))

    w = np.concatenate([[0.0], np.logspace(-2, 5, 30000)])
    v = np.array([f(x) for x in w])
    k = int(np.argmax(v))
    res = minimize_scalar(lambda x: -f(x), bounds=(w[k - 1], w[k + 1]), method="bounded",
                          options={"xatol": 1e-12})
    return 1.0 / max(v[k], -res.fun), res.x


def test_disk_margin_matches_disk_margins_and_sigma(loop, margins):
    import control as ct

    alpha, w_peak = _sigma_disk_margin(loop[2])
    assert 0 < alpha < 2
    assert margins.disk_margin == pytest.approx(alpha, rel=1e-6)
    assert margins.disk_margin_hz == pytest.approx(w_peak / (2 * math.pi), rel=2e-3)
    dm, dgm, dpm = ct.disk_margins(loop[2], np.logspace(-2, 5, 30000), skew=0.0)
    # the grid's worst point can only be less severe than the true peak
    assert dm >= margins.disk_margin * (1 - 1e-9)
    assert dm == pytest.approx(margins.disk_margin, rel=1e-4)
    assert dgm == pytest.approx(margins.disk_gain_margin_db, rel=1e-4)
    assert dpm == pytest.approx(margins.disk_phase_margin_deg, rel=1e-4)


def test_disk_margin_is_conservative(margins):
    """The disk contains the gain-only and phase-only perturbations it tolerates: its gain
    and phase margins cannot exceed the classical ones."""
    assert margins.disk_gain_margin_db <= 20 * math.log10(margins.gm_up) + 1e-9
    assert margins.disk_gain_margin_db <= -20 * math.log10(margins.gm_down) + 1e-9
    assert margins.disk_phase_margin_deg <= abs(margins.pm_deg) + 1e-9


def test_both_breaks_agree_and_table_inside_limits(case1_design):
    from asecli.closedloop.margins import case_margins

    case, d = case1_design
    s = case_margins(case, d.reduced)
    (at,) = s["at_q"]
    assert at["q"] == case.design.q
    for k in ("gm_up", "gm_down", "pm_deg", "disk_margin"):
        assert at["sensor"][k] == pytest.approx(at["actuator_input"][k], rel=1e-6)
    lo, hi = s["q_limits"]
    assert hi is not None and s["vs_q"]
    for r in s["vs_q"]:
        assert max(lo or 0.0, 0.0) < r["q"] < hi
        assert r["closed_loop_stable"] and r["disk_margin"] > 0
    # the report section: one row per break at q0 and one per q of the table
    from asecli.report.loop_report import margin_rows

    rows = [x for x in margin_rows(s) if x.startswith("| q = ")]
    assert margin_rows(s)[0] == "## Loop margins" and len(rows) == 2 + len(s["vs_q"])
    assert margin_rows(None) == []


def test_cli_margins(case1_design, tmp_path):
    case, d = case1_design
    k = tmp_path / "K.json"
    d.reduced.save(k)
    q0 = case.design.q
    r = run_cli("margins", "1", "--controller", k, "--q", q0, 1.5 * q0, "--json", "--quiet",
                "--plot", tmp_path / "m")
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    assert [x["q"] for x in s["at_q"]] == pytest.approx([q0, 1.5 * q0])
    assert set(s["at_q"][0]) >= {"q", "actuator_input", "sensor"}
    assert {"gm_up_db", "gm_down_db", "pm_deg", "disk_margin", "disk_gain_margin_db",
            "disk_phase_margin_deg"} <= set(s["at_q"][0]["actuator_input"])
    assert "provenance" in s and (tmp_path / "m_nyquist_nichols.png").stat().st_size > 0
    text = run_cli("margins", "1", "--controller", k, "--quiet")
    assert text.returncode == 0 and "disk margin" in text.stdout and " dB" in text.stdout
    bad = run_cli("margins", "1", "--controller", k, "--q", "-5", "--quiet")
    assert bad.returncode == 2 and "Traceback" not in bad.stderr
