"""Both bounds of μ at one matrix."""
from __future__ import annotations


from ..errors import NumericalError
from .blocks import MuResult, _structure
from .lower import mu_lower
from .upper import mu_upper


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
