"""Flutter searches, sweeps and envelopes (docs/user-guide.md: Flutter methods) on engine models.

Every function returns a dataclass whose ``to_dict()`` is the JSON contract of
docs/user-guide.md (Command line). SI units: q [Pa], speed [m/s], density [kg/m^3], frequency [Hz].
"""
from __future__ import annotations

import dataclasses
import math
from typing import Callable, Optional, Sequence

import numpy as np

from .. import _core
from ..defaults import MAX_SCAN_POINTS
from ..errors import InvalidInput
from ..engine.model import FlightCondition, Model
from . import validity

__all__ = [
    "Instability", "FlutterResult", "ModeTrace", "SweepResult", "EnvelopeResult",
    "flutter", "default_range", "sweep", "envelope", "divergence",
]

METHODS = ("mu", "p", "pk", "k")
VARIES = ("q", "speed")
# Incompressible theory is a subsonic model; speed searches stop at M 0.8 by default.
MAX_DEFAULT_MACH = 0.8


@dataclasses.dataclass
class Instability:
    """A stability boundary: where the critical eigenvalue crosses the imaginary axis."""

    q: float
    delta_q: float
    speed: float
    frequency_hz: float
    mode: str

    @classmethod
    def from_core(cls, c, q0: float) -> "Instability":
        return cls(q=c.q, delta_q=c.q - q0, speed=c.speed, frequency_hz=c.frequency_hz,
                   mode=c.mode)


@dataclasses.dataclass
class FlutterResult:
    model: str
    regime: str
    method: str
    vary: str
    speed: float
    density: float
    q0: float
    range: tuple
    upper: Optional[Instability]
    lower: Optional[Instability]
    crossings: dict
    unstable_at_start: bool   # then upper/lower are where the system becomes stable
    notes: list
    mach: float = 0.0     # of the aerodynamics (0: incompressible)
    aero: str = ""        # which aerodynamic model was used
    warnings: list = dataclasses.field(default_factory=list)  # {code, message} (validity)

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


def default_range(model: Model, vary: str, cond: FlightCondition) -> tuple:
    """Physically meaningful search range of the varied quantity.

    ``q``: from vacuum to the densest ISA air at the given airspeed.
    ``speed``: from 1 % of the start speed to Mach 0.8 at the density's ISA altitude
    (incompressible), or to 4 times the start speed (compressible: the aerodynamics are
    held at the model's Mach, so the bound is not a Mach limit).
    """
    if vary == "q":
        rho_max = _core.isa(_core.ISA_MIN_ALTITUDE).density
        return (0.0, 0.5 * rho_max * cond.speed**2)
    if model.compressible:
        return (0.01 * cond.speed, 4.0 * cond.speed)
    altitude = _core.altitude_from_density(cond.density)
    return (0.01 * cond.speed, MAX_DEFAULT_MACH * _core.isa(altitude).speed_of_sound)


def _options(tolerance, scan_points, algorithm) -> "_core.SearchOptions":
    o = _core.SearchOptions()
    o.tolerance = tolerance
    o.scan_points = scan_points
    o.algorithm = getattr(_core.SearchAlgorithm, algorithm)
    # From an unstable start, the boundary of the unstable region that holds it.
    o.boundary_when_unstable = True
    return o


