"""H∞/H2 synthesis, norm table, order reduction and controller files on small
textbook plants whose answers are known independently of SLICOT:

* the optimal γ by the Glover-Doyle (1988) conditions, solved here with scipy
  Hamiltonian Schur forms and a plain bisection;
* a sensitivity problem whose γ tends to the interpolation bound |W(z)| at the
  plant's right-half-plane zero z;
* the H2 optimum from the two H2 Riccati equations;
* the frequency floor from the scalar Parrott formula of an S/KS problem;
* Hankel-norm, balanced-truncation and residualisation error bounds;
* the Tustin identity K_d(e^{jωT}) = K((2/T) j tan(ωT/2)).
"""
import json
import os

import control as ct
import numpy as np
import pytest
from scipy.linalg import schur, solve_continuous_are, solve_continuous_lyapunov

from asecli import InvalidInput, NumericalError
from asecli.io import controller as kc
from asecli.lti import reduction as red
from asecli.synthesis import riccati as syn


# ------------------------------------------------------------------------ plants

def _plant(blocks, inputs, outputs):
    return ct.ss(ct.interconnect(blocks, inplist=inputs, outlist=outputs, inputs=inputs,
                                 outputs=outputs, name="P"))


def msd(c=0.4, k=1.0, wb=0.5, M=1.5, A=1e-3, wu=0.1, wd=0.5, biproper_w1=True,
        noise=None, disturbance=True):
    """Mass-spring-damper G = 1/(s² + c s + k) in an S/KS mixed-sensitivity problem
    with an input disturbance d; W1 = (s/M + wb)/(s + wb A) (or its strictly proper
    variant, making D11 = 0); optional sensor noise through a high-pass weight
    ``noise = (gain, fast pole rad/s)``."""
    G = ct.tf([1], [1, c, k], inputs="f", outputs="x", name="G")
    W1 = (ct.tf([1 / M, wb], [1, wb * A], inputs="e", outputs="z_perf", name="W1") if biproper_w1
          else ct.tf([wb / M], [1, wb * A], inputs="e", outputs="z_perf", name="W1"))
    W2 = ct.tf([wu], [1], inputs="u", outputs="z_effort", name="W2")
    blocks = [G, W1, W2, ct.summing_junction(["r", "-x"], "e", name="err")]
    inputs = ["r"]
    if disturbance:
        blocks += [ct.tf([wd], [1], inputs="d", outputs="dw", name="Wd"),
                   ct.summing_junction(["u", "dw"], "f", name="fin")]
        inputs.append("d")
    else:
        blocks.append(ct.summing_junction(["u"], "f", name="fin"))
    if noise:
        gain, fast = noise
        blocks += [ct.tf(np.array([0.1, 1]) * gain, [1 / fast, 1], inputs="n", outputs="nw",
                         name="Wn"),
                   ct.summing_junction(["e", "nw"], "y", name="meas")]
        inputs.append("n")
    else:
        blocks.append(ct.summing_junction(["e"], "y", name="meas"))
    return _plant(blocks, inputs + ["u"], ["z_perf", "z_effort", "y"])


def sensitivity(eps=1e-3, pathological=False):
    """min |W S| for G = (s - 1)/(s + 2) with an RHP zero at s = 1: γ_opt → |W(1)| as
    the effort weight ε → 0. W = 10/(2s + 1) gives |W(1)| = 10/3. The pathological
    variant (biproper W, no effort weight) is a one-block problem whose central
    controller needs infinite gain."""
    G = ct.tf([1, -1], [1, 2], inputs="u", outputs="yg", name="G")
    err = ct.summing_junction(["w", "-yg"], "y", name="err")
    if pathological:
        W = ct.tf([1, 10], [2, 1], inputs="y", outputs="z", name="W")
        return _plant([G, W, err], ["w", "u"], ["z", "y"])
    W = ct.tf([10], [2, 1], inputs="y", outputs="z", name="W")
    Wu = ct.tf([eps], [1], inputs="u", outputs="zu", name="Wu")
    return _plant([G, W, Wu, err], ["w", "u"], ["z", "zu", "y"])


