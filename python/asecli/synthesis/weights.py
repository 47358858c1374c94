"""Weighting functions of the robust synthesis (docs/user-guide.md: Weights, generalised plant and cases).

Every weight is a SISO :class:`control.StateSpace` with one named input and one named
output, so that :mod:`asecli.synthesis.plant` can interconnect it by signal name. Gains are in
SI units (rad, N, N m, Pa); frequencies are given in Hz, as in the spec's tables, and
converted with ``ω = 2π f``.

First-order weights follow the spec's parametrisation by the low-frequency gain ``g``,
the first corner frequency ``f`` and the scale ``κ`` (high-frequency gain ``g κ``)::

    low-pass  (κ < 1):  W(p) = g (1 + κ p/ω) / (1 + p/ω)       pole ω,  zero ω/κ
    high-pass (κ > 1):  W(p) = g (1 + p/ω) / (1 + p/(κ ω))       zero ω,  pole κ ω

Both are ``g [κ + (1 − κ) p_w / (p + p_w)]`` with the pole ``p_w = ω`` (low-pass) or
``κ ω`` (high-pass), which is the one-state realisation used here.
"""
from __future__ import annotations

import math

import numpy as np

from ..errors import InvalidInput

__all__ = ["low_pass", "high_pass", "first_order", "from_gains", "corner_hz_from_gains",
           "constant", "reference_model", "hz"]


def hz(f_hz: float) -> float:
    """Angular frequency [rad/s] of ``f_hz`` [Hz]."""
    return 2.0 * math.pi * f_hz


def _finite_positive(what: str, value) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InvalidInput(f"{what} = {value!r}: must be a number") from None
    if not (math.isfinite(v) and v > 0.0):
        raise InvalidInput(f"{what} = {value!r}: must be finite and > 0")
    return v


def _names(name, inputs, outputs):
    if not (isinstance(inputs, str) and isinstance(outputs, str)):
        raise InvalidInput(f"weight {name}: inputs and outputs must each be one signal name")
    return name, inputs, outputs


def _first_order_ss(g, pole, kappa, name, inputs, outputs):
    import control  # deferred: heavy import

    return control.ss([[-pole]], [[pole]], [[g * (1.0 - kappa)]], [[g * kappa]],
                      states=[f"{name}_x"], inputs=inputs, outputs=outputs, name=name)


def low_pass(g: float, f_hz: float, kappa: float, *, name: str, inputs: str, outputs: str):
    """Low-pass first-order weight ``g (1 + κ p/ω)/(1 + p/ω)``, ``ω = 2π f_hz``.

    Parameters
    ----------
    g : float
        Gain at 0 Hz (SI units of output per input), > 0.
    f_hz : float
        First corner (the pole) [Hz], > 0.
    kappa : float
        High-frequency gain over low-frequency gain, 0 < κ < 1.
    name, inputs, outputs : str
        System name and the names of its input and output signal.

    Raises
    ------
    InvalidInput
        Non-positive or non-finite g or f_hz, or κ not in (0, 1).

    Examples
    --------
    >>> W = low_pass(3.0, 2.0, 0.1, name="W", inputs="d", outputs="y")
    >>> round(float(abs(W(0.0))), 6), round(float(W.D[0, 0]), 6)
    (3.0, 0.3)
    """
    name, inputs, outputs = _names(name, inputs, outputs)
    g = _finite_positive(f"{name}: g", g)
    f = _finite_positive(f"{name}: corner frequency [Hz]", f_hz)
    kappa = _finite_positive(f"{name}: kappa", kappa)
    if kappa >= 1.0:
        raise InvalidInput(f"{name}: kappa = {kappa} must be < 1 for a low-pass weight "
                           "(kappa > 1 is a high-pass weight; kappa = 1 is a constant)")
    return _first_order_ss(g, hz(f), kappa, name, inputs, outputs)


def high_pass(g: float, f_hz: float, kappa: float, *, name: str, inputs: str, outputs: str):
    """High-pass first-order weight ``g (1 + p/ω)/(1 + p/(κ ω))``, ``ω = 2π f_hz``.

    ``g`` is the gain at 0 Hz, ``f_hz`` the zero [Hz], ``κ > 1`` the high-frequency
    gain over ``g`` (the pole sits at ``κ f_hz``). Raises :class:`InvalidInput` as
    :func:`low_pass`, with κ required > 1.

    Examples
    --------
    >>> W = high_pass(0.057, 100.0, 100.0, name="W_act", inputs="t", outputs="e")
    >>> round(float(W.D[0, 0]), 6), round(float(-W.A[0, 0] / (2 * math.pi)), 3)
    (5.7, 10000.0)
    """
    name, inputs, outputs = _names(name, inputs, outputs)
    g = _finite_positive(f"{name}: g", g)
    f = _finite_positive(f"{name}: corner frequency [Hz]", f_hz)
    kappa = _finite_positive(f"{name}: kappa", kappa)
    if kappa <= 1.0:
        raise InvalidInput(f"{name}: kappa = {kappa} must be > 1 for a high-pass weight "
                           "(kappa < 1 is a low-pass weight; kappa = 1 is a constant)")
    return _first_order_ss(g, kappa * hz(f), kappa, name, inputs, outputs)


