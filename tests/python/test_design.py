"""Case designs end to end (synthesis → reduction → controller files) and the
closed-loop analyses, each result checked by a second route: python-control's
interconnection against the engine's loop closure, the μ-method against the plant
rebuilt at every q, the weighted norms recomputed from the saved controller files,
and closed forms for the bandwidth."""
import json
import math

import numpy as np
import pytest

from asecli.closedloop import analysis as an
from asecli.io.cases import bundled_case, load_case
from asecli.io.controller import load_controller
from asecli.synthesis.design import design_controller, reduced_path
from asecli.closedloop.standard import loop_checks
from asecli.report.loop_report import analyze
from asecli.engine.model import to_control

SYNTH_KEYS = {"case", "method", "type", "plant_states", "controller_states", "reduced_states",
              "weighted_norm_reduced"}
SUMMARY_KEYS = {"q_upper", "f_upper_hz", "q_lower", "f_lower_hz", "bandwidth_hz"}
RANGE = (-3000.0, 14000.0)


@pytest.fixture(scope="module")
def case1(case1_design):
    return case1_design[0]


@pytest.fixture(scope="module")
def design1(case1_design, tmp_path_factory):
    d = case1_design[1]
    path = tmp_path_factory.mktemp("k") / "K1.json"
    d.full.save(path)
    d.reduced.save(reduced_path(path))
    return d, path


def test_case1_design(design1):
    d, _ = design1
    s = d.summary()
    assert SYNTH_KEYS <= s.keys()
    assert (s["plant_states"], s["controller_states"], s["reduced_states"]) == (18, 18, 14)
    lo, hi = s["gamma_bracket"]
    # The optimum sits on the DC floor of the command paths.
    assert s["gamma_floor"] == pytest.approx(lo) and lo <= s["gamma"] == hi
    assert hi <= lo * (1 + 1e-3)
    assert s["closed_loop_hinf_norm"] <= s["gamma"] * (1 + 1e-6)
    assert s["reduced_closed_loop_stable"]
    # Reduction can only lose: the reduced loop's norm is not below the full one's.
    assert s["weighted_norm_reduced"] >= s["closed_loop_hinf_norm"] * (1 - 1e-6)
    row = next(r for r in s["reduction_rows"] if r["order"] == 14)
    assert row["norm"] == pytest.approx(s["weighted_norm_reduced"], rel=1e-9)


def test_saved_controllers_recheck_their_norms(case1, design1):
    _, path = design1
    for p in (path, reduced_path(path)):
        c = loop_checks(case1, load_controller(p))
        assert c["weighted_loop_stable"]
        # σ̄ sweep of the rebuilt weighted loop vs the AB13DD value stored at design time.
        assert c["weighted_norm_recomputed"] == pytest.approx(c["weighted_norm_stated"],
                                                              rel=1e-4)
        assert c["lft_closure_max_rel_diff"] < 1e-9


def test_engine_loop_closure_matches_python_control(case1, design1):
    import control as ct

    d, _ = design1
    K = d.reduced
    U, q = case1.design.speed, case1.design.q
    from asecli import _core

    G = to_control(_core.ase_plant(case1.model.engine, U, q).P)
    Kc = K.continuous
    # u = K [theta_cmd; alpha_meas], current = u, by python-control's own interconnect.
    Gn = ct.ss(G.A, G.B, G.C, G.D, inputs=list(G.input_labels),
               outputs=list(G.output_labels), name="G")
    Kn = ct.ss(Kc.A, Kc.B, Kc.C, Kc.D, inputs=["theta_cmd", "alpha_meas"], outputs=["current"],
               name="K")
    ref = ct.interconnect([Gn, Kn], inplist=["w_q_h", "w_q_alpha", "F_ext", "M_ext", "theta_cmd"],
                          outlist=list(G.output_labels))
    ours = an.controller_loop(case1.model, K, U, q).P
    for w in (0.5, 6.0, 40.0):
        a = ref(1j * w)
        b = np.asarray(ours.frequency_response(w))[: a.shape[0], : a.shape[1]]
        assert np.max(np.abs(a - b)) <= 1e-8 * np.max(np.abs(a))
    assert sorted(np.linalg.eigvals(ref.A).real)[-1] == pytest.approx(
        sorted(np.linalg.eigvals(ours.A).real)[-1], rel=1e-8)