def scaled(P, factor):
    """Performance outputs (all but the last) scaled: γ scales by ``factor``."""
    S = np.diag([factor] * (P.noutputs - 1) + [1.0])
    return ct.ss(P.A, P.B, S @ P.C, S @ P.D, inputs=P.input_labels, outputs=P.output_labels,
                 states=P.state_labels, name="P")


# ------------------------------------------------------- independent references

def _ric(A, B, Q, R, S):
    """Stabilising X of A'X + XA - (XB + S) R⁻¹ (B'X + S') + Q = 0 with R indefinite,
    from the stable invariant subspace of the Hamiltonian; None if it does not exist."""
    n = A.shape[0]
    Ri = np.linalg.inv(R)
    F = A - B @ Ri @ S.T
    H = np.block([[F, -B @ Ri @ B.T], [-(Q - S @ Ri @ S.T), -F.T]])
    ev = np.linalg.eigvals(H)
    if np.min(np.abs(ev.real)) < 1e-9 * max(1.0, np.max(np.abs(ev))):
        return None
    _, Z, sdim = schur(H, sort="lhp")
    U1, U2 = Z[:n, :n], Z[n:, :n]
    if sdim != n or np.linalg.cond(U1) > 1e12:
        return None
    X = U2 @ np.linalg.inv(U1)
    return 0.5 * (X + X.T)


def _blocks(P, nmeas=1, ncon=1):
    A, B, C, D = (np.asarray(M, dtype=float) for M in (P.A, P.B, P.C, P.D))
    nw, nz = B.shape[1] - ncon, C.shape[0] - nmeas
    return A, B, C, D, nw, nz


def _parrott(P):
    _, _, _, D, nw, nz = _blocks(P)
    U, _, _ = np.linalg.svd(D[:nz, nw:])
    _, _, Vh = np.linalg.svd(D[nz:, :nw])
    left = (np.eye(nz) - U[:, :1] @ U[:, :1].T) @ D[:nz, :nw]
    right = D[:nz, :nw] @ (np.eye(nw) - Vh[:1].T @ Vh[:1])
    return max(np.linalg.norm(left, 2), np.linalg.norm(right, 2))


def _feasible(P, gamma):
    """Glover & Doyle (1988): γ is achievable iff γ exceeds the Parrott bound of D11,
    both H∞ Riccati equations have stabilising solutions X, Y ≥ 0, and ρ(XY) < γ²."""
    if gamma <= _parrott(P):
        return False
    A, B, C, D, nw, nz = _blocks(P)
    nu, ny = B.shape[1] - nw, C.shape[0] - nz
    D1, Dd = D[:nz], D[:, :nw]
    X = _ric(A, B, C[:nz].T @ C[:nz], D1.T @ D1 - np.diag([gamma**2] * nw + [0] * nu),
             C[:nz].T @ D1)
    Y = _ric(A.T, C.T, B[:, :nw] @ B[:, :nw].T,
             Dd @ Dd.T - np.diag([gamma**2] * nz + [0] * ny), B[:, :nw] @ Dd.T)
    if X is None or Y is None:
        return False

    def psd(M):
        return np.min(np.linalg.eigvalsh(M)) >= -1e-9 * max(1.0, np.abs(M).max())

    return psd(X) and psd(Y) and np.max(np.abs(np.linalg.eigvals(X @ Y))) < gamma**2


def dgkf_gamma(P, lo, hi, rtol=1e-7):
    assert _feasible(P, hi) and not _feasible(P, lo)
    while hi - lo > rtol * hi:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if _feasible(P, mid) else (mid, hi)
    return 0.5 * (lo + hi)


def h2_optimum(P):
    """min ‖T‖₂ = sqrt(tr(B1'X B1) + tr(R F Y F')) from the two H2 Riccati equations."""
    A, B, C, D, nw, nz = _blocks(P)
    B1, B2, C1, C2 = B[:, :nw], B[:, nw:], C[:nz], C[nz:]
    D12, D21 = D[:nz, nw:], D[nz:, :nw]
    R = D12.T @ D12
    X = solve_continuous_are(A, B2, C1.T @ C1, R, s=C1.T @ D12)
    F = -np.linalg.solve(R, B2.T @ X + D12.T @ C1)
    Y = solve_continuous_are(A.T, C2.T, B1 @ B1.T, D21 @ D21.T, s=B1 @ D21.T)
    return float(np.sqrt(np.trace(B1.T @ X @ B1) + np.trace(R @ F @ Y @ F.T)))


