"""Mixed H2/H∞ synthesis by LMIs (docs/mixed.md): the LMI optimum against the Riccati
designs (SB10AD, SB10HD) with one objective switched off, the trade-off curve, the
certificate re-check by the independent norm routes, and the case-file keys and CLI.

Most tests use a seeded 4-state generalised plant with nonsingular Riccati solutions;
each design takes 1–10 s. The last ones use case 1's plant, singular as it
stands (docs/mixed.md, "Singular plants"): its structural part and its regularisation
are checked, and the H2 and H∞ designs on it against SB10HD and SB10AD (marked slow).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from asecli.errors import InvalidInput, NumericalError
from asecli.lti.norms import h2_norm, hinf_norm
from asecli.synthesis.mixed import mixed_synthesis
from asecli.synthesis.riccati import closed_loop, h2_synthesis, hinf_synthesis

W_ALL, Z_ALL = ["d1", "d2", "n"], ["z1", "z2", "zu"]
HINF = (["d1", "n"], ["z1", "zu"])     # disturbance d1 and noise to z1 and effort
H2 = (["d2", "n"], ["z2", "zu"])       # disturbance d2 and noise to z2 and effort


def _plant(seed=0, n=4):
    """w = [d1, d2, n], z = [z1, z2, zu], y with noise n, effort zu = u: D12 and D21 of
    full rank, a generic (unstable) A."""
    import control as ct

    rng = np.random.default_rng(seed)
    A = rng.normal(size=(n, n)) - 0.5 * np.eye(n)
    B1, B2 = rng.normal(size=(n, 2)), rng.normal(size=(n, 1))
    C1, C2 = rng.normal(size=(2, n)), rng.normal(size=(1, n))
    B = np.hstack([B1, np.zeros((n, 1)), B2])
    C = np.vstack([C1, np.zeros((1, n)), C2])
    D = np.zeros((4, 4))
    D[2, 3] = D[3, 2] = 1.0
    return ct.ss(A, B, C, D, inputs=W_ALL + ["u"], outputs=Z_ALL + ["y"])


def _sub(sys, inputs, outputs):
    import control as ct

    cols = [list(sys.input_labels).index(s) for s in inputs]
    rows = [list(sys.output_labels).index(s) for s in outputs]
    return ct.ss(sys.A, sys.B[:, cols], sys.C[rows], sys.D[np.ix_(rows, cols)])


@pytest.fixture(scope="module")
def plant():
    return _plant()


def _recheck(P, r, nmeas=1, ncon=1):
    """The controller's loop rebuilt here and its channel norms recomputed (AB13DD
    checked by the σ̄ sweep; the Gramian), against the result and the LMI bounds."""
    cl = closed_loop(P, r.controller, nmeas, ncon)
    assert np.max(np.linalg.eigvals(cl.A).real) < 0
    if r.gamma_bound is not None:
        g = hinf_norm(_sub(cl, *r.hinf_channel))
        assert g == pytest.approx(r.gamma_inf, rel=1e-6)
        assert g <= r.gamma_bound * (1 + r.cert_rtol)
    if r.h2_bound is not None:
        # the strictly proper part: the plant's own feedthrough D11 is set aside
        sub = _sub(cl, *r.h2_channel)
        h = h2_norm(sub, feedthrough=_sub(P, *r.h2_channel).D)
        assert np.isfinite(h) and h == pytest.approx(r.h2_norm, rel=1e-9)
        assert h <= r.h2_bound * (1 + r.cert_rtol)


def test_hinf_alone_equals_sb10ad(plant):
    """With the H2 part switched off the LMI's γ is SB10AD's optimal γ within 1 %."""
    ric = hinf_synthesis(plant, 1, 1)
    assert ric.converged
    r = mixed_synthesis(plant, 1, 1, hinf_channel=(W_ALL, Z_ALL))
    assert r.h2_norm is None and r.gamma_inf is not None
    assert r.gamma_inf == pytest.approx(ric.gamma, rel=0.01)
    # the LMI's bound is at most the optimum plus the bisection's tolerance (1e-3)
    assert ric.bracket[0] * (1 - 1e-6) <= r.gamma_inf <= r.gamma_bound
    assert r.gamma_bound <= ric.bracket[1] * (1 + 2e-3)
    _recheck(plant, r)


def test_h2_alone_equals_sb10hd(plant):
    """With the H∞ part switched off the H2 norm is SB10HD's within 1 %."""
    ric = h2_synthesis(plant, 1, 1)
    r = mixed_synthesis(plant, 1, 1, h2_channel=(W_ALL, Z_ALL))
    assert r.gamma_inf is None and r.h2_norm is not None
    assert r.h2_norm == pytest.approx(ric.h2_norm, rel=0.01)
    assert r.h2_norm >= ric.h2_norm * (1 - 1e-6)     # SB10HD's is the optimum
    np.testing.assert_array_equal(np.asarray(r.controller.D), 0.0)  # strictly proper
    _recheck(plant, r)


