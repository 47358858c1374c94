"""Hybrid time simulation (docs/simulation.md): the engine against independent integrators and
analyses, the LCO/step post-processing, the DF comparison and the CLI contract.

Expected values come from independent computations only: scipy's solve_ivp on the
per-mode matrices, the engine's second (exact) integrator, the linear closed loop's
step response (python-control), the describing function, synthetic signals."""
import json
import math

import numpy as np
import pytest

import asecli
from asecli import _core
from asecli.simulation import simulate as S

Q, FP, PULSE = 500.0, 0.2, 1.0   # the source's AE run (docs/simulation.md)


@pytest.fixture(scope="module")
def m1():
    from conftest import MODELS

    return asecli.load_model(MODELS / "model1.toml")


# --- integrators -------------------------------------------------------------------
def test_cvode_matches_scipy_solve_ivp(m1):
    """2 s of the freeplay run (≈ 25 contact events): CVODE vs solve_ivp BDF with event
    location on the same per-mode equations and tolerances."""
    r = S.simulate_model(m1, Q, FP, PULSE, 10.0, 2.0, sensitivity=False)
    ref = S.scipy_reference(m1, Q, FP, [(0.0, 0.01, 0.0, PULSE)], 2.0)
    assert r.completed and len(ref["events"]) > 10
    assert len(r.events) == len(ref["events"])
    np.testing.assert_allclose([e[0] for e in r.events], ref["events"], atol=1e-6)
    scale = np.max(np.abs(ref["alpha"]))
    assert np.max(np.abs(r.history["alpha"] - ref["alpha"])) < 1e-5 * scale
    assert np.max(np.abs(r.history["h"] - ref["h"])) < 1e-5 * np.max(np.abs(ref["h"]))


def test_cvode_matches_exact_path_ae(m1):
    a = S.simulate_model(m1, Q, FP, PULSE, 10.0, 20.0, sensitivity=False)
    b = S.simulate_model(m1, Q, FP, PULSE, 10.0, 20.0, integrator="exact", sensitivity=False)
    assert a.completed and b.completed and a.stats["events"] == b.stats["events"]
    assert np.max(np.abs(a.history["alpha"] - b.history["alpha"])) < 1e-5 * np.max(
        np.abs(a.history["alpha"]))
    assert a.lco.amplitude_deg == pytest.approx(b.lco.amplitude_deg, rel=1e-5)
    assert a.lco.frequency_hz == pytest.approx(b.lco.frequency_hz, rel=1e-5)


def test_exact_path_over_long_output_intervals_keeps_every_contact(m1):
    """An output interval of many LCO periods (0.1 Hz output, LCO near 6.7 Hz): the
    exact integrator sub-steps it at a quarter period of the fastest mode, so it finds
    the same contacts as at the dense output grid and as CVODE. (Before, one step spanned
    the interval: its event search saw one turn of a guard per step, and flowed a bracket
    of many periods backwards until the exponential overflowed.)"""
    runs = [S.simulate_model(m1, 550.0, 0.2, PULSE, 10.0, 20.0, integrator=integ,
                             output_rate=rate, sensitivity=False)
            for integ, rate in (("exact", 0.1), ("exact", 2500.0), ("cvode", 0.1))]
    assert all(r.completed for r in runs)
    events = [r.stats["events"] for r in runs]
    assert events[0] > 100 and len(set(events)) == 1, events
    np.testing.assert_allclose([e[0] for e in runs[0].events], [e[0] for e in runs[1].events],
                               rtol=0, atol=1e-9)


def test_cvode_matches_exact_path_closed_loop(case1):
    """Discrete controller, freeplay, ideal sensor (a quantiser makes any two integrators
    part at the first LSB flip)."""
    case, K = case1
    kw = dict(freeplay_deg=0.05, t_end=1.0, quantise=False, noise_lsb=0.0, sensitivity=False,
              bandwidth=False)
    a = S.simulate_case(case, K, **kw)
    b = S.simulate_case(case, K, integrator="exact", **kw)
    assert a.completed and b.completed and a.stats["samples"] == 2500
    assert np.max(np.abs(a.history["alpha"] - b.history["alpha"])) < 1e-6
    assert np.max(np.abs(a.history["current"] - b.history["current"])) < 1e-4


# --- post-processing ---------------------------------------------------------------
def test_harmonics_of_a_synthetic_signal():
    t = np.arange(0, 10, 1 / 2500)
    f = 3.3
    y = 0.2 + 2.0 * np.sin(2 * np.pi * f * t + 0.3) + 0.1 * np.sin(3 * 2 * np.pi * f * t)
    mean, amps = S.harmonics(t, y, f)
    assert mean == pytest.approx(0.2, abs=1e-9)
    assert amps[0] == pytest.approx(2.0, rel=1e-9) and amps[2] == pytest.approx(0.1, rel=1e-7)
    assert max(amps[1], *amps[3:]) < 1e-9