def first_order(g: float, f_hz: float, kappa: float, *, name: str, inputs: str,
                outputs: str):
    """:func:`low_pass` for κ < 1, :func:`high_pass` for κ > 1."""
    kappa_v = _finite_positive(f"{name}: kappa", kappa)
    make = low_pass if kappa_v < 1.0 else high_pass
    return make(g, f_hz, kappa, name=name, inputs=inputs, outputs=outputs)


def corner_hz_from_gains(g0: float, g_at: float, kappa: float, f_at_hz: float = 10.0,
                         *, name: str = "weight") -> float:
    """First corner frequency [Hz] of the first-order weight with gain ``g0`` at 0 Hz,
    ``g_at`` at ``f_at_hz`` and scale ``κ``.

    With ``x = f_at/f`` the magnitude condition ``|W|² = g_at²`` is, for both forms,
    ``x² = (1 − r²)/(r² − κ²)`` (low-pass) or ``x² = (r² − 1)/(1 − r²/κ²)`` (high-pass),
    ``r = g_at/g0``; it has a positive root only when ``r`` lies strictly between 1 and κ.

    Raises
    ------
    InvalidInput
        Non-positive inputs, κ = 1, or ``g_at/g0`` not strictly between 1 and κ.
    """
    g0 = _finite_positive(f"{name}: gain at 0 Hz", g0)
    g_at = _finite_positive(f"{name}: gain at {f_at_hz} Hz", g_at)
    kappa = _finite_positive(f"{name}: kappa", kappa)
    f_at = _finite_positive(f"{name}: frequency of the second gain [Hz]", f_at_hz)
    r = g_at / g0
    lo, hi = sorted((1.0, kappa))
    if not lo < r < hi:
        raise InvalidInput(
            f"{name}: gain ratio {g_at:g}/{g0:g} = {r:g} at {f_at:g} Hz must lie strictly "
            f"between 1 and kappa = {kappa:g} for a first-order weight")
    if kappa < 1.0:
        x2 = (1.0 - r * r) / (r * r - kappa * kappa)
    else:
        x2 = (r * r - 1.0) / (1.0 - r * r / (kappa * kappa))
    return f_at / math.sqrt(x2)


def from_gains(g0: float, g_at: float, kappa: float, f_at_hz: float = 10.0, *, name: str,
               inputs: str, outputs: str):
    """First-order weight given by its gains at 0 Hz and at ``f_at_hz`` (default 10 Hz)
    with fixed κ; the corner is solved by :func:`corner_hz_from_gains`.

    Examples
    --------
    >>> W = from_gains(1400.0, 5.6, 0.001, name="W_F", inputs="d_F", outputs="F")
    >>> round(float(abs(W(2j * math.pi * 10.0))), 9)
    5.6
    """
    f = corner_hz_from_gains(g0, g_at, kappa, f_at_hz, name=name)
    return first_order(g0, f, kappa, name=name, inputs=inputs, outputs=outputs)


def constant(g: float, *, name: str, inputs: str, outputs: str):
    """Constant weight (no states), gain ``g`` > 0."""
    import control  # deferred: heavy import

    name, inputs, outputs = _names(name, inputs, outputs)
    g = _finite_positive(f"{name}: g", g)
    return control.ss(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[g]],
                      inputs=inputs, outputs=outputs, name=name)


def reference_model(f_n_hz: float, zeta: float, *, name: str = "W_model",
                    inputs: str = "theta_cmd", outputs: str = "theta_ref"):
    """Desired CAS response ``ω_n² / (p² + 2ζ ω_n p + ω_n²)``, ``ω_n = 2π f_n_hz``.

    Unit DC gain. Raises :class:`InvalidInput` for non-positive ``f_n_hz`` or ``zeta``.

    Examples
    --------
    >>> W = reference_model(6.0, 0.707)
    >>> round(float(abs(W(0.0))), 12)
    1.0
    """
    import control  # deferred: heavy import

    name, inputs, outputs = _names(name, inputs, outputs)
    wn = hz(_finite_positive(f"{name}: natural frequency [Hz]", f_n_hz))
    zeta = _finite_positive(f"{name}: zeta", zeta)
    return control.ss([[0.0, 1.0], [-wn * wn, -2.0 * zeta * wn]], [[0.0], [wn * wn]],
                      [[1.0, 0.0]], [[0.0]], states=[f"{name}_x", f"{name}_xdot"],
                      inputs=inputs, outputs=outputs, name=name)