def test_trade_off_curve_is_monotone(plant):
    """H2 minimised subject to γ∞ ≤ bound at four bounds from 3× to 1.2× the H∞
    channel's optimum: the certified H2 bound grows as the H∞ bound tightens, every
    achieved γ∞ is within its bound, every loop is re-checked."""
    import control as ct

    sub = ct.ss(plant.A, plant.B[:, [0, 2, 3]], plant.C[[0, 2, 3]],
                plant.D[np.ix_([0, 2, 3], [0, 2, 3])])
    g0 = hinf_synthesis(sub, 1, 1).gamma          # optimum of the H∞ channel alone
    curve = []
    for f in (3.0, 2.0, 1.5, 1.2):
        r = mixed_synthesis(plant, 1, 1, hinf_channel=HINF, h2_channel=H2,
                            hinf_bound=f * g0)
        assert r.gamma_bound <= f * g0 * (1 + 1e-6)
        _recheck(plant, r)
        curve.append(r.h2_bound)
    assert len(curve) == 4 and all(np.isfinite(curve))
    assert all(b > a for a, b in zip(curve, curve[1:])), curve
    # the mixed bound is never below the H2 channel's own optimum (SB10HD on it)
    h2_only = h2_synthesis(ct.ss(plant.A, plant.B[:, [1, 2, 3]], plant.C[[1, 2, 3]],
                                 plant.D[np.ix_([1, 2, 3], [1, 2, 3])]), 1, 1).h2_norm
    assert min(curve) >= h2_only * (1 - 1e-6)


def test_h2_weight_form(plant):
    """γ + w·ν² minimised: a larger weight on H2 gives a smaller H2 bound and a larger γ."""
    lo = mixed_synthesis(plant, 1, 1, hinf_channel=HINF, h2_channel=H2, h2_weight=0.01)
    hi = mixed_synthesis(plant, 1, 1, hinf_channel=HINF, h2_channel=H2, h2_weight=1.0)
    for r in (lo, hi):
        _recheck(plant, r)
    assert hi.h2_bound < lo.h2_bound and hi.gamma_bound > lo.gamma_bound


def test_infeasible_bound_fails_clearly(plant):
    """An H∞ bound below the channel's optimum: Clarabel reports infeasibility, raised as
    NumericalError (exit 3) naming it."""
    ric = hinf_synthesis(plant, 1, 1)
    with pytest.raises(NumericalError, match="infeasible"):
        mixed_synthesis(plant, 1, 1, hinf_channel=(W_ALL, Z_ALL), h2_channel=H2,
                        hinf_bound=0.5 * ric.gamma)