def loop_by_names(P, K):
    """The closed loop assembled by python-control from the signal names alone."""
    exo = [s for s in P.input_labels if s not in K.output_labels]
    perf = [s for s in P.output_labels if s not in K.input_labels]
    return ct.ss(ct.interconnect([P, K], inplist=exo, outlist=perf, inputs=exo, outputs=perf))


def dense_peak(sys, lo=1e-4, hi=1e6, points=5000):
    w = np.geomspace(lo, hi, points)
    G = np.moveaxis(sys(1j * w, squeeze=False), -1, 0)
    return float(np.max(np.linalg.svd(G, compute_uv=False)[:, 0]))


def hankel_norm(sys):
    A, B, C = (np.asarray(M, dtype=float) for M in (sys.A, sys.B, sys.C))
    Wc = solve_continuous_lyapunov(A, -B @ B.T)
    Wo = solve_continuous_lyapunov(A.T, -C.T @ C)
    return float(np.sqrt(np.max(np.linalg.eigvals(Wc @ Wo).real)))


# ---------------------------------------------------------------------- designs

PLANTS = {
    "sensitivity": lambda: sensitivity(),
    "msd_d11_zero": lambda: msd(biproper_w1=False, disturbance=False),
    "msd": lambda: msd(),
}
# (lo, hi) brackets for the reference bisection, from hand calculation
REF_BRACKETS = {"sensitivity": (3.0, 4.0), "msd_d11_zero": (0.2, 0.4), "msd": (0.7, 1.0)}


@pytest.fixture(scope="module")
def designs():
    return {name: (make(), syn.hinf_synthesis(make(), 1, 1)) for name, make in PLANTS.items()}


@pytest.fixture(scope="module")
def fast_design():
    P = msd(noise=(1e-4, 1e5))
    return P, syn.hinf_synthesis(P, 1, 1)


# ------------------------------------------------------------------ H∞ synthesis

@pytest.mark.parametrize("name", PLANTS)
def test_gamma_bracket_contains_riccati_optimum(designs, name):
    P, r = designs[name]
    g_opt = dgkf_gamma(P, *REF_BRACKETS[name])
    lo, hi = r.bracket
    assert r.converged and r.stop_reason == "tolerance"
    assert lo * (1 - 1e-6) <= g_opt <= hi * (1 + 1e-6)
    assert hi - lo <= 1e-3 * hi
    assert r.gamma == hi and len(r.iterations) <= 60
    assert lo >= r.floor.value
    assert all(s.feasible == (s.gamma >= g_opt) for s in r.iterations if abs(s.gamma / g_opt - 1) > 1e-5)


def test_sensitivity_gamma_meets_interpolation_bound(designs):
    _, r = designs["sensitivity"]
    assert 10 / 3 <= r.bracket[1] <= 10 / 3 * 1.002


@pytest.mark.parametrize("name", PLANTS)
def test_closed_loop_norm_recomputed_independently(designs, name):
    P, r = designs[name]
    K = r.controller
    assert K.input_labels == ["y"] and K.output_labels == ["u"] and K.nstates == P.nstates
    cl = loop_by_names(P, K)
    assert np.max(np.linalg.eigvals(cl.A).real) < 0
    norm = ct.norm(cl, "inf")
    assert norm <= r.gamma * (1 + 1e-6)
    assert norm >= r.bracket[0] * (1 - 1e-6)            # no controller beats the bound
    assert dense_peak(cl) == pytest.approx(norm, rel=1e-3)
    assert r.check.ok and r.check.norm == pytest.approx(norm, rel=1e-9)
    assert r.closed_loop.input_labels == cl.input_labels
    assert r.closed_loop.output_labels == cl.output_labels


