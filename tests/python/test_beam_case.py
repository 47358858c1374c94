"""A case on a pivoted [beam] fin end to end (docs/beam.md, "The fin on its shaft"): the
q-method's per-mode weights, an H∞ design whose loop is rechecked by the routes the
typical-section cases use (python-control's interconnection against the engine's closure,
the weighted norm recomputed from the controller file, δq closure against the plant
rebuilt, the μ-method against the rebuilt p-method), the time simulation with freeplay at
the shaft against the describing function, open and closed loop, and the command line."""

import json
import math

import numpy as np
import pytest

from asecli import _core
from asecli.closedloop import analysis as an
from asecli.closedloop.standard import loop_checks
from asecli.engine.model import to_control
from asecli.errors import InvalidInput
from asecli.io.cases import load_case
from asecli.io.controller import load_controller
from asecli.simulation import simulate as S
from asecli.synthesis.design import design_controller, reduced_path
from asecli.synthesis.plant import Z_Q_MARGIN, z_q_peaks

from test_beam_plant import FIN, WING, beam_text

# Case 1's design point, reference and weights on the small fin of test_beam_plant.py, the
# q-method's W_q by the rule per mode.
CASE = """schema = 1
[case]
title = "small fin on its shaft, q-method, H-infinity"
[model]
file = "fin.toml"
[design]
altitude_m = -10000.0
mach = 0.0448
[method]
name = "q"
q_dist_Pa = 1500.0
[synthesis]
type = "hinf"
reduced_order = ORDER
reduction = "balanced"
[reference]
omega_hz = 6.0
zeta = 0.707
[weights.W_cmd]
g_deg = 3.0
omega_hz = 2.0
kappa = 0.1
[weights.W_n]
g_deg = 0.022
[weights.W_F]
g_N = 1400.0
omega_hz = 0.03
kappa = 0.001
[weights.W_M]
g_Nm = 25.0
omega_hz = 0.03
kappa = 0.001
[weights.W_act]
g_per_Nm = 0.057
omega_hz = 100.0
kappa = 100.0
[weights.W_per]
g_per_deg = 2.5
omega_hz = 6.0
kappa = 0.01
[weights.W_s1]
g_per_deg = 0.1
[weights.W_s2]
g_deg = 0.022
omega_hz = 10.0
kappa = 10000.0
[weights.W_q1]
margin = 1.5
[weights.W_q2]
omega_rad_s = 10.0
kappa = 0.001
"""
ORDER = 12


def write_case(d, order=ORDER, fin=FIN):
    (d / "fin.toml").write_text(beam_text(**fin))
    p = d / "fin_case.toml"
    p.write_text(CASE.replace("ORDER", str(order)))
    return p


@pytest.fixture(scope="module")
def beam_case(tmp_path_factory):
    d = tmp_path_factory.mktemp("beam_case")
    path = write_case(d)
    case = load_case(path)
    design = design_controller(case)
    k = d / "K.json"
    design.full.save(k)
    design.reduced.save(reduced_path(k))
    return case, design, k


def test_beam_case_weights_follow_the_rule_per_mode(tmp_path):
    case = load_case(write_case(tmp_path))
    dofs = case.model.engine.dof_names()
    assert dofs == ["eta1", "eta2", "eta3"]
    peaks = z_q_peaks(case.model, case.design.speed, case.weights["W_cmd"])
    assert len(peaks) == 3 and all(p > 0 for p, _ in peaks)
    for d, (p, _) in zip(dofs, peaks):
        assert abs(case.weights[f"W_q1_{d}"](0.0)) == pytest.approx(1 / (Z_Q_MARGIN * p),
                                                                    rel=1e-12)
        assert abs(case.weights[f"W_q2_{d}"](0.0)) == pytest.approx(1500.0 * Z_Q_MARGIN * p,
                                                                    rel=1e-12)
    assert case.implied_q_dist() == pytest.approx({d: 1500.0 for d in dofs}, rel=1e-12)
    P = case.plant()
    (dq,) = [c for c in P.channels if c.name == "dq"]
    assert dq.inputs == ("w_q1", "w_q2", "w_q3") and dq.kind == "real-repeated"
    # [w_q1..3, w_s, d_F, d_M, d_n, d_cmd, u] -> [z_q1..3, z_s, e_per, e_act, theta_cmd,
    # alpha_meas]: the typical section's plant with one δq channel per mode.
    assert list(P.P.input_labels) == ["w_q1", "w_q2", "w_q3", "w_s", "d_F", "d_M", "d_n",
                                      "d_cmd", "u"]
    assert list(P.P.output_labels) == ["z_q1", "z_q2", "z_q3", "z_s", "e_per", "e_act",
                                       "theta_cmd", "alpha_meas"]


