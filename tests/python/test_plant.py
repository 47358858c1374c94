"""Weights, the generalised plant and max|z_q| (docs/user-guide.md)."""
import doctest
import math
from pathlib import Path

import control
import numpy as np
import pytest

import asecli
from asecli import _core
from asecli.synthesis import plant
from asecli.synthesis import weights
from asecli.errors import InvalidInput, NumericalError

DEG = math.pi / 180.0
MODELS = Path(__file__).resolve().parents[2] / "data" / "models"
FREQS_HZ = [0.05, 0.7, 3.0, 12.0, 80.0]


def jw(f_hz):
    return 2j * math.pi * f_hz


def resp(system, out, inp, s):
    """Frequency response of one channel of a named-signal system at s."""
    i, o = system.input_labels.index(inp), system.output_labels.index(out)
    return complex(np.atleast_2d(system(s))[o, i])


def siso(system, s):
    return complex(system(s))


def common_weights():
    """Model 1 base weights of the source (plant wiring names are applied by the plant)."""
    lp, hp, k = weights.low_pass, weights.high_pass, weights.constant
    n = dict(inputs="in", outputs="out")
    return {
        "W_cmd": lp(3 * DEG, 2.0, 0.1, name="W_cmd", **n),
        "W_model": weights.reference_model(6.0, 0.707),
        "W_F": lp(1400.0, 0.03, 0.001, name="W_F", **n),
        "W_M": lp(25.0, 0.03, 0.001, name="W_M", **n),
        "W_n": k(0.022 * DEG, name="W_n", **n),
        "W_s1": k(0.1 / DEG, name="W_s1", **n),
        "W_s2": hp(0.022 * DEG, 10.0, 1e4, name="W_s2", **n),
        "W_per": lp(2.5 / DEG, 6.0, 0.01, name="W_per", **n),
        "W_act": hp(0.057, 100.0, 100.0, name="W_act", **n),
    }


def q_weights(q_dist=500.0, z=(0.073, 0.00128), corner_hz=10.0 / (2 * math.pi)):
    n = dict(inputs="in", outputs="out")
    w = {}
    for ch, zq in zip(("h", "alpha"), z):
        w[f"W_q1_{ch}"] = weights.constant(1 / (1.5 * zq), name="W_q1", **n)
        w[f"W_q2_{ch}"] = weights.low_pass(q_dist * 1.5 * zq, corner_hz, 0.001, name="W_q2", **n)
    return w


def g_weights(delta_c=2.0, constant_c2=False):
    n = dict(inputs="in", outputs="out")
    c2 = (weights.constant(delta_c * 0.876, name="W_c2", **n) if constant_c2 else
          weights.low_pass(delta_c * 0.876, 6.0, 0.01, name="W_c2", **n))
    return {"W_c1": weights.constant(1.141, name="W_c1", **n), "W_c2": c2}


def k_weights(delta_k):
    n = dict(inputs="in", outputs="out")
    return {"W_k1": weights.constant(2.0, name="W_k1", **n),
            "W_k2": weights.constant(delta_k / 2.0, name="W_k2", **n)}


@pytest.fixture(scope="module")
def m1():
    return asecli.load_model(MODELS / "model1.toml")


@pytest.fixture(scope="module")
def design(m1):
    c = m1.flight()
    return c.speed, c.q


def physical(model, speed, q0):
    return asecli.to_control(_core.ase_plant(model.engine, speed, q0).P)


# --- weights in closed form ------------------------------------------------------------

def test_weight_docstring_examples():
    assert doctest.testmod(weights).failed == 0