def test_independent_check_rejects_bad_controllers(designs):
    P, r = designs["msd"]
    detuned = ct.ss(r.controller.A, r.controller.B, r.controller.C * 0.3, r.controller.D * 0.3,
                    inputs="y", outputs="u")
    check = syn.check_hinf(syn.closed_loop(P, detuned, 1, 1), r.gamma)
    assert check.stable and not check.ok and check.norm > r.gamma
    unstable_plant = msd(k=-1.0)
    zero = ct.ss([], [], [], [[0.0]], inputs="y", outputs="u")
    check = syn.check_hinf(syn.closed_loop(unstable_plant, zero, 1, 1), 10.0)
    assert not check.stable and not check.ok and "unstable" in check.describe()


def test_closed_loop_lft_with_algebraic_loop():
    """With D22 ≠ 0 and a controller with feedthrough the loop is algebraic (which
    control.interconnect refuses); checked against the LFT of frequency responses."""
    P = sensitivity(pathological=True)
    K = ct.ss([[-3.0, 1.0], [0.0, -5.0]], [[1.0], [2.0]], [[0.5, -1.0]], [[0.3]],
              inputs="y", outputs="u", name="K")
    mine = syn.closed_loop(P, K, 1, 1)
    assert mine.input_labels == ["w"] and mine.output_labels == ["z"]
    for s in 1j * np.geomspace(1e-2, 1e3, 20):
        G, k = P(s), K(s)     # T = P11 + P12 K (1 - P22 K)⁻¹ P21, pointwise
        expected = G[0, 0] + G[0, 1] * k / (1 - G[1, 1] * k) * G[1, 0]
        assert mine(s) == pytest.approx(expected, rel=1e-10)


def test_unstable_plant_is_stabilised():
    P = msd(k=-1.0)
    r = syn.hinf_synthesis(P, 1, 1)
    assert np.max(np.linalg.eigvals(P.A).real) > 0
    assert np.max(np.linalg.eigvals(loop_by_names(P, r.controller).A).real) < 0
    assert r.check.ok


def test_gamma_floor_is_the_parrott_bound():
    """S/KS with D11 = 0: at each ω the best any controller can do is
    |W1 W2| / sqrt(|W1 G|² + |W2|²)."""
    wb, M, A, wu = 0.5, 1.5, 1e-3, 0.1
    P = msd(biproper_w1=False, disturbance=False, wb=wb, M=M, A=A, wu=wu)
    w = np.geomspace(1e-4, 1e4, 200001)
    s = 1j * w
    W1, G = (wb / M) / (s + wb * A), 1 / (s**2 + 0.4 * s + 1)
    expected = np.max(np.abs(W1) * wu / np.sqrt(np.abs(W1 * G) ** 2 + wu**2))
    floor = syn.gamma_floor(P, 1, 1)
    assert floor.value == pytest.approx(expected, rel=1e-4)
    assert floor.omega == pytest.approx(w[np.argmax(np.abs(W1) * wu / np.sqrt(
        np.abs(W1 * G) ** 2 + wu**2))], rel=0.05)


def test_iteration_limit_returns_a_verified_controller():
    P = msd()
    r = syn.hinf_synthesis(P, 1, 1, max_iter=4)
    assert r.stop_reason == "max_iter" and not r.converged and len(r.iterations) == 4
    lo, hi = r.bracket
    assert lo <= dgkf_gamma(P, *REF_BRACKETS["msd"]) <= hi and hi > 1.01 * lo
    assert r.check.ok and r.check.norm <= r.gamma


def test_retry_probes_below_one_when_landing_just_above():
    base = msd(biproper_w1=False, disturbance=False)
    P = scaled(base, 1.03 / dgkf_gamma(base, 0.2, 0.4))
    r = syn.hinf_synthesis(P, 1, 1)
    retry = [s for s in r.iterations if s.phase == "retry"]
    assert r.retried and len(retry) == 6
    assert all(not s.feasible and s.gamma < 1.03 for s in retry)  # the optimum really is 1.03
    assert r.bracket[0] <= 1.03 * (1 + 1e-6) <= r.bracket[1] * (1 + 2e-6)


