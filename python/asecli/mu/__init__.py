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

from .blocks import Block, BlockStructure, Scalings, UpperBound, LowerBound, MuResult, structured_norm
from .bounds import mu
from .lower import mu_lower, check_destabilising
from .sweep import MuPeak, MuSweep, mu_sweep, mu_sweep_reference
from .upper import mu_upper, check_upper
from .verify import Destabilisation, verify_destabilising

__all__ = ["Block", "BlockStructure", "Scalings", "UpperBound", "LowerBound", "MuResult", "MuPeak", "MuSweep", "Destabilisation", "mu", "mu_upper", "mu_lower", "check_upper", "check_destabilising", "structured_norm", "mu_sweep", "mu_sweep_reference", "verify_destabilising"]
