"""μ over frequency for a system (or a callable ω → M(jω)): bounds on a grid with
warm starts, peak refinement, and the plain per-point reference sweep."""
from __future__ import annotations

import dataclasses
from typing import Optional

import numpy as np

from ..errors import InvalidInput
from ..lti.freqresp import abcd, freqresp, freqresp_derivative
from .blocks import Block, BlockStructure, Scalings, _structure
from .bounds import _check_order
from .lower import _DeltaLayout, _Singular, _certify, _is_real, _power_iteration, _seeds_from, mu_lower
from .upper import _ct, _upper_batch, mu_upper


def _mfun(sys, S):
    """``f(ω) -> (M(jω), dM/dω)`` and a batched evaluator for a system or a callable,
    restricted to the perturbation channels (the first Σrows inputs, Σcols outputs)."""
    mats = abcd(sys)
    nz, nw = S.nz, S.nw
    if mats is not None:
        A, B, C, D = mats
        if B.shape[1] < nw or C.shape[0] < nz:
            raise InvalidInput(f"system has {B.shape[1]} inputs and {C.shape[0]} outputs; "
                               f"the structure needs at least {nw} and {nz}")
        M = (A, B[:, :nw], C[:nz, :], D[:nz, :nw])
        return (lambda w: freqresp_derivative(M, w)), (lambda om: freqresp(M, om))
    if callable(sys):
        def f(w):
            M = np.asarray(sys(w), complex)
            h = 1e-6 * max(1.0, abs(w))
            return M, (np.asarray(sys(w + h), complex) - np.asarray(sys(w - h), complex)) / (2 * h)

        return f, (lambda om: np.array([np.asarray(sys(w), complex) for w in om]))
    raise InvalidInput("sys must be (A, B, C, D), a state-space object or a callable "
                       "omega -> M(j omega)")


@dataclasses.dataclass
class MuPeak:
    """The μ peak as an interval. ``omega_upper`` [rad/s] maximises the upper bound
    over the evaluated frequencies, ``omega_lower`` carries the best destabilising
    ``Delta``; ``lower ≤ μ_peak``, and ``upper`` bounds μ at every evaluated ω."""

    lower: float
    upper: float
    omega_lower: float
    omega_upper: float
    Delta: Optional[np.ndarray]
    scalings: Optional[Scalings]


@dataclasses.dataclass
class MuSweep:
    """Bounds on the grid ``omega`` [rad/s], the ``peak`` interval, the per-frequency
    upper-bound ``scalings`` (certificates; the D(jω) data of a D-K iteration), the
    per-frequency destabilising ``deltas`` (``None`` where the lower bound is 0), and
    the number of μ evaluations."""

    omega: np.ndarray
    upper: np.ndarray
    lower: np.ndarray
    peak: MuPeak
    evaluations: int = 0
    scalings: list = dataclasses.field(default_factory=list, repr=False)
    deltas: list = dataclasses.field(default_factory=list, repr=False)

    def to_dict(self) -> dict:
        return {"omega": self.omega.tolist(), "upper": self.upper.tolist(),
                "lower": self.lower.tolist(),
                "peak": {"lower": self.peak.lower, "upper": self.peak.upper,
                         "omega_lower": self.peak.omega_lower,
                         "omega_upper": self.peak.omega_upper}}


def _omega_grid(omega):
    om = np.asarray(omega, float).ravel()
    if om.size == 0 or not np.all(np.isfinite(om)) or np.any(om < 0):
        raise InvalidInput("omega must be a non-empty array of finite frequencies ≥ 0 [rad/s]")
    if np.any(np.diff(om) <= 0):
        raise InvalidInput("omega must be strictly increasing")
    return om


