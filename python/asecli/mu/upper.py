"""The D-G upper bound of μ (Fan, Tits & Doyle 1991; LMI form of Young, Newlin & Doyle
1995) minimised by BFGS with a weak-Wolfe line search (Lewis & Overton 2013) from
Osborne-balanced D; the returned scalings are a certificate (:func:`check_upper`)."""
from __future__ import annotations

import math
from typing import Optional

import numpy as np

from ..errors import InvalidInput
from .blocks import BlockStructure, Scalings, UpperBound, _structure

_EPS = np.finfo(float).eps
# Ĝ = sinh(X): |X| is capped (sinh 16 ≈ 4e6 stands for an inactive real block). A
# larger Ĝ would cost accuracy: λ_max(H) is computed to about eps·‖H‖, and ‖H‖ ~ ‖Ĝ‖.
_GMAX = 16.0


class _UpperLayout:
    """Parameters of the scaled D-G problem, evaluated on stacks of matrices.

    With ``D = T* T`` (T block diagonal, commuting with 𝚫) and ``M̂ = T_z M T_w⁻¹``
    the LMI becomes ``H = M̂*M̂ + j(Ĝ M̂ − M̂* Ĝ*) ≤ β² I`` with ``Ĝ = T_w⁻* G T_z⁻¹``.
    Parameters: ``log t_i`` for full and 1x1 scalar blocks, the complex entries of
    ``T_i`` for repeated scalar blocks, and Hermitian ``X_i`` with ``Ĝ_i = sinh(X_i)``
    for real blocks. Every array has a leading batch axis (one problem per matrix).
    """

    def __init__(self, S: BlockStructure):
        self.S = S
        n = 0
        self.log_slots, self.mat_slots, self.g_slots = [], [], []
        for i, b in enumerate(S.blocks):
            if b.kind == "full" or b.rows == 1:
                self.log_slots.append((i, n))
                n += 1
            else:
                self.mat_slots.append((i, n, b.rows))
                n += 2 * b.rows * b.rows
        for i, b in enumerate(S.blocks):
            if b.kind == "real":
                r = b.rows
                iu = np.triu_indices(r, 1)
                self.g_slots.append((i, n, r, iu))
                n += r * r
        self.n = n
        self.diagonal = not self.mat_slots
        self._zlog = np.zeros(S.nz, int)
        self._wlog = np.zeros(S.nw, int)
        for i, k in self.log_slots:
            self._zlog[S.zslices[i]] = k
            self._wlog[S.wslices[i]] = k

    # -- start
    def initial(self, M) -> np.ndarray:
        """Osborne-balanced diagonal T (block norms of |M|², Osborne 1960), G = 0."""
        S = self.S
        N = M.shape[0]
        groups = []
        for i, k in self.log_slots:
            groups.append((np.arange(S.nz)[S.zslices[i]], np.arange(S.nw)[S.wslices[i]]))
        for i, k, r in self.mat_slots:
            z0, w0 = S.zslices[i].start, S.wslices[i].start
            for j in range(r):
                groups.append((np.array([z0 + j]), np.array([w0 + j])))
        ng = len(groups)
        A = np.abs(M) ** 2
        W = np.empty((N, ng, ng))
        for a, (za, _) in enumerate(groups):
            Aa = A[:, za, :]
            for b, (_, wb) in enumerate(groups):
                W[:, a, b] = Aa[:, :, wb].sum(axis=(1, 2))
        W[:, np.arange(ng), np.arange(ng)] = 0.0
        W += 1e-14 * np.maximum(W.max(axis=(1, 2)), 1e-300)[:, None, None]
        W[:, np.arange(ng), np.arange(ng)] = 0.0
        logd = np.zeros((N, ng))
        for _ in range(30):
            old = logd.copy()
            for a in range(ng):
                d2 = np.exp(2 * logd)
                col = np.einsum("nb,nb->n", W[:, :, a], d2)
                row = np.einsum("nb,nb->n", W[:, a, :], 1 / d2)
                ok = (col > 0) & (row > 0)
                logd[ok, a] = 0.25 * np.log(col[ok] / row[ok])
            logd -= logd.mean(axis=1, keepdims=True)
            if np.abs(logd - old).max() < 1e-6:
                break
        x = np.zeros((N, self.n))
        g = 0
        for i, k in self.log_slots:
            x[:, k] = logd[:, g]
            g += 1
        for i, k, r in self.mat_slots:
            T = np.zeros((N, r, r))
            T[:, np.arange(r), np.arange(r)] = np.exp(logd[:, g:g + r])
            g += r
            x[:, k:k + r * r] = T.reshape(N, r * r)
        return x

    # -- pieces
    def _t(self, x):
        S = self.S
        N = x.shape[0]
        if self.diagonal:
            return np.exp(x[:, self._zlog]), np.exp(-x[:, self._wlog]), {}
        Tz = np.zeros((N, S.nz, S.nz), complex)
        Twi = np.zeros((N, S.nw, S.nw), complex)
        for i, k in self.log_slots:
            zi = np.arange(S.nz)[S.zslices[i]]
            wi = np.arange(S.nw)[S.wslices[i]]
            e = np.exp(x[:, k])[:, None]
            Tz[:, zi, zi] = e
            Twi[:, wi, wi] = 1 / e
        inv = {}
        for i, k, r in self.mat_slots:
            zs, ws = S.zslices[i], S.wslices[i]
            T = (x[:, k:k + r * r] + 1j * x[:, k + r * r:k + 2 * r * r]).reshape(N, r, r)
            Ti = np.linalg.inv(T)
            Tz[:, zs, zs] = T
            Twi[:, ws, ws] = Ti
            inv[i] = (T, Ti)
        return Tz, Twi, inv

    def _g_blocks(self, x):
        """Ĝ_i = sinh(X_i) and the pieces of its Daleckii-Krein derivative. sinh lets
        Ĝ grow exponentially: the optimal G of a real block is often unbounded (the
        block is then inactive), which a linear parameter approaches only slowly."""
        out = []
        N = x.shape[0]
        for i, k, r, iu in self.g_slots:
            p = x[:, k:k + r * r]
            if r == 1:
                c = np.clip(p[:, 0], -_GMAX, _GMAX)
                ch = np.where(np.abs(p[:, 0]) < _GMAX, np.cosh(c), 0.0)
                out.append((i, np.sinh(c)[:, None, None].astype(complex), None, None, ch))
                continue
            X = np.zeros((N, r, r), complex)
            X[:, np.arange(r), np.arange(r)] = p[:, :r]
            m = len(iu[0])
            off = p[:, r:r + m] + 1j * p[:, r + m:r + 2 * m]
            X[:, iu[0], iu[1]] = off
            X[:, iu[1], iu[0]] = np.conj(off)
            lam, V = np.linalg.eigh(X)
            lam = np.clip(lam, -_GMAX, _GMAX)
            sl = np.sinh(lam)
            dl = lam[:, :, None] - lam[:, None, :]
            same = np.abs(dl) < 1e-10
            F = np.where(same, np.cosh(0.5 * (lam[:, :, None] + lam[:, None, :])),
                         (sl[:, :, None] - sl[:, None, :]) / np.where(same, 1.0, dl))
            out.append((i, (V * sl[:, None, :]) @ _ct(V), V, F, None))
        return out

    def g_matrix(self, x, blocks=None) -> np.ndarray:
        S = self.S
        G = np.zeros((x.shape[0], S.nw, S.nz), complex)
        for i, Gi, *_ in (self._g_blocks(x) if blocks is None else blocks):
            G[:, S.wslices[i], S.zslices[i]] = Gi
        return G

    def evaluate(self, x, M, *, norm=False):
        """λ_max(H) (shape (N,)) and its gradient (N, n) for x (N, n), M (N, nz, nw);
        with ``norm``, ‖H‖₂ instead of the gradient."""
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            return self._evaluate(x, M, norm)

    def _evaluate(self, x, M, norm=False):
        S = self.S
        N = x.shape[0]
        tz, twi, inv = self._t(x)
        if self.diagonal:
            Mh = tz[:, :, None] * M * twi[:, None, :]
        else:
            Mh = tz @ M @ twi
        gb = self._g_blocks(x) if self.g_slots else None
        Hm = _ct(Mh) @ Mh
        if gb:
            G = self.g_matrix(x, gb)
            K = G @ Mh
            Hm = Hm + 1j * (K - _ct(K))
        bad = ~np.all(np.isfinite(Hm), axis=(1, 2))
        if bad.any():
            Hm[bad] = 0.0
        w, V = np.linalg.eigh(Hm)
        lam, xv = w[:, -1], V[:, :, -1]
        if norm:
            return np.where(bad, np.inf, lam), np.abs(w).max(axis=1)
        y = np.einsum("nij,nj->ni", Mh, xv)
        u = y - 1j * np.einsum("nji,nj->ni", np.conj(G), xv) if gb else y
        v = np.einsum("nji,nj->ni", np.conj(Mh), u)
        grad = np.zeros((N, self.n))
        if self.log_slots:
            a = (np.conj(u) * y).real
            b = (np.conj(v) * xv).real
            for i, k in self.log_slots:
                grad[:, k] = 2 * (a[:, S.zslices[i]].sum(1) - b[:, S.wslices[i]].sum(1))
        for i, k, r in self.mat_slots:
            zs, ws = S.zslices[i], S.wslices[i]
            C = (y[:, zs, None] * np.conj(u[:, None, zs])
                 - xv[:, ws, None] * np.conj(v[:, None, ws]))
            Wm = (inv[i][1] @ C).transpose(0, 2, 1).reshape(N, r * r)
            grad[:, k:k + r * r] = 2 * Wm.real
            grad[:, k + r * r:k + 2 * r * r] = -2 * Wm.imag
        for (i, k, r, iu), (_, _, V, F, ch) in zip(self.g_slots, gb or ()):
            C = 2j * y[:, S.zslices[i], None] * np.conj(xv[:, None, S.wslices[i]])
            if r == 1:
                grad[:, k] = C[:, 0, 0].real * ch
                continue
            C = V @ (F * (_ct(V) @ C @ V)) @ _ct(V)
            m = len(iu[0])
            grad[:, k:k + r] = np.diagonal(C, axis1=1, axis2=2).real
            grad[:, k + r:k + r + m] = (C[:, iu[1], iu[0]] + C[:, iu[0], iu[1]]).real
            grad[:, k + r + m:k + r + 2 * m] = (C[:, iu[0], iu[1]].imag
                                                - C[:, iu[1], iu[0]].imag)
        lam = np.where(bad, np.inf, lam)
        grad[bad] = 0.0
        return lam, grad

    def scalings(self, x, sigma) -> tuple:
        """D_z, D_w, G of one problem in the original coordinates."""
        S = self.S
        x2 = x[None, :]
        Dz = np.zeros((S.nz, S.nz), complex)
        Dw = np.zeros((S.nw, S.nw), complex)
        T = {}
        for i, k in self.log_slots:
            d = math.exp(2 * x[k])
            zs, ws = S.zslices[i], S.wslices[i]
            Dz[zs, zs] = d * np.eye(zs.stop - zs.start)
            Dw[ws, ws] = d * np.eye(ws.stop - ws.start)
            T[i] = math.exp(x[k]) * np.eye(ws.stop - ws.start)
        for i, k, r in self.mat_slots:
            Ti = (x[k:k + r * r] + 1j * x[k + r * r:k + 2 * r * r]).reshape(r, r)
            Di = Ti.conj().T @ Ti
            Dz[S.zslices[i], S.zslices[i]] = Di
            Dw[S.wslices[i], S.wslices[i]] = Di
            T[i] = Ti
        Gs = self.g_matrix(x2)[0] * sigma
        G = np.zeros_like(Gs)
        for i, k, r, iu in self.g_slots:
            ws, zs = S.wslices[i], S.zslices[i]
            G[ws, zs] = T[i].conj().T @ Gs[ws, zs] @ T[i]
        s = max(np.abs(Dz).max(), np.abs(Dw).max())
        return Dz / s, Dw / s, G / s