def test_backoff_designs_above_the_optimum():
    P = msd()
    r = syn.hinf_synthesis(P, 1, 1, backoff=0.05)
    assert r.iterations[-1].phase == "backoff"
    assert r.gamma == pytest.approx(1.05 * r.bracket[1], rel=1e-12)
    assert r.check.ok and ct.norm(loop_by_names(P, r.controller), "inf") <= r.gamma


def _noise_free():
    """A second measurement y2 = r - y = x: the position without noise."""
    P = msd()
    C = np.vstack([P.C, -P.C[-1:]])
    D = np.vstack([P.D, np.eye(1, P.ninputs) - P.D[-1:]])
    return ct.ss(P.A, P.B, C, D, inputs=P.input_labels,
                 outputs=list(P.output_labels) + ["y2"], states=P.state_labels)


def _unreachable():
    """An unstable mode driven by the disturbance only and seen by the measurement."""
    P = msd()
    n = P.nstates
    A = np.block([[P.A, np.zeros((n, 1))], [np.zeros((1, n)), np.ones((1, 1))]])
    B = np.vstack([P.B, [[0.0, 1.0, 0.0]]])
    C = np.hstack([P.C, [[0.0], [0.0], [1.0]]])
    return ct.ss(A, B, C, P.D, inputs=P.input_labels, outputs=P.output_labels,
                 states=list(P.state_labels) + ["bad"])


@pytest.mark.parametrize("plant, nmeas, expected", [
    (lambda: msd(wu=0.0), 1, ["D12", "no direct path: u"]),
    (_noise_free, 2, ["D21", "noise-free measurements: y2"]),
    (lambda: msd(c=0.0, disturbance=False), 1, ["A4", "ω = [1] rad/s"]),
    (lambda: msd(A=0.0), 1, ["not detectable", "W1"]),
    (_unreachable, 1, ["not stabilisable", "bad"]),
    (lambda: sensitivity(pathological=True), 1, ["one-block", "infinite gain"]),
], ids=["D12", "D21", "A4", "detectability", "stabilisability", "one-block"])
def test_plants_without_a_solution_are_refused_with_the_reason(plant, nmeas, expected,
                                                               monkeypatch):
    # Refused by the pre-checks, before any SLICOT worker is started.
    def no_worker(*args, **kwargs):
        raise AssertionError("a worker was started for a plant the pre-checks must refuse")

    monkeypatch.setattr(syn, "_run_worker", no_worker)
    with pytest.raises(InvalidInput) as err:
        syn.hinf_synthesis(plant(), nmeas, 1)
    for text in expected:
        assert text in str(err.value)


def test_no_controller_within_gamma_max():
    P = msd()
    with pytest.raises(NumericalError, match="no γ <= gamma_max = 0.7 feasible"):
        syn.hinf_synthesis(P, 1, 1, gamma_max=0.7)
    with pytest.raises(NumericalError, match="frequency floor is 0.667"):
        syn.hinf_synthesis(P, 1, 1, gamma_max=0.5)


def _children():
    pids = []
    for task in os.listdir("/proc/self/task"):
        with open(f"/proc/self/task/{task}/children") as f:
            pids += f.read().split()
    return pids


@pytest.mark.skipif(not os.path.exists("/proc/self/task"), reason="needs Linux /proc")
def test_worker_is_killed_on_timeout():
    before = set(_children())
    # A 120-state plant: its first SB10AD call takes far longer than 0.05 s, so no
    # controller exists when the limit passes (on a timeout the synthesis keeps the best
    # controller found so far: a tiny plant's first steps can beat any limit on a warm,
    # persistent worker)
    rng = np.random.default_rng(15)
    A = -np.diag(np.linspace(1.0, 100.0, 120)) + 0.1 * rng.standard_normal((120, 120))
    D = np.zeros((3, 3))
    D[1, 2] = D[2, 1] = 1.0     # D12, D21 of full rank: past the plant checks
    P = ct.ss(A, rng.standard_normal((120, 3)), rng.standard_normal((3, 120)), D)
    with pytest.raises(NumericalError, match="timed out after 0.05 s"):
        syn.hinf_synthesis(P, 1, 1, timeout=0.05)
    assert not set(_children()) - before   # (the killed one may be a worker from before)


