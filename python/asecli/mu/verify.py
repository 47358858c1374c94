"""Verification of a destabilising perturbation on the LFT itself: the closed loop
``A + B1 Δ (I − D11 Δ)⁻¹ C1`` has an eigenvalue on (or across) the imaginary axis."""
from __future__ import annotations

import dataclasses
from typing import Optional

import numpy as np

from ..errors import InvalidInput, NumericalError
from ..lti.abscissa import spectral_abscissa
from ..lti.freqresp import abcd
from .blocks import _structure

_EPS = np.finfo(float).eps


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
    A, B, C, D = abcd((A, B, C, D))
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
    nominal = spectral_abscissa(A)
    if omega is None:
        j = int(np.argmax(ev.real))
        dist = float(ev[j].real)
    else:
        j = int(np.argmin(np.abs(ev - 1j * omega)))
        dist = float(abs(ev[j] - 1j * omega))
    return Destabilisation(complex(ev[j]), ev, omega, nominal, dist)
