"""Structured singular value μ of a matrix or an LFT: bounds, certificates, sweeps.

Convention (python-control's and SLICOT's): ``z = M w`` and the loop is closed by
``w = Δ z`` (``w``: Δ's output, M's input; ``z``: M's output, Δ's input)::

    μ_Δ(M) = 1 / min{ σ̄(Δ) : Δ ∈ 𝚫, det(I − M Δ) = 0 }      (0 if no such Δ)

with ``𝚫 = {diag(Δ_1, …, Δ_k)}`` described by a :class:`BlockStructure`:

* ``Block("real", r)``    — repeated real scalar ``δ I_r``;
* ``Block("complex", r)`` — repeated complex scalar ``δ I_r``;
* ``Block("full", (rows, cols))`` — full complex ``rows × cols`` block.

``Δ`` is ``Σrows × Σcols`` and ``M`` is ``Σcols × Σrows`` (a scalar block has
``rows = cols = r``). For a system ``P`` this is the upper LFT on its first
channels: the first ``Σrows`` inputs ``w`` and the first ``Σcols`` outputs ``z``.

Bounds (see ``docs/mu.md`` for the derivations and the sources):

* :func:`mu_upper` — the D-G upper bound of Fan, Tits & Doyle (1991) in its LMI
  form (Young, Newlin & Doyle 1995): ``β`` is an upper bound when there exist
  ``D = D* > 0`` and ``G = G*`` commuting with 𝚫 (G non-zero on the real blocks
  only) with ``M* D_z M + j(G M − M* G*) − β² D_w ≤ 0``. Minimised here by BFGS
  with a weak-Wolfe line search (Lewis & Overton 2013) on the largest eigenvalue of
  the scaled matrix, from Osborne-balanced D. Whatever the optimiser reaches, the
  returned scalings are a certificate (:func:`check_upper` recomputes the bound).
* :func:`mu_lower` — a structured power iteration (Packard & Doyle 1993, Young &
  Doyle 1997) gives candidate directions; real blocks are searched over the
  vertices of their box too; each candidate is moved onto the singular set
  ``det(I − MΔ) = 0`` by Gauss-Newton and then its norm is minimised on that set by
  SLSQP. Every returned ``Δ`` is checked: ``σ_min(I − MΔ)`` is at rounding level.
"""
from __future__ import annotations

import dataclasses
import itertools
import math
from typing import NamedTuple, Optional, Sequence, Union

import numpy as np

from .errors import InvalidInput, NumericalError

__all__ = [
    "Block", "BlockStructure", "Scalings", "UpperBound", "LowerBound", "MuResult",
    "MuPeak", "MuSweep", "Destabilisation",
    "mu", "mu_upper", "mu_lower", "check_upper", "check_destabilising",
    "structured_norm", "freqresp", "mu_sweep", "mu_sweep_reference",
    "verify_destabilising",
]

KINDS = ("real", "complex", "full")
_EPS = np.finfo(float).eps
# σ_min(I − MΔ) accepted as singular, relative to 1 + ‖M‖‖Δ‖.
SINGULAR_RTOL = 1e-9
# Ĝ = sinh(X): |X| is capped (sinh 16 ≈ 4e6 stands for an inactive real block). A
# larger Ĝ would cost accuracy: λ_max(H) is computed to about eps·‖H‖, and ‖H‖ ~ ‖Ĝ‖.
_GMAX = 16.0


# ------------------------------------------------------------------ structures

@dataclasses.dataclass(frozen=True)
class Block:
    """One uncertainty block.

    Parameters
    ----------
    kind : {"real", "complex", "full"}
        ``"real"``: repeated real scalar ``δ I_r``; ``"complex"``: repeated complex
        scalar ``δ I_r``; ``"full"``: full complex block.
    size : int or (int, int)
        ``r`` for the scalar kinds; ``(rows, cols)`` of ``Δ_i`` for a full block
        (an int ``n`` means ``(n, n)``).
    """

    kind: str
    size: Union[int, tuple] = 1

    def __post_init__(self):
        if self.kind not in KINDS:
            raise InvalidInput(f"block kind must be one of {KINDS}, got {self.kind!r}")
        size = self.size
        if self.kind == "full":
            if np.ndim(size) == 0:
                size = (size, size)
            if len(size) != 2:
                raise InvalidInput(f"full block size must be (rows, cols), got {self.size!r}")
            size = tuple(_positive_int(s, "full block size") for s in size)
        else:
            if np.ndim(size) != 0:
                raise InvalidInput(f"{self.kind} scalar block size must be an int r "
                                   f"(δI_r), got {self.size!r}")
            size = _positive_int(size, f"{self.kind} block size")
        object.__setattr__(self, "size", size)

    @property
    def rows(self) -> int:
        """Rows of ``Δ_i`` (= columns of ``M`` it couples to)."""
        return self.size[0] if self.kind == "full" else self.size

    @property
    def cols(self) -> int:
        """Columns of ``Δ_i`` (= rows of ``M`` it couples to)."""
        return self.size[1] if self.kind == "full" else self.size

    @property
    def scalar(self) -> bool:
        return self.kind != "full"

    def __str__(self):
        if self.kind == "full":
            return f"full {self.rows}x{self.cols}"
        return f"{self.kind} δI_{self.size}"