def _validity(model, vary, cond, lo, hi, upper, lower, unstable) -> list:
    """The validity warnings of a flutter search (issued; see :mod:`.validity`)."""
    out = validity.model_warnings(model)
    mach = validity.flight_mach
    out += validity.incompressible_mach(model, mach(cond.speed, cond.density), "the start point")
    for tag, x in (("upper", upper), ("lower", lower)):
        if x is not None:
            rho = cond.density if vary == "speed" else 2.0 * x.q / x.speed**2
            out += validity.incompressible_mach(model, mach(x.speed, rho), f"the {tag} boundary")
    if (vary == "speed" and upper is None and not model.compressible
            and mach(hi, cond.density) > validity.INCOMPRESSIBLE_MACH_LIMIT):
        out.append(validity.issue(
            "range-beyond-validity",
            f"no upper boundary up to {hi:.4g} m/s (M {mach(hi, cond.density):.3g}), but the "
            f"incompressible aerodynamics hold only below M {validity.INCOMPRESSIBLE_MACH_LIMIT:g}"
            f" ({validity.INCOMPRESSIBLE_MACH_LIMIT * hi / mach(hi, cond.density):.4g} m/s)"))
    out += validity.mach_not_matched(model, vary)
    if unstable:
        unit, start = ("Pa", cond.q) if vary == "q" else ("m/s", cond.speed)
        out.append(validity.issue(
            "unstable-at-start", f"the start point ({vary} = {start:.6g} {unit}) is already "
            "unstable: upper/lower are the nearest boundaries, where the system becomes stable"))
    return [w.to_dict() for w in out]


def _check_range(rng, vary, start):
    lo, hi = (float(x) for x in rng)
    if not (math.isfinite(lo) and math.isfinite(hi)) or hi <= lo:
        raise InvalidInput(f"--range {lo} {hi}: must be an increasing pair of finite numbers")
    if not lo <= start <= hi:
        unit = "Pa" if vary == "q" else "m/s"
        raise InvalidInput(f"--range {lo} {hi}: must contain the start value {start:.6g} {unit}")
    if vary == "speed" and lo <= 0:
        raise InvalidInput(f"--range {lo} {hi}: speeds must be > 0")
    return lo, hi


