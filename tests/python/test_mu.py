"""Structured singular value (asecli.mu) against answers derived independently:

* full complex block: μ = σ̄(M); repeated complex scalar: μ = ρ(M);
* repeated real scalar: μ = max |real eigenvalue| (0 if none);
* rank-one M = a bᴴ: complex blocks μ = Σ‖a_i‖‖b_i‖; real/mixed scalars by linear
  programming over q (scipy linprog) and by Young's closed form min_x;
* small real-scalar problems by brute force over the parameter box (ρ_R on a grid of
  the box boundary for real M; the exact 2-parameter quadratic for complex M);
* SLICOT AB13MD (slycot) upper bounds where its structures apply;
* LFTs whose destabilising parameter is known in closed form or by a plain eigenvalue
  scan of the closed loop.
Every bound is also checked through its certificate: the returned D, G scalings are
re-evaluated by a generalised eigenvalue problem, and every Δ makes I − MΔ singular.
"""
import itertools

import numpy as np
import pytest
from scipy.optimize import linprog, minimize_scalar

from asecli import InvalidInput
from asecli import mu as mm
from asecli.lti.freqresp import freqresp

RNG = np.random.default_rng(20261217)


def crandn(*shape, rng=RNG):
    return rng.standard_normal(shape) + 1j * rng.standard_normal(shape)


def assert_certified(M, S, res_or_lower, upper=None):
    """The lower bound's Δ is structured, has σ̄ = 1/lower and makes I − MΔ singular;
    the scalings reproduce the upper bound."""
    if isinstance(res_or_lower, mm.MuResult):
        lower, Delta, up, scal = (res_or_lower.lower, res_or_lower.Delta,
                                  res_or_lower.upper, res_or_lower.scalings)
    else:
        (lower, Delta, _), (up, scal) = res_or_lower, upper
    if lower > 0:
        assert mm.structured_norm(Delta, S) == pytest.approx(1 / lower, rel=1e-12)
        assert mm.check_destabilising(M, S, Delta) < 1e-9 * (1 + np.linalg.norm(M, 2) / lower)
    assert mm.check_upper(M, S, scal) <= up * (1 + 1e-9) + 1e-14
    assert lower <= up * (1 + 1e-8) + 1e-14


# --------------------------------------------------------------- complex blocks

@pytest.mark.parametrize("shape", [(4, 4), (3, 5), (5, 2)])
def test_full_block_is_max_singular_value(shape):
    M = crandn(*shape)
    S = [("full", (shape[1], shape[0]))]          # Δ is cols(M) x rows(M)
    r = mm.mu(M, S)
    smax = np.linalg.svd(M, compute_uv=False)[0]
    assert r.lower == pytest.approx(smax, rel=1e-10)
    assert r.upper == pytest.approx(smax, rel=1e-10)
    assert_certified(M, S, r)


def test_repeated_complex_scalar_is_spectral_radius():
    M = crandn(5, 5)
    S = [("complex", 5)]
    rho = np.abs(np.linalg.eigvals(M)).max()
    r = mm.mu(M, S)
    assert r.lower == pytest.approx(rho, rel=1e-12)
    # a full Hermitian D: inf σ̄(T M T⁻¹) over invertible T is ρ(M) (diagonalisable M)
    assert rho * (1 - 1e-12) <= r.upper <= rho * (1 + 1e-6)
    assert_certified(M, S, r)


def test_repeated_complex_scalar_normal_matrix():
    U, _ = np.linalg.qr(crandn(4, 4))
    lam = np.array([3.0, -2.0 + 1j, 0.5j, 1.0])
    M = U @ np.diag(lam) @ U.conj().T
    r = mm.mu(M, [("complex", 4)])
    assert r.lower == pytest.approx(abs(lam).max(), rel=1e-12)
    assert r.upper == pytest.approx(abs(lam).max(), rel=1e-9)


def test_diagonal_complex_scalars_are_similarity_invariant():
    # μ with non-repeated complex scalars is invariant under diagonal similarity;
    # a 2x2 matrix has μ = sqrt(|m12 m21|) + ... closed form: for [[0,x],[y,0]] μ = sqrt|xy|
    M = np.array([[0.0, 8.0], [0.5j, 0.0]])
    r = mm.mu(M, [("complex", 1), ("complex", 1)])
    assert r.lower == pytest.approx(2.0, rel=1e-12)
    assert r.upper == pytest.approx(2.0, rel=1e-9)