def test_mu_and_rebuilt_limits_agree(case1, design1):
    d, _ = design1
    U, q0 = case1.design.speed, case1.design.q
    mu = an.instability_limits(case1.model, d.reduced, U, q0, RANGE)
    p = an.rebuilt_limits(case1.model, d.reduced, U, q0, RANGE)
    rmu = an.real_mu_limits(case1.model, d.reduced, U, q0)
    assert mu.upper is not None and mu.lower is not None
    for a, b, c in ((mu.upper, p.upper, rmu["upper"]), (mu.lower, p.lower, rmu["lower"])):
        assert abs(a.q - b.q) < 0.05 and abs(a.q - c["q"]) < 0.05
        assert a.frequency_hz == pytest.approx(b.frequency_hz, rel=1e-4)
        assert a.frequency_hz == pytest.approx(c["frequency_hz"], rel=1e-4)
    # The controller moves flutter well above the open-loop 664.8 Pa (issue 2) ...
    assert mu.upper.q > 5 * 664.8
    # ... and each limit is a genuine boundary: stable inside, unstable just outside.
    for q, inside in ((mu.upper.q, -1.0), (mu.lower.q, 1.0)):
        for dq, stable in ((inside, True), (-inside, False)):
            A = an.controller_loop(case1.model, d.reduced, U, q + dq).closed_a(0.0)
            assert (np.max(np.linalg.eigvals(A).real) < 0) == stable


def test_narrow_unstable_window_is_found():
    # Case 11's loop is unstable for q in about [-25, -14] kPa only: a window the
    # coarse bracketing scan of early versions stepped over (the μ-method then reported
    # -28.6 kPa). The real-μ sweep has no q scan at all, so it arbitrates.
    case = load_case(bundled_case(11))
    K = design_controller(case).reduced
    U, q0 = case.design.speed, case.design.q
    rng = (q0 - 700000.0, q0 + 700000.0)
    mu = an.instability_limits(case.model, K, U, q0, rng)
    p = an.rebuilt_limits(case.model, K, U, q0, rng)
    rmu = an.real_mu_limits(case.model, K, U, q0)
    for a, b, c in ((mu.upper, p.upper, rmu["upper"]), (mu.lower, p.lower, rmu["lower"])):
        assert abs(a.q - b.q) < 0.05 and abs(a.q - c["q"]) < 0.05


def test_adaptive_scans_find_the_narrow_window_as_the_uniform_ones():
    # Case 11's window (about [-25, -14] kPa in ±700 kPa) with the adaptive scans (up to
    # ADAPTIVE_MAX_STRIDE uniform steps of 1750 Pa at once, several times the window's
    # width) and with the uniform ones: same limits, and the adaptive μ-method evaluates
    # fewer points.
    case = load_case(bundled_case(11))
    K = design_controller(case).reduced
    U, q0 = case.design.speed, case.design.q
    rng = (q0 - 700000.0, q0 + 700000.0)
    for fn in (an.instability_limits, an.rebuilt_limits):
        a, u = fn(case.model, K, U, q0, rng), fn(case.model, K, U, q0, rng, adaptive=False)
        for side in ("upper", "lower"):
            assert abs(getattr(a, side).q - getattr(u, side).q) <= 0.02
    assert -25500.0 < an.instability_limits(case.model, K, U, q0, rng).lower.q < -13500.0


def test_bandwidth_of_a_second_order_reference():
    # |T| = 1/sqrt(1 + (f/fn)^4) for ζ = 1/√2: -3 dB and 90° lag both at fn exactly,
    # found to the crossing (not interpolated on the coarse grid).
    import control as ct

    fn = 6.0
    wn = 2 * np.pi * fn
    T = ct.ss(ct.tf([wn ** 2], [1.0, math.sqrt(2) * wn, wn ** 2]))
    bw, p90 = an.bandwidth(T, np.logspace(-2, 2, 41))
    assert bw == pytest.approx(fn, rel=1e-9) and p90 == pytest.approx(fn, rel=1e-9)
    # a sign flip changes neither; beyond the grid there is no bandwidth
    assert an.bandwidth(-T, np.logspace(-2, 2, 41))[0] == pytest.approx(fn, rel=1e-9)
    assert an.bandwidth(T, np.logspace(-2, 0.5, 41)) == (None, None)


