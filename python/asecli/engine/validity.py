"""Validity ranges of the aerodynamic theories and of the analyses' inputs.

The engine refuses what it cannot compute (transonic 0.8 < M < 1.2, a subsonic
indicial set above M 0.8, supersonic theory below M 1.2) and records the aerodynamic
model's own doubts (piston theory below M 1.6, published data off its limits, a fit
missing its tolerances) in ``Model.warnings``. This module adds what only the analysis
knows, the Mach number its incompressible aerodynamics are used at, and issues every
doubt as an :class:`asecli.errors.AsecliWarning` (code + message) through
:func:`warnings.warn`, so the command line reports them (stderr, JSON ``"warnings"``,
``--strict``) and result objects carry them.
"""
from __future__ import annotations

import contextlib
import warnings

from .. import _core
from ..errors import AsecliWarning

__all__ = ["INCOMPRESSIBLE_MACH_LIMIT", "issue", "collecting", "warnings_markdown",
           "flight_mach", "model_warnings", "incompressible_mach", "mach_not_matched"]

# Theodorsen/Jones, steady and quasi-steady aerodynamics neglect compressibility; the
# usual engineering limit of that assumption (density change below ~5 %) is M 0.3.
INCOMPRESSIBLE_MACH_LIMIT = 0.3


# The lists of the open `collecting` blocks (innermost last).
_collectors: list = []


def issue(code: str, message: str) -> AsecliWarning:
    """Emit the warning ``code``/``message`` and return it (for the result's list)."""
    w = AsecliWarning(code, message)
    for found in _collectors:
        if w.to_dict() not in found:
            found.append(w.to_dict())
    warnings.warn(w, stacklevel=3)
    return w


@contextlib.contextmanager
def collecting():
    """A list that receives the ``{code, message}`` of every warning issued inside (once
    each), for a report's Warnings section; the warnings are issued as usual besides."""
    found: list = []
    _collectors.append(found)
    try:
        yield found
    finally:
        _collectors.remove(found)


def warnings_markdown(found: list) -> list:
    """The "Warnings" section of a report (Markdown lines), [] when there are none."""
    if not found:
        return []
    return ["## Warnings", "", *(f"- `{w['code']}`: {w['message']}" for w in found), ""]


def flight_mach(speed: float, density: float) -> float:
    """Mach number of airspeed ``speed`` [m/s] in ISA air of ``density`` [kg/m^3]; outside
    the ISA table the density is clipped to it (the speed of sound varies by < 15 %)."""
    lo = _core.isa(_core.ISA_MAX_ALTITUDE).density
    hi = _core.isa(_core.ISA_MIN_ALTITUDE).density
    altitude = _core.altitude_from_density(min(max(density, lo), hi))
    return speed / _core.isa(altitude).speed_of_sound


def model_warnings(model) -> list:
    """The aerodynamic model's own warnings (``Model.warnings``), issued."""
    return [issue("aero-model", w) for w in model.warnings]


def incompressible_mach(model, mach: float, where: str) -> list:
    """A warning when incompressible aerodynamics are used at ``mach`` > M 0.3 (``where``
    names the point: "the start point", "the upper boundary", ...); [] otherwise or for a
    compressible model."""
    if model.compressible or mach <= INCOMPRESSIBLE_MACH_LIMIT:
        return []
    return [issue("incompressible-mach",
                  f"{where} is at M {mach:.3g} > M {INCOMPRESSIBLE_MACH_LIMIT:g}, beyond the "
                  f"validity of incompressible aerodynamics (regime {model.regime}); use "
                  "regime compressible for Mach-dependent aerodynamics")]


def mach_not_matched(model, vary: str) -> list:
    """A warning when a compressible model's speed varies while its aerodynamics stay at
    the model's Mach; [] otherwise."""
    if not (model.compressible and vary == "speed"):
        return []
    return [issue("mach-not-matched", f"aerodynamics held at M {model.mach:g} while the speed "
                  "varies (non-matched); use matchpoint for Mach-consistent points")]