def _ct(X):
    """Conjugate transpose of the last two axes."""
    return np.conj(np.swapaxes(X, -1, -2))


def _bfgs(fun, x0, *, maxiter=300, rtol=1e-9, window=8):
    """Batched BFGS with a weak-Wolfe bisection line search (Lewis & Overton 2013,
    who show it works on nonsmooth functions such as λ_max), one problem per row.

    ``fun(x, idx) -> (f, g)`` evaluates the problems ``idx`` at the rows of ``x``.
    A problem stops when f ≤ 0, when f decreased by less than ``rtol`` (relative) over
    ``window`` iterations or the line search finds no decrease — each after one restart
    from a scaled identity — or after ``maxiter`` iterations. Returns (x, f, iterations).
    """
    c1, c2 = 1e-4, 0.9
    x = np.array(x0, float)
    N, n = x.shape
    idx_all = np.arange(N)
    f, g = fun(x, idx_all)
    I = np.eye(n)

    def identity(gg):
        s = 1.0 / np.maximum(1.0, np.linalg.norm(gg, axis=1))
        return I[None] * s[:, None, None]

    H = identity(g)
    kick = np.random.default_rng(0)
    fresh = np.ones(N, bool)
    restarted = np.zeros(N, bool)
    xbest, fbest = x.copy(), f.copy()
    active = (f > 0) & np.any(g != 0, axis=1) & np.isfinite(f)
    hist = np.full((N, window + 1), np.inf)
    hist[:, 0] = f
    count = np.ones(N, int)
    iters = np.zeros(N, int)
    for _ in range(maxiter):
        A = np.flatnonzero(active)
        if A.size == 0:
            break
        iters[A] += 1
        gA = g[A]
        d = -np.einsum("nij,nj->ni", H[A], gA)
        gd = np.einsum("ni,ni->n", gA, d)
        bad = ~(gd < 0)
        if bad.any():
            H[A[bad]] = identity(gA[bad])
            fresh[A[bad]] = True
            d[bad] = -np.einsum("nij,nj->ni", H[A[bad]], gA[bad])
            gd[bad] = np.einsum("ni,ni->n", gA[bad], d[bad])
        m = A.size
        t = np.ones(m)
        lo = np.zeros(m)
        hi = np.full(m, np.inf)
        pending = np.ones(m, bool)
        wolfe = np.zeros(m, bool)
        fb = np.full(m, np.inf)           # best trial (for a step that misses Wolfe)
        tb = np.zeros(m)
        gb = np.zeros((m, n))
        fw = np.zeros(m)
        gw = np.zeros((m, n))
        fA = f[A]
        for _ls in range(40):
            L = np.flatnonzero(pending)
            if L.size == 0:
                break
            ft, gt = fun(x[A[L]] + t[L, None] * d[L], A[L])
            better = ft < fb[L]
            fb[L[better]], tb[L[better]], gb[L[better]] = ft[better], t[L[better]], gt[better]
            armijo = np.isfinite(ft) & (ft <= fA[L] + c1 * t[L] * gd[L])
            curv = np.einsum("ni,ni->n", gt, d[L]) >= c2 * gd[L]
            ok = armijo & curv
            Lok = L[ok]
            wolfe[Lok] = True
            pending[Lok] = False
            fw[Lok], gw[Lok] = ft[ok], gt[ok]
            hi[L[~armijo]] = t[L[~armijo]]
            lo[L[armijo & ~curv]] = t[L[armijo & ~curv]]
            Ln = L[~ok]
            t[Ln] = np.where(np.isfinite(hi[Ln]), 0.5 * (lo[Ln] + hi[Ln]), 2.0 * lo[Ln])
            stuck = (hi[Ln] - lo[Ln]) < 1e-15 * np.maximum(1.0, t[Ln])
            pending[Ln[stuck]] = False
        # steps: Wolfe point, else the best trial if it decreased f
        use_best = ~wolfe & (fb < fA)
        step_t = np.where(wolfe, t, tb)
        fn = np.where(wolfe, fw, fb)
        gn = np.where(wolfe[:, None], gw, gb)
        moved = wolfe | use_best
        # no decrease (a nonsmooth point: the gradient of one eigenvalue of a multiple
        # λ_max is not a descent direction): restart once from a slightly perturbed
        # point, then stop
        stop_now = ~moved & restarted[A]
        active[A[stop_now]] = False
        rs = ~moved & ~restarted[A]
        if rs.any():
            Ar = A[rs]
            xp = x[Ar] + 1e-3 * kick.standard_normal((Ar.size, n))
            fp, gp = fun(xp, Ar)
            take = np.isfinite(fp)
            x[Ar[take]], f[Ar[take]], g[Ar[take]] = xp[take], fp[take], gp[take]
            H[Ar] = identity(g[Ar])
            fresh[Ar] = True
            restarted[Ar] = True
        if not moved.any():
            continue
        Am = A[moved]
        s = step_t[moved, None] * d[moved]
        yv = gn[moved] - gA[moved]
        sy = np.einsum("ni,ni->n", s, yv)
        upd = sy > 1e-300
        if upd.any():
            Au, su, yu, syu = Am[upd], s[upd], yv[upd], sy[upd]
            fr = fresh[Au]
            if fr.any():
                scale0 = syu[fr] / np.einsum("ni,ni->n", yu[fr], yu[fr])
                H[Au[fr]] = I[None] * scale0[:, None, None]
                fresh[Au[fr]] = False
            rho = 1.0 / syu
            Hu = H[Au]
            Hy = np.einsum("nij,nj->ni", Hu, yu)
            yHy = np.einsum("ni,ni->n", yu, Hy)
            ss = su[:, :, None] * su[:, None, :]
            H[Au] = (Hu + (rho * rho * yHy + rho)[:, None, None] * ss
                     - rho[:, None, None] * (Hy[:, :, None] * su[:, None, :]
                                            + su[:, :, None] * Hy[:, None, :]))
        x[Am] = x[Am] + s
        f[Am] = fn[moved]
        g[Am] = gn[moved]
        # stall test over the window
        c = count[Am]
        hist[Am, c % (window + 1)] = f[Am]
        count[Am] = c + 1
        old = hist[Am, (c + 1) % (window + 1)]
        stall = (c >= window) & (old - f[Am] <= rtol * np.abs(f[Am]))
        if stall.any():
            As = Am[stall]
            done = restarted[As]
            active[As[done]] = False
            Ar = As[~done]
            H[Ar] = identity(g[Ar])
            fresh[Ar] = True
            restarted[Ar] = True
            count[Ar] = 1
            hist[Ar] = np.inf
            hist[Ar, 0] = f[Ar]
        active[Am[f[Am] <= 0]] = False
        imp = f < fbest
        xbest[imp], fbest[imp] = x[imp], f[imp]
    return xbest, fbest, iters


