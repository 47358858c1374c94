"""Block structures of μ (repeated real/complex scalars, full complex blocks) and the
result types of the bounds. Conventions: see :mod:`asecli.mu`."""
from __future__ import annotations

import dataclasses
from typing import NamedTuple, Optional, Sequence, Union

import numpy as np

from ..errors import InvalidInput

KINDS = ("real", "complex", "full")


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
