"""Design of a gain schedule (docs/scheduling.md): the case's H∞ design repeated at each
design point of a constant-altitude flight line, with a reduced dynamic-pressure
uncertainty range per point, brought to the common realisation of
:mod:`asecli.scheduling.schedule`.

Each design point is the case file with overrides (the same validation as the case):
``design.mach`` moved to U(q)/a at the case's altitude, and for the q-method
``method.q_dist_Pa`` with W_q2's gains scaled by q_dist/q_dist_case (gain =
q_dist·1.5·max|z_q|, as the q_dist study does); W_q1 and every other weight are kept, so
the case's own design point with its own q_dist reproduces the case's design.
"""
from __future__ import annotations

import dataclasses
import math
from typing import Optional, Sequence

import numpy as np

from ..errors import InvalidInput
from ..io.cases import Case, load_case
from ..synthesis.design import INPUT_UNITS, OUTPUT_UNITS, Design, design_controller
from .schedule import FlightLine, ScheduledController, check_blendable

__all__ = ["PointDesign", "default_q_dists", "point_case", "design_schedule",
           "Q_DIST_OVERLAP"]

# Default q_dist of a design point: this fraction of its longer gap to a neighbouring
# point (capped at the case's q_dist), so that neighbouring ranges overlap: every q
# between two points lies in the nearer design's range, the middle half of the gap in both.
Q_DIST_OVERLAP = 0.75


@dataclasses.dataclass
class PointDesign:
    """One design point: its case (with overrides), design and q_dist [Pa] (None for
    methods without a δq channel)."""

    q: float
    case: Case
    design: Design
    q_dist: Optional[float]

    def record(self) -> dict:
        r = self.design.result
        return {"q": self.case.design.q, "speed": self.case.design.speed,
                "mach": self.case.design.mach, "q_dist": self.q_dist,
                "gamma": getattr(r, "gamma", None),
                "weighted_norm_reduced": (self.design.reduced_norm
                                          if math.isfinite(self.design.reduced_norm) else None),
                "reduced_loop_stable": self.design.reduced_stable,
                "full_states": self.design.full.order, "reduced_states": self.design.reduced.order}


def _check_points(points) -> np.ndarray:
    q = np.asarray([float(x) for x in points])
    if q.size < 2:
        raise InvalidInput(f"--points: give at least two design points (got {q.size})")
    if not np.all(np.isfinite(q)) or np.any(q <= 0):
        raise InvalidInput(f"--points {list(points)}: dynamic pressures must be finite and "
                           "> 0 Pa")
    if np.any(np.diff(q) <= 0):
        raise InvalidInput(f"--points {list(points)}: must be strictly increasing")
    return q


def default_q_dists(q: np.ndarray, case_q_dist: float) -> list:
    """Q_DIST_OVERLAP of each point's longer gap to a neighbour, capped at the case's."""
    gaps = np.diff(q)
    longer = np.maximum(np.r_[gaps[:1], gaps], np.r_[gaps, gaps[-1:]])
    return [float(min(case_q_dist, Q_DIST_OVERLAP * g)) for g in longer]


def point_case(case: Case, line: FlightLine, q: float, q_dist: Optional[float]) -> Case:
    """The case moved to ``q`` on ``line`` (and to ``q_dist`` for the q-method)."""
    U = line.speed(q)
    over = {"design.mach": U / line.speed_of_sound, "design.label": f"q = {q:.1f} Pa",
            "design.q_source_Pa": None}
    if case.method == "q":
        f = q_dist / case.q_dist
        over.update({"method.q_dist_Pa": float(q_dist),
                     "weights.W_q2.g_plunge_N": _dc(case.weights["W_q2_h"]) * f,
                     "weights.W_q2.g_pitch_Nm": _dc(case.weights["W_q2_alpha"]) * f})
    return load_case(case.path, over)


def _dc(w) -> float:
    return float(abs(w(0.0)))


def design_schedule(case: Case, points: Sequence[float],
                    q_dists: Optional[Sequence[float]] = None, *, timeout: float = 300.0,
                    progress=None):
    """Design the case at each q of ``points`` [Pa] on its constant-altitude line.

    ``q_dists`` [Pa]: one per point, one for all, or None for :func:`default_q_dists`
    (q-method only). Returns (list of PointDesign, ScheduledController).

    Raises
    ------
    InvalidInput
        Fewer than two points, points not increasing or not > 0, q_dist given for a
        method without a δq channel, or a compressible (Mach-dependent) case.
    NumericalError
        A synthesis fails, or a design's reduced controller is unstable (an idle design
        of the blend would grow without bound).
    """
    say = progress or (lambda msg: None)
    if case.model.compressible:
        raise InvalidInput(f"{case.path.name}: the {case.model.regime} aerodynamics depend on "
                           "Mach; scheduling in q along a constant-altitude line needs "
                           "Mach-independent aerodynamics (incompressible, quasi-steady, steady). "
                           "Mach scheduling for Models 2/3 is not implemented")
    if case.synthesis != "hinf":
        raise InvalidInput(f"{case.path.name}: synthesis {case.synthesis!r}; the schedule is "
                           "built from H∞ designs (synthesis.type = \"hinf\")")
    q = _check_points(points)
    line = FlightLine.at(case.design.altitude)
    if case.method == "q":
        if q_dists is None:
            dists = default_q_dists(q, case.q_dist)
        else:
            dists = [float(x) for x in q_dists]
            if len(dists) == 1:
                dists = dists * q.size
            if len(dists) != q.size or not all(math.isfinite(x) and x > 0 for x in dists):
                raise InvalidInput(f"--q-dist {list(q_dists)}: one value > 0 Pa, or one per "
                                   f"design point ({q.size})")
    else:
        if q_dists is not None:
            raise InvalidInput(f"--q-dist: the {case.method}-method has no δq channel")
        dists = [None] * q.size
    designs = []
    for k, (qk, qd) in enumerate(zip(q, dists)):
        c = point_case(case, line, qk, qd)
        say(f"design point {k + 1}/{q.size}: q = {qk:.1f} Pa, U = {c.design.speed:.3f} m/s"
            + (f", q_dist = {qd:.1f} Pa" if qd is not None else ""))
        d = design_controller(c, timeout=timeout)
        check_blendable(d.reduced.continuous.A, c.design.q)  # before designing the rest
        designs.append(PointDesign(float(qk), c, d, qd))
    records = [d.record() for d in designs]
    K0 = designs[0].design.reduced
    sched = ScheduledController(
        line, np.asarray([d.case.design.q for d in designs]),
        [tuple(np.asarray(getattr(d.design.reduced.continuous, k), dtype=float) for k in "ABCD")
         for d in designs],
        inputs=list(K0.inputs), outputs=list(K0.outputs), input_units=dict(INPUT_UNITS),
        output_units=dict(OUTPUT_UNITS), points=records, sample_rate_hz=K0.sample_rate_hz,
        provenance={"case": case.number, "case_file": str(case.path), "title": case.title,
                    "method": case.method, "reduction": case.reduction,
                    "reduced_order": case.reduced_order})
    return designs, sched
