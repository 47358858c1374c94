"""Controller files (docs/user-guide.md: JSON): matrices, sample time, signal names, units and
provenance, continuous and Tustin-discretised.

The file is plain JSON (``"format": "asecli-controller"``). Floats are written with
Python's shortest round-trip representation, so a save/load cycle reproduces the
matrices bit for bit; non-finite numbers in the provenance are written as the
strings ``"inf"``, ``"-inf"``, ``"nan"`` to keep the file strict JSON. The
discrete controller is stored as computed, and checked on load against a fresh
Tustin discretisation of the continuous one, so that a hand-edited file with
inconsistent halves is refused.
"""
from __future__ import annotations

import dataclasses
import json
import math
import numbers
from pathlib import Path

import numpy as np

from ..errors import InvalidInput
from .checks import is_finite_number, read_json
from ..defaults import SAMPLE_RATE_HZ

__all__ = ["Controller", "DEFAULT_RATE_HZ", "make_controller", "discretise",
           "synthesis_provenance", "save_controller", "load_controller",
           "controller_from_dict"]

FORMAT = "asecli-controller"
VERSION = 1
DEFAULT_RATE_HZ = SAMPLE_RATE_HZ


@dataclasses.dataclass
class Controller:
    """A controller ready for simulation and export.

    ``continuous`` and ``discrete`` are :class:`control.StateSpace` with the same
    signal names; ``discrete`` is the Tustin discretisation at ``sample_rate_hz``.
    ``input_units`` / ``output_units`` map signal names to unit strings.
    """

    continuous: "object"
    discrete: "object"
    sample_rate_hz: float
    input_units: dict
    output_units: dict
    provenance: dict

    @property
    def name(self) -> str:
        return self.continuous.name

    def __repr__(self) -> str:
        """A readable summary: order, signals with units, sampling."""
        def signals(names, units):
            return ", ".join(f"{s} [{units[s]}]" for s in names)

        return "\n".join([
            f"Controller {self.name!r}: {self.order} state{'' if self.order == 1 else 's'}",
            f"  inputs: {signals(self.inputs, self.input_units)}",
            f"  outputs: {signals(self.outputs, self.output_units)}",
            f"  discrete: Tustin at {self.sample_rate_hz:g} Hz"])

    @property
    def inputs(self) -> list:
        return list(self.continuous.input_labels)

    @property
    def outputs(self) -> list:
        return list(self.continuous.output_labels)

    @property
    def order(self) -> int:
        return self.continuous.nstates

    def poles_above_nyquist_hz(self) -> list:
        """Magnitudes [Hz] of continuous poles above the Nyquist frequency: Tustin
        folds them towards z = -1, so the discrete controller no longer follows the
        continuous one there (fast weight poles should be reduced away first)."""
        return _fast_poles_hz(self.continuous, self.sample_rate_hz)

    def to_dict(self) -> dict:
        K, Kd = self.continuous, self.discrete
        return {
            "format": FORMAT, "version": VERSION, "name": K.name,
            "inputs": [{"name": s, "unit": self.input_units[s]} for s in self.inputs],
            "outputs": [{"name": s, "unit": self.output_units[s]} for s in self.outputs],
            "states": list(K.state_labels),
            "continuous": _matrices_dict(K),
            "discrete": {"sample_rate_hz": self.sample_rate_hz, "dt": Kd.dt,
                         "method": "tustin", **_matrices_dict(Kd)},
            "poles_above_nyquist_hz": self.poles_above_nyquist_hz(),
            "provenance": _jsonable(self.provenance),
        }

    def save(self, path) -> Path:
        return save_controller(self, path)


def _matrices_dict(sys):
    return {k: np.asarray(getattr(sys, k), dtype=float).tolist() for k in "ABCD"}


def _fast_poles_hz(K, rate_hz):
    if not K.nstates:
        return []
    wn, _, _ = K.damp()       # natural frequencies [rad/s] of the poles
    return sorted(float(f) for f in wn / (2 * math.pi) if f > rate_hz / 2)