def mu_sweep(sys, structure, omega, *, refine: bool = True, seed: int = 0,
             polish: int = 3) -> MuSweep:
    """μ bounds on a frequency grid, vectorised over ω, and the peak as an interval.

    Parameters
    ----------
    sys : (A, B, C, D), state-space object, or callable ``omega -> M(jω)``
        For a system, μ is taken on the transfer from its first ``Σrows`` inputs to
        its first ``Σcols`` outputs (continuous time).
    structure : BlockStructure or sequence of blocks
    omega : array_like
        Increasing frequencies [rad/s].
    refine : bool
        Zoom on the upper bound around the best grid point (four rounds of 12
        frequencies, each on the two cells around the previous best), and (for
        structures with real blocks) a lower-bound search with ω free near the peak:
        purely real μ is discontinuous in ω and non-zero only where
        ``det(I − M(jω)Δ)`` can vanish, which a grid misses.
    seed : int
    polish : int
        Grid points (largest upper bounds) that get the full :func:`mu_lower`.

    Returns
    -------
    MuSweep
        Per-frequency ``upper``/``lower`` (the grid's lower bound is the batched
        power iteration plus Gauss-Newton, polished at the ``polish`` best points) and
        the ``peak``.

    Notes
    -----
    All grid points are solved together: the upper-bound BFGS and the power
    iteration run on stacks of matrices (one LAPACK call per step for all ω). The peak
    upper bound is the largest over the evaluated frequencies, not a bound over the
    continuum.
    """
    S = _structure(structure)
    om = _omega_grid(omega)
    f, batch = _mfun(sys, S)
    Ms = batch(om)
    if Ms.shape[1:] != S.m_shape:
        raise InvalidInput(f"M(jω) is {Ms.shape[1:]} but the structure needs {S.m_shape}")
    if not np.all(np.isfinite(Ms)):
        raise InvalidInput("M(jω) is not finite on the grid (a pole on the imaginary axis?)")
    lay = _DeltaLayout(S)
    upper, X, sigma, _, ulay = _upper_batch(Ms, S, rtol=1e-7, maxiter=100)
    lower, deltas = _lower_batch(Ms, S, lay, np.random.default_rng(seed))
    _propagate(Ms, S, lay, lower, deltas)
    evals = om.size
    k = int(np.argmax(upper))
    w_up, b_up, x_up = om[k], upper[k], X[k]
    if refine and om.size >= 2 and upper[k] > 0:
        lo_w, hi_w = om[max(k - 1, 0)], om[min(k + 1, om.size - 1)]
        for _ in range(4):
            ws = np.linspace(lo_w, hi_w, 12)
            Mz = batch(ws)
            bz, Xz, sz, _, _ = _upper_batch(Mz, S, np.repeat(x_up[None], ws.size, 0),
                                            rtol=1e-7, maxiter=100)
            evals += ws.size
            j = int(np.argmax(bz))
            if bz[j] > b_up:
                w_up, b_up, x_up = ws[j], bz[j], Xz[j]
            lo_w, hi_w = ws[max(j - 1, 0)], ws[min(j + 1, ws.size - 1)]
    # the peak's upper bound to full accuracy
    up = mu_upper(f(w_up)[0], S, init=Scalings(None, None, None, x_up))
    b_up, scal = max(b_up, up.bound), up.scalings
    evals += 1
    # full-effort lower bounds where the upper bound is largest
    kl = int(np.argmax(lower))
    best = (float(lower[kl]), float(om[kl]), deltas[kl])
    for j in np.argsort(-upper)[:polish]:
        lo = mu_lower(Ms[j], S, seed=seed, init=deltas[j])
        evals += 1
        if lo.bound > lower[j]:
            lower[j], deltas[j] = lo.bound, lo.Delta
        if lo.bound > best[0]:
            best = (lo.bound, float(om[j]), lo.Delta)
    if refine and w_up not in om:
        lo = mu_lower(f(w_up)[0], S, seed=seed, init=best[2])
        evals += 1
        if lo.bound > best[0]:
            best = (lo.bound, float(w_up), lo.Delta)
    if refine and S.has_real:
        cand = _lower_omega_free(f, S, lay, om, Ms, best, seed)
        if cand is not None and cand[0] > best[0]:
            best = cand
            up = mu_upper(f(best[1])[0], S, init=scal)
            evals += 1
            if up.bound > b_up:
                b_up, w_up, scal = up.bound, best[1], up.scalings
    # the order check at the lower bound's own frequency
    jl = np.flatnonzero(om == best[1])
    if jl.size:
        up_at_lower = upper[jl[0]]
    elif best[1] == w_up:
        up_at_lower = b_up
    else:
        up = mu_upper(f(best[1])[0], S, init=scal)
        evals += 1
        up_at_lower = up.bound
        if up.bound > b_up:
            b_up, w_up, scal = up.bound, best[1], up.scalings
    _check_order(best[0], up_at_lower)
    peak = MuPeak(lower=best[0], upper=float(b_up), omega_lower=best[1],
                  omega_upper=float(w_up), Delta=best[2], scalings=scal)
    grid_scal = []
    for j in range(om.size):
        Dz, Dw, G = ulay.scalings(X[j], sigma[j])
        grid_scal.append(Scalings(Dz, Dw, G, X[j]))
    return MuSweep(om, upper, lower, peak, evals, grid_scal, deltas)