def test_beam_case_refuses_typical_section_gains(tmp_path):
    p = write_case(tmp_path)
    p.write_text(p.read_text().replace("margin = 1.5", "g_plunge_Pa_per_N = 9.13"))
    with pytest.raises(Exception, match=r"weights\.W_q1\.g_plunge_Pa_per_N.*allowed here: margin"):
        load_case(p)


def test_undamped_beam_case_is_refused_naming_the_damping(tmp_path):
    p = write_case(tmp_path, fin=dict(FIN, damping_ratio=0.0))
    with pytest.raises(InvalidInput, match=r"weights\.W_q1: max\|z_q\| per mode needs a "
                                           r"decaying step response.*damping_ratio > 0"):
        load_case(p)


def test_clamped_beam_case_is_refused(tmp_path):
    p = write_case(tmp_path, fin=WING)
    with pytest.raises(Exception, match=r"clamped \[beam\] \(a wing, no shaft\)"):
        load_case(p)


def test_beam_design_and_its_loop_recheck(beam_case):
    case, design, k = beam_case
    s = design.summary()
    assert s["reduced_closed_loop_stable"]
    assert s["closed_loop_hinf_norm"] <= s["gamma"] * (1 + 1e-6)
    assert s["weighted_norm_reduced"] >= s["closed_loop_hinf_norm"] * (1 - 1e-6)
    for p in (k, reduced_path(k)):
        c = loop_checks(case, load_controller(p))
        assert c["weighted_loop_stable"]
        assert c["weighted_norm_recomputed"] == pytest.approx(c["weighted_norm_stated"],
                                                              rel=1e-4)
        assert c["lft_closure_max_rel_diff"] < 1e-9


def test_beam_loop_closure_matches_python_control(beam_case):
    import control as ct

    case, design, _ = beam_case
    K = design.reduced
    U, q = case.design.speed, case.design.q
    G = to_control(_core.ase_plant(case.model.engine, U, q).P)
    Kc = K.continuous
    Gn = ct.ss(G.A, G.B, G.C, G.D, inputs=list(G.input_labels),
               outputs=list(G.output_labels), name="G")
    Kn = ct.ss(Kc.A, Kc.B, Kc.C, Kc.D, inputs=["theta_cmd", "alpha_meas"], outputs=["current"],
               name="K")
    w_q = [f"w_q_eta{i + 1}" for i in range(3)]
    ref = ct.interconnect([Gn, Kn], inplist=w_q + ["F_ext", "M_ext", "theta_cmd"],
                          outlist=list(G.output_labels))
    ours = an.controller_loop(case.model, K, U, q)
    assert ours.channels == 3
    for w in (0.5, 6.0, 40.0):
        a = ref(1j * w)
        b = np.asarray(to_control(ours.P)(1j * w))[: a.shape[0], : a.shape[1]]
        assert np.max(np.abs(a - b)) <= 1e-8 * np.max(np.abs(a))
    assert max(np.linalg.eigvals(ref.A).real) == pytest.approx(
        max(np.linalg.eigvals(ours.P.A).real), rel=1e-8)


def test_beam_mu_and_rebuilt_limits_agree(beam_case):
    case, design, _ = beam_case
    U, q0 = case.design.speed, case.design.q
    rng = (-20000.0, 40000.0)
    mu = an.instability_limits(case.model, design.reduced, U, q0, rng)
    p = an.rebuilt_limits(case.model, design.reduced, U, q0, rng)
    assert not mu.unstable_at_design
    assert mu.upper is not None
    for a, b in ((mu.upper, p.upper), (mu.lower, p.lower)):
        if a is None:
            assert b is None
            continue
        assert abs(a.q - b.q) < 0.05
        assert a.frequency_hz == pytest.approx(b.frequency_hz, rel=1e-4)
    # The real-μ sweep on the loop's n δq channels (δq I_n): no scan in q, the same
    # limits where they are within its reach.
    rmu = an.real_mu_limits(case.model, design.reduced, U, q0)
    assert rmu["upper"] is not None
    assert rmu["upper"]["q"] == pytest.approx(mu.upper.q, abs=0.05)
    assert rmu["upper"]["frequency_hz"] == pytest.approx(mu.upper.frequency_hz, rel=1e-4)
    if mu.lower is not None and rmu["lower"] is not None:
        assert rmu["lower"]["q"] == pytest.approx(mu.lower.q, abs=0.05)
    # Each limit a genuine boundary: stable inside, unstable just outside.
    for q, inside in ((mu.upper.q, -1.0),):
        for dq, stable in ((inside, True), (-inside, False)):
            A = an.controller_loop(case.model, design.reduced, U, q + dq).closed_a(0.0)
            assert (np.max(np.linalg.eigvals(A).real) < 0) == stable


