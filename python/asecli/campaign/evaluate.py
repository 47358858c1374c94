"""One sample of a campaign: the base model (or a case's plant) with the sample's
dispersed keys applied, run through the campaign's analyses at every flight point, open
loop or closed with the campaign's controller. A pure function of (campaign, index).

The sample's model is built from TOML text (:func:`sample_model_text`), the same text
that ``asecli campaign --sample K --model-out FILE`` writes, so a written sample model is
the model the campaign analysed.
"""
from __future__ import annotations

import json
import math
import tomllib
import warnings

from .sampling import sample_values
from .spec import FREEPLAY

__all__ = ["POINT_COLUMNS", "RESULT_COLUMNS", "LOOP_RESULT_COLUMNS", "result_columns",
           "toml_text", "sample_model_text", "resolve_point", "evaluate_rows",
           "evaluate_sample", "sample_result", "result_rows", "blank_rows"]

# The flight point of a row: (name, type, unit, meaning).
POINT_COLUMNS = (
    ("point", "int", "-", "index of the flight point in [flight] points (0: the one "
     "point of [flight] q)"),
    ("speed", "float", "m/s", "airspeed of the point on the sample's model (null: the "
     "model was refused)"),
    ("density", "float", "kg/m^3", "air density of the point"),
    ("q", "float", "Pa", "dynamic pressure of the point"),
)

# The result columns of each analysis: (name, type, unit, meaning).
RESULT_COLUMNS = {
    "flutter": (
        ("q_flutter", "float", "Pa", "flutter q by the μ-method search from [flight] q "
         "at the model's airspeed: the first boundary above it, or the one below it when "
         "[flight] q is already unstable (null: none in range)"),
        ("flutter_frequency_hz", "float", "Hz", "frequency of that flutter point"),
        ("flutter_below_design", "bool", "-", "[flight] q is at or beyond flutter"),
        ("flutter_speed", "float", "m/s", "flutter speed by the μ-method flutter-speed "
         "iteration at the density of [flight] q (the airspeed varies; the same choice of "
         "boundary as q_flutter)"),
    ),
    "lco": (
        ("lco_amplitude_deg", "float", "deg", "largest stable DF LCO amplitude (pitch "
         "freeplay deflection) at [flight] q (null: no stable LCO)"),
        ("lco_frequency_hz", "float", "Hz", "frequency of that LCO"),
        ("lco_count", "int", "-", "number of stable LCO branches"),
    ),
    "simulate": (
        ("sim_status", "str", "-", "LCO status of the run: lco, decayed, irregular, "
         "growing, not settled"),
        ("sim_amplitude_deg", "float", "deg", "freeplay-deflection amplitude over the last "
         "quarter of the run"),
        ("sim_frequency_hz", "float", "Hz", "frequency of that oscillation"),
        ("sim_max_pitch_deg", "float", "deg", "largest |pitch| of the run"),
        ("sim_diverged", "bool", "-", "the run diverged"),
    ),
}


# Closed-loop campaigns (base.case): the flutter columns are the loop's instability
# limits; lco and simulate keep the open-loop names, computed on the closed loop.
LOOP_RESULT_COLUMNS = {
    "flutter": (
        ("q_flutter", "float", "Pa", "closed loop: the first instability above the point's "
         "q at its airspeed (μ-method on the loop's δq channel; null: none in the searched "
         "range, the one of `asecli case` from the nominal plant)"),
        ("flutter_frequency_hz", "float", "Hz", "closed loop: frequency of that instability"),
        ("flutter_below_design", "bool", "-", "closed loop: unstable at the point's q"),
        ("q_flutter_lower", "float", "Pa", "closed loop: the first instability below the "
         "point's q (null: none in range)"),
    ),
    "lco": (
        ("lco_amplitude_deg", "float", "deg", "closed loop: largest stable DF LCO amplitude "
         "of the spring deflection α − θ at the point (null: no stable LCO)"),
        ("lco_frequency_hz", "float", "Hz", "closed loop: frequency of that LCO"),
        ("lco_count", "int", "-", "closed loop: number of stable LCO branches"),
    ),
    "simulate": tuple((n, kind, unit, "closed loop (discrete controller, no command, "
                       "quantised sensor of seed 1): " + meaning)
                      for n, kind, unit, meaning in RESULT_COLUMNS["simulate"]),
}


def result_columns(campaign) -> list:
    """[(name, type, unit, meaning)] of the results of ``campaign``'s analyses."""
    table = LOOP_RESULT_COLUMNS if campaign.closed_loop else RESULT_COLUMNS
    return [c for a in campaign.analyses for c in table[a]]


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)   # repr round-trips a float exactly
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"model value {v!r} of type {type(v).__name__}")


