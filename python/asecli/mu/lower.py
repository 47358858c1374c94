"""Lower bound of μ: structured power iteration (Packard & Doyle 1993, Young & Doyle
1997) for candidate directions, vertices of the real boxes, Gauss-Newton onto the
singular set det(I − MΔ) = 0 and SLSQP to minimise σ̄(Δ) on it; every returned Δ is
checked (σ_min(I − MΔ) at rounding level)."""
from __future__ import annotations

import itertools
import math
from typing import Optional

import numpy as np

from ..errors import NumericalError
from .blocks import BlockStructure, LowerBound, _structure

# σ_min(I − MΔ) accepted as singular, relative to 1 + ‖M‖‖Δ‖.
SINGULAR_RTOL = 1e-9


class _DeltaLayout:
    """Real parameters of a structured Δ: q (real), Re/Im δ (complex), Re/Im
    entries (full)."""

    def __init__(self, S: BlockStructure):
        self.S = S
        n = 0
        self.slots = []
        for i, b in enumerate(S.blocks):
            m = 1 if b.kind == "real" else 2 if b.kind == "complex" else 2 * b.rows * b.cols
            self.slots.append((i, b, n, m))
            n += m
        self.n = n

    def build(self, p) -> np.ndarray:
        S = self.S
        D = np.zeros(S.delta_shape, complex)
        for i, b, k, m in self.slots:
            ws, zs = S.wslices[i], S.zslices[i]
            if b.kind == "real":
                D[ws, zs] = p[k] * np.eye(b.rows)
            elif b.kind == "complex":
                D[ws, zs] = (p[k] + 1j * p[k + 1]) * np.eye(b.rows)
            else:
                h = m // 2
                D[ws, zs] = (p[k:k + h] + 1j * p[k + h:k + m]).reshape(b.rows, b.cols)
        return D

    def params(self, D) -> np.ndarray:
        S = self.S
        p = np.zeros(self.n)
        for i, b, k, m in self.slots:
            blk = D[S.wslices[i], S.zslices[i]]
            if b.kind == "real":
                p[k] = np.trace(blk).real / b.rows
            elif b.kind == "complex":
                d = np.trace(blk) / b.rows
                p[k:k + 2] = d.real, d.imag
            else:
                h = m // 2
                p[k:k + h] = blk.real.ravel()
                p[k + h:k + m] = blk.imag.ravel()
        return p

    def dlambda(self, L, R) -> np.ndarray:
        """dλ/dp (complex) for dλ = L dΔ R."""
        S = self.S
        out = np.zeros(self.n, complex)
        for i, b, k, m in self.slots:
            Li, Ri = L[S.wslices[i]], R[S.zslices[i]]
            if b.kind == "real":
                out[k] = Li @ Ri
            elif b.kind == "complex":
                s = Li @ Ri
                out[k:k + 2] = s, 1j * s
            else:
                o = np.outer(Li, Ri).ravel()
                out[k:k + m // 2] = o
                out[k + m // 2:k + m] = 1j * o
        return out

    def norms2(self, p):
        """Squared block norms (|q|², |δ|², ‖Δ_i‖_F²) and their Jacobian."""
        v = np.zeros(len(self.slots))
        J = np.zeros((len(self.slots), self.n))
        for j, (i, b, k, m) in enumerate(self.slots):
            v[j] = p[k:k + m] @ p[k:k + m]
            J[j, k:k + m] = 2 * p[k:k + m]
        return v, J


class _Singular:
    """The eigenvalue λ of M(ω)Δ(p) nearest to 1 and its derivatives; the singular
    set is λ = 1. ``Mfun(ω) -> (M, dM/dω)`` when ω is free."""

    def __init__(self, M, S, lay, real_data, Mfun=None):
        self.M, self.S, self.lay, self.real = M, S, lay, real_data
        self.Mfun = Mfun

    def eig(self, p, omega=None):
        if omega is not None:
            M, dM = self.Mfun(omega)
        else:
            M, dM = self.M, None
        D = self.lay.build(p)
        A = M @ D
        if not np.all(np.isfinite(A)):
            return np.inf, None, None
        w, V = np.linalg.eig(A)
        j = int(np.argmin(np.abs(w - 1.0)))
        xr = V[:, j]
        # left eigenvector with yᴴx = 1: row j of V⁻¹ (through a solve, for accuracy)
        e = np.zeros(w.size)
        e[j] = 1.0
        try:
            ylh = np.linalg.solve(V.T, e)
        except np.linalg.LinAlgError:
            return w[j], None, None
        if not np.all(np.isfinite(ylh)) or np.linalg.norm(ylh) > 1e12:
            return w[j], None, None          # (nearly) defective eigenvalue
        L = ylh @ M
        dl = self.lay.dlambda(L, xr)
        dw = None
        if dM is not None:
            dw = ylh @ dM @ D @ xr
        return w[j], dl, dw

    def residual_rows(self, lam, dl, dw=None):
        J = dl if dw is None else np.append(dl, dw)
        r = lam - 1.0
        if self.real:
            return np.array([r.real]), J.real[None, :]
        return np.array([r.real, r.imag]), np.vstack([J.real, J.imag])

    def project(self, p, omega=None, iters=40):
        """Gauss-Newton (minimum-norm steps) onto λ = 1; returns (p, ω, ok)."""
        with np.errstate(all="ignore"):
            return self._project(p, omega, iters)

    def _project(self, p, omega, iters):
        free = omega is not None
        n = self.lay.n
        z = np.append(p, omega) if free else np.array(p, float)

        def at(z):
            lam, dl, dw = self.eig(z[:n], z[n] if free else None)
            if dl is None:
                return None
            r, J = self.residual_rows(lam, dl, dw if free else None)
            return float(np.linalg.norm(r)), r, J

        cur = at(z)
        for _ in range(iters):
            if cur is None or not np.isfinite(cur[0]):
                break
            nr, r, J = cur
            if nr < 1e-14:
                break
            step = np.linalg.lstsq(J, r, rcond=None)[0]
            alpha = 1.0
            for _ in range(12):                # damped: the residual must decrease
                zn = z - alpha * step
                if free and zn[n] < 0:
                    zn[n] = -zn[n]             # M(−jω) is the conjugate problem
                new = at(zn)
                if new is not None and new[0] < (1 - 1e-4 * alpha) * nr:
                    z, cur = zn, new
                    break
                alpha *= 0.5
            else:
                break
        ok = cur is not None and cur[0] < 1e-10
        return z[:n], (z[n] if free else None), ok

    def minimise(self, p, omega=None, maxiter=100):
        """SLSQP: min t subject to block norms ≤ t and λ(p[, ω]) = 1."""
        with np.errstate(all="ignore"):
            return self._minimise(p, omega, maxiter)

    def _minimise(self, p, omega, maxiter):
        from scipy.optimize import minimize

        free = omega is not None
        n = self.lay.n
        nb = len(self.lay.slots)
        v0, _ = self.lay.norms2(p)
        z0 = np.concatenate([p, [omega] if free else [], [math.sqrt(v0.max())]])
        nz = z0.size

        def obj(z):
            g = np.zeros(nz)
            g[-1] = 1.0
            return z[-1], g

        def ineq(z):
            v, _ = self.lay.norms2(z[:n])
            return z[-1] ** 2 - v

        def ineq_jac(z):
            _, J = self.lay.norms2(z[:n])
            out = np.zeros((nb, nz))
            out[:, :n] = -J
            out[:, -1] = 2 * z[-1]
            return out

        cache = {}

        def eq_parts(z):
            key = z.tobytes()
            if key not in cache:
                cache.clear()
                lam, dl, dw = self.eig(z[:n], z[n] if free else None)
                if dl is None:
                    dl = np.zeros(n, complex)
                    dw = 0j
                cache[key] = self.residual_rows(lam, dl, dw if free else None)
            return cache[key]

        def eq(z):
            return eq_parts(z)[0]

        def eq_jac(z):
            J = eq_parts(z)[1]
            out = np.zeros((J.shape[0], nz))
            out[:, :J.shape[1]] = J
            return out

        cons = [{"type": "ineq", "fun": ineq, "jac": ineq_jac},
                {"type": "eq", "fun": eq, "jac": eq_jac}]
        bounds = None
        if free:
            bounds = [(None, None)] * n + [(0.0, None), (0.0, None)]
        with np.errstate(all="ignore"):
            res = minimize(obj, z0, jac=True, method="SLSQP", constraints=cons,
                           bounds=bounds, options={"maxiter": maxiter, "ftol": 1e-13})
        z = res.x
        if not np.all(np.isfinite(z)):
            return p, omega
        return z[:n], (z[n] if free else None)


def _power_iteration(M, S, rng, iters=60):
    """Structured power iteration for Q ∈ 𝐐 (σ̄(Q_i) ≤ 1, real blocks ±1) aligning
    the right and left eigenvectors of QM (Packard & Doyle 1993; for real blocks the
    sign of Re(z_i* a_i), a vertex of their box). Returns Q."""
    nz, nw = S.nz, S.nw
    b = rng.standard_normal(nw) + 1j * rng.standard_normal(nw)
    zl = rng.standard_normal(nw) + 1j * rng.standard_normal(nw)
    Q = np.zeros((nw, nz), complex)
    Mh = M.conj().T
    for _ in range(iters):
        a = M @ b
        for i, (blk, ws, zs) in enumerate(zip(S.blocks, S.wslices, S.zslices)):
            ai, zi = a[zs], zl[ws]
            if blk.kind == "full":
                na, nzl = np.linalg.norm(ai), np.linalg.norm(zi)
                Q[ws, zs] = (np.outer(zi / nzl, np.conj(ai / na)) if na > 0 and nzl > 0
                             else 0.0)
            else:
                s = np.conj(zi) @ ai
                if blk.kind == "complex":
                    q = np.conj(s) / abs(s) if abs(s) > 0 else 1.0
                else:
                    q = 1.0 if s.real >= 0 else -1.0
                Q[ws, zs] = q * np.eye(blk.rows)
        b = Q @ a
        zl = Mh @ (Q.conj().T @ zl)
        nb, nzl = np.linalg.norm(b), np.linalg.norm(zl)
        if nb == 0 or nzl == 0:
            b = rng.standard_normal(nw) + 0j
            zl = rng.standard_normal(nw) + 0j
            continue
        b, zl = b / nb, zl / nzl
    return Q


def _seeds_from(M, S, lay, Q, real_data, limit=4):
    """Starting parameter vectors from the eigenvalues of M Q: Q scaled by 1/λ (the
    complex blocks take the phase, real blocks only the magnitude and sign)."""
    lam = np.linalg.eigvals(M @ Q)
    if real_data:
        # real eigenvalues of a real matrix are exactly real in LAPACK's output
        lam = lam[np.abs(lam.imag) <= 1e-12 * np.abs(lam)]
        order = np.argsort(-np.abs(lam))
    elif S.all_real:
        order = np.lexsort((-np.abs(lam), np.round(np.abs(lam.imag) / np.maximum(
            np.abs(lam), 1e-300), 2)))
    else:
        order = np.argsort(-np.abs(lam))
    out = []
    for l in lam[order][:limit]:
        if abs(l) < 1e-14 * max(1.0, np.abs(M).max()):
            continue
        D = Q.copy()
        ph = l / abs(l)
        for blk, ws, zs in zip(S.blocks, S.wslices, S.zslices):
            if blk.kind == "real":
                D[ws, zs] = D[ws, zs].real * (np.sign(l.real) or 1.0) / abs(l)
            else:
                D[ws, zs] = D[ws, zs] / (ph * abs(l))
        score = abs(l) * (abs(l.real) / abs(l) if S.all_real else 1.0)
        out.append((lay.params(D), score))
    return out


def _certify(M, S, Delta):
    """(bound, residual) of a candidate; bound 0 when I − MΔ is not singular."""
    nrm = max(float(np.linalg.norm(Delta[ws, zs], 2)) for ws, zs in zip(S.wslices, S.zslices))
    if nrm == 0:
        return 0.0, 1.0
    res = float(np.linalg.svd(np.eye(S.nz) - M @ Delta, compute_uv=False)[-1])
    ok = res <= SINGULAR_RTOL * (1.0 + float(np.linalg.norm(M, 2)) * nrm)
    return (1.0 / nrm if ok else 0.0), res


def _is_real(M):
    return bool(np.abs(M.imag).max(initial=0.0) <= 1e-14 * max(np.abs(M).max(), 1e-300))


def mu_lower(M, structure, *, starts: int = 4, seed: int = 0, refine: bool = True,
             init: Optional[np.ndarray] = None, vertex_limit: int = 64,
             max_seeds: int = 16) -> LowerBound:
    """Lower bound of μ with a verified destabilising perturbation.

    Parameters
    ----------
    M : (Σcols, Σrows) array_like
    structure : BlockStructure or sequence of blocks
    starts : int
        Random restarts of the power iteration (the first start is deterministic
        given ``seed``).
    seed : int
        Seed of the random restarts (results are reproducible).
    refine : bool
        Minimise ``σ̄(Δ)`` over the singular set by SLSQP from the best candidates
        (needed for real blocks; for complex-only structures the power iteration's
        candidate is exact already and refinement only polishes it).
    init : array_like, optional
        A structured Δ to start from as well (e.g. from a nearby frequency).
    vertex_limit : int
        Sign patterns of the real blocks tried (all of them if 2**n_real is smaller).
    max_seeds : int
        Candidates (ranked by their unprojected bound) moved onto the singular set.

    Returns
    -------
    LowerBound
        ``(bound, Delta, residual)``: ``Delta`` is structured, ``σ̄(Δ) = 1/bound`` and
        ``σ_min(I − MΔ) = residual`` is at rounding level (checked).
    """
    S = _structure(structure)
    M = S.check_matrix(M)
    lay = _DeltaLayout(S)
    real_data = S.all_real and _is_real(M)
    if real_data:
        M = M.real.astype(complex)
    sing = _Singular(M, S, lay, real_data)
    rng = np.random.default_rng(seed)
    if not np.any(M):
        return LowerBound(0.0, None, 1.0)

    Qs = [_power_iteration(M, S, rng) for _ in range(max(1, starts))]
    nreal = sum(b.kind == "real" for b in S.blocks)
    if nreal:
        base = max(Qs, key=lambda Q: np.abs(np.linalg.eigvals(M @ Q)).max())
        idx = [i for i, b in enumerate(S.blocks) if b.kind == "real"]
        if 2 ** nreal <= vertex_limit:
            patterns = itertools.product((1.0, -1.0), repeat=nreal)
        else:
            patterns = (rng.choice((1.0, -1.0), nreal) for _ in range(vertex_limit))
        for sg in patterns:
            Q = base.copy()
            for s_, i in zip(sg, idx):
                Q[S.wslices[i], S.zslices[i]] = s_ * np.eye(S.blocks[i].rows)
            Qs.append(Q)
        for _ in range(4 * max(1, starts)):     # interior directions of the real box
            Q = base.copy()
            for i in idx:
                Q[S.wslices[i], S.zslices[i]] = rng.uniform(-1, 1) * np.eye(S.blocks[i].rows)
            Qs.append(Q)

    cands = []   # (bound, p)
    seen = []
    def consider(p, project=True):
        if project:
            p, _, ok = sing.project(p)
            if not ok:
                return
        D = lay.build(p)
        bnd, _ = _certify(M, S, D)
        if bnd > 0:
            cands.append((bnd, p))

    if init is not None:
        p0 = lay.params(S.check_delta(init))
        consider(p0)
    seeds = [ps for Q in Qs for ps in _seeds_from(M, S, lay, Q, real_data)]
    seeds.sort(key=lambda ps: -ps[1])
    for p, _ in seeds:
        if len(seen) >= max_seeds:
            break
        key = np.round(p, 8).tobytes()
        if key in seen:
            continue
        seen.append(key)
        consider(p, project=S.has_real)
    if not cands:
        return LowerBound(0.0, None, 1.0)
    cands.sort(key=lambda c: -c[0])
    best_bound, best_p = cands[0]
    if refine:
        tried = 0
        for bnd, p in cands:
            if tried >= 3:
                break
            tried += 1
            p2, _ = sing.minimise(p)
            p2, _, ok = sing.project(p2)
            if ok:
                b2, _ = _certify(M, S, lay.build(p2))
                if b2 > best_bound:
                    best_bound, best_p = b2, p2
    Delta = lay.build(best_p)
    bnd, res = _certify(M, S, Delta)
    if bnd == 0:
        raise NumericalError("lower bound: the selected perturbation failed the "
                             "singularity check")
    return LowerBound(bnd, Delta, res)


def check_destabilising(M, structure, Delta) -> float:
    """``σ_min(I − M Δ)`` after checking that ``Delta`` has the structure."""
    S = _structure(structure)
    M = S.check_matrix(M)
    Delta = S.check_delta(Delta)
    return float(np.linalg.svd(np.eye(S.nz) - M @ Delta, compute_uv=False)[-1])