def test_worker_ends_on_a_plant_without_stabilising_controller():
    """Past the pre-checks, the worker's JOB = 4 calls end at once where SB10AD's own
    iteration (control.hinfsyn) scans γ down from 1e100 in steps of 0.1."""
    P = _unreachable()
    request = dict(task="hinf", A=np.asarray(P.A), B=np.asarray(P.B), C=np.asarray(P.C),
                   D=np.asarray(P.D), ncon=1, nmeas=1, floor=0.0, gamma_min=0.0,
                   gamma_max=1e6, rtol=1e-3, max_iter=60, retry_band=0.1, retry_points=6,
                   backoff=0.0)
    messages, status, _ = syn._run_worker(request, 20)
    assert status == "done"   # not "timeout": the worker ended by itself within 20 s
    (kind, step, controller), last = messages
    assert kind == "step" and not step["feasible"] and step["info"] == 12 and controller is None
    assert last == ("done", {"stop_reason": "infeasible", "retried": False})


def test_worker_crash_is_reported():
    messages, status, detail = syn._run_worker({"task": "h2"}, 30)
    assert status == "crashed" and not messages and "KeyError" in detail


def test_invalid_arguments():
    P = msd()
    with pytest.raises(InvalidInput):
        syn.hinf_synthesis(P, 1, 1, gamma_min=2.0, gamma_max=1.0)
    with pytest.raises(InvalidInput, match="nmeas"):
        syn.hinf_synthesis(P, 3, 1)
    with pytest.raises(InvalidInput, match="continuous-time"):
        syn.hinf_synthesis(ct.c2d(P, 0.01), 1, 1)


# ------------------------------------------------------------------ H2 synthesis

@pytest.mark.parametrize("name", ["sensitivity", "msd_d11_zero"])
def test_h2_norm_matches_riccati_optimum_and_gramian(name):
    P = PLANTS[name]()
    r = syn.h2_synthesis(P, 1, 1)
    assert r.h2_norm == pytest.approx(h2_optimum(P), rel=1e-8)
    assert r.h2_norm_ab13bd == pytest.approx(r.h2_norm, rel=1e-8)
    cl = loop_by_names(P, r.controller)
    assert np.max(np.linalg.eigvals(cl.A).real) < 0 and not np.any(cl.D)
    x = np.linspace(np.log(1e-7), np.log(1e6), 20001)        # ∫ f dω = ∫ f ω d(ln ω)
    G = np.moveaxis(cl(1j * np.exp(x), squeeze=False), -1, 0)
    integral = np.sqrt(np.trapezoid(np.sum(np.abs(G) ** 2, axis=(1, 2)) * np.exp(x), x) / np.pi)
    assert integral == pytest.approx(r.h2_norm, rel=1e-4)


def test_h2_refuses_direct_feedthrough():
    with pytest.raises(InvalidInput, match="z_perf <- r"):
        syn.h2_synthesis(msd(), 1, 1)


# --------------------------------------------------------------------- norm table

def test_io_norm_table(designs):
    _, r = designs["msd"]
    cl = r.closed_loop
    table = syn.io_norm_table(cl)
    assert table.inputs == ("r", "d") and table.outputs == ("z_perf", "z_effort")
    for i, out in enumerate(table.outputs):
        for j, inp in enumerate(table.inputs):
            assert table.value(out, inp) == pytest.approx(dense_peak(cl[i, j]), rel=1e-3)
    total = ct.norm(cl, "inf")
    assert table.values.max() <= total * (1 + 1e-9)
    assert total <= np.linalg.norm(table.values, 2) * (1 + 1e-9)
    text = table.format()
    assert all(s in text for s in table.inputs + table.outputs)
    assert table.as_dict()["z_perf"]["d"] == table.value("z_perf", "d")


# ---------------------------------------------------------------------- reduction