def flutter(model: Model, *, vary: str = "q", method: str = "mu",
            condition: Optional[FlightCondition] = None, range: Optional[Sequence[float]] = None,
            tolerance: float = 0.01, scan_points: int = 16,
            algorithm: str = "brent") -> FlutterResult:
    """First instabilities above and below the start point.

    Parameters
    ----------
    vary : {"q", "speed"}
        ``q``: dynamic pressure at fixed airspeed (density varies);
        ``speed``: airspeed at fixed density.
    method : {"mu", "p", "pk", "k"}
        ``mu``: nominal μ-method on the δq LFT (vary q) or the source's
        flutter-speed iteration (vary speed); ``p``: p-method, model rebuilt at each
        point; ``pk``/``k``: exact Theodorsen frequency-domain methods.
    range : (lo, hi)
        Bounds of the varied quantity (absolute q [Pa] or speed [m/s]).
    """
    if vary not in VARIES:
        raise InvalidInput(f"vary = {vary!r}: must be one of {', '.join(VARIES)}")
    if method not in METHODS:
        raise InvalidInput(f"method = {method!r}: must be one of {', '.join(METHODS)}")
    if algorithm not in ("brent", "bisection"):
        raise InvalidInput(f"algorithm = {algorithm!r}: must be brent or bisection")
    if method in ("pk", "k") and model.regime in ("steady", "quasi-steady"):
        raise InvalidInput(f"method {method} uses the exact unsteady aerodynamics "
                           f"(Theodorsen or indicial); model has regime {model.regime}")
    cond = condition or model.flight()
    start = cond.q if vary == "q" else cond.speed
    lo, hi = _check_range(range if range is not None else default_range(model, vary, cond),
                          vary, start)
    opts = _options(tolerance, scan_points, algorithm)
    eng = model.engine
    notes = list(model.warnings)
    if model.compressible and vary == "speed":
        notes.append(f"aerodynamics held at M {model.mach:g} while the speed varies "
                     "(non-matched); use matchpoint for Mach-consistent points")
    if vary == "q" and lo < 0:
        notes.append("negative q is a mathematical continuation (negative density)")
    if method == "mu" and vary == "speed" and model.is_beam:
        # The source's iteration steps through μ-searches within q_span of each iterate,
        # sized for the typical section; a beam's first boundary in q at a fixed speed may
        # be far away (or its divergence), so the same state-space model is searched in U.
        notes.append("boundaries by the p-method speed search on the μ-method's state-space "
                     "model (the mu flutter-speed iteration is sized for the typical section)")
        res = _core.speed_search(eng, cond.density, cond.speed, lo, hi, opts)
    elif method == "mu" and vary == "speed" and _unstable(eng, cond):
        # The flutter-speed iteration approaches flutter from a stable point only.
        notes.append("boundaries by the p-method speed search (the mu flutter-speed "
                     "iteration needs a stable start)")
        res = _core.speed_search(eng, cond.density, cond.speed, lo, hi, opts)
    elif method == "mu" and vary == "speed":
        r = _iterate_speed(eng, cond, lo, hi)
        upper = r and Instability(q=r.q, delta_q=r.q - cond.q, speed=r.speed,
                                  frequency_hz=r.frequency_hz, mode=r.mode)
        if r:
            notes.append(f"flutter-speed iteration converged in {r.iterations} steps")
        return FlutterResult(model.name, model.regime, method, vary, cond.speed, cond.density,
                             cond.q, (lo, hi), upper, None, {"upper": int(bool(upper)),
                                                             "lower": 0}, False, notes,
                             model.mach, model.aero.description,
                             _validity(model, vary, cond, lo, hi, upper, None, False))
    elif method == "mu":
        res = _core.mu_search(eng.dq_lft(cond.speed, cond.q), lo, hi, opts)
    elif method == "p":
        res = (_core.q_search_rebuild(eng, cond.speed, cond.q, lo, hi, opts) if vary == "q" else
               _core.speed_search(eng, cond.density, cond.speed, lo, hi, opts))
    else:
        fn = _core.pk_flutter if method == "pk" else _core.k_flutter
        fixed = cond.speed if vary == "q" else cond.density
        res = fn(eng, vary == "speed", fixed, start, lo, hi, opts)
    if res.upper_crossings > 1 or res.lower_crossings > 1:
        notes.append(f"more than one stability boundary in range (upper side: "
                     f"{res.upper_crossings}, lower side: {res.lower_crossings}); "
                     "the first from the start point is reported")
    if res.unstable_at_start:
        notes.append("the start point itself is unstable; upper/lower are the nearest "
                     "boundaries, where the system becomes stable")
    conv = lambda c: c and Instability.from_core(c, cond.q)  # noqa: E731
    upper, lower = conv(res.upper), conv(res.lower)
    lost = []  # the warnings of p-k boundaries that are a lost branch

    def keep(x):
        w = x and method == "pk" and _pk_false_boundary(eng, vary, cond, x, start, tolerance,
                                                         res.unstable_at_start)
        if w:
            lost.append(w.to_dict())
        return None if w else x

    upper, lower = keep(upper), keep(lower)
    return FlutterResult(model.name, model.regime, method, vary, cond.speed, cond.density, cond.q,
                         (lo, hi), upper, lower,
                         {"upper": res.upper_crossings, "lower": res.lower_crossings},
                         res.unstable_at_start, notes, model.mach, model.aero.description,
                         lost + _validity(model, vary, cond, lo, hi, upper, lower,
                                          res.unstable_at_start))