def _positive_int(v, what):
    try:
        iv = int(v)
    except (TypeError, ValueError):
        raise InvalidInput(f"{what} must be a positive integer, got {v!r}") from None
    if iv != v or iv < 1:
        raise InvalidInput(f"{what} must be a positive integer, got {v!r}")
    return iv


class BlockStructure:
    """A block-diagonal uncertainty structure ``𝚫 = diag(Δ_1, …, Δ_k)``.

    Parameters
    ----------
    blocks : sequence of Block or (kind, size) tuples

    Examples
    --------
    >>> s = BlockStructure([("real", 2), ("real", 1), ("full", (1, 2))])
    >>> s.delta_shape, s.m_shape
    ((4, 5), (5, 4))
    """

    def __init__(self, blocks: Sequence):
        out = []
        for i, b in enumerate(blocks):
            if isinstance(b, Block):
                out.append(b)
            elif isinstance(b, (tuple, list)) and len(b) == 2:
                out.append(Block(*b))
            else:
                raise InvalidInput(f"block {i}: expected Block or (kind, size), got {b!r}")
        if not out:
            raise InvalidInput("a block structure needs at least one block")
        self.blocks = tuple(out)
        r = np.cumsum([0] + [b.rows for b in out])
        c = np.cumsum([0] + [b.cols for b in out])
        # Δ rows / M columns (w side) and Δ columns / M rows (z side) of each block
        self.wslices = tuple(slice(int(r[i]), int(r[i + 1])) for i in range(len(out)))
        self.zslices = tuple(slice(int(c[i]), int(c[i + 1])) for i in range(len(out)))
        self.nw, self.nz = int(r[-1]), int(c[-1])

    @property
    def delta_shape(self) -> tuple:
        return (self.nw, self.nz)

    @property
    def m_shape(self) -> tuple:
        return (self.nz, self.nw)

    @property
    def has_real(self) -> bool:
        return any(b.kind == "real" for b in self.blocks)

    @property
    def all_real(self) -> bool:
        return all(b.kind == "real" for b in self.blocks)

    def __len__(self):
        return len(self.blocks)

    def __iter__(self):
        return iter(self.blocks)

    def __repr__(self):
        return "BlockStructure([" + ", ".join(str(b) for b in self.blocks) + "])"

    def check_matrix(self, M, name="M") -> np.ndarray:
        """Return ``M`` as a complex array, or raise :class:`InvalidInput`."""
        M = np.asarray(M)
        if M.ndim != 2:
            raise InvalidInput(f"{name} must be a 2-D matrix, got shape {M.shape}")
        if M.shape != self.m_shape:
            sizes = ", ".join(f"block {i} ({b}): Δ_{i} {b.rows}x{b.cols}"
                              for i, b in enumerate(self.blocks))
            raise InvalidInput(
                f"{name} is {M.shape[0]}x{M.shape[1]} but the structure needs "
                f"{self.nz}x{self.nw} (rows = Σ block cols = {self.nz}, cols = Σ block "
                f"rows = {self.nw}; {sizes})")
        if not np.all(np.isfinite(M)):
            raise InvalidInput(f"{name} has non-finite entries")
        return M.astype(complex)

    def check_delta(self, Delta, *, atol=1e-10) -> np.ndarray:
        """Return ``Delta`` as a complex array after checking it lies in 𝚫."""
        Delta = np.asarray(Delta, dtype=complex)
        if Delta.shape != self.delta_shape:
            raise InvalidInput(f"Delta is {Delta.shape} but the structure needs "
                               f"{self.delta_shape}")
        scale = atol * max(1.0, float(np.abs(Delta).max(initial=0.0)))
        mask = np.zeros(Delta.shape, bool)
        for i, (b, ws, zs) in enumerate(zip(self.blocks, self.wslices, self.zslices)):
            mask[ws, zs] = True
            blk = Delta[ws, zs]
            if b.scalar:
                d = blk[0, 0]
                if np.abs(blk - d * np.eye(b.rows)).max() > scale:
                    raise InvalidInput(f"Delta block {i} ({b}) is not a scalar times I")
                if b.kind == "real" and abs(d.imag) > scale:
                    raise InvalidInput(f"Delta block {i} ({b}) is not real: {d}")
        if np.abs(Delta[~mask]).max(initial=0.0) > scale:
            raise InvalidInput("Delta has entries outside the block diagonal")
        return Delta


