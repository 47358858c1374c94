"""Match points and Mach-line flutter envelopes of compressible models (docs/user-guide.md: Match points).

A match point is the ISA altitude at which the flutter dynamic pressure at
``U = M a(h)`` equals the atmosphere's; below it the fin flutters at that Mach. Both
engine routes are run (the source's iteration and a bracketed root solve in altitude)
and their agreement is part of the result. SI units; frequencies in Hz.
"""
from __future__ import annotations

import dataclasses
from typing import Optional, Sequence

from .. import _core
from ..errors import InvalidInput, NumericalError
from ..engine.model import Model

__all__ = ["MatchResult", "MachLine", "MachEnvelopeResult", "matchpoint", "mach_envelope"]

# The two routes converge to their own tolerances (1 m in altitude, 1e-6 in U); a
# larger disagreement means one of them found a different boundary.
AGREEMENT_M = 50.0
# Airspeed bounds of a Mach line, in multiples of M a(0): the fixed-Mach flutter speed
# rises with altitude as the density falls.
LINE_SPEED_RANGE = (0.05, 6.0)


@dataclasses.dataclass
class MatchResult:
    model: str
    mach: float
    altitude: Optional[float]
    speed: Optional[float]
    density: Optional[float]
    q: Optional[float]
    frequency_hz: Optional[float]
    mode: Optional[str]
    iteration: Optional[dict]   # the source's iteration (altitude, iterations, history)
    root: Optional[dict]        # the direct root solve (altitude, evaluations)
    agreement_m: Optional[float]
    aero: dict
    altitude_range: tuple
    notes: list

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


def _options(altitude_range) -> "_core.MatchOptions":
    o = _core.MatchOptions()
    lo, hi = (float(x) for x in altitude_range)
    if not (_core.ISA_MIN_ALTITUDE <= lo < hi <= _core.ISA_MAX_ALTITUDE):
        raise InvalidInput(f"altitude range {lo:g} {hi:g} m: need "
                           f"{_core.ISA_MIN_ALTITUDE:g} <= low < high <= {_core.ISA_MAX_ALTITUDE:g}")
    o.altitude_lo, o.altitude_hi = lo, hi
    return o


def matchpoint(model: Model, mach: Optional[float] = None, *,
               altitude_range: Sequence[float] = (-35000.0, 40000.0)) -> MatchResult:
    """Match point at ``mach`` (default: the model's) by both routes.

    Raises
    ------
    InvalidInput
        Incompressible model, Mach outside the aero model's range, bad altitude range.
    NumericalError
        The routes disagree by more than ``AGREEMENT_M`` or one fails to converge.
    """
    if not model.compressible:
        raise InvalidInput(f"{model.name}: match points need Mach-dependent aerodynamics "
                           f"(regime compressible or piston), model has {model.regime}")
    m = model if mach is None else model.at_flight(model.data.flight.altitude, mach)
    o = _options(altitude_range)
    start = min(max(m.data.flight.altitude, o.altitude_lo), o.altitude_hi)
    it = _core.match_point_iterative(m.engine, start, o)
    rt = _core.match_point_direct(m.engine, o)
    notes = []
    if (it is None) != (rt is None):
        raise NumericalError(f"match point at M {m.mach:g}: the iteration "
                             f"{'found none' if it is None else f'gives {it.altitude:.1f} m'}"
                             f" but the root solve "
                             f"{'found none' if rt is None else f'gives {rt.altitude:.1f} m'}")
    if rt is None:
        notes.append(f"no flutter at M {m.mach:g} between {o.altitude_lo:g} and "
                     f"{o.altitude_hi:g} m (ISA below sea level is a continuation)")
        return MatchResult(m.name, m.mach, None, None, None, None, None, None, None, None, None,
                           m.aero_info(), (o.altitude_lo, o.altitude_hi), notes)
    gap = abs(it.altitude - rt.altitude)
    if gap > AGREEMENT_M:
        raise NumericalError(f"match point at M {m.mach:g}: iteration {it.altitude:.1f} m and "
                             f"root solve {rt.altitude:.1f} m disagree by {gap:.1f} m")
    if rt.altitude < 0:
        notes.append("the match point lies below sea level: flutter-free in the real "
                     "atmosphere at this Mach (margin shown by the ISA continuation)")
    return MatchResult(
        m.name, m.mach, rt.altitude, rt.speed, rt.density, rt.q, rt.frequency_hz, rt.mode,
        {"altitude": it.altitude, "iterations": it.iterations, "history": list(it.history)},
        {"altitude": rt.altitude, "evaluations": rt.iterations}, gap, m.aero_info(),
        (o.altitude_lo, o.altitude_hi), notes)


@dataclasses.dataclass
class MachLine:
    mach: float
    points: list        # dicts: altitude, density, speed, q, frequency_hz, mach (true Mach)
    match: dict         # MatchResult.to_dict()
    aero: dict


@dataclasses.dataclass
class MachEnvelopeResult:
    model: str
    regime: str
    lines: list         # MachLine as dicts

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


def mach_envelope(model: Model, machs: Sequence[float], altitudes: Sequence[float], *,
                  progress=None) -> MachEnvelopeResult:
    """One flutter line per Mach in the altitude–airspeed plane (aerodynamics held at
    that Mach, speed varied at each altitude's density) and its match point."""
    if not model.compressible:
        raise InvalidInput(f"{model.name}: Mach lines need regime compressible or piston, "
                           f"model has {model.regime}")
    machs = [float(x) for x in machs]
    altitudes = [float(h) for h in altitudes]
    if not machs or not altitudes:
        raise InvalidInput("envelope needs at least one Mach and one altitude")
    lines = []
    a0 = _core.isa(0.0).speed_of_sound
    for i, mach in enumerate(machs):
        m = model.at_flight(model.data.flight.altitude, mach)
        lo, hi = (f * mach * a0 for f in LINE_SPEED_RANGE)
        pts = _core.flutter_envelope(m.engine, altitudes, lo, hi, _core.SearchOptions(), None)
        match = matchpoint(m)
        lines.append(MachLine(mach, [dict(altitude=p.altitude, density=p.density, speed=p.speed,
                                          q=p.q, frequency_hz=p.frequency_hz, mach=p.mach)
                                     for p in pts], match.to_dict(), m.aero_info()))
        if progress:
            progress(i + 1, len(machs))
    return MachEnvelopeResult(model.name, model.regime, [dataclasses.asdict(x) for x in lines])