def _pk_false_boundary(eng, vary, cond, x, start, tolerance, unstable_at_start):
    """The warning (issued) that the p-k sign change at ``x`` is not a stability boundary,
    from the roots just beyond it (away from the start), else None:

    * ``pk-branch-lost``: two structural branches' iterations converge to one root and the
      engine's further starts found no root in its place (``pk_roots`` lists one root per
      mode, then the distinct roots reached from the other eigenvalues): the lost branch
      moved the margin;
    * ``pk-margin-jump``: the margin (the largest Re p) does not cross zero at ``x`` —
      beyond it, it does not have the sign of the far side (unstable, or stable from an
      unstable start), or it does by a jump: a root the iterations reach only at some
      points (Goland's wing at 100 m/s: the divergent real root, unstable from 39 kPa,
      reached near 115 kPa). Through a genuine boundary the margin is continuous, so at
      half the step beyond it is about half its value at the step; by a jump it stays."""
    value = x.q if vary == "q" else x.speed
    step = math.copysign(max(tolerance, 1e-6 * abs(value)), value - start)
    unit = "Pa" if vary == "q" else "m/s"

    def roots(v):
        speed, density = ((cond.speed, 2.0 * v / cond.speed**2) if vary == "q"
                          else (v, cond.density))
        return [r.p for r in _core.pk_roots(eng, speed, density)]

    p = roots(value + step)
    distinct = [a for i, a in enumerate(p)
                if not any(abs(a - b) <= 1e-9 * max(abs(a), 1.0) for b in p[:i])]
    if len(distinct) < eng.n_dof:
        return validity.issue("pk-branch-lost", f"p-k: beyond {vary} = {value:.6g} {unit} "
                              "two modes' iterations converge to one root; the sign change "
                              "there is the lost branch, not a stability boundary, and is not "
                              "reported (use --method k or p)")
    side = -1.0 if unstable_at_start else 1.0  # the margin's sign beyond a boundary
    far = side * max(a.real for a in p)
    if far > 0 and side * max(a.real for a in roots(value + step / 2)) <= 0.75 * far:
        return None
    return validity.issue("pk-margin-jump", f"p-k: at {vary} = {value:.6g} {unit} the "
                          "largest Re p does not cross zero (beyond it: "
                          f"{side * far:.3g} 1/s; a root the iterations reach only at some "
                          "points); it is not reported as a boundary (use --method mu or p)")


def _unstable(eng, cond) -> bool:
    """Whether the model at the flight condition has an eigenvalue with Re >= 0."""
    return bool(np.linalg.eigvals(eng.state_space(cond.speed, cond.density).A).real.max() >= 0)


def _iterate_speed(eng, cond, lo, hi):
    opts = _core.IterationOptions()
    r = _core.flutter_speed_iterative(eng, cond.density, cond.speed, opts)
    return r if r is not None and lo <= r.speed <= hi else None


@dataclasses.dataclass
class ModeTrace:
    label: str
    eigenvalues: np.ndarray  # complex [1/s], one per sweep value

    @property
    def frequency_hz(self) -> np.ndarray:
        return np.abs(self.eigenvalues.imag) / (2 * np.pi)

    @property
    def damping_ratio(self) -> np.ndarray:
        mag = np.abs(self.eigenvalues)
        return np.where(mag > 0, -self.eigenvalues.real / np.where(mag > 0, mag, 1), 0.0)


@dataclasses.dataclass
class SweepResult:
    model: str
    vary: str
    speed: Optional[float]    # fixed airspeed (vary q)
    density: Optional[float]  # fixed density (vary speed)
    values: np.ndarray
    modes: list
    flutter: Optional[Instability]

    def to_dict(self) -> dict:
        return {
            "model": self.model, "vary": self.vary, "speed": self.speed, "density": self.density,
            "values": self.values.tolist(),
            "modes": [{"label": m.label, "frequency_hz": m.frequency_hz.tolist(),
                       "damping_ratio": m.damping_ratio.tolist(),
                       "real": m.eigenvalues.real.tolist(), "imag": m.eigenvalues.imag.tolist()}
                      for m in self.modes],
            "flutter": dataclasses.asdict(self.flutter) if self.flutter else None,
            "negative_q_is_continuation": bool(self.vary == "q" and self.values.min() < 0),
        }