@pytest.mark.parametrize("kwargs, match", [
    (dict(), "both the H∞ and the H2 channel are empty"),
    (dict(hinf_channel=HINF, h2_channel=H2), "exactly one of hinf_bound and h2_weight"),
    (dict(hinf_channel=HINF, hinf_bound=1.0), "need both"),
    (dict(hinf_channel=(["nope"], ["z1"])), "nope not among"),
    (dict(hinf_channel=HINF, h2_channel=H2, hinf_bound=-1.0), "hinf_bound = -1.0"),
])
def test_bad_arguments(plant, kwargs, match):
    with pytest.raises(InvalidInput, match=match):
        mixed_synthesis(plant, 1, 1, **kwargs)


# --------------------------------------------------------------- dilated LMIs
# One Lyapunov matrix per objective, coupled through a common slack (docs/mixed.md,
# "Dilated LMIs"); each design one Clarabel problem, about a second on the test plant.

def test_dilated_one_objective_matches_riccati(plant):
    """The dilated LMIs with one objective: the H2 design is SB10HD's optimum (the
    dilated H2 condition loses nothing; measured to 1e-10 at α = 3) and the H∞ design
    within 1 % of SB10AD's γ at α = 10 (the condition is exact only as α grows;
    measured +0.18 %), each controller re-checked."""
    h2 = mixed_synthesis(plant, 1, 1, h2_channel=(W_ALL, Z_ALL), dilation=3.0)
    assert h2.solver["formulation"] == "dilated" and h2.solver["dilation"] == 3.0
    opt = h2_synthesis(plant, 1, 1).h2_norm
    assert h2.h2_norm >= opt * (1 - 1e-6)
    assert h2.h2_bound == pytest.approx(opt, rel=0.01)
    _recheck(plant, h2)
    hinf = mixed_synthesis(plant, 1, 1, hinf_channel=(W_ALL, Z_ALL), dilation=10.0)
    ric = hinf_synthesis(plant, 1, 1)
    assert hinf.gamma_inf >= ric.bracket[0] * (1 - 1e-6)
    assert hinf.gamma_bound == pytest.approx(ric.gamma, rel=0.01)
    _recheck(plant, hinf)


@pytest.fixture(scope="module")
def hinf_optimum(plant):
    """The H∞ channel's own optimum (SB10AD on it alone)."""
    import control as ct

    sub = ct.ss(plant.A, plant.B[:, [0, 2, 3]], plant.C[[0, 2, 3]],
                plant.D[np.ix_([0, 2, 3], [0, 2, 3])])
    return hinf_synthesis(sub, 1, 1).gamma


def test_dilated_mixed_is_less_conservative(plant, hinf_optimum):
    """H2 minimised subject to γ∞ ≤ 1.5 and 1.2 × the H∞ channel's optimum: the dilated
    LMIs' certified H2 bound is below SGC97's common-Lyapunov bound at the same H∞
    bound (measured 2.60 against 4.33, and 3.68 against 11.87, at α = 3), and closer to
    the achieved H2 norm; every loop re-checked."""
    for f in (1.5, 1.2):
        kw = dict(hinf_channel=HINF, h2_channel=H2, hinf_bound=f * hinf_optimum)
        common = mixed_synthesis(plant, 1, 1, **kw)
        dilated = mixed_synthesis(plant, 1, 1, dilation=3.0, **kw)
        assert common.solver["formulation"] == "sgc97"
        for r in (common, dilated):
            assert r.gamma_bound <= f * hinf_optimum * (1 + 1e-6)
            _recheck(plant, r)
        assert dilated.h2_bound < common.h2_bound
        assert dilated.h2_bound / dilated.h2_norm < common.h2_bound / common.h2_norm