@pytest.mark.parametrize("g,f,kappa", [(3.0, 2.0, 0.1), (1400.0, 0.03, 0.001), (0.5, 6.0, 0.01)])
def test_low_pass_closed_form(g, f, kappa):
    W = weights.low_pass(g, f, kappa, name="W", inputs="a", outputs="b")
    w = 2 * math.pi * f
    assert W.input_labels == ["a"] and W.output_labels == ["b"] and W.nstates == 1
    np.testing.assert_allclose(control.poles(W), [-w], rtol=1e-10)
    assert abs(siso(W, -w / kappa)) < 1e-9 * g  # the zero
    assert abs(siso(W, 0)) == pytest.approx(g, rel=1e-12)
    assert abs(siso(W, 1e6j * w)) == pytest.approx(g * kappa, rel=1e-5)
    # |W(jω)|² = g² (1 + κ²)/2 at the corner
    assert abs(siso(W, 1j * w)) == pytest.approx(g * math.sqrt((1 + kappa**2) / 2), rel=1e-12)


@pytest.mark.parametrize("g,f,kappa", [(0.057, 100.0, 100.0), (0.022 * DEG, 10.0, 1e4)])
def test_high_pass_closed_form(g, f, kappa):
    W = weights.high_pass(g, f, kappa, name="W", inputs="a", outputs="b")
    w = 2 * math.pi * f
    assert abs(siso(W, -w)) < 1e-9 * g * kappa  # the zero
    np.testing.assert_allclose(control.poles(W), [-kappa * w], rtol=1e-10)
    assert abs(siso(W, 0)) == pytest.approx(g, rel=1e-12)
    assert W.D[0, 0] == pytest.approx(g * kappa, rel=1e-12)
    # |W(jω)|² = g² 2/(1 + 1/κ²) at the zero
    assert abs(siso(W, 1j * w)) == pytest.approx(g * math.sqrt(2 / (1 + kappa**-2)), rel=1e-12)


@pytest.mark.parametrize("g0,g10,kappa", [(1400.0, 5.6, 0.001), (2800.0, 16.8, 0.001),
                                          (50.0, 1.0, 0.001), (0.1, 0.5, 100.0)])
def test_weight_from_two_gains(g0, g10, kappa):
    W = weights.from_gains(g0, g10, kappa, name="W", inputs="a", outputs="b")
    assert abs(siso(W, 0)) == pytest.approx(g0, rel=1e-12)
    assert abs(siso(W, jw(10.0))) == pytest.approx(g10, rel=1e-10)
    r = g10 / g0
    x2 = (1 - r * r) / (r * r - kappa**2) if kappa < 1 else (r * r - 1) / (1 - (r / kappa) ** 2)
    f = weights.corner_hz_from_gains(g0, g10, kappa)
    assert f == pytest.approx(10.0 / math.sqrt(x2), rel=1e-12)


def test_case2_force_weight_corner():
    # 1400 N at 0 Hz, 5.6 N at 10 Hz, κ = 0.001: x² = (1 − 1.6e-5)/(1.6e-5 − 1e-6)
    assert weights.corner_hz_from_gains(1400.0, 5.6, 0.001) == pytest.approx(0.038730, rel=1e-4)


def test_reference_model():
    W = weights.reference_model(6.0, 0.707)
    wn = 2 * math.pi * 6.0
    assert W.input_labels == ["theta_cmd"] and W.output_labels == ["theta_ref"]
    assert abs(siso(W, 0)) == pytest.approx(1.0, rel=1e-12)
    assert abs(siso(W, 1j * wn)) == pytest.approx(1 / (2 * 0.707), rel=1e-12)
    np.testing.assert_allclose(sorted(abs(control.poles(W))), [wn, wn], rtol=1e-10)


