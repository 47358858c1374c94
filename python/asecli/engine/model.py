"""Model files and state-space views of the C++ engine's aeroelastic models.

All physics is assembled in the C++ engine (``asecli._core``); this module only
loads files, resolves the flight point and converts the engine's named-signal
systems to :class:`control.StateSpace` (by :func:`asecli.lti.convert.to_control`,
re-exported here and as ``asecli.to_control``). SI units throughout.
"""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path

from .. import _core
from ..errors import InvalidInput
from ..lti.convert import to_control
from .data import data_dir

__all__ = ["Model", "FlightCondition", "load_model", "to_control"]

@dataclasses.dataclass(frozen=True)
class FlightCondition:
    """Airspeed [m/s], density [kg/m^3] and dynamic pressure [Pa] of an analysis."""

    speed: float
    density: float

    @property
    def q(self) -> float:
        return 0.5 * self.density * self.speed * self.speed  # inf, not OverflowError


class Model:
    """A fin model backed by the C++ engine: a typical section or a ``[beam]``'s modes with
    strip aerodynamics (docs/beam.md).

    Parameters
    ----------
    data : asecli._core.ModelData
        Validated model data, usually from :func:`load_model`.
    """

    def __init__(self, data: "_core.ModelData"):
        if not data.aero.data_dir:
            data.aero.data_dir = str(data_dir("aero"))
        self.data = data
        self.engine = _core.AeroelasticModel(data)

    @property
    def name(self) -> str:
        return self.data.name

    @property
    def is_beam(self) -> bool:
        """Whether the structure is a ``[beam]``'s modes (else the typical section)."""
        return not self.engine.typical_section

    def require_typical_section(self, what: str) -> None:
        """Raise :class:`InvalidInput` naming ``what`` for a ``[beam]`` model (the analyses
        built on the typical section's shaft and pitch spring; the engine refuses them too)."""
        if self.is_beam:
            raise InvalidInput(f"{self.data.source}: {what} needs a typical-section model "
                               "([structure]); this model is a [beam] (flutter, sweep, "
                               "envelope, divergence and matchpoint run on it)")

    def shaft_stiffness(self, what: str) -> float:
        """k_αθ [N m/rad] of the fin on its shaft: the typical section's k_alpha or a
        pivoted beam's k_shaft (docs/beam.md); :class:`InvalidInput` naming ``what`` for a
        clamped beam (a wing has no shaft)."""
        return float(_core.fin_shaft(self.engine, what).stiffness)

    def natural_frequencies_hz(self) -> list:
        """In-vacuo natural frequencies [Hz], ascending: the kept beam modes, or the typical
        section's two coupled modes."""
        return [float(w) / (2.0 * math.pi) for w in self.engine.natural_frequencies()]

    def state_count(self) -> int:
        """States of the aeroelastic model: 2 n structural + the aerodynamic lags (each strip
        has its own, or those of the ``[aero] reduction``)."""
        c = self.flight()
        return int(self.engine.state_space(c.speed, c.density).A.shape[0])

    def finite_span(self) -> dict | None:
        """The ``[aero] finite_span`` correction of a ``[beam]``'s strips (docs/beam.md), None
        when off: ``correction``, the ``aspect_ratio`` it used (given, or from the strips) and
        ``lift_slope_factor`` κ = C_Lα / 2π, the factor on every strip's circulatory forces."""
        return self.engine.finite_span()

    def aero_reduction(self) -> dict | None:
        """The ``[aero] reduction`` of a ``[beam]`` (docs/beam.md), None when off: ``form``,
        ``lags``, ``lag_roots`` (in p̄ = s b / U, b = ``semichord`` [m]), ``k_max``, ``fit_error`` (max over
        [0, k_max] of ‖Q̃(ik) − Q(ik)‖_F / ‖Q(ik)‖_F) and ``fit_error_k`` where it peaks,
        ``states`` and ``unreduced_states`` (the model's, with and without it)."""
        r = self.engine.aero_reduction()
        if r is None:
            return None
        structural = 2 * self.engine.n_dof
        return {"form": r["form"], "lags": len(r["lag_roots"]),
                "lag_roots": [float(b) for b in r["lag_roots"]], "k_max": r["k_max"],
                "semichord": r["semichord"],
                "fit_error": r["fit_error"], "fit_error_k": r["fit_error_k"],
                "states": structural + int(r["lag_states"]),
                "unreduced_states": structural + int(r["unreduced_lag_states"])}

    def __repr__(self) -> str:
        """A readable summary: regime and aerodynamics, flight point, structure (SI)."""
        s, f, c = self.data.structure, self.data.flight, self.flight()
        n = self.state_count()
        where = f"h = {f.altitude:g} m, M {f.mach:g}: " if f.by_altitude else ""
        head = [f"Model {self.name!r}: {self.regime}, {self.aero.description}; {n} states",
                f"  flight point: {where}U = {c.speed:.4g} m/s, ρ = {c.density:.4g} kg/m³, "
                f"q = {c.q:.4g} Pa"]
        hz = ", ".join(f"{x:.4g}" for x in self.natural_frequencies_hz())
        if self.data.modal is not None:
            f = self.data.modal
            return "\n".join(head + [
                f"  modes from {f.path}: {f.root} root, {self.engine.n_dof} modes ({hz} Hz), "
                f"{self.engine.n_strips} strips",
                *([] if self.has_actuator else ["  no [actuator] table: fin-only analyses"]),
                f"  file: {self.data.source}"])
        if self.is_beam:
            b = self.data.beam
            return "\n".join(head + [
                f"  beam: {b.root} root, span {b.span:g} m, {b.elements} elements, "
                f"{b.modes} modes kept ({hz} Hz), {b.strips} strips, damping ratio "
                f"{b.damping_ratio:g}",
                *([] if self.has_actuator else ["  no [actuator] table: fin-only analyses"]),
                f"  file: {self.data.source}"])
        return "\n".join(head + [
            f"  section: b = {s.b:g} m (semichord), span {s.span:g} m, EA a = {s.a:g} "
            f"semichords ({50 * (1 + s.a):.3g} % chord), CG {s.x_cg:g} m aft of the EA",
            f"  mass {s.mass:g} kg (plunging {s.plunge_mass:g} kg), I_α = {s.I_alpha:g} kg m² "
            "about the EA",
            f"  k_h = {s.k_h:g} N/m, k_α = {s.k_alpha:g} N m/rad, c_h = {s.c_h:g} N s/m, "
            f"c_α = {s.c_alpha:g} N m s/rad",
            *[f"  {describe_conversion(c)}" for c in self.converted_inputs()],
            *([] if self.has_actuator else ["  no [actuator] table: fin-only analyses"]),
            f"  file: {self.data.source}"])

    @property
    def has_actuator(self) -> bool:
        """Whether the file has an [actuator] table (the ASE plant needs one)."""
        return self.data.has_actuator

    def converted_inputs(self) -> list:
        """The values the loader derived from convenience keys (``f_h`` -> ``k_h``, ...)
        as JSON-ready dicts ``{key, value, unit, from, input, input_unit}``."""
        return [{"key": c.key, "value": c.value, "unit": c.unit, "from": c.source_key,
                 "input": c.input, "input_unit": c.input_unit} for c in self.data.converted]

    @property
    def regime(self) -> str:
        return self.data.regime

    @property
    def compressible(self) -> bool:
        """Mach-dependent aerodynamics (indicial or piston theory)."""
        return self.data.regime in ("compressible", "piston")

    @property
    def mach(self) -> float:
        """Mach number of the aerodynamics (0 for the incompressible regimes)."""
        return self.engine.mach

    @property
    def aero(self) -> "_core.AeroSelection":
        """Which aerodynamic model is used (source, realisation, fit residuals, warnings)."""
        return self.engine.aero_selection

    @property
    def warnings(self) -> list:
        return list(self.aero.warnings)

    def aero_info(self) -> dict:
        """The aerodynamic model as a JSON-ready dict."""
        a = self.aero
        return {"description": a.description, "source": a.source, "mach": a.mach,
                "realisation": a.realisation, "terms": a.terms,
                "residuals": dict(a.residuals), "warnings": list(a.warnings)}

    def at_flight(self, altitude: float, mach: float) -> "Model":
        """The same fin with its design point moved to (altitude, mach); a compressible
        model reselects its aerodynamics for the new Mach (a Mach-continuous supersonic
        fit refits only its amplitudes: the engine's data carry its exponents)."""
        _positive("mach", mach)
        data = _core.ModelData(self.engine.data)
        data.flight.by_altitude = True
        data.flight.altitude = float(altitude)
        data.flight.mach = float(mach)
        return Model(data)

    def flight(self) -> FlightCondition:
        """The file's design flight point."""
        f = self.data.flight
        return FlightCondition(f.resolved_speed, f.resolved_density)

    def condition(self, *, altitude=None, mach=None, speed=None, density=None, q=None):
        """Resolve command-line style overrides to a :class:`FlightCondition`.

        ``altitude``/``mach`` use the ISA; ``speed``/``density`` are taken as given, one of
        them alone keeping the design point's other (``--vary speed --density 1.225``
        starts at the file's airspeed); ``q`` [Pa] changes only the density at the
        resulting airspeed (the δq convention of docs/user-guide.md (Regimes and their
        validity)).
        """
        base = self.flight()
        if (altitude is None) != (mach is None):
            raise InvalidInput("--altitude and --mach must be given together")
        if altitude is not None and (speed is not None or density is not None):
            raise InvalidInput("give either --altitude/--mach or --speed/--density, not both")
        if (speed is None) != (density is None):
            speed = base.speed if speed is None else speed
            density = base.density if density is None else density
        if altitude is not None:
            _positive("mach", mach)
            atm = _core.isa(float(altitude))
            cond = FlightCondition(mach * atm.speed_of_sound, atm.density)
        elif speed is not None:
            _positive("speed [m/s]", speed)
            _non_negative("density [kg/m^3]", density)
            cond = FlightCondition(float(speed), float(density))
        else:
            cond = base
        if q is not None:
            _non_negative("q [Pa]", q)
            cond = FlightCondition(cond.speed, 2.0 * q / (cond.speed * cond.speed))
        # A product beyond the float range (e.g. --speed 1e300) is a bad input, not a
        # numerical failure of an analysis: refuse it before anything is computed.
        if not (math.isfinite(cond.speed) and math.isfinite(cond.density)
                and math.isfinite(0.5 * cond.density * cond.speed * cond.speed)):
            raise InvalidInput(f"the flight point (speed {cond.speed:g} m/s, density "
                               f"{cond.density:g} kg/m^3) has no finite dynamic pressure")
        return cond

    def state_space(self, speed=None, density=None):
        """AE model at (speed, density) as :class:`control.StateSpace` with named signals.

        Defaults to the design flight point.
        """
        cond = self.flight() if speed is None else FlightCondition(speed, density)
        return to_control(self.engine.state_space(cond.speed, cond.density))

    def dq_lft(self, speed=None, q0=None):
        """The δq LFT (inputs ``w_q_h, w_q_alpha, F_ext, M_ext``; outputs
        ``z_q_h, z_q_alpha, h, alpha, h_dot, alpha_dot``; a beam's ``w_q_eta<k>``, ``f_eta<k>``
        and ``z_q_eta<k>``, ``eta<k>``, ``eta<k>_dot``) as :class:`control.StateSpace`."""
        cond = self.flight()
        speed = cond.speed if speed is None else speed
        q0 = 0.5 * cond.density * speed**2 if q0 is None else q0
        return to_control(self.engine.dq_lft(speed, q0).P)


def describe_conversion(c: dict) -> str:
    """One line for a converted input of :meth:`Model.converted_inputs`."""
    return (f"converted input: {c['key']} = {c['value']:.6g} {c['unit']} from {c['from']} = "
            f"{c['input']:g} {c['input_unit']}")


def _positive(name, value):
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
        raise InvalidInput(f"{name} = {value}: must be > 0")


def _non_negative(name, value):
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
        raise InvalidInput(f"{name} = {value}: must be >= 0")


def load_model(path) -> Model:
    """Load and validate a model TOML file (docs/model-format.md).

    Raises
    ------
    InvalidInput
        Missing file, malformed TOML, unknown/missing key, wrong type or a
        non-physical value; the message names the file and the key.
    """
    path = Path(path)
    if not path.is_file():
        raise InvalidInput(f"{path}: no such model file")
    return Model(_core.load_model_data(str(path)))