# --------------------------------------------------------------- repeated real scalar

def test_single_repeated_real_scalar_real_eigenvalues():
    V = crandn(4, 4)
    lam = np.array([2.5, 1.0 + 3.0j, -0.5j, -1.5])   # |1+3j| > 2.5 but is not real
    M = V @ np.diag(lam) @ np.linalg.inv(V)
    S = [("real", 4)]
    r = mm.mu(M, S)
    assert r.lower == pytest.approx(2.5, rel=1e-9)
    assert r.upper == pytest.approx(2.5, rel=1e-6)
    assert_certified(M, S, r)
    assert np.allclose(r.Delta, np.eye(4) / 2.5, atol=1e-9)


def test_single_repeated_real_scalar_real_matrix():
    M = RNG.standard_normal((5, 5))
    ev = np.linalg.eigvals(M)
    expect = np.abs(ev[np.abs(ev.imag) < 1e-12]).max()
    r = mm.mu(M, [("real", 5)])
    assert r.lower == pytest.approx(expect, rel=1e-10)
    assert r.upper == pytest.approx(expect, rel=1e-6)


def test_repeated_real_scalar_without_real_eigenvalue_is_zero():
    M = np.array([[1.0, 2.0], [-3.0, 1.0]]) * (1 + 0.5j)   # eigenvalues (1 ± j√6)(1+0.5j)
    r = mm.mu(M, [("real", 2)])
    assert r.lower == 0.0 and r.Delta is None
    assert r.upper < 1e-3 * np.linalg.norm(M, 2)


# --------------------------------------------------------------- rank one

def test_rank_one_complex_blocks():
    # det(I − a bᴴ Δ) = 1 − Σ b_iᴴ Δ_i a_i, whose largest value over σ̄(Δ_i) ≤ 1 is
    # Σ ‖a_i‖‖b_i‖ (Δ_i = b_i a_iᴴ / (‖a_i‖‖b_i‖)): μ = Σ ‖a_i‖‖b_i‖.
    S = mm.BlockStructure([("complex", 1), ("full", 2), ("complex", 1), ("full", (1, 2))])
    a, b = crandn(S.nz), crandn(S.nw)          # z side (Δ columns), w side (Δ rows)
    M = np.outer(a, b.conj())
    expect = sum(np.linalg.norm(a[zs]) * np.linalg.norm(b[ws])
                 for ws, zs in zip(S.wslices, S.zslices))
    r = mm.mu(M, S)
    assert r.lower == pytest.approx(expect, rel=1e-9)
    assert r.upper == pytest.approx(expect, rel=1e-7)
    assert_certified(M, S, r)


def _rank_one_lp(c, real):
    """max Σ Re(δ_i c_i) s.t. Σ δ_i c_i real, |δ_i| ≤ 1, δ_i real where ``real``:
    an LP for all-real δ (complex entries handled by the closed form instead)."""
    k = c.size
    res = linprog(-c.real, A_eq=c.imag[None, :], b_eq=[0.0], bounds=[(-1, 1)] * k,
                  method="highs")
    assert res.status == 0
    return -res.fun


def _rank_one_young(c, real):
    """Young's rank-one formula: min_x Σ_R |Re c + x Im c| + √(1+x²) Σ_C |c|."""
    def f(x):
        return (np.abs(c[real].real + x * c[real].imag).sum()
                + np.sqrt(1 + x * x) * np.abs(c[~real]).sum())
    # convex, piecewise smooth: bracket from the kinks of the real terms
    kinks = -c[real].real / np.where(c[real].imag == 0, np.inf, c[real].imag)
    xs = np.concatenate([kinks, [0.0]])
    x0 = xs[np.argmin([f(x) for x in xs])]
    r = minimize_scalar(f, bounds=(x0 - 10, x0 + 10), method="bounded",
                        options={"xatol": 1e-13})
    return min(r.fun, f(x0))


@pytest.mark.parametrize("kinds", [("real",) * 4, ("real", "complex", "real"),
                                   ("real", "real", "complex", "complex", "real")])