@pytest.mark.parametrize("call,match", [
    (lambda: weights.low_pass(1.0, 2.0, 2.0, name="W", inputs="a", outputs="b"), "< 1"),
    (lambda: weights.low_pass(1.0, 2.0, 1.0, name="W", inputs="a", outputs="b"), "constant"),
    (lambda: weights.high_pass(1.0, 2.0, 0.5, name="W", inputs="a", outputs="b"), "> 1"),
    (lambda: weights.low_pass(1.0, 0.0, 0.1, name="W", inputs="a", outputs="b"), "frequency"),
    (lambda: weights.high_pass(1.0, -5.0, 10.0, name="W", inputs="a", outputs="b"), "frequency"),
    (lambda: weights.low_pass(-1.0, 2.0, 0.1, name="W", inputs="a", outputs="b"), "W: g = -1"),
    (lambda: weights.low_pass(1.0, math.inf, 0.1, name="W", inputs="a", outputs="b"), "finite"),
    (lambda: weights.constant(0.0, name="W", inputs="a", outputs="b"), "> 0"),
    (lambda: weights.from_gains(1400.0, 2000.0, 0.001, name="W", inputs="a", outputs="b"),
     "between 1 and kappa"),
    (lambda: weights.from_gains(1400.0, 1.0, 0.001, name="W", inputs="a", outputs="b"),
     "between 1 and kappa"),
    (lambda: weights.reference_model(0.0, 0.7), "natural frequency"),
    (lambda: weights.low_pass(1.0, 2.0, 0.1, name="W", inputs=["a", "b"], outputs="c"),
     "one signal"),
])
def test_weight_refusals(call, match):
    with pytest.raises(InvalidInput, match=match):
        call()


# --- the generalised plant --------------------------------------------------------------

def gk_weights():
    return {**g_weights(), **k_weights(5.52)}


@pytest.mark.parametrize("method,extra,n", [("q", q_weights, 18), ("g", g_weights, 17),
                                            ("gq", g_weights, 17), ("gk", gk_weights, 17)])
def test_model1_state_count(m1, design, method, extra, n):
    # 4 structural + 2 aero (R. T. Jones) + 2 motor + weights (docs/user-guide.md: Weights, generalised plant and cases)
    G = plant.generalised_plant(m1, *design, method, {**common_weights(), **extra()})
    assert G.n_states == n
    assert sum(s.startswith("ase_") for s in G.P.state_labels) == 8


def test_model2_reduced_state_counts():
    data = _core.ModelData(asecli.load_model(MODELS / "model2.toml").data)
    data.aero.fit, data.aero.fit_terms = "reduced", 3
    m2 = asecli.Model(data)
    c = m2.flight()
    q = plant.generalised_plant(m2, c.speed, c.q, "q", {**common_weights(), **q_weights()})
    g = plant.generalised_plant(m2, c.speed, c.q, "g", {**common_weights(), **g_weights()})
    assert (q.n_states, g.n_states) == (28, 27)


def test_signals_and_channels(m1, design):
    G = plant.generalised_plant(m1, *design, "q", {**common_weights(), **q_weights()})
    assert G.P.input_labels == ["w_q1", "w_q2", "w_s", "d_F", "d_M", "d_n", "d_cmd", "u"]
    assert G.P.output_labels == ["z_q1", "z_q2", "z_s", "e_per", "e_act", "theta_cmd",
                                 "alpha_meas"]
    assert [c.kind for c in G.channels] == ["real-repeated", "complex", "performance"]
    assert (G.n_meas, G.n_ctrl) == (2, 1)
    gk = plant.generalised_plant(m1, *design, "gk",
                                 {**common_weights(), **g_weights(), **k_weights(5.0)})
    assert gk.P.input_labels[:2] == ["w_c", "w_k"]
    assert gk.P.output_labels[:2] == ["z_c", "z_k"]