def _structure(structure) -> BlockStructure:
    if isinstance(structure, BlockStructure):
        return structure
    return BlockStructure(structure)


def structured_norm(Delta, structure) -> float:
    """``max_i σ̄(Δ_i)`` (the norm μ is measured in) of a structured ``Delta``."""
    S = _structure(structure)
    Delta = S.check_delta(Delta)
    return max(float(np.linalg.norm(Delta[ws, zs], 2))
               for ws, zs in zip(S.wslices, S.zslices))


# ------------------------------------------------------------------ results

@dataclasses.dataclass
class Scalings:
    """D-G scalings certifying an upper bound ``β``:
    ``M* D_z M + j(G M − M* G*) − β² D_w ≤ 0``.

    ``D_z`` (``Σcols × Σcols``, the ``z`` side) and ``D_w`` (``Σrows × Σrows``)
    hold the same block scalings (``d_i I`` on full blocks, a Hermitian positive
    definite ``D_i`` on repeated scalar blocks); ``G`` (``Σrows × Σcols``) is
    Hermitian on the real blocks and zero elsewhere. ``params`` is the optimiser's
    state, usable as a warm start (``init=``) for a nearby matrix.
    """

    D_z: np.ndarray
    D_w: np.ndarray
    G: np.ndarray
    params: np.ndarray = dataclasses.field(repr=False, default=None)
    iterations: int = 0


class UpperBound(NamedTuple):
    bound: float
    scalings: Scalings


class LowerBound(NamedTuple):
    """``bound`` and a structured ``Delta`` with ``σ̄(Δ) = 1/bound`` and
    ``det(I − M Δ) = 0`` (``None`` when ``bound == 0``); ``residual`` is
    ``σ_min(I − MΔ)``."""

    bound: float
    Delta: Optional[np.ndarray]
    residual: float = 0.0


@dataclasses.dataclass
class MuResult:
    lower: float
    upper: float
    Delta: Optional[np.ndarray]
    scalings: Scalings

    @property
    def gap(self) -> float:
        """Relative gap ``(upper − lower)/upper`` (0 when both vanish)."""
        return 0.0 if self.upper == 0 else (self.upper - self.lower) / self.upper


# ------------------------------------------------------------------ upper bound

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


# ------------------------------------------------------------------ lower bound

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


def mu(M, structure, *, starts: int = 4, seed: int = 0) -> MuResult:
    """Both bounds of μ: ``MuResult(lower, upper, Delta, scalings)``.

    Raises :class:`NumericalError` if the lower bound exceeds the upper bound by more
    than rounding (a bug, never expected).

    Examples
    --------
    >>> r = mu(np.array([[0.0, 2.0], [0.5, 0.0]]), [("complex", 1), ("complex", 1)])
    >>> round(r.lower, 6), round(r.upper, 6)
    (1.0, 1.0)
    """
    S = _structure(structure)
    up = mu_upper(M, S)
    lo = mu_lower(M, S, starts=starts, seed=seed)
    _check_order(lo.bound, up.bound)
    return MuResult(lo.bound, up.bound, lo.Delta, up.scalings)


def _check_order(lower, upper):
    if lower > upper * (1 + 1e-6) + 1e-12:
        raise NumericalError(f"μ lower bound {lower:.12g} above upper bound {upper:.12g}")


# ------------------------------------------------------------------ systems and sweeps

def _abcd(sys):
    if isinstance(sys, (tuple, list)) and len(sys) == 4:
        A, B, C, D = (np.atleast_2d(np.asarray(m, float if np.isrealobj(m) else complex))
                      for m in sys)
    elif all(hasattr(sys, k) for k in "ABCD"):
        A, B, C, D = (np.atleast_2d(np.asarray(getattr(sys, k))) for k in "ABCD")
        if getattr(sys, "dt", 0) not in (0, None):
            raise InvalidInput("mu sweeps need a continuous-time system (dt = 0)")
    else:
        return None
    n = A.shape[0]
    if A.shape != (n, n) or B.shape[0] != n or C.shape[1] != n \
            or D.shape != (C.shape[0], B.shape[1]):
        raise InvalidInput(f"inconsistent state-space shapes A{A.shape} B{B.shape} "
                           f"C{C.shape} D{D.shape}")
    return A, B, C, D