def _jsonable(value):
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [_jsonable(v) for v in value]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else str(float(value))
    if value is None or isinstance(value, str):
        return value
    raise InvalidInput(f"controller provenance: {value!r} ({type(value).__name__}) is not "
                       "JSON-serialisable")


def discretise(K, sample_rate_hz=DEFAULT_RATE_HZ):
    """Tustin (bilinear) discretisation, names kept."""
    import control as ct

    if not (isinstance(sample_rate_hz, numbers.Real) and math.isfinite(sample_rate_hz)
            and sample_rate_hz > 0):
        raise InvalidInput(f"sample rate {sample_rate_hz!r} Hz: must be > 0")
    return ct.c2d(K, 1.0 / sample_rate_hz, method="tustin", name=K.name)


def _units(names, units, what):
    units = dict(units or {})
    unknown = sorted(set(units) - set(names))
    if unknown:
        raise InvalidInput(f"{what} units given for unknown signals {unknown}; "
                           f"signals are {list(names)}")
    return {s: str(units.get(s, "")) for s in names}


def make_controller(K, *, sample_rate_hz=DEFAULT_RATE_HZ, input_units=None,
                    output_units=None, provenance=None) -> Controller:
    """Wrap a continuous controller: discretise it and attach units and provenance
    (a JSON-ready dict: case, weights, γ, reduction, …; see
    :func:`synthesis_provenance`)."""
    import control as ct

    if not isinstance(K, ct.StateSpace) or not K.isctime(strict=True):
        raise InvalidInput("controller must be a continuous-time control.StateSpace")
    provenance = dict(provenance or {})
    _jsonable(provenance)
    return Controller(K, discretise(K, sample_rate_hz), float(sample_rate_hz),
                      _units(K.input_labels, input_units, "input"),
                      _units(K.output_labels, output_units, "output"), provenance)


def synthesis_provenance(result) -> dict:
    """The record of an :class:`~asecli.synthesis.riccati.HinfResult`,
    :class:`~asecli.synthesis.riccati.H2Result` or :class:`~asecli.synthesis.dk.DKResult` for a
    controller file."""
    from ..synthesis.riccati import H2Result, HinfResult

    if isinstance(result, HinfResult):
        return {"method": "hinf", "gamma": result.gamma, "gamma_bracket": list(result.bracket),
                "gamma_floor": result.floor.value, "gamma_floor_omega": result.floor.omega,
                "closed_loop_hinf_norm": result.check.norm, "sb10ad_calls": len(result.iterations),
                "stop_reason": result.stop_reason, "retried": result.retried,
                "rcond": list(result.rcond), "order": result.controller.nstates,
                "synthesis_time_s": result.time_s}
    from ..synthesis.dk import DKResult

    if isinstance(result, DKResult):
        return {"method": "mu", "mu_peak": result.mu_peak, "mu_lower": result.mu_lower,
                "gamma": result.gamma, "best_iteration": result.best,
                "stop_reason": result.stop_reason, "iterations": result.iterations,
                "dscale_fits": [f.to_dict() for f in result.fits],
                "order": result.controller.nstates, "synthesis_time_s": result.time_s}
    if isinstance(result, H2Result):
        return {"method": "h2", "h2_norm": result.h2_norm, "rcond": list(result.rcond),
                "order": result.controller.nstates, "synthesis_time_s": result.time_s}
    from ..synthesis.mixed import MixedResult

    if isinstance(result, MixedResult):
        return {"method": "mixed", **result.to_dict(), "order": result.controller.nstates}
    raise InvalidInput(f"synthesis_provenance: not a synthesis result: {type(result).__name__}")


def save_controller(controller: Controller, path) -> Path:
    path = Path(path)
    path.write_text(json.dumps(controller.to_dict(), indent=1, allow_nan=False) + "\n")
    return path


def load_controller(path) -> Controller:
    """Read a controller file.

    Raises
    ------
    InvalidInput
        Missing file, malformed JSON, wrong format or version, a missing key,
        matrices of the wrong shape or non-finite, or a discrete half that is not the
        Tustin discretisation of the continuous one; the message names file and key.
    """
    path = Path(path)
    data = read_json(path, "controller")
    return controller_from_dict(data, path)