def test_q_channels_are_weight_times_physical_plant(m1, design):
    """Each channel of the generalised plant equals the product of separately evaluated
    frequency responses of the weights and the engine's physical plant."""
    W = {**common_weights(), **q_weights()}
    G = plant.generalised_plant(m1, *design, "q", W).P
    P = physical(m1, *design)
    for f in FREQS_HZ:
        s = jw(f)
        w = {k: siso(v, s) for k, v in W.items()}
        expect = {
            ("z_s", "d_F"): w["W_s1"] * resp(P, "alpha", "F_ext", s) * w["W_F"],
            ("z_s", "d_M"): w["W_s1"] * resp(P, "alpha", "M_ext", s) * w["W_M"],
            ("z_q1", "u"): w["W_q1_h"] * resp(P, "z_q_h", "current", s),
            ("z_q2", "w_q1"): w["W_q1_alpha"] * resp(P, "z_q_alpha", "w_q_h", s) * w["W_q2_h"],
            ("e_act", "u"): w["W_act"] * resp(P, "motor_torque", "current", s),
            ("e_per", "d_cmd"): w["W_per"] * w["W_model"] * w["W_cmd"],
            ("e_per", "u"): -w["W_per"] * resp(P, "alpha", "current", s),
            ("theta_cmd", "d_cmd"): w["W_cmd"],
            ("alpha_meas", "u"): resp(P, "alpha_meas", "current", s),
            ("alpha_meas", "w_s"): w["W_s2"],
            ("alpha_meas", "d_n"): w["W_n"],
            ("theta_cmd", "u"): 0.0,
        }
        for (out, inp), want in expect.items():
            got = resp(G, out, inp, s)
            assert abs(got - want) <= 1e-8 * max(abs(want), 1e-12), (f, out, inp, got, want)


def test_g_damping_channel(m1, design):
    W = {**common_weights(), **g_weights()}
    G = plant.generalised_plant(m1, *design, "g", W).P
    P = physical(m1, *design)
    for f in FREQS_HZ:
        s = jw(f)
        got = resp(G, "z_c", "w_c", s)
        want = siso(W["W_c1"], s) * resp(P, "alpha_dot", "M_ext", s) * siso(W["W_c2"], s)
        assert got == pytest.approx(want, rel=1e-9)


def close(M, n_unc, delta):
    """F_u of a frequency-response matrix with Δ = δ I on its first n_unc channels."""
    M11, M12 = M[:n_unc, :n_unc], M[:n_unc, n_unc:]
    M21, M22 = M[n_unc:, :n_unc], M[n_unc:, n_unc:]
    D = delta * np.eye(n_unc)
    return M22 + M21 @ D @ np.linalg.solve(np.eye(n_unc) - M11 @ D, M12)


def test_dq_channel_closure_is_the_plant_at_another_q(m1, design):
    """Closing w̃_q = δ z̃_q is the plant at q0 + δq(s), δq = δ W_q1 W_q2(s) — at DC the
    physical plant rebuilt by the engine at q0 + δ q_dist, elsewhere the LFT of the
    engine's own δq channel with the complex δq(jω)."""
    speed, q0 = design
    q_dist, delta = 500.0, 0.6
    W = {**common_weights(), **q_weights(q_dist)}
    G = plant.generalised_plant(m1, speed, q0, "q", W).P
    rebuilt = physical(m1, speed, q0 + delta * q_dist)
    P = physical(m1, speed, q0)
    u = G.input_labels.index("u")
    z_s = G.output_labels.index("z_s") - 2
    w_s1 = siso(W["W_s1"], 0)
    closed = close(np.atleast_2d(G(0)), 2, delta)
    assert closed[z_s, u - 2] == pytest.approx(w_s1 * resp(rebuilt, "alpha", "current", 0),
                                               rel=1e-9)
    for f in FREQS_HZ:
        s = jw(f)
        dq = delta * q_dist * siso(W["W_q2_h"], s) / siso(W["W_q2_h"], 0)
        Pj = np.atleast_2d(P(s))
        rows = [P.output_labels.index(n) for n in ("z_q_h", "z_q_alpha", "alpha")]
        cols = [P.input_labels.index(n) for n in ("w_q_h", "w_q_alpha", "current")]
        phys = close(Pj[np.ix_(rows, cols)], 2, dq)[0, 0]
        got = close(np.atleast_2d(G(s)), 2, delta)[z_s, u - 2]
        assert got == pytest.approx(siso(W["W_s1"], s) * phys, rel=1e-9)