def test_dilated_trade_off_is_monotone(plant, hinf_optimum):
    """At a fixed α the dilated feasible set shrinks as the H∞ bound tightens, so the
    certified H2 bound grows (3 → 2 → 1.5 → 1.2 × the optimum), never below the H2
    channel's own SB10HD optimum; every loop re-checked."""
    import control as ct

    curve = []
    for f in (3.0, 2.0, 1.5, 1.2):
        r = mixed_synthesis(plant, 1, 1, hinf_channel=HINF, h2_channel=H2,
                            hinf_bound=f * hinf_optimum, dilation=3.0)
        _recheck(plant, r)
        curve.append(r.h2_bound)
    assert len(curve) == 4 and all(np.isfinite(curve))
    assert all(b > a for a, b in zip(curve, curve[1:])), curve
    h2_only = h2_synthesis(ct.ss(plant.A, plant.B[:, [1, 2, 3]], plant.C[[1, 2, 3]],
                                 plant.D[np.ix_([1, 2, 3], [1, 2, 3])]), 1, 1).h2_norm
    assert min(curve) >= h2_only * (1 - 1e-6)


def test_dilation_auto_keeps_the_best(plant, hinf_optimum):
    """``dilation="auto"`` solves at every α of DILATIONS and keeps the smallest
    certified objective: its H2 bound is the least of the α tried, each of which the
    same design at that α alone reproduces."""
    from asecli.synthesis.mixed import DILATIONS

    kw = dict(hinf_channel=HINF, h2_channel=H2, hinf_bound=1.5 * hinf_optimum)
    r = mixed_synthesis(plant, 1, 1, dilation="auto", **kw)
    _recheck(plant, r)
    tried = r.solver["dilations"]
    assert [d["dilation"] for d in tried] == list(DILATIONS)
    certified = [d for d in tried if "h2_bound" in d]
    assert certified and r.h2_bound == min(d["h2_bound"] for d in certified)
    alone = mixed_synthesis(plant, 1, 1, dilation=r.solver["dilation"], **kw)
    assert alone.h2_bound == pytest.approx(r.h2_bound, rel=1e-9)


def test_dilation_auto_fails_clearly(plant):
    """An H∞ bound below the optimum (0.5 × SB10AD's γ): no α gives a certified
    controller, raised as NumericalError (exit 3) naming the α tried."""
    ric = hinf_synthesis(plant, 1, 1)
    with pytest.raises(NumericalError, match="no certified controller at any dilation"):
        mixed_synthesis(plant, 1, 1, hinf_channel=(W_ALL, Z_ALL), h2_channel=H2,
                        hinf_bound=0.5 * ric.gamma, dilation="auto")


@pytest.mark.parametrize("dilation", [0.0, -1.0, float("nan"), "big"])
def test_bad_dilation(plant, dilation):
    with pytest.raises(InvalidInput, match="dilation"):
        mixed_synthesis(plant, 1, 1, hinf_channel=HINF, dilation=dilation)


# --------------------------------------------------------------- case file and CLI

def _case(tmp_path, synthesis_lines):
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    text = (root / "data/cases/case04.toml").read_text()
    text = text.replace('"../models/', f'"{root}/data/models/')
    text = text.replace('type = "hinf"\n', 'type = "hinf"\n' + synthesis_lines + "\n", 1)
    path = tmp_path / "mixed.toml"
    path.write_text(text)
    return path


def test_case_keys_load(tmp_path):
    from asecli.io.cases import load_case
    from asecli.synthesis.design import mixed_channels

    case = load_case(_case(tmp_path, 'objective = "mixed"\nhinf_channels = ["damping", '
                                     '"sensor"]\nh2_channels = ["performance"]\n'
                                     'hinf_bound = 1.2'))
    assert case.synthesis == "mixed"
    assert case.mixed == {"hinf_channels": ["damping", "sensor"],
                          "h2_channels": ["performance"], "hinf_bound": 1.2,
                          "h2_weight": None}
    ch = mixed_channels(case.plant(), case.mixed)
    assert ch["hinf_channel"] == (("w_c", "w_s"), ("z_c", "z_s"))
    assert ch["h2_channel"] == (("d_F", "d_M", "d_n", "d_cmd"), ("e_per", "e_act"))