def controller_from_dict(data, path="controller data") -> Controller:
    """The controller of ``data``, a controller file's parsed JSON (e.g. from
    :meth:`Controller.to_dict`), checked as :func:`load_controller` checks a file;
    ``path`` names the source in the messages."""
    import control as ct

    def get(obj, key, where=""):
        if not isinstance(obj, dict) or key not in obj:
            raise InvalidInput(f"{path}: missing key {where}{key}")
        return obj[key]

    def text(obj, key, where=""):
        v = get(obj, key, where)
        if not isinstance(v, str):
            raise InvalidInput(f"{path}: {where}{key} = {v!r}: must be a string")
        return v

    def signals(key):
        block = get(data, key)
        if not isinstance(block, list):
            raise InvalidInput(f"{path}: {key} must be a list of {{name, unit}} signals")
        names = [text(s, "name", f"{key}[].") for s in block]
        units = {s["name"]: s.get("unit", "") for s in block}
        for name, unit in units.items():
            if not isinstance(unit, str):
                raise InvalidInput(f"{path}: {key}[].unit of {name!r} = {unit!r}: must be a string")
        if len(set(names)) != len(names):
            raise InvalidInput(f"{path}: {key}: signal names {names} repeat")
        return names, units

    def number(obj, key, where):
        v = get(obj, key, where)
        if not is_finite_number(v) or v <= 0:
            raise InvalidInput(f"{path}: {where}{key} = {v!r}: must be a finite number > 0")
        return float(v)

    if not isinstance(data, dict):
        raise InvalidInput(f"{path}: must be a JSON object (an {FORMAT} file)")
    if get(data, "format") != FORMAT or get(data, "version") != VERSION:
        raise InvalidInput(f"{path}: not an {FORMAT} file of version {VERSION} "
                           f"(format {data.get('format')!r}, version {data.get('version')!r})")
    (inputs, input_units), (outputs, output_units) = signals("inputs"), signals("outputs")
    states = get(data, "states")
    if not (isinstance(states, list) and all(isinstance(s, str) for s in states)):
        raise InvalidInput(f"{path}: states must be a list of state names")
    n, m, p = len(states), len(inputs), len(outputs)
    provenance = get(data, "provenance")
    if not isinstance(provenance, dict):
        raise InvalidInput(f"{path}: provenance must be a JSON object")

    def mats(section):
        block = get(data, section)
        out = []
        for key, shape in zip("ABCD", [(n, n), (n, m), (p, n), (p, m)]):
            try:
                M = np.asarray(get(block, key, f"{section}."), dtype=float)
                M = M.reshape(shape) if M.size == shape[0] * shape[1] else None
            except (TypeError, ValueError, OverflowError):  # OverflowError: a huge int
                M = None
            if M is None or not np.all(np.isfinite(M)):
                raise InvalidInput(f"{path}: {section}.{key} must be a finite "
                                   f"{shape[0]}x{shape[1]} matrix")
            out.append(M)
        return out

    names = dict(inputs=inputs, outputs=outputs, states=states, name=text(data, "name"))
    K = ct.ss(*mats("continuous"), 0, **names)
    disc = get(data, "discrete")
    rate = number(disc, "sample_rate_hz", "discrete.")
    dt = number(disc, "dt", "discrete.")
    if get(disc, "method", "discrete.") != "tustin" or not math.isclose(dt, 1.0 / rate, rel_tol=1e-12):
        raise InvalidInput(f"{path}: discrete must be Tustin with dt = 1/sample_rate_hz")
    Kd = ct.ss(*mats("discrete"), dt, **names)
    fresh = discretise(K, rate)
    for key in "ABCD":
        stored, ref = np.asarray(getattr(Kd, key)), np.asarray(getattr(fresh, key))
        if not np.allclose(stored, ref, rtol=1e-8, atol=1e-10 * max(1.0, np.abs(ref).max(initial=0))):
            raise InvalidInput(f"{path}: discrete.{key} is not the Tustin discretisation of "
                               "continuous (file edited by hand?)")
    return Controller(K, Kd, rate, input_units, output_units, dict(provenance))