def test_g_closure_is_a_pitch_damping_change(m1, design):
    """With a constant W_c2, w_c = δ z_c is the fin's pitch damping c_α − δ W_c1 W_c2."""
    speed, q0 = design
    W = {**common_weights(), **g_weights(constant_c2=True)}
    G = plant.generalised_plant(m1, speed, q0, "g", W).P
    delta = -1.0
    data = _core.ModelData(m1.data)
    data.structure.c_alpha -= delta * siso(W["W_c1"], 0).real * siso(W["W_c2"], 0).real
    rebuilt = physical(asecli.Model(data), speed, q0)
    for f in FREQS_HZ:
        s = jw(f)
        closed = close(np.atleast_2d(G(s)), 1, delta)
        for out, phys_out, inp, phys_in in [("z_s", "alpha", "u", "current"),
                                            ("z_s", "alpha", "d_M", "M_ext")]:
            i = G.input_labels.index(inp) - 1
            o = G.output_labels.index(out) - 1
            scale = siso(W["W_s1"], s) * (siso(W["W_M"], s) if inp == "d_M" else 1.0)
            assert closed[o, i] == pytest.approx(scale * resp(rebuilt, phys_out, phys_in, s),
                                                 rel=1e-8)


def test_gk_closure_is_a_spring_stiffness_change(m1, design):
    """w_k = δ z_k is the spring k_αθ + δ W_k1 W_k2 on both of its ends (fin and rotor);
    e_act still weights the controller's own torque k_T u."""
    speed, q0 = design
    dk = 0.15 * m1.data.structure.k_alpha
    W = {**common_weights(), **g_weights(), **k_weights(dk)}
    G = plant.generalised_plant(m1, speed, q0, "gk", W).P
    data = _core.ModelData(m1.data)
    data.structure.k_alpha += dk
    rebuilt = physical(asecli.Model(data), speed, q0)
    k = G.input_labels.index("w_k")
    for f in FREQS_HZ:
        s = jw(f)
        M = np.atleast_2d(G(s))
        order = [k] + [i for i in range(M.shape[1]) if i != k]
        rows = [G.output_labels.index("z_k")] + [i for i in range(M.shape[0])
                                                  if G.output_labels[i] != "z_k"]
        closed = close(M[np.ix_(rows, order)], 1, 1.0)
        outs = [G.output_labels[i] for i in rows[1:]]
        ins = [G.input_labels[i] for i in order[1:]]
        w_s1 = siso(W["W_s1"], s)
        checks = [("z_s", "u", w_s1 * resp(rebuilt, "alpha", "current", s)),
                  ("z_s", "d_M", w_s1 * resp(rebuilt, "alpha", "M_ext", s) * siso(W["W_M"], s)),
                  ("alpha_meas", "u", resp(rebuilt, "alpha_meas", "current", s)),
                  ("e_act", "u",
                   siso(W["W_act"], s) * resp(rebuilt, "motor_torque", "current", s))]
        for out, inp, want in checks:
            assert closed[outs.index(out), ins.index(inp)] == pytest.approx(want, rel=1e-8)


def test_plant_refusals(m1, design):
    W = common_weights()
    with pytest.raises(InvalidInput, match="method"):
        plant.generalised_plant(m1, *design, "k", W)
    with pytest.raises(InvalidInput, match="missing weights.*W_q1_h"):
        plant.generalised_plant(m1, *design, "q", W)
    with pytest.raises(InvalidInput, match="unexpected weights.*W_c1"):
        plant.generalised_plant(m1, *design, "q", {**W, **q_weights(), **g_weights()})
    two = control.ss(-np.eye(2), np.eye(2), np.eye(2), 0 * np.eye(2))
    with pytest.raises(InvalidInput, match="SISO"):
        plant.generalised_plant(m1, *design, "g", {**W, **g_weights(), "W_c1": two})
    with pytest.raises(ValueError, match="speed"):
        plant.generalised_plant(m1, 0.0, 100.0, "g", {**W, **g_weights()})


