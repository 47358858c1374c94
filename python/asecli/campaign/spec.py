"""The campaign file: its one declared schema (:data:`CAMPAIGN_SCHEMA`, from which
docs/campaign-format.md is generated) and the loader that validates a file against it
before any work starts.

A campaign carries the text of its base model, not only its path, so that a worker on
another machine needs no shared file system, and so that its digest (which keys the
checkpoints) changes when the model file does.
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import tomllib
from pathlib import Path
from typing import Optional

from .. import _core
from ..errors import InvalidInput
from ..io.checks import is_finite_number

__all__ = ["CampaignKey", "CAMPAIGN_SCHEMA", "ANALYSES", "Dispersion", "GridAxis",
           "FlightPoint", "Campaign", "load_campaign", "parameter_unit"]

ANALYSES = ("flutter", "lco", "simulate")
MAX_SAMPLES = 1_000_000
MAX_POINTS = 1000
MAX_AXIS_POINTS = 10_000
FREEPLAY = "freeplay_deg"   # the one dispersed parameter that is not a model-file key


@dataclasses.dataclass(frozen=True)
class CampaignKey:
    """One key of the campaign-file schema."""

    table: str
    key: str
    type: str
    unit: str
    range: str
    requirement: str
    description: str


_PARAM = "disperse.PARAMETER"   # the inline table of one dispersed parameter
_AXIS = "grid.PARAMETER"        # the inline table of one grid axis
_POINT = "flight.points[]"      # one flight point of [flight] points

# The one campaign-file schema: the loader reads nothing it does not declare and
# docs/campaign-format.md is generated from it.
CAMPAIGN_SCHEMA = (
    CampaignKey("campaign", "name", "string", "-", "any text", "required",
                "Name of the campaign, in the report and summary."),
    CampaignKey("campaign", "samples", "integer or \"grid\"", "-",
                f"in 1..{MAX_SAMPLES}, or \"grid\"", "required",
                "Number of Monte Carlo samples (indices 0 .. samples-1); \"grid\": one "
                "sample per point of the Cartesian product of the [grid] axes, sample k "
                "the k-th in row-major order over the axes in file order (the last axis "
                "varies fastest)."),
    CampaignKey("campaign", "seed", "integer", "-", ">= 0", "required",
                "Seed of the campaign: sample k draws from (seed, k) alone, so any sample "
                "can be recomputed by itself."),
    CampaignKey("campaign", "analyses", "list of strings", "-", " | ".join(ANALYSES),
                "required, non-empty", "Analyses of every sample at every flight point: "
                "flutter (μ-method q search from the point's q at its airspeed, and the "
                "flutter speed at its density; with base.case: the closed loop's "
                "instability limits in q at the point's airspeed), lco (describing-function "
                "LCO at the point, open or closed loop), simulate (time-domain run at the "
                "point with freeplay, open or closed loop)."),
    CampaignKey("campaign", "lco_limit_deg", "number", "deg", "> 0", "optional",
                "LCO amplitude limit: the summary estimates P(LCO amplitude > limit)."),
    CampaignKey("base", "model", "string", "path", "an existing model file",
                "one of model or case", "Base model file, relative to the campaign file "
                "(an open-loop campaign)."),
    CampaignKey("base", "case", "integer or string", "-",
                "a bundled case number 1..13 or a case file (relative to the campaign file)",
                "one of model or case",
                "Closed-loop campaign: the case's plant (its model file with the case's "
                "[aero] settings at its design point) is dispersed and closed with the "
                "controller; q-only flight points are at the case's design airspeed."),
    CampaignKey("base", "controller", "string", "path", "an asecli controller file (JSON)",
                "optional with case (default: the case's reduced design, synthesised once "
                "before the samples)",
                "Controller of a closed-loop campaign, relative to the campaign file; its "
                "matrices travel with every task, so workers need no file."),
    CampaignKey("disperse", "PARAMETER", "inline table", "-",
                "a dotted model key (\"structure.k_alpha\") or freeplay_deg",
                "optional (none: every sample is the nominal)",
                "One dispersed parameter; the model key must be a number in the base model "
                "file (its nominal value)."),
    CampaignKey(_PARAM, "normal", "number", "relative (absolute: the key's unit)", "> 0",
                "one of normal or uniform",
                "Normal with σ = normal × nominal (absolute: σ = normal) about the nominal."),
    CampaignKey(_PARAM, "uniform", "number or list of 2 numbers",
                "relative (absolute: the key's unit)", "> 0; [a, b] with a < b",
                "one of normal or uniform",
                "A number r: uniform on nominal × [1 − r, 1 + r] (absolute: nominal ± r). "
                "[a, b]: with scale = true nominal × [a, b], with absolute = true [a, b]."),
    CampaignKey(_PARAM, "scale", "boolean", "-", "true | false", "optional (default false)",
                "uniform = [a, b] are factors on the nominal."),
    CampaignKey(_PARAM, "absolute", "boolean", "-", "true | false",
                "optional (default false)",
                "The numbers are in the key's own unit, not relative to the nominal."),
    CampaignKey("grid", "PARAMETER", "inline table", "-",
                "a dotted model key or freeplay_deg, as in [disperse], not also dispersed",
                "required by samples = \"grid\" (at least one axis); refused otherwise",
                "One grid axis. [disperse] may be given too: each grid point then draws "
                "the dispersed parameters from (seed, k) as a Monte Carlo sample does."),
    CampaignKey(_AXIS, "values", "list of numbers", "relative (scale / absolute as in "
                "[disperse])", f"1..{MAX_AXIS_POINTS} values",
                "one of values or from/to/points",
                "The axis values: relative x gives nominal × (1 + x), scale = true "
                "nominal × x, absolute = true x in the key's unit."),
    CampaignKey(_AXIS, "from", "number", "as values", "finite", "with to and points",
                "First value of an evenly spaced axis (included)."),
    CampaignKey(_AXIS, "to", "number", "as values", "finite", "with from and points",
                "Last value of an evenly spaced axis (included)."),
    CampaignKey(_AXIS, "points", "integer", "-", f"in 2..{MAX_AXIS_POINTS}",
                "with from and to", "Number of evenly spaced values from .. to."),
    CampaignKey(_AXIS, "scale", "boolean", "-", "true | false", "optional (default false)",
                "The values are factors on the nominal."),
    CampaignKey(_AXIS, "absolute", "boolean", "-", "true | false",
                "optional (default false)",
                "The values are in the key's own unit (no nominal needed)."),
    CampaignKey("flight", "q", "number", "Pa", ">= 0",
                "one of q or points (with base.case: optional, default the design q)",
                "Dynamic pressure of a single flight point, at the base's airspeed (the "
                "model's, or the case's design airspeed); the design q of P(q_flutter < q)."),
    CampaignKey("flight", "points", "list of inline tables", "-", f"1..{MAX_POINTS} points",
                "one of q or points",
                "Flight points: every sample is analysed at each, one row per (sample, "
                "point) with the point's index in column point; the summary gives the "
                "probabilities per point and over the envelope (any point)."),
    CampaignKey(_POINT, "q", "number", "Pa", ">= 0",
                "alone, or with speed/density or altitude/mach",
                "Dynamic pressure: alone, at the base's airspeed; with the other keys, it "
                "sets the density at their airspeed."),
    CampaignKey(_POINT, "speed", "number", "m/s", "> 0", "with density",
                "Airspeed, as the model file's [flight] speed."),
    CampaignKey(_POINT, "density", "number", "kg/m^3", ">= 0", "with speed", "Air density."),
    CampaignKey(_POINT, "altitude", "number", "m", "the ISA table's range", "with mach",
                "ISA altitude, as the model file's [flight] altitude."),
    CampaignKey(_POINT, "mach", "number", "-", "> 0", "with altitude",
                "Mach number (the airspeed is mach × the ISA speed of sound; a compressible "
                "model takes its aerodynamics at this Mach)."),
    CampaignKey("flight", FREEPLAY, "number", "deg", "> 0",
                "required by lco and simulate unless freeplay_deg is dispersed absolutely",
                "Nominal freeplay half-width."),
    CampaignKey("simulate", "t_end", "number", "s", "in (0, 60]", "optional (default 2)",
                "Length of each time-domain run."),
    CampaignKey("simulate", "pulse_moment", "number", "N m", "finite",
                "optional (default 1)", "Pitch-moment pulse (10 ms) that starts each run."),
)


@dataclasses.dataclass(frozen=True)
class Dispersion:
    """One dispersed parameter: ``kind`` normal/uniform; ``mode`` relative (fractions of
    the nominal), scale (factors on the nominal) or absolute (the key's unit); normal:
    ``lo`` = σ; uniform: ``[lo, hi]`` (relative/absolute ±r is ``[-r, r]`` about the
    nominal). ``nominal`` is None for an absolute uniform [a, b]."""

    name: str
    kind: str
    mode: str
    lo: float
    hi: float
    nominal: Optional[float]
    centred: bool = False    # uniform ±r about the nominal (relative or absolute)

    def value(self, draw: float) -> float:
        """The parameter for ``draw`` (standard normal for normal, U[0, 1) for uniform)."""
        if self.kind == "normal":
            return (self.nominal * (1.0 + self.lo * draw) if self.mode == "relative"
                    else self.nominal + self.lo * draw)
        x = self.lo + (self.hi - self.lo) * draw
        if self.mode == "scale" or (self.mode == "relative" and self.centred):
            return self.nominal * (x if self.mode == "scale" else 1.0 + x)
        return self.nominal + x if self.centred else x

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


@dataclasses.dataclass(frozen=True)
class GridAxis:
    """One grid axis: its parameter and its values (SI, as the analyses take them)."""

    name: str
    values: tuple


@dataclasses.dataclass(frozen=True)
class FlightPoint:
    """One flight point as given (SI); :func:`asecli.campaign.evaluate.resolve_point`
    turns it into an airspeed and a density on a sample's model."""

    q: Optional[float] = None
    speed: Optional[float] = None
    density: Optional[float] = None
    altitude: Optional[float] = None
    mach: Optional[float] = None

    def to_dict(self) -> dict:
        return {k: v for k, v in dataclasses.asdict(self).items() if v is not None}


@dataclasses.dataclass(frozen=True)
class Campaign:
    """A validated campaign file (SI: q [Pa], t_end [s]; freeplay in degrees as the
    analyses take it)."""

    name: str
    samples: int
    seed: int
    analyses: tuple
    lco_limit_deg: Optional[float]
    model_path: str
    model_text: str
    disperse: tuple
    q: float
    freeplay_deg: Optional[float]
    t_end: float
    pulse_moment: float
    source: str
    grid: tuple = ()          # GridAxis; samples = the product of their lengths
    points: tuple = ()        # FlightPoint; () = the one point of q
    loop: Optional[dict] = None        # closed loop: case, design point, q search range
    controller: Optional[dict] = None  # closed loop: the controller file's data
    case_path: str = ""
    controller_path: str = ""          # "" = the case's design

    @property
    def parameters(self) -> list:
        return [a.name for a in self.grid] + [d.name for d in self.disperse]

    @property
    def flight_points(self) -> tuple:
        """The flight points of every sample (the one of [flight] q when no points)."""
        return self.points or (FlightPoint(q=self.q),)

    @property
    def closed_loop(self) -> bool:
        return self.loop is not None

    def digest(self) -> str:
        """SHA-256 of everything a sample depends on (not the file names)."""
        d = dataclasses.asdict(self)
        for k in ("name", "samples", "source", "model_path", "lco_limit_deg", "case_path",
                  "controller_path"):
            d.pop(k)
        if not d["grid"]:
            d.pop("grid")   # so a Monte Carlo campaign keeps the digest it had
        for k in ("points", "loop", "controller"):
            if not d[k]:
                d.pop(k)
        return hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()


def _closest(key, choices) -> str:
    near = _core.closest_match(key, sorted(choices))
    return f" (did you mean '{near}'?)" if near else ""


def _declared(table) -> set:
    return {k.key for k in CAMPAIGN_SCHEMA if k.table == table}


class _Reader:
    """Typed reads of one table that refuse undeclared keys, naming file and key."""

    def __init__(self, file, table, data, schema_table=None):
        self.file, self.table = file, table
        if not isinstance(data, dict):
            self.fail(f"[{table}] must be a table")
        self.data = data
        declared = _declared(schema_table or table)
        for key in data:
            if key not in declared:
                self.fail(f"unknown key '{key}' in [{table}]" + _closest(key, declared))

    def fail(self, message):
        raise InvalidInput(f"{self.file}: {message}")

    def get(self, key, required=False):
        if key not in self.data:
            if required:
                self.fail(f"{self.table}.{key} is missing")
            return None
        return self.data[key]

    def number(self, key, *, required=False, lo=None, lo_open=False, hi=None, default=None):
        v = self.get(key, required)
        if v is None:
            return default
        bad = (not is_finite_number(v) or (lo is not None and (v <= lo if lo_open else v < lo))
               or (hi is not None and v > hi))
        if bad:
            rng = "" if lo is None else (f" > {lo:g}" if lo_open else f" >= {lo:g}")
            rng += "" if hi is None else f" and <= {hi:g}"
            self.fail(f"{self.table}.{key} = {v!r}: must be a finite number{rng}")
        return float(v)


def load_campaign(path) -> Campaign:
    """Read and validate the campaign file ``path`` (docs/campaign-format.md).

    Raises
    ------
    InvalidInput
        Unreadable TOML, a missing, unknown or misspelt key, a bad value; the message
        names the file and the key.
    """
    path = Path(path)
    if not path.is_file():
        raise InvalidInput(f"{path}: no such campaign file")
    try:
        raw = tomllib.loads(path.read_text())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
        raise InvalidInput(f"{path}: not valid TOML: {e}") from None
    tables = ("campaign", "base", "disperse", "grid", "flight", "simulate")
    for key in raw:
        if key not in tables:
            raise InvalidInput(f"{path}: unknown table [{key}]" + _closest(key, tables))
    for t in ("campaign", "base"):
        if t not in raw:
            raise InvalidInput(f"{path}: table [{t}] is missing")
    c = _Reader(path, "campaign", raw["campaign"])
    name = c.get("name", True)
    if not isinstance(name, str):
        c.fail(f"campaign.name = {name!r}: must be a string")
    samples = c.get("samples", True)
    is_grid = samples == "grid"
    if not is_grid and not (isinstance(samples, int) and not isinstance(samples, bool)
                            and 1 <= samples <= MAX_SAMPLES):
        c.fail(f"campaign.samples = {samples!r}: must be an integer in 1..{MAX_SAMPLES} "
               "or \"grid\"")
    seed = c.get("seed", True)
    if not (isinstance(seed, int) and not isinstance(seed, bool) and seed >= 0):
        c.fail(f"campaign.seed = {seed!r}: must be an integer >= 0")
    analyses = c.get("analyses", True)
    if (not isinstance(analyses, list) or not analyses
            or not all(isinstance(a, str) for a in analyses)):
        c.fail(f"campaign.analyses = {analyses!r}: must be a non-empty list of "
               f"{', '.join(ANALYSES)}")
    for a in analyses:
        if a not in ANALYSES:
            c.fail(f"campaign.analyses: unknown analysis {a!r}" + _closest(a, ANALYSES))
    analyses = tuple(a for a in ANALYSES if a in analyses)   # canonical order, no repeats
    limit = c.number("lco_limit_deg", lo=0, lo_open=True)

    b = _Reader(path, "base", raw["base"])
    if (b.get("model") is None) == (b.get("case") is None):
        b.fail("give exactly one of base.model (open loop) or base.case (closed loop)")
    if b.get("controller") is not None and b.get("case") is None:
        b.fail("base.controller needs base.case (the loop it closes)")
    case = None
    if b.get("case") is not None:
        case = _load_case(b, path)
        model_path, model_text = case.model_path, _case_model_text(case)
    else:
        model = b.get("model")
        if not isinstance(model, str):
            b.fail(f"base.model = {model!r}: must be a string (a model file path)")
        model_path = (path.parent / model).resolve()
        if not model_path.is_file():
            b.fail(f"base.model = {model!r}: no such model file ({model_path})")
        model_text = model_path.read_text()
        try:
            _core.parse_model_data(model_text, str(model_path))
        except ValueError as e:
            b.fail(f"base.model = {model!r}: {e}")
    model_raw = tomllib.loads(model_text)

    if "flight" not in raw and case is None:
        raise InvalidInput(f"{path}: table [flight] is missing")
    f = _Reader(path, "flight", raw.get("flight", {}))
    if f.get("q") is not None and f.get("points") is not None:
        f.fail("flight.q and flight.points exclude each other (give q as a point)")
    q = f.number("q", lo=0)
    points = ()
    if f.get("points") is not None:
        points = _points(path, f.get("points"))
    elif q is None:
        if case is None:
            f.fail("flight.q is missing (or give flight.points)")
        q = case.design.q
    freeplay = f.number(FREEPLAY, lo=0, lo_open=True)

    d = raw.get("disperse", {})
    if not isinstance(d, dict):
        raise InvalidInput(f"{path}: [disperse] must be a table")
    disperse = tuple(_dispersion(path, key, spec, model_raw, freeplay)
                     for key, spec in d.items())
    grid = _grid(path, raw.get("grid"), is_grid, model_raw, freeplay,
                 {x.name for x in disperse})
    if is_grid:
        samples = math.prod(len(a.values) for a in grid)
        if samples > MAX_SAMPLES:
            raise InvalidInput(f"{path}: [grid]: {samples} grid points; at most "
                               f"{MAX_SAMPLES}")
    needs_gap = any(a in analyses for a in ("lco", "simulate"))
    gap_free = (any(x.name == FREEPLAY and x.nominal is None for x in disperse)
                or any(a.name == FREEPLAY for a in grid))
    if needs_gap and freeplay is None and not gap_free:
        f.fail(f"flight.{FREEPLAY} is missing (required by lco and simulate unless "
               f"{FREEPLAY} is dispersed with absolute = true or is a grid axis)")

    s = _Reader(path, "simulate", raw.get("simulate", {}))
    t_end = s.number("t_end", lo=0, lo_open=True, hi=60.0, default=2.0)
    pulse = s.number("pulse_moment", default=1.0)
    _check_points(path, points, model_text, model_path, case)
    loop = controller = None
    controller_path = ""
    if case is not None:
        # Last: the only slow steps (an open-loop search; perhaps a synthesis), once
        # every key has been checked.
        controller_path, controller = _controller(b, path, case)
        loop = _loop_data(case)
    return Campaign(name, samples, seed, analyses, limit, str(model_path), model_text,
                    disperse, q, freeplay, t_end, pulse, str(path.resolve()), grid, points,
                    loop, controller, str(case.path.resolve()) if case else "",
                    controller_path)


def _load_case(b, path):
    from ..io.cases import case_file, load_case

    v = b.get("case")
    if isinstance(v, bool) or not isinstance(v, (int, str)):
        b.fail(f"base.case = {v!r}: must be a case number or a case file path")
    try:
        where = v if isinstance(v, int) or v.isdigit() else str(path.parent / v)
        return load_case(case_file(where))
    except InvalidInput as e:
        b.fail(f"base.case = {v!r}: {e}")


def _case_model_text(case) -> str:
    """The model file of ``case``'s plant as TOML text: its model file with the case's
    [aero] settings and its design point as the [flight] table."""
    from .evaluate import toml_text

    data = tomllib.loads(Path(case.model_path).read_text())
    raw = tomllib.loads(Path(case.path).read_text())
    if raw.get("aero"):
        data.setdefault("aero", {}).update(raw["aero"])
    data["flight"] = {"altitude": case.design.altitude, "mach": case.design.mach}
    return toml_text(data)


def _controller(b, path, case) -> tuple:
    """(path or "", the controller's data) of a closed-loop campaign; the data holds
    the matrices and signals only, so that a fresh synthesis of the same design keys
    the same checkpoints."""
    from ..closedloop.analysis import check_signals
    from ..io.controller import load_controller

    v = b.get("controller")
    if v is None:
        from ..synthesis.design import design_controller

        K, source = design_controller(case).reduced, ""
    else:
        if not isinstance(v, str):
            b.fail(f"base.controller = {v!r}: must be a string (a controller file path)")
        source = str((path.parent / v).resolve())
        try:
            K = load_controller(source)
            check_signals(K)
        except InvalidInput as e:
            b.fail(f"base.controller = {v!r}: {e}")
    data = K.to_dict()
    data["provenance"] = {}
    return source, data


def _loop_data(case) -> dict:
    """The closed loop's fixed data: the case, its design point and the q range of the
    instability search (the one `asecli case` uses, from the nominal plant)."""
    from ..closedloop.standard import default_q_range, open_loop_flutter

    upper = open_loop_flutter(case)["upper"]
    lo, hi = default_q_range(case, upper["q"] if upper else None)
    d = case.design
    return {"case": case.number if case.number is not None else case.path.stem,
            "speed": d.speed, "density": d.density, "q": d.q, "q_range": [lo, hi]}


def _points(path, points) -> tuple:
    if not (isinstance(points, list) and 1 <= len(points) <= MAX_POINTS):
        raise InvalidInput(f"{path}: flight.points must be a list of 1..{MAX_POINTS} "
                           "inline tables")
    out = []
    for i, p in enumerate(points):
        r = _Reader(path, f"flight.points[{i}]", p, schema_table=_POINT)
        given = {k: r.number(k) for k in ("q", "speed", "density", "altitude", "mach")}
        for a, b in (("speed", "density"), ("altitude", "mach")):
            if (given[a] is None) != (given[b] is None):
                r.fail(f"flight.points[{i}]: {a} and {b} go together")
        if given["speed"] is not None and given["altitude"] is not None:
            r.fail(f"flight.points[{i}]: give speed/density or altitude/mach, not both")
        if all(v is None for v in given.values()):
            r.fail(f"flight.points[{i}]: give q, speed/density or altitude/mach")
        if given["q"] is not None and given["q"] < 0:
            r.fail(f"flight.points[{i}].q = {given['q']!r}: must be >= 0")
        out.append(FlightPoint(**given))
    return tuple(out)


def _check_points(path, points, model_text, model_path, case) -> None:
    """Resolve every flight point on the base model, so that a bad one (a Mach <= 0,
    an altitude outside the ISA table) is refused before any work."""
    if not points:
        return
    import warnings

    from ..engine.model import Model
    from .evaluate import resolve_point

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model = Model(_core.parse_model_data(model_text, str(model_path)))
    speed = case.design.speed if case is not None else None
    for i, p in enumerate(points):
        try:
            resolve_point(model, p, speed)
        except (InvalidInput, ValueError) as e:
            raise InvalidInput(f"{path}: flight.points[{i}]: {e}") from None


def _grid(path, table, is_grid, model_raw, freeplay, dispersed) -> tuple:
    if table is None:
        if is_grid:
            raise InvalidInput(f"{path}: campaign.samples = \"grid\" needs a [grid] table "
                               "of axes")
        return ()
    if not is_grid:
        raise InvalidInput(f"{path}: [grid] needs campaign.samples = \"grid\"")
    if not isinstance(table, dict) or not table:
        raise InvalidInput(f"{path}: [grid] must be a table of at least one axis")
    axes = []
    for key, spec in table.items():
        if key in dispersed:
            raise InvalidInput(f'{path}: grid."{key}": also in [disperse]; a parameter is '
                               "either a grid axis or dispersed")
        axes.append(_axis(path, key, spec, model_raw, freeplay))
    return tuple(axes)


def _nominal(fail, key, model_raw, freeplay):
    """The nominal value of parameter ``key`` (None when the base does not set it)."""
    if key == FREEPLAY:
        return freeplay
    keys = _model_keys()
    if key not in keys:
        fail("not a model-file key" + _closest(key, list(keys) + [FREEPLAY]))
    if keys[key] != "number":
        fail(f"a {keys[key]} key cannot be dispersed (numbers only)")
    table, leaf = key.split(".", 1)
    nominal = model_raw.get(table, {}).get(leaf)
    if nominal is not None and not is_finite_number(nominal):
        fail(f"the base model's value {nominal!r} is not a number")
    return nominal


def _flags(r, fail) -> tuple:
    """(scale, absolute) of a [disperse] or [grid] entry: booleans, not both."""
    scale, absolute = r.get("scale") or False, r.get("absolute") or False
    for flag, v in (("scale", scale), ("absolute", absolute)):
        if not isinstance(v, bool):
            fail(f"{flag} = {v!r}: must be true or false")
    if scale and absolute:
        fail("scale and absolute exclude each other")
    return scale, absolute


def _axis(path, key, spec, model_raw, freeplay) -> GridAxis:
    where = f'grid."{key}"'

    def fail(msg):
        raise InvalidInput(f"{path}: {where}: {msg}")

    nominal = _nominal(fail, key, model_raw, freeplay)
    if not isinstance(spec, dict):
        fail("must be an inline table such as { values = [-0.1, 0, 0.1] }")
    r = _Reader(path, where, spec, schema_table=_AXIS)
    scale, absolute = _flags(r, fail)
    ranged = [k for k in ("from", "to", "points") if k in spec]
    if ("values" in spec) == bool(ranged):
        fail("give either values or from, to and points")
    if "values" in spec:
        v = spec["values"]
        if not (isinstance(v, list) and 1 <= len(v) <= MAX_AXIS_POINTS
                and all(map(is_finite_number, v))):
            fail(f"values = {v!r}: must be a list of 1..{MAX_AXIS_POINTS} finite numbers")
        xs = [float(x) for x in v]
    else:
        if len(ranged) != 3:
            fail("from, to and points go together")
        lo, hi = r.number("from"), r.number("to")
        n = spec["points"]
        if not (isinstance(n, int) and not isinstance(n, bool)
                and 2 <= n <= MAX_AXIS_POINTS):
            fail(f"points = {n!r}: must be an integer in 2..{MAX_AXIS_POINTS}")
        xs = [lo + (hi - lo) * i / (n - 1) for i in range(n)]
    if not absolute and nominal is None:
        fail("no nominal value: " + ("give flight.freeplay_deg" if key == FREEPLAY else
                                     "the key is not in the base model file")
             + " (or absolute = true)")
    if absolute:
        values = xs
    elif scale:
        values = [nominal * x for x in xs]
    else:
        values = [nominal * (1.0 + x) for x in xs]
    return GridAxis(key, tuple(float(x) for x in values))


def parameter_unit(name: str) -> str:
    """The unit of dispersed parameter ``name`` (the model schema's, or deg)."""
    if name == FREEPLAY:
        return "deg"
    table, leaf = name.split(".", 1)
    return next((k.unit for k in _core.model_schema().keys
                 if k.table == table and k.key == leaf), "-")


def _model_keys() -> dict:
    """{"table.key": type} of the engine's model-file schema."""
    return {f"{k.table}.{k.key}": k.type for k in _core.model_schema().keys}


def _dispersion(path, key, spec, model_raw, freeplay) -> Dispersion:
    where = f'disperse."{key}"'

    def fail(msg):
        raise InvalidInput(f"{path}: {where}: {msg}")

    nominal = _nominal(fail, key, model_raw, freeplay)
    if not isinstance(spec, dict):
        fail("must be an inline table such as { normal = 0.05 }")
    r = _Reader(path, where, spec, schema_table=_PARAM)
    scale, absolute = _flags(r, fail)
    if ("normal" in spec) == ("uniform" in spec):
        fail("give exactly one of normal or uniform")
    mode = "absolute" if absolute else ("scale" if scale else "relative")
    if "normal" in spec:
        sigma = r.number("normal", lo=0, lo_open=True)
        if scale:
            fail("normal takes a relative (default) or absolute σ, not scale")
        x = Dispersion(key, "normal", mode, sigma, sigma, nominal)
    else:
        u = spec["uniform"]
        if is_finite_number(u):
            width = r.number("uniform", lo=0, lo_open=True)
            if scale:
                fail("uniform = r is ± r about the nominal; scale needs uniform = [a, b]")
            x = Dispersion(key, "uniform", mode, -width, width, nominal, centred=True)
        elif isinstance(u, list) and len(u) == 2 and all(map(is_finite_number, u)) and u[0] < u[1]:
            if mode == "relative":
                fail("uniform = [a, b] needs scale = true (factors on the nominal) or "
                     "absolute = true (the key's unit)")
            x = Dispersion(key, "uniform", mode, float(u[0]), float(u[1]),
                           None if absolute else nominal)
        else:
            fail(f"uniform = {u!r}: must be a number r > 0 or a list [a, b] with a < b")
    if x.nominal is None and not (x.kind == "uniform" and x.mode == "absolute"
                                  and not x.centred):
        fail("no nominal value: " + ("give flight.freeplay_deg" if key == FREEPLAY else
                                     "the key is not in the base model file"))
    return x