def test_rank_one_real_and_mixed_scalars(kinds):
    n = len(kinds)
    a, b = crandn(n), crandn(n)
    M = np.outer(a, b.conj())
    c = np.conj(b) * a                      # det(I − MΔ) = 1 − Σ δ_i c_i
    real = np.array([k == "real" for k in kinds])
    expect = _rank_one_young(c, real)
    if real.all():
        assert _rank_one_lp(c, real) == pytest.approx(expect, rel=1e-9)
    S = [(k, 1) for k in kinds]
    r = mm.mu(M, S)
    assert r.lower == pytest.approx(expect, rel=1e-7)
    assert r.upper == pytest.approx(expect, rel=1e-6)   # the D-G bound is exact for rank one
    assert_certified(M, S, r)


# --------------------------------------------------------------- brute force (real)

def _brute_real_matrix(M, grid=201):
    """max ρ_R(M diag(q)) over the boundary of the box |q_i| ≤ 1 (μ = max over the
    box, Young & Doyle; ρ_R scales with q so the boundary suffices)."""
    k = M.shape[0]
    g = np.linspace(-1, 1, grid)
    best = 0.0
    for face in range(k):
        for sgn in (-1.0, 1.0):
            for rest in itertools.product(g, repeat=k - 1):
                q = np.insert(np.array(rest), face, sgn)
                ev = np.linalg.eigvals(M * q[None, :])
                ev = ev[np.abs(ev.imag) <= 1e-12 * np.maximum(1, np.abs(ev))]
                if ev.size:
                    best = max(best, np.abs(ev.real).max())
    return best


def _brute_two_real_complex(M):
    """Two real scalars, complex M: 1 − m11 q1 − m22 q2 + det(M) q1 q2 = 0 has finitely
    many real solutions (q1 eliminated, Im(...) = 0 is a quadratic in q2)."""
    a, b, c, d = 1.0, -M[0, 0], -M[1, 1], np.linalg.det(M)
    coef = [np.imag(c * np.conj(d)), np.imag(a * np.conj(d) + c * np.conj(b)),
            np.imag(a * np.conj(b))]
    best = 0.0
    for q2 in np.roots(coef):
        if abs(q2.imag) > 1e-9:
            continue
        q2 = q2.real
        q1 = -(a + c * q2) / (b + d * q2)
        assert abs(q1.imag) < 1e-8
        best = max(best, 1 / max(abs(q1.real), abs(q2)))
    return best


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("k", [2, 3])
def test_brute_force_real_scalars_real_matrix(seed, k):
    M = np.random.default_rng(seed).standard_normal((k, k))
    S = [("real", 1)] * k
    brute = _brute_real_matrix(M, grid=801 if k == 2 else 61)
    r = mm.mu(M, S)
    assert brute <= r.upper * (1 + 1e-9)
    assert r.lower >= brute * (1 - 1e-3)    # the local search finds the optimum
    assert_certified(M, S, r)


@pytest.mark.parametrize("seed", range(6))
def test_brute_force_two_real_scalars_complex_matrix(seed):
    M = crandn(2, 2, rng=np.random.default_rng(100 + seed))
    S = [("real", 1)] * 2
    brute = _brute_two_real_complex(M)
    r = mm.mu(M, S)
    assert r.lower == pytest.approx(brute, rel=1e-9)
    assert brute <= r.upper * (1 + 1e-9)
    assert_certified(M, S, r)


def test_three_real_scalars_complex_matrix_brackets_brute_force():
    """Complex M, three real scalars: for fixed q3 the (q1, q2) solutions are exact
    (a quadratic); maximise over q3 on a grid, then refine the best grid cell."""
    rng = np.random.default_rng(7)
    M = crandn(3, 3, rng=rng)
    S = [("real", 1)] * 3

    def g(q3):
        dets = {}
        for q1, q2 in ((0, 0), (1, 0), (0, 1), (1, 1)):
            dets[q1, q2] = np.linalg.det(np.eye(3) - M @ np.diag([q1, q2, q3]))
        a = dets[0, 0]
        b, c = dets[1, 0] - a, dets[0, 1] - a
        d = dets[1, 1] - a - b - c
        coef = [np.imag(c * np.conj(d)), np.imag(a * np.conj(d) + c * np.conj(b)),
                np.imag(a * np.conj(b))]
        best = 0.0
        for q2 in np.roots(coef):
            if abs(q2.imag) > 1e-9:
                continue
            q1 = -(a + c * q2.real) / (b + d * q2.real)
            best = max(best, 1 / max(abs(q1.real), abs(q2.real), abs(q3)))
        return best

    grid = np.linspace(-3, 3, 6001)
    vals = np.array([g(q) for q in grid])
    i = int(np.argmax(vals))
    ref = minimize_scalar(lambda q: -g(q), bounds=(grid[i - 1], grid[i + 1]),
                          method="bounded", options={"xatol": 1e-12})
    brute = max(vals[i], -ref.fun)
    r = mm.mu(M, S)
    assert brute <= r.upper * (1 + 1e-9)
    assert r.lower == pytest.approx(brute, rel=1e-6)
    assert_certified(M, S, r)