def test_beam_closed_loop_lco_points_are_neutral_with_the_spring_as_feedback(beam_case):
    """The closed-loop DF crossings k_eq (the shaft spring's rank-one change in the kept
    modes, with_pitch_stiffness) against the plant at k_shaft with the change applied as
    what it is physically, a torque Δk (alpha − theta), Δk = k_eq − k_shaft, pulling the fin
    back (−Δk (alpha − theta) through M_ext, a moment about the shaft) and driving the rotor
    through the gear (+Δk (alpha − theta)/N, which the plant takes as a motor current
    /(N k_T)), closed with the controller by python-control: neutrally stable at each k_eq,
    at the crossing's frequency."""
    import control as ct

    case, design, _ = beam_case
    U, q, k = case.design.speed, Q_CLOSED_LCO, FIN["k_shaft"]
    act = case.model.data.actuator
    r = an.closed_loop_lco(case.model, design.reduced, U, q, [0.1, 0.2])
    assert r["crossings"], f"expected a describing-function crossing at {q} Pa"
    G = _core.ase_plant(case.model.engine, U, q).close(0.0)
    col = G.B[:, G.inputs.index("M_ext")] - G.B[:, G.inputs.index("current")] / (act.N * act.k_T)
    c_g = G.C[G.outputs.index("alpha")] - G.C[G.outputs.index("theta")]
    Kc = design.reduced.continuous
    Kn = ct.ss(Kc.A, Kc.B, Kc.C, Kc.D, inputs=["theta_cmd", "alpha_meas"],
               outputs=["current"], name="K")
    for c in r["crossings"]:
        Gn = ct.ss(G.A - (c["k_eq"] - k) * np.outer(col, c_g), G.B, G.C, G.D,
                   inputs=list(G.inputs), outputs=list(G.outputs), name="G")
        loop = ct.interconnect([Gn, Kn], inplist=["F_ext", "M_ext", "theta_cmd"],
                               outlist=list(G.outputs))
        eig = np.linalg.eigvals(loop.A)
        crit = eig[np.argmax(eig.real)]
        assert abs(crit.real) < 1e-7 * abs(crit), (c, crit)
        assert abs(crit.imag) / (2 * np.pi) == pytest.approx(c["frequency_hz"], rel=1e-7)
    a1, a2 = (x["branches"] for x in r["lco"])
    for b1, b2 in zip(a1, a2):      # k_eq depends on A/δ only
        assert b2["amplitude_deg"] == pytest.approx(2 * b1["amplitude_deg"], rel=1e-9)


def test_beam_open_loop_simulation_agrees_with_the_describing_function(tmp_path):
    """Freeplay in the shaft spring of the open-loop fin (shaft held): the simulated LCO
    amplitude against the DF's within its first-harmonic bound, as for Model 1."""
    from asecli import load_model

    (tmp_path / "fin.toml").write_text(beam_text(**FIN))
    m = load_model(tmp_path / "fin.toml")
    sw = S.lco_sweep(m, [Q_LCO], [0.2], t_end=20.0)
    (p,) = sw.points
    assert p.status == "lco" and p.agrees, p
    assert abs(p.amplitude_deg - p.df_match_deg) <= p.tolerance_deg
    # The bound is not vacuous: a fifth of the amplitude at most.
    assert p.tolerance_deg < 0.2 * p.df_match_deg


Q_LCO = 400.0
Q_CLOSED_LCO = 1000.0


def test_beam_closed_loop_simulation_agrees_with_the_describing_function(beam_case):
    """Freeplay in the shaft spring of the closed loop (no command, quantiser or noise):
    the simulated LCO against the closed-loop DF, as case 1's (test_simulate.py): an LCO,
    predicted by the DF's stable branch and within its first-harmonic bound. (The bound is
    wide here, 80–120 % of the amplitude: the shaft's LCO carries 15–21 % harmonics.)"""
    case, design, _ = beam_case
    sw = S.lco_sweep(None, [case.design.q, Q_CLOSED_LCO], [0.2], case=case,
                     controller=design.reduced, t_end=20.0)
    assert len(sw.points) == 2
    for p in sw.points:
        assert p.status == "lco" and p.agrees and p.predicted, p


def test_cli_margins_and_simulate_a_beam_case(cli, beam_case):
    """The command line on a beam case with its designed controller (the synthesis is
    design_controller's above; `asecli synth` writes the same files): exit 0, JSON out."""
    case, _, k = beam_case
    K = reduced_path(k)
    r = cli("margins", case.path, "--controller", K, "--q", "0", "400", "--json", "--quiet")
    assert r.returncode == 0, r.stderr
    m = json.loads(r.stdout)
    assert [x["q"] for x in m["at_q"]] == [0.0, 400.0]
    assert all(x["actuator_input"]["closed_loop_stable"] for x in m["at_q"])
    r = cli("simulate", "--case", case.path, "--controller", K, "--q", "400",
            "--freeplay-deg", "0.2", "--t-end", "1", "--json", "--quiet")
    assert r.returncode == 0, r.stderr
    sim = json.loads(r.stdout)
    assert sim["completed"] and sim["freeplay_deg"] == 0.2 and sim["events"] > 0
    assert math.isfinite(sim["max_pitch_deg"])
