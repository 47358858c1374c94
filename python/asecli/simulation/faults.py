"""Timed sensor and actuator faults of the simulator (docs/simulation.md: Faults).

A fault is active for ``start <= t < end`` [s] (``end`` = inf: permanent). Values are in
the units of the Python and CLI edge: the hold period [s], the bias and the noise-burst
RMS [deg], the torque-constant factor [-]; :meth:`FaultSpec.to_engine` converts them to
the engine's SI (``asecli._core.Fault``, radians).

Sensor faults (on the encoder reading the controller sees, ``alpha_meas``):
``stuck``, ``hold`` (period), ``dropout`` (reads 0), ``bias`` (deg), ``noise_burst``
(RMS deg, from the encoder's seeded generator). Actuator faults: ``current_loss``,
``stuck_current``, ``torque_constant`` (factor on k_T), ``jammed_shaft``.

The CLI form is ``KIND:START[:END]`` for the kinds without a value and
``KIND:START[:END]:VALUE`` for those with one (``END`` may be ``inf``), e.g.
``current_loss:0.5``, ``stuck:0.2:0.4``, ``bias:0.5:0.1`` (0.1° from 0.5 s on),
``torque_constant:1:2:0.7``.
"""
from __future__ import annotations

import dataclasses
import math

from .. import _core
from ..errors import InvalidInput

__all__ = ["FaultSpec", "parse_fault", "fault_specs", "FAULT_KINDS", "SENSOR_FAULTS",
           "ACTUATOR_FAULTS", "FAULT_VALUES"]

SENSOR_FAULTS = ("stuck", "hold", "dropout", "bias", "noise_burst")
ACTUATOR_FAULTS = ("current_loss", "stuck_current", "torque_constant", "jammed_shaft")
FAULT_KINDS = SENSOR_FAULTS + ACTUATOR_FAULTS
# The kinds that take a value: its meaning and edge unit.
FAULT_VALUES = {"hold": "period [s]", "bias": "bias [deg]", "noise_burst": "RMS [deg]",
                "torque_constant": "k_T factor"}
_DEG_VALUES = ("bias", "noise_burst")


@dataclasses.dataclass(frozen=True)
class FaultSpec:
    """One timed fault: ``kind`` (:data:`FAULT_KINDS`), ``start`` and ``end`` [s] (end
    inf = permanent), ``value`` in the edge unit of :data:`FAULT_VALUES` (0 for the
    kinds without one). Checked on construction (InvalidInput naming the fault)."""
    kind: str
    start: float
    end: float = math.inf
    value: float = 0.0

    def __post_init__(self):
        name = f"fault {self.kind!r}"
        if self.kind not in FAULT_KINDS:
            raise InvalidInput(f"{name}: kind must be one of {', '.join(FAULT_KINDS)}")
        for field in ("start", "end", "value"):
            v = getattr(self, field)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or math.isnan(v):
                raise InvalidInput(f"{name}: {field} = {v!r} is not a number")
            object.__setattr__(self, field, float(v))
        if not (math.isfinite(self.start) and self.start >= 0):
            raise InvalidInput(f"{name}: start {self.start:g} s must be finite and >= 0")
        if not self.end > self.start:
            raise InvalidInput(f"{name}: end {self.end:g} s must be after start "
                               f"{self.start:g} s (inf = permanent)")
        v = self.value
        if self.kind not in FAULT_VALUES:
            if v != 0:
                raise InvalidInput(f"{name}: {self.kind} takes no value")
        elif not math.isfinite(v):
            raise InvalidInput(f"{name}: {FAULT_VALUES[self.kind]} {v:g} must be finite")
        elif self.kind == "hold" and not v > 0:
            raise InvalidInput(f"{name}: hold period {v:g} s must be > 0")
        elif self.kind in ("noise_burst", "torque_constant") and v < 0:
            raise InvalidInput(f"{name}: {FAULT_VALUES[self.kind]} {v:g} must be >= 0")

    @property
    def is_sensor(self) -> bool:
        return self.kind in SENSOR_FAULTS

    def label(self) -> str:
        """The CLI form of this fault."""
        parts = [str(self.kind), f"{self.start:g}"]
        if self.end != math.inf or self.kind in FAULT_VALUES:
            parts.append(f"{self.end:g}")
        if self.kind in FAULT_VALUES:
            parts.append(f"{self.value:g}")
        return ":".join(parts)

    def to_engine(self) -> "_core.Fault":
        """The engine's fault (SI: the bias and RMS in radians)."""
        v = math.radians(self.value) if self.kind in _DEG_VALUES else self.value
        return _core.Fault(self.kind, self.start, self.end, v)

    def to_dict(self) -> dict:
        return {"kind": self.kind, "start_s": self.start,
                "end_s": None if self.end == math.inf else self.end,
                "value": self.value if self.kind in FAULT_VALUES else None,
                "value_unit": FAULT_VALUES.get(self.kind)}


def parse_fault(text: str) -> FaultSpec:
    """A fault from the CLI form ``KIND:START[:END]`` or ``KIND:START[:END]:VALUE`` (the
    kinds of :data:`FAULT_VALUES` need the value; ``END`` may be ``inf``)."""
    parts = str(text).strip().split(":")
    kind = parts[0]
    if kind not in FAULT_KINDS:
        raise InvalidInput(f"fault {text!r}: kind {kind!r} must be one of "
                           f"{', '.join(FAULT_KINDS)}")
    takes = kind in FAULT_VALUES
    lo, hi = (3, 4) if takes else (2, 3)
    if not lo <= len(parts) <= hi:
        form = f"{kind}:START[:END]" + (":VALUE" if takes else "")
        raise InvalidInput(f"fault {text!r}: expected {form}"
                           + (f" (VALUE: {FAULT_VALUES[kind]})" if takes else ""))
    try:
        nums = [float(p) for p in parts[1:]]
    except ValueError:
        raise InvalidInput(f"fault {text!r}: START, END and VALUE must be numbers") from None
    value = nums.pop() if takes else 0.0
    start = nums[0]
    end = nums[1] if len(nums) > 1 else math.inf
    try:
        return FaultSpec(kind, start, end, value)
    except InvalidInput as e:  # named by the text as given, not the kind alone
        raise InvalidInput(f"fault {text!r}: {str(e).split(': ', 1)[1]}") from None


def fault_specs(faults) -> list:
    """:class:`FaultSpec` list of ``faults``: FaultSpecs, CLI strings or dicts with the
    fields of :class:`FaultSpec`."""
    if faults is None:
        return []
    if isinstance(faults, (str, FaultSpec, dict)):
        faults = [faults]
    out = []
    for f in faults:
        if isinstance(f, FaultSpec):
            out.append(f)
        elif isinstance(f, str):
            out.append(parse_fault(f))
        elif isinstance(f, dict):
            try:
                out.append(FaultSpec(**f))
            except TypeError as e:
                raise InvalidInput(f"fault {f!r}: {e}") from None
        else:
            raise InvalidInput(f"fault {f!r}: give a FaultSpec, a KIND:START[:END][:VALUE] "
                               "string or a dict")
    return out