def test_command_response_tracks_at_dc(case1, design1):
    d, _ = design1
    r = an.command_response(case1.model, d.reduced, case1.design.speed, 0.0)
    assert r.stable
    # Frequency response at the lowest grid point tends to the DC gain.
    assert r.magnitude[0] == pytest.approx(r.dc_gain, rel=1e-3)
    assert r.bandwidth_hz is not None and r.phase90_hz is not None


def test_analyze_report(case1, design1, tmp_path):
    d, path = design1
    s = analyze(case1, load_controller(reduced_path(path)), tmp_path, q_range=RANGE,
                envelope_altitudes=[-10000.0, 0.0])
    assert SUMMARY_KEYS <= s.keys()
    disk = json.loads((tmp_path / "summary.json").read_text())
    assert disk["q_upper"] == s["q_upper"]
    assert (tmp_path / "report.html").is_file() and (tmp_path / "root_locus.png").is_file()
    assert s["q_upper"] == pytest.approx(s["p_method"]["q_upper"], abs=0.05)
    # The controlled envelope lies beyond the open-loop one at every altitude.
    for ol, cl in zip(s["envelope"]["open_loop"], s["envelope"]["closed_loop"]):
        first = next(b for b in cl["boundaries"] if b["becomes"] == "unstable")
        assert not cl["unstable_at_start"] and first["speed"] > ol["speed"]


def test_h2_design_sets_the_feedthrough_aside():
    d = design_controller(load_case(bundled_case(2)))
    s = d.summary()
    assert s["type"] == "h2" and s["d11_norm"] > 0
    assert s["h2_norm"] == pytest.approx(s["h2_norm_ab13bd"], rel=1e-6)
    assert s["reduced_states"] == 13 and s["reduced_closed_loop_stable"]


def test_cli_synth_and_analyze(cli, tmp_path):
    out = tmp_path / "K4.json"
    r = cli("synth", "4", "--out", out, "--json", "--quiet")
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    assert SYNTH_KEYS <= s.keys() and s["method"] == "g" and s["type"] == "hinf"
    assert s["plant_states"] == 17 and s["reduced_states"] == 13
    assert load_controller(reduced_path(out)).order == 13
    r = cli("analyze", "4", "--controller", reduced_path(out), "--json", "--quiet",
            "--q", "0", "2000")
    assert r.returncode == 0, r.stderr
    a = json.loads(r.stdout)
    assert SUMMARY_KEYS <= a.keys() and [b["q"] for b in a["bandwidth_hz"]] == [0.0, 2000.0]


def test_cli_refusals(cli, tmp_path, design1):
    _, path = design1
    r = cli("synth", "14")
    assert r.returncode == 2 and "1 to 13" in r.stderr
    r = cli("synth", "1", "--quiet", "--timeout", "0.01")     # worker killed: no controller
    assert r.returncode == 3 and "timed out" in r.stderr and r.stderr.count("\n") == 1
    r = cli("analyze", "1", "--controller", path, "--q-range", "1000", "2000")
    assert r.returncode == 2 and "must contain the design q0" in r.stderr
    bad = json.loads(path.read_text())
    bad["inputs"][1]["name"] = "alpha_wrong"
    (tmp_path / "bad.json").write_text(json.dumps(bad))
    r = cli("analyze", "1", "--controller", tmp_path / "bad.json")
    assert r.returncode == 2 and r.stderr.count("\n") == 1


@pytest.mark.slow
def test_cli_qstudy_rows_reproduce_the_base_design(cli, tmp_path, case1, design1):
    # AP 3 and q_dist = 1500 Pa are case 1's own settings: those rows must be case 1's
    # full-order design, found through the override machinery.
    d, _ = design1
    r = cli("qstudy", "1", "--ap", "1", "3", "--q-dist", "750", "1500", "--json", "--quiet",
            "--report", tmp_path)
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    assert [x["label"] for x in s["q_cont"]] == ["AP 1", "AP 3"]
    base = an.instability_limits(case1.model, d.full, case1.design.speed, case1.design.q,
                                 (-20000.0, 30000.0))
    for row in (s["q_cont"][1], s["q_dist"][1]):
        assert row["q_cont"] == pytest.approx(case1.design.q, rel=1e-12)
        assert row["gamma"] == pytest.approx(d.result.gamma, rel=1e-9)
        assert row["q_upper"] == pytest.approx(base.upper.q, abs=0.05)
        assert row["q_lower"] == pytest.approx(base.lower.q, abs=0.05)
    assert (tmp_path / "q_study.png").is_file() and (tmp_path / "summary.json").is_file()
    r = cli("qstudy", "4", "--quiet")
    assert r.returncode == 2 and "q-method" in r.stderr