def _upper_batch(Ms, S, x0=None, *, rtol=1e-9, maxiter=300):
    """D-G upper bounds of a stack of matrices: (bounds, params, sigma, iterations)."""
    lay = _UpperLayout(S)
    sigma = np.linalg.norm(Ms, 2, axis=(1, 2))
    nz = sigma > 0
    Mn = np.zeros_like(Ms)
    Mn[nz] = Ms[nz] / sigma[nz, None, None]
    xs = lay.initial(np.where(nz[:, None, None], Mn, 1.0))
    if x0 is not None:
        fw, _ = lay.evaluate(x0, Mn)
        fc, _ = lay.evaluate(xs, Mn)
        xs = np.where((fw < fc)[:, None], x0, xs)
    x, f, it = _bfgs(lambda z, idx: lay.evaluate(z, Mn[idx]), xs, maxiter=maxiter, rtol=rtol)
    # the certified value: λ_max(H) plus its rounding error (≈ n eps ‖H‖)
    f, hn = lay.evaluate(x, Mn, norm=True)
    f = f + 4 * Ms.shape[2] * _EPS * hn
    bounds = sigma * np.sqrt(np.maximum(np.where(np.isfinite(f), f, np.inf), 0.0))
    bounds[~nz] = 0.0
    return bounds, x, sigma, it, lay