def sweep(model: Model, *, vary: str, start: float, stop: float, points: int,
          condition: Optional[FlightCondition] = None,
          progress: Optional[Callable[[int, int], None]] = None) -> SweepResult:
    """p-method sweep with mode tracking; the first damping zero crossing from
    ``start`` is refined by a root solve (not read off the grid)."""
    if vary not in VARIES:
        raise InvalidInput(f"vary = {vary!r}: must be one of {', '.join(VARIES)}")
    if not (isinstance(points, int) and 2 <= points <= MAX_SCAN_POINTS):
        raise InvalidInput(f"--points {points}: must be an integer in [2, {MAX_SCAN_POINTS}]")
    if not (math.isfinite(start) and math.isfinite(stop)) or stop <= start:
        raise InvalidInput(f"--start {start} --stop {stop}: need start < stop")
    cond = condition or model.flight()
    values = np.linspace(start, stop, points)
    eng = model.engine
    if vary == "q":
        lft = eng.dq_lft(cond.speed, start)
        s = _core.p_sweep_q(lft, values.tolist(), progress)
        res = _core.mu_search(lft, start, stop)
        fixed = dict(speed=cond.speed, density=None)
    else:
        if start <= 0:
            raise InvalidInput(f"--start {start}: speeds must be > 0")
        s = _core.p_sweep_speed(eng, cond.density, values.tolist(), progress)
        res = _core.speed_search(eng, cond.density, start, start, stop)
        fixed = dict(speed=None, density=cond.density)
    modes = [ModeTrace(m.label, np.asarray(m.eigenvalues)) for m in s.modes]
    q0 = start if vary == "q" else cond.q
    validity.model_warnings(model)
    validity.mach_not_matched(model, vary)
    if res.upper:
        rho = cond.density if vary == "speed" else 2.0 * res.upper.q / res.upper.speed**2
        validity.incompressible_mach(model, validity.flight_mach(res.upper.speed, rho),
                                     "the first damping zero crossing")
    return SweepResult(model.name, vary, values=values, modes=modes,
                       flutter=res.upper and Instability.from_core(res.upper, q0), **fixed)


@dataclasses.dataclass
class EnvelopeResult:
    model: str
    regime: str
    points: list  # dicts: altitude, density, speed, q, frequency_hz, mach
    speed_range: tuple
    warnings: list = dataclasses.field(default_factory=list)  # {code, message} (validity)

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


def envelope(model: Model, altitudes: Sequence[float], *, speed_range=None,
             progress=None) -> EnvelopeResult:
    """Incompressible flutter envelope: flutter speed (direct root solve in U) per altitude."""
    if model.compressible:
        raise InvalidInput(f"{model.name} has Mach-dependent aerodynamics: use "
                           "asecli.matchpoint.mach_envelope (one line per Mach)")
    altitudes = [float(h) for h in altitudes]
    if not altitudes:
        raise InvalidInput("envelope needs at least one altitude")
    lo, hi = speed_range or (0.5, MAX_DEFAULT_MACH * _core.isa(min(altitudes)).speed_of_sound)
    pts = _core.flutter_envelope(model.engine, altitudes, lo, hi, _core.SearchOptions(), progress)
    out = validity.model_warnings(model)
    beyond = [p for p in pts if p.mach > validity.INCOMPRESSIBLE_MACH_LIMIT]
    if beyond:
        worst = max(beyond, key=lambda p: p.mach)
        out += validity.incompressible_mach(
            model, worst.mach, f"the envelope at {len(beyond)} of {len(pts)} altitudes "
            f"(highest Mach at {worst.altitude:.0f} m)")
    return EnvelopeResult(model.name, model.regime,
                          [dict(altitude=p.altitude, density=p.density, speed=p.speed, q=p.q,
                                frequency_hz=p.frequency_hz, mach=p.mach) for p in pts], (lo, hi),
                          [w.to_dict() for w in out])


def divergence(model: Model) -> Optional[float]:
    """Divergence dynamic pressure [Pa], or None (EA ahead of the aerodynamic centre)."""
    return _core.divergence_q(model.engine)