def test_df_tolerance_uses_the_true_keq_slope():
    """A dk_eq/dA = (4/π) k r √(1 − r²) of the derivation, against a finite difference of
    the engine's k_eq(A)."""
    k, d = 55.2, math.radians(0.2)
    for A in (1.2 * d, 3 * d, 7.5 * d):
        h = 1e-7 * A
        slope = (_core.freeplay_keq(A + h, d, k) - _core.freeplay_keq(A - h, d, k)) / (2 * h)
        r = d / A
        assert A * slope == pytest.approx(4 / math.pi * k * r * math.sqrt(1 - r * r), rel=1e-5)
    D = 0.01
    r = 0.2 / 1.5
    assert S.df_tolerance_deg(1.5, 0.2, D) == pytest.approx(
        1.5 * D * (1 / (r * math.sqrt(1 - r * r)) + 1))


def test_pulses_of_the_source(m1):
    """The source's AE run: 0.1 N m decays to 0, 1 and 10 N m reach the same LCO."""
    runs = {M: S.simulate_model(m1, Q, FP, M, 10.0, 40.0, integrator="exact") for M in
            (0.1, 1.0, 10.0)}
    assert runs[0.1].lco.status == "decayed" and not runs[0.1].lco.settled
    lo, hi = runs[1.0].lco, runs[10.0].lco
    assert lo.settled and hi.settled
    assert lo.amplitude_deg == pytest.approx(hi.amplitude_deg, rel=1e-6)
    assert lo.amplitude_deg == pytest.approx(lo.pitch_amplitude_deg)  # θ = 0 in the AE run
    # the freeplay nonlinearity is odd: even harmonics vanish
    h = lo.signals["gap"].harmonics
    assert max(h[1], h[3]) < 1e-6 * h[0] and h[2] > 1e-4 * h[0]
    assert lo.signals["gap"].fft_frequency_hz == pytest.approx(lo.frequency_hz, rel=1e-3)


def test_homogeneity_in_freeplay(m1):
    """The piecewise-linear loop is positively homogeneous in (δ, state, input): scaling
    δ and the pulse by 2 scales the whole trajectory by 2."""
    a = S.simulate_model(m1, Q, 0.1, 0.5, 10.0, 5.0, integrator="exact", sensitivity=False)
    b = S.simulate_model(m1, Q, 0.2, 1.0, 10.0, 5.0, integrator="exact", sensitivity=False)
    np.testing.assert_allclose(2 * a.history["alpha"], b.history["alpha"], rtol=0,
                               atol=1e-9 * np.max(np.abs(b.history["alpha"])))


# --- DF vs simulation --------------------------------------------------------------
def test_df_and_simulation_agree_ae(m1):
    """Open loop: |A_sim − A_DF| within the first-harmonic bound df_tolerance_deg
    (from the simulated harmonic content) at three q and two freeplays; the frequency
    within the same relative bound."""
    sw = S.lco_sweep(m1, [400.0, 500.0, 600.0], [0.05, 0.2], t_end=40.0)
    assert len(sw.points) == 6
    for p in sw.points:
        assert p.status == "lco" and p.agrees, p
        assert abs(p.amplitude_deg - p.df_match_deg) <= p.tolerance_deg
        # the bound is not vacuous here: less than 15 % of the amplitude
        assert p.tolerance_deg < 0.15 * p.df_match_deg


def test_df_and_simulation_agree_closed_loop(case1):
    case, K = case1
    sw = S.lco_sweep(None, [0.0, 2000.0], [0.2], case=case, controller=K, t_end=20.0)
    assert len(sw.points) == 2
    for p in sw.points:
        assert p.status == "lco" and p.agrees and p.predicted, p


@pytest.mark.slow
def test_case13_has_an_lco_the_describing_function_misses():
    """Case 13 at its design point, freeplay 0.2°: a large initial pulse settles on the
    DF's stable LCO (amplitude within the first-harmonic bound, frequency within 1 %);
    a small one on a second, smaller oscillation at another frequency, which the sweep
    reports as not predicted by the DF rather than as a disagreement with the nearest
    branch."""
    from asecli.io.cases import bundled_case, load_case
    from asecli.synthesis.design import design_controller

    case = load_case(bundled_case(13))
    K = design_controller(case).reduced
    big, small = (S.lco_sweep(None, [case.design.q], [0.2], case=case, controller=K,
                              t_end=60.0, pulse_moment=pm).points[0] for pm in (500.0, 5.0))
    assert big.status == "lco" and big.predicted and big.agrees, big
    assert len(big.df_stable_hz) == 1
    assert big.frequency_hz == pytest.approx(big.df_stable_hz[0], rel=0.01)
    assert small.status == "lco" and small.predicted is False and small.agrees is None, small
    assert small.amplitude_deg < 0.5 * big.amplitude_deg


