"""Spectral abscissa: the one stability measure of a state matrix every analysis uses."""
from __future__ import annotations

import numpy as np

__all__ = ["spectral_abscissa"]


def spectral_abscissa(A) -> float:
    """Largest real part of the eigenvalues of ``A`` [1/s]; ``-inf`` for a system
    without states. The continuous-time system ``ẋ = A x`` is asymptotically stable
    exactly when it is negative.

    Examples
    --------
    >>> spectral_abscissa([[-1.0, 2.0], [0.0, -3.0]])
    -1.0
    >>> spectral_abscissa(np.zeros((0, 0)))
    -inf
    """
    A = np.asarray(A)
    A = A if np.iscomplexobj(A) else A.astype(float)
    if not A.size:
        return -np.inf
    return float(np.max(np.linalg.eigvals(A).real))