def test_controller_files_hold_a_balanced_realisation_of_the_synthesised_controller(design1):
    d, _ = design1
    raw, K = d.result.controller, d.full.continuous
    # The comparison's floor is the raw realisation's own evaluation error (its entries
    # span 1e-3…1e7): about 1e-9 relative at 10 rad/s here.
    for w in (0.1, 10.0, 1000.0, 1e5):
        assert np.allclose(K(1j * w), raw(1j * w), rtol=1e-7, atol=0)
    half_dt = 0.5 / d.full.sample_rate_hz

    def cond(A):
        return np.linalg.cond(np.eye(A.shape[0]) - half_dt * np.asarray(A))

    assert cond(K.A) <= cond(raw.A)


def test_w_q2_corner_in_hz_loses_the_upper_limit():
    # Units of the W_q2 corner (docs/validation.md): with the printed 10 Hz the upper instability
    # disappears and the lower one moves to the plunge mode.
    case = load_case(bundled_case(1), {"weights.W_q2.omega_hz": 10.0})
    K = design_controller(case).full
    lim = an.instability_limits(case.model, K, case.design.speed, case.design.q,
                                (-20000.0, 30000.0))
    rmu = an.real_mu_limits(case.model, K, case.design.speed, case.design.q)
    assert lim.upper is None and rmu["upper"] is None
    assert lim.lower.mode == "plunge" and abs(lim.lower.q - rmu["lower"]["q"]) < 0.05


def test_closed_loop_lco_points_are_neutral_in_a_rebuilt_loop(case1, design1):
    from asecli import _core
    from asecli.engine.model import Model

    d, _ = design1
    U = case1.design.speed
    # A q between the open-loop flutter point and the controlled limit.
    r = an.closed_loop_lco(case1.model, d.reduced, U, 3000.0, [0.1, 0.2])
    assert r["crossings"], "expected a describing-function crossing at 3000 Pa"
    for c in r["crossings"]:
        data = _core.ModelData(case1.model.data)
        data.structure.k_alpha = c["k_eq"]
        lft = an.controller_loop(Model(data), d.reduced, U, 3000.0)   # fitted afresh
        eig = np.linalg.eigvals(lft.closed_a(0.0))
        crit = eig[np.argmax(eig.real)]
        assert abs(crit.real) < 1e-5 * abs(crit)
        assert abs(crit.imag) / (2 * np.pi) == pytest.approx(c["frequency_hz"], rel=1e-6)
    a1, a2 = (x["branches"] for x in r["lco"])
    for b1, b2 in zip(a1, a2):      # k_eq depends on A/δ only
        assert b2["amplitude_deg"] == pytest.approx(2 * b1["amplitude_deg"], rel=1e-9)


def test_compressible_mach_line_boundary_is_the_mu_limit_at_that_speed():
    case = load_case(bundled_case(10))
    K = design_controller(case).reduced
    (line,) = an.closed_loop_mach_lines(case.model, K, [0.5], np.arange(-20000.0, 20001.0, 2000.0))
    b = line["boundaries"][0]
    assert b["becomes"] == "unstable" and not line["unstable_at_top"]
    # Altitude scan (plant rebuilt along the Mach line) vs the μ-method on the δq channel
    # at the boundary's airspeed, started from a stable low q.
    lim = an.instability_limits(case.model.at_flight(b["altitude"], 0.5), K, b["speed"], 1000.0,
                                (1000.0, 3 * b["q"]))
    assert lim.upper.q == pytest.approx(b["q"], rel=2e-4)   # 1 m in altitude ≈ 1e-4 in q
    # The controller moves the M 0.5 boundary below the open-loop match point.
    assert b["altitude"] < line["open_loop_match"]["altitude"]