def test_weights_may_be_transfer_functions(m1, design):
    W = {**common_weights(), **g_weights()}
    W["W_c2"] = control.tf(W["W_c2"])
    assert plant.generalised_plant(m1, *design, "g", W).n_states == 17


# --- max|z_q| ------------------------------------------------------------------------------

def test_max_z_q_model1(m1, design):
    """0.0706 N/Pa and 0.00121 N m/Pa are the values of an independent computation
    (the source: 0.073, 0.00128)."""
    speed, _ = design
    W_cmd = common_weights()["W_cmd"]
    peak = plant.max_z_q(m1, speed, W_cmd)
    assert peak.plunge == pytest.approx(0.0706, rel=2e-3)
    assert peak.pitch == pytest.approx(0.00121, rel=5e-3)
    # A second method: python-control's own step simulation on a dense grid.
    shaft = asecli.to_control(_core.shaft_lft(m1.engine, speed, 0.0).P)
    theta = shaft.input_labels.index("theta")
    sys = control.series(W_cmd, shaft[:, theta])
    t = np.linspace(0.0, 5.0, 50001)
    y = control.step_response(sys, t).outputs
    for name, value in (("z_q_h", peak.plunge), ("z_q_alpha", peak.pitch)):
        sim = np.abs(y[shaft.output_labels.index(name)]).max()
        assert value == pytest.approx(sim, rel=1e-5)


def test_max_z_q_refuses_an_unstable_point(m1, design):
    with pytest.raises(NumericalError, match="not asymptotically stable"):
        plant.max_z_q(m1, design[0], common_weights()["W_cmd"], q0=2000.0)


def test_step_peaks_refuses_a_response_too_long_to_sample():
    """A pole at -6e5 1/s beside a mode decaying at 0.2 1/s (a D-K loop's spread) would
    need 1.4e8 samples: refused with the numbers, above MAX_STEP_SAMPLES; with
    the slow mode below the significance threshold the peak is that of the fast part,
    1 − e^(−6e5 t) up to the horizon where it has decayed by e^−12."""
    A = np.diag([-6e5, -0.2])
    b = np.array([6e5, 1e-9])
    C = np.array([[1.0, 1.0]])
    with pytest.raises(NumericalError, match=r"needs 1.44e\+08 samples"):
        plant._step_peaks(A, b, C, np.zeros(1))
    (peak, _), = plant._step_peaks(A, b, C, np.zeros(1), significance=1e-3)
    assert peak == pytest.approx(1.0, abs=math.exp(-12.0))


def test_streamed_step_peaks_equal_the_whole_response():
    """The peaks found block by block (256 samples) are those of the whole sampled
    response held at once (argmax of |C x_k + d| over every k, and the state one sample
    before it), with peaks inside a block (an oscillation), at k = 0 (a feedthrough that
    the response then cancels) and at a block start (a slow rise, last at k = 512)."""
    from scipy.linalg import expm

    A = np.diag([-0.3, -0.3, -50.0, -0.3])
    A[0, 1], A[1, 0] = 8.0, -8.0
    b = np.array([1.0, 0.0, 50.0, 0.3])
    C = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, -1.0, 0.0], [0.0, 0.0, 0.0, 1.0]])
    d = np.array([0.0, 2.0, 0.0])
    n, dt, steps = 4, 0.25 / 50.0, 512
    aug = np.zeros((n + 1, n + 1))
    aug[:n, :n], aug[:n, n] = A, b
    E = expm(aug * dt)
    X = plant._zoh_step_states(E, n, steps, np.zeros(n))
    Y = np.abs(X @ C.T + d)
    streamed = plant._sampled_peaks(E, n, steps, C, d)
    assert len(streamed) == 3
    for i, (idx, x) in enumerate(streamed):
        k = int(np.argmax(Y[:, i]))
        assert idx == k
        np.testing.assert_array_equal(x, X[max(k - 1, 0)])
    assert 0 < streamed[0][0] % 256 and streamed[1][0] == 0 and streamed[2][0] == 512