def toml_text(data: dict) -> str:
    """TOML text of a model file's data (tables of scalars and lists)."""
    lines = [f"{k} = {_toml_value(v)}" for k, v in data.items() if not isinstance(v, dict)]
    for table, values in data.items():
        if isinstance(values, dict):
            lines += ["", f"[{table}]"]
            lines += [f"{k} = {_toml_value(v)}" for k, v in values.items()]
    return "\n".join(lines) + "\n"


def sample_model_text(campaign, k: int, values=None) -> str:
    """The model file (TOML text) of sample ``k``: the base model with the sample's
    dispersed model keys set."""
    values = sample_values(campaign, k) if values is None else values
    data = tomllib.loads(campaign.model_text)
    for key, v in values.items():
        if key != FREEPLAY:
            table, leaf = key.split(".", 1)
            data.setdefault(table, {})[leaf] = v
    return (f"# Sample {k} of campaign {campaign.name!r} (seed {campaign.seed}), from "
            f"{campaign.model_path}\n" + toml_text(data))


def _finite(x):
    return float(x) if x is not None and math.isfinite(x) else None


def _flutter(model, cond) -> dict:
    from ..engine.flutter import flutter

    def boundary(r):
        return r.lower if r.unstable_at_start else r.upper

    r = flutter(model, condition=cond)
    point = boundary(r)
    speed = boundary(flutter(model, vary="speed", condition=cond))
    return {"q_flutter": point.q if point else None,
            "flutter_frequency_hz": point.frequency_hz if point else None,
            "flutter_below_design": bool(r.unstable_at_start),
            "flutter_speed": speed.speed if speed else None}


def _lco(model, cond, q, freeplay) -> dict:
    from ..engine.lco import lco

    stable = [b for b in lco(model, q, freeplay, condition=cond).lco
              if b.stable and b.kind == "lco"]
    top = max(stable, key=lambda b: b.amplitude_deg, default=None)
    return {"lco_amplitude_deg": top.amplitude_deg if top else None,
            "lco_frequency_hz": top.frequency_hz if top else None,
            "lco_count": len(stable)}


def _sim_columns(r) -> dict:
    from ..errors import NumericalError

    if not r.completed:
        raise NumericalError(f"simulate: {r.message}")
    return {"sim_status": r.lco.status if r.lco else None,
            "sim_amplitude_deg": _finite(r.lco.amplitude_deg) if r.lco else None,
            "sim_frequency_hz": _finite(r.lco.frequency_hz) if r.lco else None,
            "sim_max_pitch_deg": _finite(r.max_pitch_deg),
            "sim_diverged": bool(r.diverged)}


def _simulate(model, cond, q, campaign, freeplay) -> dict:
    from ..simulation.simulate import simulate_model

    return _sim_columns(simulate_model(model, q=q, freeplay_deg=freeplay,
                                       t_end=campaign.t_end,
                                       pulse_moment=campaign.pulse_moment,
                                       speed=cond.speed, sensitivity=False))


def _loop_flutter(model, K, cond, q, campaign) -> dict:
    from ..closedloop.analysis import instability_limits

    lo, hi = campaign.loop["q_range"]
    r = instability_limits(model, K, cond.speed, q, (min(lo, q), max(hi, q)))
    return {"q_flutter": r.upper.q if r.upper else None,
            "flutter_frequency_hz": r.upper.frequency_hz if r.upper else None,
            "flutter_below_design": bool(r.unstable_at_design),
            "q_flutter_lower": r.lower.q if r.lower else None}


def _loop_lco(model, K, cond, q, freeplay) -> dict:
    from ..closedloop.analysis import closed_loop_lco

    branches = closed_loop_lco(model, K, cond.speed, q, [freeplay])["lco"][0]["branches"]
    stable = [b for b in branches if b["stable"]]
    top = max(stable, key=lambda b: b["amplitude_deg"], default=None)
    return {"lco_amplitude_deg": top["amplitude_deg"] if top else None,
            "lco_frequency_hz": top["frequency_hz"] if top else None,
            "lco_count": len(stable)}


def _loop_simulate(model, K, cond, q, campaign, freeplay) -> dict:
    from ..simulation.simulate import simulate_loop

    return _sim_columns(simulate_loop(model, K, cond.speed, q, freeplay_deg=freeplay,
                                      t_end=campaign.t_end, command="none",
                                      pulse_moment=campaign.pulse_moment,
                                      sensitivity=False, bandwidth=False))