# --------------------------------------------------------------- SLICOT AB13MD

STRUCTS_AB13MD = [
    [("real", 1)] * 4,
    [("real", 1), ("real", 1), ("full", 2)],
    [("full", 2), ("real", 1), ("full", 1)],
    [("complex", 1), ("real", 1), ("full", 2)],
]


@pytest.mark.parametrize("seed", range(3))
@pytest.mark.parametrize("blocks", STRUCTS_AB13MD, ids=["4real", "2real+full2", "full2+real+full1",
                                                        "cplx+real+full2"])
def test_upper_bound_agrees_with_ab13md(blocks, seed):
    slycot = pytest.importorskip("slycot")
    M = crandn(4, 4, rng=np.random.default_rng(seed))
    nblock = np.array([b[1] for b in blocks])
    itype = np.array([1 if b[0] == "real" else 2 for b in blocks])
    ref = slycot.ab13md(M, nblock, itype)[0]
    r = mm.mu(M, blocks)
    assert r.upper == pytest.approx(ref, rel=2e-4)
    assert r.lower <= ref * (1 + 1e-9)
    assert_certified(M, blocks, r)


# --------------------------------------------------------------- general structures

def test_mixed_repeated_and_nonsquare_certificates():
    S = mm.BlockStructure([("real", 2), ("complex", 2), ("real", 1), ("full", (2, 1)),
                           ("full", (1, 3))])
    M = crandn(*S.m_shape)
    r = mm.mu(M, S)
    assert r.lower > 0
    assert r.gap < 0.3
    assert_certified(M, S, r)
    D = r.scalings
    assert np.allclose(D.D_z, D.D_z.conj().T) and np.linalg.eigvalsh(D.D_w).min() > 0


def test_zero_matrix_and_scaling_homogeneity():
    S = [("real", 1), ("full", 2)]
    r0 = mm.mu(np.zeros((3, 3)), S)
    assert r0.lower == 0 and r0.upper == 0
    M = crandn(3, 3)
    r1, r2 = mm.mu(M, S), mm.mu(3.0 * M, S)
    assert r2.upper == pytest.approx(3 * r1.upper, rel=1e-5)
    assert r2.lower == pytest.approx(3 * r1.lower, rel=1e-5)


def test_warm_start_does_not_hurt():
    S = [("real", 1), ("real", 1), ("full", 2)]
    M = crandn(4, 4)
    cold = mm.mu_upper(M, S)
    warm = mm.mu_upper(M * (1 + 1e-3), S, init=cold.scalings)
    assert warm.bound == pytest.approx(cold.bound * (1 + 1e-3), rel=1e-4)


# --------------------------------------------------------------- LFTs and sweeps

def _msd(k=4.0, c=0.3, wc=0.0, wk=0.0):
    """x'' + (c + wc δ) x' + (k + wk δ) x = 0 as an LFT on one real δ."""
    A = np.array([[0.0, 1.0], [-k, -c]])
    B = np.array([[0.0], [-1.0]])
    C = np.array([[wk, wc]])
    return A, B, C, np.zeros((1, 1))


def test_lft_uncertain_damping_destabilises_at_predicted_bound():
    k, c, wc = 4.0, 0.3, 0.1
    sys = _msd(k, c, wc=wc)
    om = np.linspace(0.1, 5.0, 100)                 # √k = 2 is not a grid point
    sw = mm.mu_sweep(sys, [("real", 1)], om)
    assert sw.peak.lower == pytest.approx(wc / c, rel=1e-9)     # δ* = −c/wc
    assert sw.peak.omega_lower == pytest.approx(np.sqrt(k), rel=1e-9)
    assert sw.peak.upper >= sw.peak.lower
    assert sw.peak.Delta[0, 0].real == pytest.approx(-c / wc, rel=1e-9)
    v = mm.verify_destabilising(*sys, [("real", 1)], sw.peak.Delta, omega=sw.peak.omega_lower)
    assert v.nominal_abscissa < 0
    assert v.distance < 1e-9 and v.on_or_right_of_axis
    assert v.eigenvalue.imag == pytest.approx(np.sqrt(k), rel=1e-9)