# --- closed loop ---------------------------------------------------------------------
def test_closed_loop_linear_step_matches_linear_analysis(case1):
    """No freeplay, no saturation, ideal sensor, continuous controller: the simulated
    step is the linear closed loop's step response (python-control on
    analysis.controller_loop)."""
    import control

    from asecli.closedloop.analysis import controller_loop

    case, K = case1
    r = S.simulate_case(case, K, freeplay_deg=0.0, t_end=1.0, quantise=False, noise_lsb=0.0,
                        saturate=False, discrete=False, command_deg=1.0, sensitivity=False,
                        bandwidth=False)
    Scl = controller_loop(case.model, K, case.design.speed, case.design.q).close(0.0)
    sys = control.ss(Scl.A, Scl.B, Scl.C, Scl.D)
    i, o = list(Scl.inputs).index("theta_cmd"), list(Scl.outputs).index("alpha")
    t = r.history["t"]
    y = control.forced_response(sys[o, i], t, np.full_like(t, math.radians(1.0))).outputs
    assert np.max(np.abs(r.history["alpha"] - y)) < 1e-6


def test_closed_loop_case1_full(case1):
    """Discrete controller, freeplay, saturation, quantised noisy sensor, 1° step."""
    case, K = case1
    kw = dict(freeplay_deg=0.05, t_end=4.0, integrator="exact", sensitivity=False)
    r = S.simulate_case(case, K, **kw)
    assert r.completed and r.stats["samples"] == 10000
    lsb = 2 * math.pi / 2 ** case.model.data.sensor.bits
    counts = r.history["sensor"] / lsb
    assert np.max(np.abs(counts - np.round(counts))) < 1e-6
    kt, tp = case.model.data.actuator.k_T, case.model.data.actuator.T_peak
    assert np.max(np.abs(r.history["torque"])) <= tp * (1 + 1e-12)
    np.testing.assert_allclose(r.history["torque"], kt * r.history["current"])
    st = r.step
    assert st["rise_time_s"] is not None and st["rise_time_s"] > 0
    assert abs(st["ess_mean_deg"]) < 0.1 and st["cr1_A"] > 0
    assert st["omega_n_hz"] > 0
    assert st["max_spring_deflection_deg"] >= 0.05
    # seeded noise: reproducible, and another seed gives another history
    again = S.simulate_case(case, K, **kw)
    np.testing.assert_array_equal(again.history["sensor"], r.history["sensor"])
    other = S.simulate_case(case, K, seed=2, **kw)
    assert np.any(other.history["sensor"] != r.history["sensor"])
    json.dumps(r.to_dict(), allow_nan=False)


def test_sensitivity_rerun(m1):
    r = S.simulate_model(m1, Q, FP, PULSE, 10.0, 10.0, integrator="exact", sensitivity=True)
    s = r.sensitivity
    assert s["scale"] == 1.01 and s["scaled"] == "pulse" and s["rerun_completed"]
    assert s["max_difference_deg"] > 0


def test_partial_result_on_failure(m1):
    r = S.simulate_model(m1, Q, FP, PULSE, 10.0, 1.0, max_steps=2)
    assert r.partial and not r.completed and "CV_TOO_MUCH_WORK" in r.message
    assert len(r.history["t"]) < 2501
    with pytest.raises(asecli.NumericalError):
        r.raise_if_failed()


def test_bad_input_raises(m1):
    with pytest.raises(asecli.InvalidInput):
        S.simulate_model(m1, Q, -0.1)
    with pytest.raises(asecli.InvalidInput):
        S.simulate_model(m1, Q, FP, t_end=0.0)
    with pytest.raises(asecli.InvalidInput):
        S.simulate_model(m1, Q, FP, integrator="rk4")


