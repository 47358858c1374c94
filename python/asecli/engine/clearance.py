"""Flutter clearance of a p-method sweep (docs/user-guide.md: Flutter clearance).

Damping is presented as the structural-damping coefficient ``g = 2ζ`` of each tracked
mode, ζ = −Re λ/|λ|, so **g > 0 is stable** and flutter is where g falls through zero:
the sign of the damping coefficient in MIL-A-8870C §3.1.1, whose requirements are the
defaults here:

* flutter margin: no flutter up to ``margin_speed`` (1.15) × the limit speed, i.e. a 15 %
  margin in equivalent airspeed; at fixed airspeed (a sweep in q) the same margin in
  dynamic pressure is ``margin_q`` = 1.15² ≈ 1.32;
* damping: g ≥ ``g_required`` (0.03) for every oscillatory mode at all swept points up
  to the limit.

Real (non-oscillatory) roots, the aerodynamic lags, carry no damping coefficient and are
left out of the damping check.
"""
from __future__ import annotations

import dataclasses
import math
from typing import Optional

import numpy as np

from ..defaults import (CLEARANCE_G_REQUIRED as G_REQUIRED,
                        CLEARANCE_MARGIN_Q as MARGIN_Q, CLEARANCE_MARGIN_SPEED as MARGIN_SPEED)
from ..errors import InvalidInput
from .flutter import SweepResult

__all__ = ["Criterion", "clearance", "structural_damping"]
# A root with |Im λ| below this fraction of |λ| is real (an aerodynamic lag, a static
# branch): no damping coefficient.
OSCILLATORY = 1e-6


@dataclasses.dataclass(frozen=True)
class Criterion:
    margin_speed: float = MARGIN_SPEED
    margin_q: float = MARGIN_Q
    g_required: float = G_REQUIRED

    def check(self) -> None:
        for name, v in (("--margin-speed", self.margin_speed), ("--margin-q", self.margin_q)):
            if not (math.isfinite(v) and v >= 1.0):
                raise InvalidInput(f"{name} {v}: must be a factor >= 1")
        if not (math.isfinite(self.g_required) and 0.0 <= self.g_required < 2.0):
            raise InvalidInput(f"--g-required {self.g_required}: must be in [0, 2)")


def structural_damping(eigenvalues) -> np.ndarray:
    """g = 2ζ = −2 Re λ/|λ| of each eigenvalue (g > 0 stable; 0 at λ = 0)."""
    lam = np.asarray(eigenvalues)
    mag = np.abs(lam)
    return np.where(mag > 0, -2.0 * lam.real / np.where(mag > 0, mag, 1.0), 0.0)


def _oscillatory(lam) -> np.ndarray:
    return np.abs(lam.imag) > OSCILLATORY * np.abs(lam)


def clearance(result: SweepResult, limit: float, criterion: Optional[Criterion] = None) -> dict:
    """Pass/fail of the flutter-clearance ``criterion`` for a sweep ``result`` with the
    limit ``limit`` of the swept quantity (q [Pa] or speed [m/s]): the JSON of
    ``"clearance"`` (docs/user-guide.md: Flutter clearance)."""
    c = criterion or Criterion()
    c.check()
    x = result.values
    unit = "Pa" if result.vary == "q" else "m/s"
    if not (math.isfinite(limit) and x[0] <= limit <= x[-1]):
        raise InvalidInput(f"limit {limit:g} {unit} must lie in the swept range "
                           f"[{x[0]:g}, {x[-1]:g}] {unit}")
    margin = c.margin_q if result.vary == "q" else c.margin_speed
    key = "q" if result.vary == "q" else "speed"
    required = margin * limit
    fl = result.flutter
    x_flutter = None if fl is None else (fl.q if key == "q" else fl.speed)
    reasons = []
    if x_flutter is not None and x_flutter < required:
        reasons.append(f"flutter at {key} = {x_flutter:.6g} {unit} is below {margin:g} × the "
                       f"limit = {required:.6g} {unit}")
    elif x_flutter is None and x[-1] < required:
        reasons.append(f"the sweep stops at {key} = {x[-1]:.6g} {unit}, below {margin:g} × "
                       f"the limit = {required:.6g} {unit}: extend --stop to show the margin")
    below = x <= limit
    worst = None
    for m in result.modes:
        lam = m.eigenvalues[below]
        osc = _oscillatory(lam)
        if not osc.any():
            continue
        g = structural_damping(lam)[osc]
        i = int(np.argmin(g))
        if worst is None or g[i] < worst["g"]:
            worst = {"g": float(g[i]), "mode": m.label, key: float(x[below][osc][i])}
    if worst is not None and worst["g"] < c.g_required:
        reasons.append(f"mode {worst['mode']} has g = {worst['g']:.4f} < {c.g_required:g} at "
                       f"{key} = {worst[key]:.6g} {unit} (at or below the limit)")
    return {"criterion": {"margin_speed": c.margin_speed, "margin_q": c.margin_q,
                          "g_required": c.g_required, "applies_to": key,
                          "source": "MIL-A-8870C 3.1.1"},
            f"limit_{key}": float(limit), f"required_flutter_{key}": float(required),
            f"flutter_{key}": x_flutter,
            "min_g_below_limit": None if worst is None else worst["g"],
            "min_g_mode": None if worst is None else worst["mode"],
            f"min_g_at_{key}": None if worst is None else worst[key],
            "pass": not reasons, "reasons": reasons}