@pytest.fixture(scope="module")
def stable7():
    rng = np.random.default_rng(3)
    A = rng.standard_normal((7, 7))
    A -= (np.max(np.linalg.eigvals(A).real) + 0.3) * np.eye(7)
    return ct.ss(A, rng.standard_normal((7, 2)), rng.standard_normal((3, 7)),
                 rng.standard_normal((3, 2)), inputs=["a", "b"], outputs=["p", "q", "r"])


def test_hankel_singular_values_match_gramians(stable7):
    A, B, C = (np.asarray(M) for M in (stable7.A, stable7.B, stable7.C))
    Wc = solve_continuous_lyapunov(A, -B @ B.T)
    Wo = solve_continuous_lyapunov(A.T, -C.T @ C)
    expected = np.sort(np.sqrt(np.linalg.eigvals(Wc @ Wo).real))[::-1]
    table = red.hankel_singular_values(stable7)
    assert table.n_unstable == 0
    np.testing.assert_allclose(table.hsv, expected, rtol=1e-8)
    np.testing.assert_allclose(table.ratios, expected[:-1] / expected[1:], rtol=1e-7)
    assert "sigma_i/sigma_i+1" in table.format()


@pytest.mark.parametrize("order", range(7))
def test_reduction_error_bounds(stable7, order):
    hsv = red.hankel_singular_values(stable7).hsv
    tail, first = hsv[order:].sum(), hsv[order]
    for method in ("balanced", "residualise"):
        Kr = red.reduce(stable7, order, method)
        assert Kr.nstates == order and Kr.input_labels == ["a", "b"]
        err = ct.norm(stable7 - Kr, "inf")
        assert first * (1 - 1e-8) <= err <= 2 * tail * (1 + 1e-8), method
    np.testing.assert_array_equal(red.reduce(stable7, order, "balanced").D, stable7.D)
    np.testing.assert_allclose(ct.dcgain(red.reduce(stable7, order, "residualise")),
                               ct.dcgain(stable7), rtol=1e-8, atol=1e-10)
    Kh = red.reduce(stable7, order, "hankel")
    assert Kh.nstates == order and np.max(np.linalg.eigvals(Kh.A).real, initial=-1) < 0
    assert hankel_norm(stable7 - Kh) == pytest.approx(first, rel=1e-6)   # Glover's theorem
    err = ct.norm(stable7 - Kh, "inf")
    assert first * (1 - 1e-8) <= err <= 2 * tail * (1 + 1e-8)
    if order == 6:      # no anti-stable part is dropped: the error is all-pass
        assert err == pytest.approx(first, rel=1e-6)


def test_unstable_poles_are_kept(stable7):
    bad = ct.ss([[0.5]], [[1.0, 1.0]], [[1.0], [2.0], [0.0]], np.zeros((3, 2)))
    K = ct.ss(stable7 + bad, inputs=["a", "b"], outputs=["p", "q", "r"])
    assert red.hankel_singular_values(K).n_unstable == 1
    stable, unstable = red.split_stable(K)
    assert unstable.nstates == 1 and unstable.A[0, 0] == pytest.approx(0.5, rel=1e-12)
    assert ct.norm(K - stable - unstable, "inf", print_warning=False) < 1e-9
    for method in red.METHODS:
        Kr = red.reduce(K, 3, method)
        poles = np.linalg.eigvals(Kr.A)
        assert Kr.nstates == 3 and np.min(np.abs(poles - 0.5)) < 1e-10
        reference = red.reduce(stable7, 2, method)
        if method == "hankel":
            # Optimal Hankel-norm approximations are not unique (the dilation's U is
            # free on the null space of C2 B2, and with it the D term and the L∞ error),
            # so compare what the theorem fixes: the Hankel norm of the error, σ₃.
            err = red.hankel_singular_values(K - Kr).hsv[0]
            assert err == pytest.approx(red.hankel_singular_values(stable7).hsv[2], rel=1e-6)
            continue
        assert ct.norm(K - Kr, "inf", print_warning=False) == pytest.approx(
            ct.norm(stable7 - reference, "inf"), rel=1e-6)
    with pytest.raises(InvalidInput, match="unstable"):
        red.reduce(K, 0)