def _lower_batch(Ms, S, lay, rng, iters=40):
    """Lower bounds of a stack of matrices: one batched power iteration, the
    eigenvalues of M Q, and (real blocks) a batched Gauss-Newton projection onto
    det(I − MΔ) = 0. Returns (bounds, list of Δ or None)."""
    N = Ms.shape[0]
    nz, nw = S.nz, S.nw
    b = rng.standard_normal((N, nw)) + 1j * rng.standard_normal((N, nw))
    zl = rng.standard_normal((N, nw)) + 1j * rng.standard_normal((N, nw))
    Q = np.zeros((N, nw, nz), complex)
    MH = _ct(Ms)
    with np.errstate(invalid="ignore", divide="ignore"):
        for _ in range(iters):
            a = np.einsum("nij,nj->ni", Ms, b)
            for blk, ws, zs in zip(S.blocks, S.wslices, S.zslices):
                ai, zi = a[:, zs], zl[:, ws]
                if blk.kind == "full":
                    na = np.linalg.norm(ai, axis=1)[:, None]
                    nzl = np.linalg.norm(zi, axis=1)[:, None]
                    Q[:, ws, zs] = np.nan_to_num((zi / nzl)[:, :, None]
                                                 * np.conj(ai / na)[:, None, :])
                else:
                    s = np.einsum("ni,ni->n", np.conj(zi), ai)
                    if blk.kind == "complex":
                        q = np.where(np.abs(s) > 0, np.conj(s) / np.abs(s), 1.0)
                    else:
                        q = np.where(s.real >= 0, 1.0, -1.0)
                    Q[:, ws, zs] = q[:, None, None] * np.eye(blk.rows)
            b = np.einsum("nij,nj->ni", Q, a)
            zl = np.einsum("nij,nj->ni", MH, np.einsum("nji,nj->ni", np.conj(Q), zl))
            nb = np.linalg.norm(b, axis=1)
            nzl = np.linalg.norm(zl, axis=1)
            dead = (nb == 0) | (nzl == 0) | ~np.isfinite(nb) | ~np.isfinite(nzl)
            b[dead] = 1.0
            zl[dead] = 1.0
            b /= np.linalg.norm(b, axis=1)[:, None]
            zl /= np.linalg.norm(zl, axis=1)[:, None]
    lam = np.linalg.eigvals(Ms @ Q)
    bounds = np.zeros(N)
    deltas = [None] * N
    if not S.has_real:
        j = np.argmax(np.abs(lam), axis=1)
        l = lam[np.arange(N), j]
        ok = np.abs(l) > 0
        D = np.zeros_like(Q)
        D[ok] = Q[ok] / l[ok, None, None]
    else:
        # one seed per matrix: the largest eigenvalue, preferring near-real ones when
        # every block is real
        absl = np.abs(lam)
        score = absl.copy()
        if S.all_real:
            score = absl * (np.abs(lam.imag) <= 0.2 * absl)
            score = np.where(score.max(axis=1, keepdims=True) > 0, score, absl)
        j = np.argmax(score, axis=1)
        l = lam[np.arange(N), j]
        ok = np.abs(l) > 0
        D = Q.copy()
        for blk, ws, zs in zip(S.blocks, S.wslices, S.zslices):
            if blk.kind == "real":
                sgn = np.where(l.real >= 0, 1.0, -1.0)
                fac = np.where(ok, sgn / np.where(ok, np.abs(l), 1.0), 0.0)
                D[:, ws, zs] = D[:, ws, zs].real * fac[:, None, None]
            else:
                D[:, ws, zs] = np.where(ok[:, None, None], D[:, ws, zs]
                                        / np.where(ok, l, 1.0)[:, None, None], 0.0)
        D = _project_batch(Ms, S, lay, D)
    for n in range(N):
        if ok[n] and np.all(np.isfinite(D[n])):
            bnd, _ = _certify(Ms[n], S, D[n])
            if bnd > 0:
                bounds[n], deltas[n] = bnd, D[n]
    return bounds, deltas


def _propagate(Ms, S, lay, lower, deltas):
    """Vectorised warm start along ω: project each point's neighbours' Δ onto its own
    singular set and keep it where it certifies a larger bound (in place)."""
    N = Ms.shape[0]
    for shift in (1, -1):
        src = np.arange(N) - shift
        ok = (src >= 0) & (src < N)
        idx = np.flatnonzero(ok)
        idx = idx[[deltas[src[i]] is not None and lower[src[i]] > lower[i] for i in idx]]
        if idx.size == 0:
            continue
        D = _project_batch(Ms[idx], S, lay, np.array([deltas[src[i]] for i in idx]))
        for i, Di in zip(idx, D):
            if np.all(np.isfinite(Di)):
                b, _ = _certify(Ms[i], S, Di)
                if b > lower[i]:
                    lower[i], deltas[i] = b, Di