def mu_upper(M, structure, *, init: Optional[Scalings] = None, rtol: float = 1e-9,
             maxiter: int = 300) -> UpperBound:
    """D-G upper bound of μ (Fan, Tits & Doyle 1991).

    Parameters
    ----------
    M : (Σcols, Σrows) array_like
    structure : BlockStructure or sequence of blocks
    init : Scalings, optional
        Warm start (``scalings`` of a previous call on the same structure); used when
        it starts lower than the Osborne-balanced scalings.
    rtol : float
        Stop when ``β²`` decreased by less than ``rtol`` (relative) over 8 iterations
        (after one restart of the quasi-Newton matrix).
    maxiter : int
        BFGS iterations.

    Returns
    -------
    UpperBound
        ``(bound, scalings)``; ``scalings`` certify the bound: see :class:`Scalings`
        and :func:`check_upper`.

    Examples
    --------
    >>> M = np.array([[1.0, 2.0], [0.0, 1.0]])
    >>> round(mu_upper(M, [("complex", 1), ("complex", 1)]).bound, 6)
    1.0
    """
    S = _structure(structure)
    M = S.check_matrix(M)
    x0 = None
    if init is not None and init.params is not None \
            and init.params.size == _UpperLayout(S).n:
        x0 = init.params[None, :]
    b, x, sigma, it, lay = _upper_batch(M[None], S, x0, rtol=rtol, maxiter=maxiter)
    Dz, Dw, G = lay.scalings(x[0], sigma[0])
    return UpperBound(float(b[0]), Scalings(Dz, Dw, G, x[0], int(it[0])))