def freqresp(sys, omega) -> np.ndarray:
    """Frequency response ``C (jωI − A)⁻¹ B + D`` on ``omega`` [rad/s], shape
    ``(len(omega), p, m)`` (vectorised over ω)."""
    A, B, C, D = _abcd(sys)
    omega = np.atleast_1d(np.asarray(omega, float))
    n = A.shape[0]
    if n == 0:
        return np.broadcast_to(D, (omega.size,) + D.shape).astype(complex)
    # Hessenberg form: one O(n³) reduction, then batched solves
    from scipy.linalg import hessenberg
    Hh, Qh = hessenberg(A, calc_q=True)
    Bt, Ct = Qh.conj().T @ B, C @ Qh
    stack = 1j * omega[:, None, None] * np.eye(n) - Hh[None]
    X = np.linalg.solve(stack, np.broadcast_to(Bt, (omega.size,) + Bt.shape))
    return Ct[None] @ X + D[None]


def _mfun(sys, S):
    """``f(ω) -> (M(jω), dM/dω)`` and a batched evaluator for a system or a callable,
    restricted to the perturbation channels (the first Σrows inputs, Σcols outputs)."""
    abcd = _abcd(sys)
    nz, nw = S.nz, S.nw
    if abcd is not None:
        A, B, C, D = abcd
        if B.shape[1] < nw or C.shape[0] < nz:
            raise InvalidInput(f"system has {B.shape[1]} inputs and {C.shape[0]} outputs; "
                               f"the structure needs at least {nw} and {nz}")
        B1, C1, D11 = B[:, :nw], C[:nz, :], D[:nz, :nw]
        n = A.shape[0]

        def f(w):
            R = np.linalg.solve(1j * w * np.eye(n) - A, B1)
            return C1 @ R + D11, -1j * (C1 @ np.linalg.solve(1j * w * np.eye(n) - A, R))

        return f, (lambda om: freqresp((A, B1, C1, D11), om))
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


# ------------------------------------------------------------------ LFT verification

@dataclasses.dataclass
class Destabilisation:
    """Closed loop ``A + B1 Δ (I − D11 Δ)⁻¹ C1`` of a system with the perturbation
    ``Delta`` on its first channels (``w = Δ z``, python-control's upper LFT)."""

    eigenvalue: complex          # the closed-loop eigenvalue nearest jω (or max real part)
    eigenvalues: np.ndarray
    omega: Optional[float]       # rad/s
    nominal_abscissa: float      # max Re λ(A)
    distance: float              # |eigenvalue − jω| (or its real part if ω is None)

    @property
    def on_or_right_of_axis(self) -> bool:
        return self.eigenvalue.real >= -1e-7 * max(1.0, abs(self.eigenvalue))


def verify_destabilising(A, B, C, D, structure, Delta, *, omega: Optional[float] = None,
                         scale: float = 1.0) -> Destabilisation:
    """Close the loop of ``(A, B, C, D)`` through ``scale · Delta`` on its first
    ``Σrows`` inputs / ``Σcols`` outputs and report the critical eigenvalue.

    With ``Delta`` from :func:`mu_lower` of ``M(jω)`` (``det(I − M(jω)Δ) = 0``) and a
    stable ``A``, the closed loop has the eigenvalue ``jω``: the result's
    ``eigenvalue`` is the closed-loop eigenvalue nearest ``jω`` (with ``omega=None``,
    the one with the largest real part).
    """
    S = _structure(structure)
    A, B, C, D = _abcd((A, B, C, D))
    nz, nw = S.nz, S.nw
    if B.shape[1] < nw or C.shape[0] < nz:
        raise InvalidInput(f"system has {B.shape[1]} inputs and {C.shape[0]} outputs; "
                           f"the structure needs at least {nw} and {nz}")
    if Delta is None:
        raise InvalidInput("Delta is None: the lower bound found no destabilising "
                           "perturbation (μ lower bound 0)")
    Dl = S.check_delta(Delta) * scale
    B1, C1, D11 = B[:, :nw], C[:nz, :], D[:nz, :nw]
    Ir = np.eye(nz) - D11 @ Dl
    if np.linalg.cond(Ir) > 1 / _EPS:
        raise NumericalError("I − D11 Δ is singular: the loop is not well posed")
    Acl = A + B1 @ Dl @ np.linalg.solve(Ir, C1)
    if np.abs(Acl.imag).max(initial=0) == 0:
        Acl = Acl.real
    ev = np.linalg.eigvals(Acl)
    nominal = float(np.linalg.eigvals(A).real.max()) if A.size else -np.inf
    if omega is None:
        j = int(np.argmax(ev.real))
        dist = float(ev[j].real)
    else:
        j = int(np.argmin(np.abs(ev - 1j * omega)))
        dist = float(abs(ev[j] - 1j * omega))
    return Destabilisation(complex(ev[j]), ev, omega, nominal, dist)