def _project_batch(Ms, S, lay, D, iters=20):
    """Batched Gauss-Newton (minimum-norm steps) of structured Δ onto the eigenvalue
    λ(MΔ) = 1 nearest 1; rows that do not converge are left where they are."""
    N = Ms.shape[0]
    p = np.array([lay.params(d) for d in D])
    real = np.array([S.all_real and _is_real(M) for M in Ms])
    active = np.ones(N, bool)
    with np.errstate(all="ignore"):
        for _ in range(iters):
            A = np.flatnonzero(active)
            if A.size == 0:
                break
            Dl = np.array([lay.build(q) for q in p[A]])
            Mm = Ms[A]
            w, V = np.linalg.eig(Mm @ Dl)
            j = np.argmin(np.abs(w - 1.0), axis=1)
            rows = np.arange(A.size)
            lam = w[rows, j]
            r = lam - 1.0
            conv = np.abs(r) < 1e-14
            active[A[conv]] = False
            try:
                Vi = np.linalg.inv(V)
            except np.linalg.LinAlgError:
                break
            L = np.einsum("ni,nij->nj", Vi[rows, j, :], Mm)
            R = V[rows, :, j]
            dl = np.array([lay.dlambda(L[i], R[i]) for i in range(A.size)])
            for i in np.flatnonzero(~conv):
                n = A[i]
                if real[n]:
                    J, res = dl[i].real[None, :], np.array([r[i].real])
                else:
                    J = np.vstack([dl[i].real, dl[i].imag])
                    res = np.array([r[i].real, r[i].imag])
                if not np.all(np.isfinite(J)):
                    active[n] = False
                    continue
                p[n] -= np.linalg.lstsq(J, res, rcond=None)[0]
    return np.array([lay.build(q) for q in p])


def _complexified(S):
    return BlockStructure([Block("complex", b.size) if b.kind == "real" else b
                           for b in S.blocks])


def _lower_omega_free(f, S, lay, om, Ms, best, seed, tries=6):
    """Lower bound with ω as an extra unknown: solve λ(M(jω)Δ) = 1 for (Δ, ω) and
    minimise σ̄(Δ) over both, from the grid points where μ with the real blocks
    taken as complex (continuous in ω, unlike real μ) has its largest local maxima."""
    rng = np.random.default_rng(seed + 1)
    sing = _Singular(None, S, lay, False, Mfun=f)
    score, *_ = _upper_batch(Ms, _complexified(S), rtol=1e-5, maxiter=20)   # a ranking only
    peaks = [j for j in range(om.size)
             if score[j] >= score[max(j - 1, 0)] and score[j] >= score[min(j + 1, om.size - 1)]]
    peaks = sorted(peaks, key=lambda j: -score[j])[:tries]
    starts = []
    if best[2] is not None:
        starts.append((lay.params(best[2]), best[1]))
    for j in peaks:
        M = Ms[j]
        Q = _power_iteration(M, S, rng, iters=40)
        for p, _ in _seeds_from(M, S, lay, Q, False, limit=2):
            starts.append((p, om[j]))
    out = None
    for p, w in starts:
        p, w, ok = sing.project(p, w)
        if not ok:
            continue
        p2, w2 = sing.minimise(p, w)
        p2, w2, ok2 = sing.project(p2, w2)
        if ok2:
            p, w = p2, w2
        D = lay.build(p)
        b, _ = _certify(f(w)[0], S, D)
        if b > 0 and (out is None or b > out[0]):
            out = (b, float(w), D)
    return out


def mu_sweep_reference(sys, structure, omega, *, seed: int = 0) -> MuSweep:
    """Plain reference: :func:`mu_upper` and :func:`mu_lower` at every ω from cold
    starts (identity-free Osborne start, no warm starts, no refinement). For
    benchmarks and cross-checks of :func:`mu_sweep`."""
    S = _structure(structure)
    om = _omega_grid(omega)
    f, _ = _mfun(sys, S)
    upper = np.zeros(om.size)
    lower = np.zeros(om.size)
    deltas, scal = [], []
    for k, w in enumerate(om):
        M = f(w)[0]
        up = mu_upper(M, S)
        lo = mu_lower(M, S, seed=seed)
        upper[k], lower[k] = up.bound, lo.bound
        deltas.append(lo.Delta)
        scal.append(up.scalings)
    ku, kl = int(np.argmax(upper)), int(np.argmax(lower))
    peak = MuPeak(lower=lower[kl], upper=max(upper[ku], lower[kl]), omega_lower=om[kl],
                  omega_upper=om[ku], Delta=deltas[kl], scalings=scal[ku])
    return MuSweep(om, upper, lower, peak, om.size, scal, deltas)