def check_upper(M, structure, scalings: Scalings) -> float:
    """The upper bound certified by ``scalings``, recomputed independently of the
    optimiser: ``sqrt(max λ(M* D_z M + j(G M − M* G*), D_w))`` (generalised
    eigenvalues; 0 if all are negative). Also checks that D and G have the structure."""
    from scipy.linalg import eigh

    S = _structure(structure)
    M = S.check_matrix(M)
    Dz, Dw, G = (np.asarray(a, complex) for a in (scalings.D_z, scalings.D_w, scalings.G))
    for i, (b, ws, zs) in enumerate(zip(S.blocks, S.wslices, S.zslices)):
        if b.kind == "full":
            for D, sl in ((Dz, zs), (Dw, ws)):
                blk = D[sl, sl]
                if np.abs(blk - blk[0, 0] * np.eye(blk.shape[0])).max() > 1e-12:
                    raise InvalidInput(f"D block {i} ({b}) is not d·I")
            if abs(Dz[zs, zs][0, 0] - Dw[ws, ws][0, 0]) > 1e-12:
                raise InvalidInput(f"D_z and D_w differ on block {i}")
        elif np.abs(Dz[zs, zs] - Dw[ws, ws]).max() > 1e-12:
            raise InvalidInput(f"D_z and D_w differ on block {i}")
        if b.kind != "real" and np.abs(G[ws, zs]).max(initial=0) > 0:
            raise InvalidInput(f"G is non-zero on the non-real block {i}")
    mask_z = np.zeros((S.nz, S.nz), bool)
    mask_w = np.zeros((S.nw, S.nw), bool)
    mask_g = np.zeros((S.nw, S.nz), bool)
    for ws, zs in zip(S.wslices, S.zslices):
        mask_z[zs, zs] = mask_w[ws, ws] = mask_g[ws, zs] = True
    if np.abs(Dz[~mask_z]).max(initial=0) or np.abs(Dw[~mask_w]).max(initial=0) \
            or np.abs(G[~mask_g]).max(initial=0):
        raise InvalidInput("scalings are not block diagonal")
    K = G @ M
    A = M.conj().T @ Dz @ M + 1j * (K - K.conj().T)
    A = 0.5 * (A + A.conj().T)
    lam = eigh(A, 0.5 * (Dw + Dw.conj().T), eigvals_only=True)
    return math.sqrt(max(float(lam[-1]), 0.0))