def test_channel_names_match_the_plants():
    """CHANNEL_NAMES (what the case keys accept) is what generalised_plant builds."""
    from asecli.io.cases import bundled_case, load_case
    from asecli.synthesis.plant import CHANNEL_NAMES

    for number, method in ((1, "q"), (4, "g"), (7, "gq")):
        plant = load_case(bundled_case(number)).plant()
        assert tuple(c.name for c in plant.channels) == CHANNEL_NAMES[method]


@pytest.mark.parametrize("lines, key", [
    ('objective = "lmi"', "synthesis.objective"),
    ('objective = "mixed"\nh2_channels = ["performance"]\nhinf_bound = 1.0',
     "synthesis.hinf_channels is missing"),
    ('objective = "mixed"\nhinf_channels = ["dq"]\nh2_channels = []', "synthesis.hinf_channels"),
    ('objective = "mixed"\nhinf_channels = ["damping"]\nh2_channels = ["performance"]',
     "exactly one of hinf_bound"),
    ('objective = "mixed"\nhinf_channels = ["damping"]\nh2_channels = ["performance"]\n'
     'hinf_bound = 1.0\nh2_weight = 1.0', "exactly one of hinf_bound"),
    ('objective = "mixed"\nhinf_channels = ["damping"]\nh2_channels = []\nhinf_bound = 1.0',
     "synthesis.hinf_bound"),
    ('objective = "mixed"\nhinf_channels = ["damping"]\nh2_channels = ["performance"]\n'
     'hinf_bound = -2.0', "synthesis.hinf_bound"),
    ('h2_weight = 1.0', "synthesis.h2_weight applies to objective"),
])
def test_bad_case_keys_exit_2(cli, tmp_path, lines, key):
    r = cli("synth", str(_case(tmp_path, lines)), "--out", str(tmp_path / "K.json"))
    assert r.returncode == 2, r.stderr
    assert key in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr


def test_cli_trade_off_flags_exit_2(cli, tmp_path):
    path = _case(tmp_path, "")
    r = cli("synth", str(path), "--objective", "mixed", "--hinf-bound", "1.0")
    assert r.returncode == 2 and "synthesis.hinf_channels is missing" in r.stderr, r.stderr
    r = cli("synth", str(path), "--objective", "mixed", "--hinf-bound", "-1")
    assert r.returncode == 2 and "--hinf-bound = -1" in r.stderr, r.stderr
    r = cli("synth", str(path), "--h2-weight", "1", "--hinf-bound", "1")
    assert r.returncode == 2 and "not allowed with" in r.stderr, r.stderr


def test_cli_objective_replaces_the_case_type(cli, tmp_path):
    """--objective hinf on an H2 case (5) runs the SB10AD design: the JSON is an H∞
    record whose γ is the recomputed closed-loop norm's."""
    import json

    r = cli("synth", "5", "--objective", "hinf", "--json", "--quiet",
            "--out", str(tmp_path / "K.json"))
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["type"] == "hinf" and d["case"] == 5
    assert d["closed_loop_hinf_norm"] == pytest.approx(d["gamma"], rel=1e-5)
    assert d["gamma_inf"] >= d["closed_loop_hinf_norm"]
    assert d["gamma_inf"] == pytest.approx(d["gamma"], rel=1e-5)
    # on case 5's mixed case file the override drops the mixed keys: the same plant,
    # so the same SB10AD design
    mixed_file = Path(__file__).parents[2] / "docs" / "mixed" / "case05-mixed.toml"
    r = cli("synth", str(mixed_file), "--objective", "hinf", "--json", "--quiet",
            "--out", str(tmp_path / "Km.json"))
    assert r.returncode == 0, r.stderr
    m = json.loads(r.stdout)
    assert m["type"] == "hinf" and m["gamma"] == pytest.approx(d["gamma"], rel=1e-9)
    r = cli("synth", str(mixed_file), "--objective", "hinf", "--hinf-bound", "1",
            "--out", str(tmp_path / "Kb.json"))
    assert r.returncode == 2 and "applies to objective" in r.stderr, r.stderr