def test_reduction_study_rechecks_the_loop_and_removes_fast_poles(fast_design):
    P, r = fast_design
    K = r.controller
    nyquist = kc.DEFAULT_RATE_HZ / 2
    assert kc.make_controller(K).poles_above_nyquist_hz(), "the full controller has a fast pole"
    study = red.reduction_study(P, K, 1, 1)
    assert study.full_order == K.nstates == 4
    assert study.full_norm == pytest.approx(r.check.norm, rel=1e-9)
    assert {(row.method, row.order) for row in study.rows} == {
        (m, k) for m in red.METHODS for k in range(4)}
    for row in study.rows:
        cl = loop_by_names(P, study.controllers[(row.method, row.order)])
        stable = np.max(np.linalg.eigvals(cl.A).real) < 0
        assert stable == row.closed_loop_stable
        if stable:
            assert row.norm == pytest.approx(ct.norm(cl, "inf"), rel=1e-6)
    best = study.smallest("balanced", 1.05 * study.full_norm)
    assert best.order == 3 and best.fastest_pole_hz < nyquist
    reduced = kc.make_controller(study.controllers[("balanced", 3)])
    assert reduced.poles_above_nyquist_hz() == []
    assert "balanced" in study.format()


# ------------------------------------------------------------- controller files

def test_controller_json_round_trip(designs, tmp_path):
    _, r = designs["msd"]
    prov = {"case": "msd-test", "weights": {"W1": {"M": 1.5, "wb": 0.5}, "W2": 0.1},
            **kc.synthesis_provenance(r), "unbounded": float("inf")}
    c = kc.make_controller(r.controller, input_units={"y": "m"}, output_units={"u": "N"},
                           provenance=prov)
    path = c.save(tmp_path / "K.json")
    raw = json.loads(path.read_text())
    assert raw["provenance"]["unbounded"] == "inf" and raw["discrete"]["dt"] == 1 / 2500
    back = kc.load_controller(path)
    for key in "ABCD":
        np.testing.assert_array_equal(getattr(back.continuous, key), getattr(c.continuous, key))
        np.testing.assert_array_equal(getattr(back.discrete, key), getattr(c.discrete, key))
    assert back.inputs == ["y"] and back.outputs == ["u"] and back.name == "K"
    assert back.input_units == {"y": "m"} and back.output_units == {"u": "N"}
    assert back.sample_rate_hz == 2500 and back.discrete.dt == 1 / 2500
    assert back.provenance["gamma"] == r.gamma and back.provenance["case"] == "msd-test"
    assert back.provenance["weights"]["W1"]["M"] == 1.5


def test_discrete_controller_is_tustin(designs):
    _, r = designs["msd"]
    c = kc.make_controller(r.controller)
    T = 1 / 2500
    for f in (0.1, 10.0, 300.0):
        w = 2 * np.pi * f
        zd = c.discrete(np.exp(1j * w * T))
        warped = c.continuous(1j * (2 / T) * np.tan(w * T / 2))
        assert zd == pytest.approx(warped, rel=1e-9)
    assert c.discrete(np.exp(1j * 2 * np.pi * T)) == pytest.approx(c.continuous(2j * np.pi), rel=1e-5)


def test_controller_file_errors(designs, tmp_path):
    _, r = designs["msd"]
    c = kc.make_controller(r.controller)
    with pytest.raises(InvalidInput, match="unknown signals"):
        kc.make_controller(r.controller, input_units={"theta": "rad"})
    path = c.save(tmp_path / "K.json")
    data = json.loads(path.read_text())
    data["discrete"]["A"][0][0] += 1e-3
    path.write_text(json.dumps(data))
    with pytest.raises(InvalidInput, match="not the Tustin"):
        kc.load_controller(path)
    del data["continuous"]["B"]
    path.write_text(json.dumps(data))
    with pytest.raises(InvalidInput, match="continuous.B"):
        kc.load_controller(path)
    path.write_text("{")
    with pytest.raises(InvalidInput, match="not valid JSON"):
        kc.load_controller(path)
    with pytest.raises(InvalidInput, match="no such controller file"):
        kc.load_controller(tmp_path / "missing.json")