def test_lft_uncertain_stiffness_divergence_at_zero_frequency():
    k, wk = 4.0, 0.5
    sys = _msd(k, 0.3, wk=wk)
    sw = mm.mu_sweep(sys, [("real", 1)], np.r_[0.0, np.logspace(-2, 1, 60)])
    assert sw.peak.lower == pytest.approx(wk / k, rel=1e-9)
    assert sw.peak.upper == pytest.approx(wk / k, rel=1e-6)
    v = mm.verify_destabilising(*sys, [("real", 1)], sw.peak.Delta, omega=0.0)
    assert abs(v.eigenvalue) < 1e-9
    # slightly beyond the bound, the loop is unstable
    v2 = mm.verify_destabilising(*sys, [("real", 1)], sw.peak.Delta, scale=1.01)
    assert v2.eigenvalue.real > 0


def _circulatory(w=1.0):
    """2-DOF oscillator with a circulatory (follower-type) stiffness δ·w·[[0,1],[−1,0]]:
    flutter at a non-zero frequency; δ enters twice (repeated real scalar δI₂)."""
    K0 = np.diag([1.0, 4.0])
    Cd = 0.05 * np.eye(2) + 0.02 * K0
    Sk = np.array([[0.0, 1.0], [-1.0, 0.0]])
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-K0, -Cd]])
    B = np.vstack([np.zeros((2, 2)), -np.eye(2)])
    C = np.hstack([w * Sk, np.zeros((2, 2))])
    return (A, B, C, np.zeros((2, 2))), K0, Cd, Sk


def test_lft_repeated_real_flutter_matches_eigenvalue_scan():
    (A, B, C, D), K0, Cd, Sk = _circulatory()

    def abscissa(delta):
        Acl = np.block([[np.zeros((2, 2)), np.eye(2)], [-(K0 + delta * Sk), -Cd]])
        return np.linalg.eigvals(Acl).real.max()

    # independent: scan δ > 0 and δ < 0 for the first loss of stability, then bisect
    crit = []
    for sgn in (1.0, -1.0):
        ds = sgn * np.linspace(0, 5, 5001)
        vals = np.array([abscissa(d) for d in ds])
        i = int(np.argmax(vals >= 0))
        lo, hi = ds[i - 1], ds[i]
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            lo, hi = (lo, mid) if abscissa(mid) >= 0 else (mid, hi)
        crit.append(abs(hi))
    mu_expect = 1 / min(crit)
    S = [("real", 2)]
    sw = mm.mu_sweep((A, B, C, D), S, np.linspace(0.2, 3.0, 120))
    assert sw.peak.lower == pytest.approx(mu_expect, rel=1e-7)
    assert sw.peak.upper >= sw.peak.lower * (1 - 1e-9)
    v = mm.verify_destabilising(A, B, C, D, S, sw.peak.Delta, omega=sw.peak.omega_lower)
    assert v.distance < 1e-8 and abs(v.eigenvalue.imag) > 0.5


@pytest.mark.slow
def test_sweep_matches_reference_loop():
    rng = np.random.default_rng(3)
    n = 8
    S = mm.BlockStructure([("real", 1), ("complex", 1), ("full", 2)])
    A = rng.standard_normal((n, n))
    A -= (np.linalg.eigvals(A).real.max() + 0.5) * np.eye(n)
    B = rng.standard_normal((n, S.nw))
    C = rng.standard_normal((S.nz, n))
    D = 0.1 * rng.standard_normal((S.nz, S.nw))
    om = np.logspace(-1, 1, 25)
    sw = mm.mu_sweep((A, B, C, D), S, om)
    ref = mm.mu_sweep_reference((A, B, C, D), S, om)
    assert np.allclose(sw.upper, ref.upper, rtol=2e-3)
    assert np.all(sw.lower <= sw.upper * (1 + 1e-8))
    assert sw.peak.upper >= ref.peak.upper * (1 - 2e-3)
    assert sw.peak.lower >= ref.peak.lower * (1 - 1e-6)
    # per-frequency certificates (the D(jω) of a D-K iteration) and perturbations
    for j in (0, 12, 24):
        M = C[:S.nz] @ np.linalg.solve(1j * om[j] * np.eye(n) - A, B[:, :S.nw]) + D
        assert mm.check_upper(M, S, sw.scalings[j]) <= sw.upper[j] * (1 + 1e-9)
        if sw.deltas[j] is not None:
            assert mm.check_destabilising(M, S, sw.deltas[j]) < 1e-8
            assert mm.structured_norm(sw.deltas[j], S) == pytest.approx(1 / sw.lower[j])
    # the callable form gives the same grid
    fun = lambda w: C[:S.nz] @ np.linalg.solve(1j * w * np.eye(n) - A, B[:, :S.nw]) + D
    sw2 = mm.mu_sweep(fun, S, om, refine=False)
    assert np.allclose(sw2.upper, sw.upper, rtol=2e-3)