# --------------------------------------------------------------- the case plants
# Case 1's generalised plant (Model 1, q-method, 18 states) is singular for the LMIs
# (docs/mixed.md, "Singular plants"): structural_part drops the states a channel
# never sees, regularised_plant adds calibrated inputs/outputs where the channel's LQG
# Riccati solutions are singular.

PERF = (("d_F", "d_M", "d_n", "d_cmd"), ("e_per", "e_act"))
ROBUST = (("w_q1", "w_q2", "w_s"), ("z_q1", "z_q2", "z_s"))


@pytest.fixture(scope="module")
def case1_plant():
    from asecli.io.cases import bundled_case, load_case

    return load_case(bundled_case(1)).plant().P


def _channel_plant(P, channel):
    """P with only ``channel``'s inputs and outputs (and u, y): what SB10AD/SB10HD
    design for that channel alone."""
    import control as ct

    ins, outs = list(channel[0]) + ["u"], list(channel[1]) + ["theta_cmd", "alpha_meas"]
    cols = [list(P.input_labels).index(s) for s in ins]
    rows = [list(P.output_labels).index(s) for s in outs]
    return ct.ss(P.A, P.B[:, cols], P.C[rows], P.D[np.ix_(rows, cols)], inputs=ins,
                 outputs=outs, states=P.state_labels)


def test_structural_part_is_exact(case1_plant):
    """The performance channel's part of case 1 drops exactly the states of W_q2 and
    W_s2 (driven only by the δq and sensor channels) and has the full plant's
    frequency response on every kept input/output pair."""
    from asecli.lti.freqresp import freqresp
    from asecli.synthesis.mixed import structural_part

    P = case1_plant
    part = structural_part(P, 2, 1, h2_channel=PERF)
    dropped = set(P.state_labels) - set(part.state_labels)
    assert dropped == {"W_q2_h_x0", "W_q2_alpha_x0", "W_s2_x0"}
    full = _channel_plant(P, PERF)
    omega = np.geomspace(1e-2, 1e5, 40)
    G, Gp = freqresp(full, omega), freqresp(part, omega)
    assert np.all(np.isfinite(G)) and np.abs(G).max() > 0
    np.testing.assert_allclose(Gp, G, rtol=1e-9, atol=1e-12 * np.abs(G).max())
    # both channels together need every state
    both = structural_part(P, 2, 1, hinf_channel=ROBUST, h2_channel=PERF)
    assert list(both.state_labels) == list(P.state_labels)


def test_regularisation_is_a_small_sub_block(case1_plant):
    """regularised_plant keeps A, B2, C2 and the channel as a sub-block, makes the
    channel's LQG Riccati solutions nonsingular, and moves its Riccati optima (SB10HD,
    SB10AD on the channel alone) by little: measured +8e-6 (H2) on case 1."""
    from asecli.synthesis.mixed import (REG_EPS, REG_NULL, _lqg, _scale, channel_indices,
                                        regularised_plant, structural_part)
    from asecli.synthesis.riccati import _partition

    P = structural_part(case1_plant, 2, 1, h2_channel=PERF)
    Pr, _, ch = regularised_plant(P, 2, 1, h2_channel=PERF)
    extra_w, extra_z = len(ch[0]) - len(PERF[0]), len(ch[1]) - len(PERF[1])
    assert extra_w > 0 and extra_z > 0           # the channel was singular
    b, br = _partition(P, 2, 1), _partition(Pr, 2, 1)
    for name in ("A", "B2", "C2", "D22"):
        np.testing.assert_array_equal(getattr(br, name), getattr(b, name))
    np.testing.assert_array_equal(br.B1[:, :len(b.w)], b.B1)
    np.testing.assert_array_equal(br.C1[:len(b.z)], b.C1)
    np.testing.assert_array_equal(br.D11[:len(b.z), :len(b.w)], b.D11)
    # the LQG Riccati solutions: singular to rounding on the plant (eigenvalues down to
    # 1e-17 of the largest), lifted well above rounding (measured 3e-11) on the
    # regularised plant, whose directions are sized for cost, not for these eigenvalues
    smallest = {}
    for label, plant, chan in (("plain", P, PERF), ("regularised", Pr, ch)):
        _, X2, Y2 = _lqg(_scale(_partition(plant, 2, 1)), channel_indices(plant, 2, 1, *chan))
        smallest[label] = min(np.linalg.eigvalsh(M).min() / np.linalg.eigvalsh(M).max()
                              for M in (X2, Y2))
    assert smallest["plain"] < min(REG_NULL, 1e-15) and smallest["regularised"] > 1e-12, smallest
    h2 = h2_synthesis(_channel_plant(P, PERF), 2, 1, ignore_d11=True).h2_norm
    h2r = h2_synthesis(_channel_plant(Pr, ch), 2, 1, ignore_d11=True).h2_norm
    # never below (a sub-block), and the calibrated directions cost ~ (number of them) ε²
    assert h2 * (1 - 1e-9) <= h2r <= h2 * (1 + (extra_w + extra_z) * REG_EPS ** 2)