# --- CLI -----------------------------------------------------------------------------
def test_cli_json_contract(cli, model1_path, m1, tmp_path):
    csv, png = tmp_path / "h.csv", tmp_path / "h.png"
    out = cli("simulate", model1_path, "--q", Q, "--freeplay-deg", FP, "--pulse-moment", PULSE,
              "--pulse-ms", 10, "--t-end", 8, "--json", "--csv", csv, "--plot", png,
              "--integrator", "exact")
    assert out.returncode == 0, out.stderr
    d = json.loads(out.stdout)
    assert d["t_end"] == 8 and d["completed"] is True
    assert isinstance(d["steps"], int) and isinstance(d["events"], int) and d["events"] > 0
    lco = d["lco"]
    assert isinstance(lco["settled"], bool)
    for k in ("amplitude_deg", "pitch_amplitude_deg", "frequency_hz"):
        assert isinstance(lco[k], float)
    api = S.simulate_model(m1, Q, FP, PULSE, 10.0, 8.0, integrator="exact")
    assert d["events"] == api.stats["events"]
    assert lco["amplitude_deg"] == pytest.approx(api.lco.amplitude_deg, rel=1e-12)
    rows = np.loadtxt(csv, delimiter=",", skiprows=1)
    header = csv.read_text().splitlines()[0].split(",")
    assert header[:3] == ["t_s", "h_m", "alpha_deg"] and rows.shape == (8 * 2500 + 1, len(header))
    np.testing.assert_allclose(rows[:, 2], np.degrees(api.history["alpha"]), rtol=1e-9, atol=1e-12)
    assert png.read_bytes()[:4] == b"\x89PNG"


def test_cli_case_mode(cli, controller_file):
    out = cli("simulate", "--case", 1, "--controller", controller_file, "--q", 0,
              "--freeplay-deg", 0.05, "--t-end", 2, "--integrator", "exact", "--json")
    assert out.returncode == 0, out.stderr
    d = json.loads(out.stdout)
    assert d["loop"] == "closed_loop" and d["q"] == 0 and d["step"]["rise_time_s"] > 0


@pytest.mark.parametrize("args", [
    ("--q", 500, "--freeplay-deg", -0.2),
    ("--q", 500, "--t-end", 0),
    ("--q", -5),
    ("--q", 500, "--freeplay-deg", 0.1, 0.2),
    ("--controller", "K.json"),
])
def test_cli_bad_input_exit_2(cli, model1_path, args):
    out = cli("simulate", model1_path, *args)
    assert out.returncode == 2
    assert out.stdout == "" and len(out.stderr.strip().splitlines()) == 1


def test_cli_missing_files_exit_2(cli, tmp_path):
    out = cli("simulate", tmp_path / "nope.toml", "--q", 500)
    assert out.returncode == 2 and len(out.stderr.strip().splitlines()) == 1
    out = cli("simulate", "--case", 1)  # no controller
    assert out.returncode == 2


def test_cli_numerical_failure_exit_3(cli, model1_path):
    out = cli("simulate", model1_path, "--q", 500, "--freeplay-deg", 0.2, "--t-end", 1,
              "--max-steps", 2, "--json")
    assert out.returncode == 3
    d = json.loads(out.stdout)
    assert d["completed"] is False and d["partial"] is True
    assert "numerical failure" in out.stderr and len(out.stderr.strip().splitlines()) == 1


def test_cli_lco_sweep(cli, model1_path, tmp_path):
    png = tmp_path / "s.png"
    out = cli("simulate", model1_path, "--lco-sweep", 450, 550, 2, "--freeplay-deg", 0.1,
              "--t-end", 40, "--integrator", "exact", "--json", "--plot", png, "--quiet")
    assert out.returncode == 0, out.stderr
    d = json.loads(out.stdout)
    assert [p["q"] for p in d["points"]] == [450.0, 550.0]
    assert all(p["agrees"] for p in d["points"])
    assert png.read_bytes()[:4] == b"\x89PNG"


def test_lco_classifier_separates_chatter_from_growth():
    """A periodic oscillation (steady or growing) crosses its mid-range once per period;
    noise-driven chatter does not, and is classed irregular rather than growing."""
    from asecli.simulation.simulate import _signal_lco

    t = np.arange(0.0, 8.0, 1 / 2500)
    steady = _signal_lco(t, 0.01 * np.sin(2 * np.pi * 5 * t), 1.0, 1e-9, 0.25)
    growing = _signal_lco(t, 0.01 * np.exp(0.5 * t) * np.sin(2 * np.pi * 5 * t), 1.0, 1e-9,
                          0.25)
    rng = np.random.default_rng(3)
    noise = 0.01 * np.convolve(rng.standard_normal(t.size), np.ones(25) / 25, "same")
    chatter = _signal_lco(t, noise * (1 + 0.3 * (t > 7.0)), 1.0, 1e-9, 0.25)
    assert steady.settled and not steady.irregular
    assert growing.growing and not growing.irregular and not growing.settled
    assert chatter.irregular and not chatter.settled