def resolve_point(model, point, base_speed=None) -> tuple:
    """(model, FlightCondition) of flight point ``point`` on ``model``: altitude/mach by
    the ISA (a compressible model moved to that Mach), speed/density as given, q alone
    at ``base_speed`` (None: the model's airspeed); a q beside the others sets the
    density at their airspeed."""
    if point.altitude is not None:
        cond = model.condition(altitude=point.altitude, mach=point.mach, q=point.q)
        if model.compressible:
            model = model.at_flight(point.altitude, point.mach)
        return model, cond
    if point.speed is not None:
        return model, model.condition(speed=point.speed, density=point.density, q=point.q)
    if base_speed is None:
        return model, model.condition(q=point.q)
    return model, model.condition(speed=base_speed, density=0.0, q=point.q)


def _blank_rows(campaign, k, values) -> list:
    """The rows of sample ``k``, one per flight point, with no results yet."""
    return [{"sample": k, "point": i, "speed": None, "density": None, "q": p.q, **values,
             **{c[0]: None for c in result_columns(campaign)}, "status": "ok",
             "message": ""} for i, p in enumerate(campaign.flight_points)]


def _analyse(row, campaign, model, point, K, freeplay) -> None:
    base_speed = campaign.loop["speed"] if campaign.closed_loop else None
    model, cond = resolve_point(model, point, base_speed)
    # The q as given, not ½ρU² recomputed, so a q-only point analyses exactly that q.
    q = point.q if point.q is not None else cond.q
    row.update(speed=cond.speed, density=cond.density, q=q)
    if K is None:
        if "flutter" in campaign.analyses:
            row.update(_flutter(model, cond))
        if "lco" in campaign.analyses:
            row.update(_lco(model, cond, q, freeplay))
        if "simulate" in campaign.analyses:
            row.update(_simulate(model, cond, q, campaign, freeplay))
        return
    if "flutter" in campaign.analyses:
        row.update(_loop_flutter(model, K, cond, q, campaign))
    if "lco" in campaign.analyses:
        row.update(_loop_lco(model, K, cond, q, freeplay))
    if "simulate" in campaign.analyses:
        row.update(_loop_simulate(model, K, cond, q, campaign, freeplay))


def evaluate_rows(campaign, k: int) -> list:
    """The rows of sample ``k``, one per flight point (see
    :func:`asecli.campaign.evaluate_sample`). Bad input (a draw the model loader
    refuses) or a numerical failure makes a row "failed" with the one-line message (all
    of the sample's rows when its model is refused); the results not computed are null."""
    from .. import _core
    from ..engine.model import Model
    from ..errors import InvalidInput, NumericalError, one_line

    values = sample_values(campaign, k)
    rows = _blank_rows(campaign, k, values)
    faults = (InvalidInput, NumericalError, ArithmeticError)
    with warnings.catch_warnings():
        # Validity warnings are the base model's, reported when the campaign loads.
        warnings.simplefilter("ignore")
        try:
            model = Model(_core.parse_model_data(sample_model_text(campaign, k, values),
                                                 f"{campaign.name} sample {k}"))
            K = None
            if campaign.closed_loop:
                from ..io.controller import controller_from_dict

                K = controller_from_dict(campaign.controller, "campaign controller")
        except faults as e:
            for row in rows:
                row.update(status="failed", message=one_line(e))
            return rows
        freeplay = values.get(FREEPLAY, campaign.freeplay_deg)
        for row, point in zip(rows, campaign.flight_points):
            try:
                _analyse(row, campaign, model, point, K, freeplay)
            except faults as e:
                row.update(status="failed", message=one_line(e))
    return rows


def sample_result(campaign, k: int, rows: list) -> dict:
    """What sample ``k`` reports for its ``rows``: the row itself when the campaign has
    one flight point, else ``{"sample": k, "rows": rows}``."""
    return rows[0] if len(campaign.flight_points) == 1 else {"sample": k, "rows": rows}


def result_rows(result: dict) -> list:
    """The rows of a :func:`sample_result`."""
    return result["rows"] if "rows" in result else [result]


def evaluate_sample(campaign, k: int) -> dict:
    """The result of sample ``k`` (see :func:`asecli.campaign.evaluate_sample`)."""
    return sample_result(campaign, k, evaluate_rows(campaign, k))


def blank_rows(campaign, k: int) -> list:
    """The rows of sample ``k`` with no results (for a task that failed as a whole)."""
    return _blank_rows(campaign, k, sample_values(campaign, k))