def test_sweep_peak_full_block_is_hinf_norm():
    """One full block: the μ peak over ω is the H∞ norm (SLICOT AB13DD via
    python-control); the peak refinement must find it off the grid."""
    ct = pytest.importorskip("control")
    rng = np.random.default_rng(11)
    n = 6
    A = rng.standard_normal((n, n))
    A -= (np.linalg.eigvals(A).real.max() + 0.2) * np.eye(n)
    B, C = rng.standard_normal((n, 2)), rng.standard_normal((3, n))
    D = np.zeros((3, 2))
    hinf = ct.norm(ct.ss(A, B, C, D), "inf")
    sw = mm.mu_sweep((A, B, C, D), [("full", (2, 3))], np.linspace(0.0, 10.0, 41))
    assert sw.peak.upper == pytest.approx(hinf, rel=1e-6)
    assert sw.peak.lower == pytest.approx(hinf, rel=1e-6)


def test_freqresp_matches_direct_solve():
    rng = np.random.default_rng(1)
    A = rng.standard_normal((6, 6)) - 3 * np.eye(6)
    B, C, D = rng.standard_normal((6, 2)), rng.standard_normal((3, 6)), rng.standard_normal((3, 2))
    om = np.array([0.0, 0.3, 7.0])
    H = freqresp((A, B, C, D), om)
    for w, Hw in zip(om, H):
        assert np.allclose(Hw, C @ np.linalg.solve(1j * w * np.eye(6) - A, B) + D)


# --------------------------------------------------------------- validation

def test_input_validation():
    with pytest.raises(InvalidInput, match="kind"):
        mm.Block("imaginary", 1)
    with pytest.raises(InvalidInput, match="positive integer"):
        mm.Block("real", 0)
    with pytest.raises(InvalidInput, match="scalar block size"):
        mm.Block("complex", (2, 3))
    with pytest.raises(InvalidInput, match="at least one block"):
        mm.BlockStructure([])
    S = mm.BlockStructure([("real", 2), ("full", (1, 3))])
    assert S.m_shape == (5, 3)
    with pytest.raises(InvalidInput, match=r"block 1 \(full 1x3\)"):
        mm.mu(np.ones((3, 3)), S)
    with pytest.raises(InvalidInput, match="non-finite"):
        mm.mu_upper(np.full((5, 3), np.nan), S)
    with pytest.raises(InvalidInput, match="2-D"):
        mm.mu_lower(np.ones(5), S)
    with pytest.raises(InvalidInput, match="not real"):
        S.check_delta(np.diag([1j, 1j, 0])[:, :3] @ np.eye(3, 5))
    with pytest.raises(InvalidInput, match="scalar times I"):
        S.check_delta(np.diag([1.0, 2.0, 0.0]) @ np.eye(3, 5))
    with pytest.raises(InvalidInput, match="increasing"):
        mm.mu_sweep(lambda w: np.ones((5, 3)), S, [2.0, 1.0])
    with pytest.raises(InvalidInput, match="inputs"):
        mm.mu_sweep((np.eye(1) * -1, np.ones((1, 1)), np.ones((1, 1)), np.zeros((1, 1))),
                    S, [1.0])
    with pytest.raises(InvalidInput, match="None"):
        mm.verify_destabilising(-np.eye(1), np.ones((1, 1)), np.ones((1, 1)),
                                np.zeros((1, 1)), [("real", 1)], None)
    # InvalidInput is a ValueError
    with pytest.raises(ValueError):
        mm.Block("full", (1, -2))