@pytest.mark.slow
def test_case1_h2_alone_equals_sb10hd(case1_plant):
    """Case 1, H∞ part off, every channel in H2 (the case's own channels, SB10HD with
    D11 set aside as the H2 design does): the LMI controller's H2 norm, recomputed on
    the plant, is SB10HD's optimum within 1 %, on the regularised plant and on the
    plant itself (measured +0.03 %)."""
    from asecli.synthesis.mixed import regularised_plant

    P = case1_plant
    nw, nz = P.ninputs - 1, P.noutputs - 2
    ALL = (tuple(P.input_labels[:nw]), tuple(P.output_labels[:nz]))
    Pr, _, ch = regularised_plant(P, 2, 1, h2_channel=ALL)
    opt = h2_synthesis(P, 2, 1, ignore_d11=True).h2_norm
    opt_reg = h2_synthesis(_channel_plant(Pr, ch), 2, 1, ignore_d11=True).h2_norm
    r = mixed_synthesis(P, 2, 1, h2_channel=ALL)
    assert r.h2_norm is not None and r.gamma_inf is None
    assert r.solver["lmi_states"] == P.nstates and r.regularisation > 0
    assert r.h2_norm >= opt * (1 - 1e-6)          # SB10HD's is the optimum
    assert r.h2_norm == pytest.approx(opt_reg, rel=0.01)
    assert r.h2_norm == pytest.approx(opt, rel=0.01)
    _recheck(P, r, 2, 1)


@pytest.mark.slow
def test_case1_hinf_alone_equals_sb10ad(case1_plant):
    """Case 1, H2 part off, every channel in H∞: the LMI controller's γ∞, recomputed
    on the plant, is SB10AD's within 1 % and not below the plant's frequency floor (a
    proven lower bound for any controller); the loop re-checked. The optimum sits on
    the floor, so the bisection's first feasibility problem, at the floor (1 + 1e-3),
    ends it (measured: γ∞ 0.76876 against SB10AD's 0.76868, +0.01 %)."""
    from asecli.synthesis.riccati import gamma_floor

    P = case1_plant
    nw, nz = P.ninputs - 1, P.noutputs - 2
    ALL = (tuple(P.input_labels[:nw]), tuple(P.output_labels[:nz]))
    ric = hinf_synthesis(P, 2, 1)
    assert ric.converged
    r = mixed_synthesis(P, 2, 1, hinf_channel=ALL)
    assert r.gamma_inf is not None and r.h2_norm is None
    assert r.solver["stop_reason"] == "tolerance"
    assert r.gamma_inf == pytest.approx(ric.gamma, rel=0.01)
    assert r.gamma_inf >= gamma_floor(P, 2, 1).value * (1 - 1e-9)
    _recheck(P, r, 2, 1)
