"""Verification of a gain schedule against the case's single robust design
(docs/scheduling.md: Verification).

- Frozen points: on a grid between (and at) the design points of the flight line, each
  controller frozen at that q closed with the unweighted ASE plant at (U(q), q):
  stability (spectral abscissa), the nominal H∞ performance ‖T(d → e)‖∞ of the case's
  performance channel (d_F, d_M, d_n, d_cmd → e_per, e_act, the case's weights; the δq
  channel is left out because at a frozen, known q there is no q uncertainty), the
  command bandwidth θ_cmd → α (−3 dB) and the peak |z_q| after a 1° command step.
- Instability limits along the line: below the first and above the last design point
  the schedule holds its end design, whose stability boundaries in airspeed at the
  line's altitude the engine's closed-loop envelope search finds; in between, the grid.
- Trajectory: q(t) ramped linearly at constant altitude; the harness steps
  ``Loop::Plant`` with the exact integrator, sets the flight condition as the
  simulator's own schedule does (every 10 ms, the value at the middle of the interval),
  and evaluates the controller at every 2500 Hz sample as the engine's discrete
  controller does: encoder quantisation of α, Tustin matrices, current saturation. The
  scheduled controller's bank (every design running) has its outputs blended at the
  trajectory's q(t_k) at each sample.
- Mach × altitude (compressible cases): the frozen grid over both variables with the
  engine's aerodynamics at each Mach, the limits along each design Mach line (the
  engine's closed-loop Mach-line search), constant-Mach altitude ramps through the same
  harness, and accelerations across Mach in Mach segments (a new simulator per segment
  continued from the previous state; docs/scheduling.md: Mach segments).
"""
from __future__ import annotations

import math
from typing import Callable

import numpy as np

from .. import _core
from ..closedloop import analysis as an
from ..defaults import SIM_DIVERGED_PITCH_DEG
from ..errors import InvalidInput, NumericalError
from ..io.cases import Case
from ..io.controller import Controller
from ..lti.abscissa import spectral_abscissa
from ..lti.convert import to_control
from ..lti.norms import hinf_norm
from ..simulation.simulate import SCHEDULE_UPDATE_S
# _step_peaks: the refined exact step-response peak that defines max|z_q| (reused).
from ..synthesis.plant import _step_peaks, generalised_plant
from ..synthesis.riccati import closed_loop
from .envelope import altitude_at_q, isa_point
from .schedule import BlendedBank, FlightLine, ScheduledController

__all__ = ["frozen_point", "frozen_grid", "grid_q", "line_limits", "trajectory_schedule",
           "Stepper", "run_trajectory", "ENVELOPE_POINTS", "frozen_envelope_grid",
           "mach_line_limits", "altitude_trajectory_schedule", "run_altitude_trajectory",
           "mach_trajectory_schedule", "run_mach_trajectory"]

DEG = math.pi / 180.0
# Airspeeds of the envelope scan along the line (sign changes of the spectral abscissa
# between them are refined by bisection).
ENVELOPE_POINTS = 400
# Loops with a controller pole near -1e5 1/s beside a structural mode decaying at 0.2 1/s
# that the command hardly excites (compressible cases; Model 1's g-method: 2.6e7 samples
# of 34 states): modes below this share of the z_q step response set neither its time
# step nor its horizon (synthesis.plant._step_peaks).
ZQ_SIGNIFICANCE = 1e-3


def grid_q(q_nodes, per_interval: int) -> np.ndarray:
    """The design points and ``per_interval`` evenly spaced points inside each interval."""
    if per_interval < 0:
        raise InvalidInput(f"--grid {per_interval}: must be >= 0")
    out = [q_nodes[0]]
    for a, b in zip(q_nodes[:-1], q_nodes[1:]):
        out += list(np.linspace(a, b, per_interval + 2)[1:])
    out[-1] = q_nodes[-1]
    return np.asarray(out, dtype=float)


def frozen_point(case: Case, controller: Controller, speed: float, q: float,
                 model=None, zq_significance=ZQ_SIGNIFICANCE) -> dict:
    """Closed-loop measures of ``controller`` frozen at (``speed``, ``q``): stability,
    spectral abscissa [1/s], nominal performance H∞ norm, −3 dB command bandwidth [Hz]
    and peak |z_q| after a 1° command step (plunge [N/Pa], pitch [N m/Pa]). ``model``:
    the plant's model (default the case's; a compressible case's at another Mach);
    ``zq_significance``: passed to the step-peak routine (modes below it do not set the
    sampling, see ``synthesis.plant._step_peaks``)."""
    model = case.model if model is None else model
    lft = an.controller_loop(model, controller, speed, q)
    P = to_control(lft.P)
    A = np.asarray(P.A)
    abscissa = float(spectral_abscissa(A))
    K_poles = np.linalg.eigvals(np.asarray(controller.continuous.A))
    row = {"q": float(q), "speed": float(speed), "stable": bool(abscissa < 0),
           "abscissa": abscissa, "controller_stable": bool(np.all(K_poles.real < 0)),
           "performance_hinf": None, "bandwidth_hz": None, "z_q_plunge_per_deg": None,
           "z_q_pitch_per_deg": None}
    if not row["stable"]:
        return row
    gp = generalised_plant(model, speed, q, case.method, case.weights)
    cl = closed_loop(gp.P, controller.continuous, gp.n_meas, gp.n_ctrl)
    perf = gp.channels[-1]
    ins, outs = list(cl.input_labels), list(cl.output_labels)
    sub = cl[[outs.index(o) for o in perf.outputs], [ins.index(i) for i in perf.inputs]]
    row["performance_hinf"] = float(hinf_norm(sub))
    row["bandwidth_hz"] = an.command_response(model, controller, speed, q).bandwidth_hz
    j = list(P.input_labels).index("theta_cmd")
    rows = [list(P.output_labels).index(s) for s in ("z_q_h", "z_q_alpha")]
    (zh, _), (za, _) = _step_peaks(A, np.asarray(P.B)[:, j], np.asarray(P.C)[rows],
                                   np.asarray(P.D)[rows, j], significance=zq_significance)
    row["z_q_plunge_per_deg"], row["z_q_pitch_per_deg"] = zh * DEG, za * DEG
    return row


def frozen_grid(case: Case, sched: ScheduledController, single: Controller, qs,
                progress=None) -> list:
    """:func:`frozen_point` of the scheduled controller (frozen at each q) and of the
    single design at every q of ``qs`` on the schedule's flight line."""
    rows = []
    for k, q in enumerate(qs):
        U = sched.line.speed(q)
        rows.append({"q": float(q), "speed": U, "mach": sched.line.mach(q),
                     "design_point": bool(np.any(sched.q == q)),
                     "scheduled": frozen_point(case, sched.controller(q), U, q),
                     "single": frozen_point(case, single, U, q)})
        if progress:
            progress(k + 1, len(qs))
    return rows


def frozen_envelope_grid(case: Case, sched, single: Controller, machs, altitudes,
                         progress=None) -> list:
    """:func:`frozen_point` of the Mach × altitude schedule frozen at each (M, h) of
    ``machs`` × ``altitudes`` [m] and of the single design, the plant at U = M a(h),
    q = ½ρ(h)U² with the engine's aerodynamics at M (``aero``: which realisation)."""
    rows, nodes, n = [], set(sched.nodes), len(machs) * len(altitudes)
    for m in machs:
        model = case.model.at_flight(float(altitudes[0]), float(m))
        for h in altitudes:
            pt = isa_point(m, h)
            x = (float(m), float(h))
            rows.append({**pt, "aero": model.aero.description, "design_point": x in nodes,
                         **{who: frozen_point(case, K, pt["speed"], pt["q"], model)
                            for who, K in (("scheduled", sched.controller(x)),
                                           ("single", single))}})
            if progress:
                progress(len(rows), n)
    return rows


def _mach_line(case: Case, controller: Controller, mach: float, top: float, bottom: float):
    """Stability boundaries of ``controller`` on the Mach line from altitude ``top`` down
    to ``bottom`` [m] (``becomes`` for decreasing altitude) and whether it is unstable at
    ``top``."""
    hs = np.linspace(top, bottom, ENVELOPE_POINTS // 4)
    line = an.closed_loop_mach_lines(case.model, controller, [mach], hs)[0]
    return line["boundaries"], bool(line["unstable_at_top"])


def _unstable_at(case: Case, controller: Controller, mach: float, altitude: float) -> bool:
    pt = isa_point(mach, altitude)
    lft = an.controller_loop(case.model.at_flight(altitude, mach), controller, pt["speed"],
                             pt["q"])
    return not spectral_abscissa(np.asarray(to_control(lft.P).A)) < 0


def mach_line_limits(case: Case, low: Controller, high: Controller, mach: float,
                     h_lo: float, h_hi: float, q_factor: float) -> dict:
    """First instabilities at ``mach`` below altitude ``h_lo`` (higher q) with ``low``
    and above ``h_hi`` (lower q) with ``high``, each frozen (the schedule holds its end
    designs outside its altitude nodes). Searched down to the altitude of ``q_factor``
    times q(M, h_lo) and up to that of q(M, h_hi)/``q_factor`` (clipped to the ISA
    table). Returns {"mach", "below", "above": {altitude, speed, q} or None (stable over
    the searched part), "unstable_at_start": {"below", "above"}, "searched": [bottom,
    top] [m]}."""
    bottom = altitude_at_q(mach, q_factor * isa_point(mach, h_lo)["q"])
    top = altitude_at_q(mach, isa_point(mach, h_hi)["q"] / q_factor)
    down, unstable_lo = _mach_line(case, low, mach, h_lo, bottom)
    below = (None if unstable_lo else
             next((b for b in down if b["becomes"] == "unstable"), None))
    up, _ = _mach_line(case, high, mach, top, h_hi)
    # Ascending from h_hi, the first instability is the lowest boundary of the downward
    # scan (where, going down, the loop becomes stable).
    unstable_hi = _unstable_at(case, high, mach, h_hi)
    above = up[-1] if up and not unstable_hi else None

    def keep(b):
        return None if b is None else {k: b[k] for k in ("altitude", "speed", "q")}

    return {"mach": float(mach), "below": keep(below), "above": keep(above),
            "unstable_at_start": {"below": unstable_lo, "above": unstable_hi},
            "searched": [float(bottom), float(top)]}


def altitude_trajectory_schedule(mach: float, h0: float, h1: float, t_end: float,
                                 interval: float = SCHEDULE_UPDATE_S) -> "_core.FlightSchedule":
    """Altitude ramped linearly from ``h0`` to ``h1`` [m] over ``t_end`` [s] at constant
    ``mach``: a FlightSchedule tabulated every ``interval`` with U = M a(h), ρ(h) and the
    Mach column constant (the compressible model's own Mach, which the simulator keeps)."""
    return _isa_schedule(t_end, interval, lambda t: (mach, h0 + (h1 - h0) * t / t_end))


def mach_trajectory_schedule(altitude: float, m0: float, m1: float, t_end: float,
                             interval: float = SCHEDULE_UPDATE_S) -> "_core.FlightSchedule":
    """Mach ramped linearly from ``m0`` to ``m1`` over ``t_end`` [s] at constant
    ``altitude`` [m], tabulated every ``interval`` (U = M a(h), ρ(h), the Mach column
    M(t): the harness runs it in Mach segments, :func:`run_mach_trajectory`)."""
    return _isa_schedule(t_end, interval, lambda t: (m0 + (m1 - m0) * t / t_end, altitude))


def _isa_schedule(t_end, interval, point_of_t):
    """The FlightSchedule of the ISA points (Mach, altitude) = ``point_of_t(t)``."""
    if not (math.isfinite(t_end) and t_end > 0):
        raise InvalidInput(f"--t-end {t_end}: must be > 0 s")
    n = max(1, int(math.ceil(t_end / interval)))
    t = np.linspace(0.0, t_end, n + 1)
    pts = [isa_point(*point_of_t(tk)) for tk in t]
    fs = _core.FlightSchedule()
    fs.t = t.tolist()
    fs.speed = [p["speed"] for p in pts]
    fs.density = [p["density"] for p in pts]
    fs.mach = [p["mach"] for p in pts]
    fs.update_interval = interval
    return fs


def run_altitude_trajectory(case: Case, controller, mach: float, h0: float, h1: float,
                            t_end: float, *, command_deg: float = 1.0,
                            command_hz: float = 2.0) -> dict:
    """``controller`` (a Mach × altitude schedule, evaluated at (M, h(t_k)) at every
    sample, or a fixed Controller) along the constant-Mach altitude ramp ``h0`` → ``h1``
    [m] in ``t_end`` [s], the plant the engine's at ``mach`` with (U, ρ) set every 10 ms
    (:func:`altitude_trajectory_schedule`); histories (``altitude``, ``q`` per sample)
    and the metrics of :func:`trajectory_metrics`."""
    fs = altitude_trajectory_schedule(mach, h0, h1, t_end)
    model = case.model.at_flight(float(h0), float(mach))

    def x_of_t(t):
        return (float(mach), h0 + (h1 - h0) * min(t, t_end) / t_end)

    h = _fly(case, controller, fs, t_end, x_of_t, command_deg, command_hz, model=model)
    return _isa_history(h, case)


# Least terms per function of the accelerations' Mach-continuous fit. With three shared
# exponents over M 1.2-2.0 (Model 3) φ_c and φ_cM miss the frequency tolerance and φ_cq
# meets it only with the frequency rows weighted 30 (time residual 0.60 against the
# per-Mach fits' <= 5e-4); with four every function meets it at weight 1-3 with time
# residuals within the per-Mach fits' range (docs/user-guide.md: A fit continuous in Mach).
CONTINUOUS_FIT_TERMS = 4


def mach_continuous_model(model, m0: float, m1: float):
    """The model the Mach-varying runs M ``m0`` → ``m1`` fly (docs/scheduling.md: Mach
    segments): where the engine fits the supersonic-linear functions at each Mach (fits
    whose exponents jump between local optima in Mach, so lag states carried across Mach
    segments would not correspond), the same fin with the fit continuous in Mach over
    [m0, m1] ([aero] fit = "mach-continuous": exponents shared, amplitudes per Mach);
    any other model (tables, generic subsonic, already continuous) as it is."""
    probe = model.at_flight(model.data.flight.altitude, m0)
    if not (probe.aero.source == "supersonic-linear" and probe.aero.realisation == "fit"):
        return model
    data = _core.ModelData(model.engine.data)
    data.aero.fit = "mach-continuous"
    data.aero.fit_terms = max(data.aero.fit_terms, CONTINUOUS_FIT_TERMS)
    data.aero.fit_mach_min, data.aero.fit_mach_max = float(m0), float(m1)
    data.flight.mach = float(m0)
    return type(model)(data)


def run_mach_trajectory(case: Case, controller, altitude: float, m0: float, m1: float,
                        t_end: float, segments: int, *, command_deg: float = 1.0,
                        command_hz: float = 2.0, model_at=None) -> dict:
    """``controller`` along the Mach ramp ``m0`` → ``m1`` in ``t_end`` [s] at constant
    ``altitude`` [m] (docs/scheduling.md: Mach segments): U(t) = M(t) a(h) set every
    10 ms as at constant Mach, the aerodynamic realisation piecewise constant in
    ``segments`` equal time segments, each the engine's at the segment's middle Mach and
    continued from the previous one's state (:meth:`Stepper._switch`); the schedule
    evaluated at the true (M(t_k), h) every sample. Histories and metrics as
    :func:`run_altitude_trajectory`. ``model_at(altitude, mach)``: the models
    (default ``case.model.at_flight``; a caller running several controllers may memoise
    it)."""
    if segments < 1:
        raise InvalidInput(f"Mach segments {segments}: must be >= 1")
    fs = mach_trajectory_schedule(altitude, m0, m1, t_end)

    def mach(t):
        return m0 + (m1 - m0) * min(t, t_end) / t_end

    seg = t_end / segments
    model_at = model_at or case.model.at_flight
    models = [model_at(float(altitude), mach((k + 0.5) * seg)) for k in range(segments)]
    h = _fly(case, controller, fs, t_end, lambda t: (mach(t), float(altitude)), command_deg,
             command_hz, model=models[0], segments=[(k * seg, models[k])
                                                   for k in range(1, segments)])
    return _isa_history(h, case)


def _isa_history(h: dict, case: Case) -> dict:
    h["mach"], h["altitude"] = h["x"][:, 0], h["x"][:, 1]
    h["q"] = np.array([isa_point(m, a)["q"] for m, a in zip(h["mach"], h["altitude"])])
    return {**h, **trajectory_metrics(h, case)}


def _line_boundaries(case: Case, controller: Controller, line: FlightLine, q_max: float):
    return an.closed_loop_envelope(case.model, controller, [line.altitude], q_max,
                                   points=ENVELOPE_POINTS)[0]


def line_limits(case: Case, low: Controller, high: Controller, q_lo: float, q_hi: float,
                line: FlightLine, q_max: float) -> dict:
    """First instabilities along ``line`` below ``q_lo`` with ``low`` and above ``q_hi``
    with ``high`` (each frozen): {"lower", "upper": {q, speed, becomes} or None,
    "searched": [q at 0.5 m/s, q_max]} (None: stable over the searched part)."""
    below = _line_boundaries(case, low, line, q_max)
    above = below if high is low else _line_boundaries(case, high, line, q_max)
    lower = [b for b in below["boundaries"] if b["q"] < q_lo]
    upper = [b for b in above["boundaries"] if b["q"] > q_hi]
    lo_speed = below["speed_range"][0]
    return {"lower": lower[-1] if lower else None, "upper": upper[0] if upper else None,
            "searched": [0.5 * line.density * lo_speed ** 2, float(q_max)],
            "unstable_at_lowest_speed": bool(below["unstable_at_start"] and not lower)}


def trajectory_schedule(line: FlightLine, q0: float, q1: float, t_end: float,
                        interval: float = SCHEDULE_UPDATE_S) -> "_core.FlightSchedule":
    """q ramped linearly from ``q0`` to ``q1`` [Pa] over ``t_end`` [s] at the line's
    altitude, as a FlightSchedule tabulated every ``interval`` (its linear interpolation
    of U between rows then follows U = √(2q/ρ) to O(interval²))."""
    if not (math.isfinite(t_end) and t_end > 0):
        raise InvalidInput(f"--t-end {t_end}: must be > 0 s")
    if not (q0 > 0 and q1 > 0 and math.isfinite(q0) and math.isfinite(q1)):
        raise InvalidInput(f"trajectory q from {q0} to {q1} Pa: must be finite and > 0")
    n = max(1, int(math.ceil(t_end / interval)))
    t = np.linspace(0.0, t_end, n + 1)
    q = q0 + (q1 - q0) * t / t_end
    fs = _core.FlightSchedule()
    fs.t = t.tolist()
    fs.speed = [line.speed(x) for x in q]
    fs.density = [line.density] * len(t)
    fs.mach = [line.mach(x) for x in q]
    fs.update_interval = interval
    return fs


def _at(fs, t: float):
    """(U, ρ) of the schedule at ``t``: the linear interpolation of FlightSchedule::at."""
    ts = fs.t
    return float(np.interp(t, ts, fs.speed)), float(np.interp(t, ts, fs.density))


class Stepper:
    """The engine's discrete-controller loop in the harness: ``Loop::Plant`` (exact
    integrator) stepped sample by sample, the controller evaluated in Python.

    ``discrete(x)`` returns the controller's Tustin (A, B, C, D) at the scheduling
    variable x (the dynamic pressure q, or (Mach, altitude)); ``model`` is the plant's
    (default the case's). Per sample t_k (as ``ase::sim`` does in ``Loop::ClosedLoop``):
    the flight condition is updated when an update instant is due; the encoder reading is
    α(t_k) rounded to the LSB (std::round, no noise); the output i = C x + D w and the
    state x ← A x + B w with w = (θ_cmd(t_k), α_meas); the current sat(i) is held until
    t_{k+1}. :meth:`run` can continue on other models (Mach segments, see there).
    """

    def __init__(self, case: Case, speed: float, q: float, sample_rate_hz: float,
                 discrete: Callable, inputs, schedule=None, model=None):
        self.model = case.model if model is None else model
        self.sim = self._simulator(self.model, speed, q, sample_rate_hz)
        self._done = []  # histories of the simulators switched away from
        self.dt = 1.0 / float(sample_rate_hz)
        self.discrete, self.inputs, self.schedule = discrete, list(inputs), schedule
        act = self.model.engine.data.actuator
        self.i_max = act.T_peak / act.k_T
        self.lsb = self.model.engine.data.sensor.resolution

    def _quantise(self, a: float) -> float:
        n = a / self.lsb
        return self.lsb * math.copysign(math.floor(abs(n) + 0.5), n)  # std::round

    @staticmethod
    def _simulator(model, speed, q, sample_rate_hz, x0=None):
        o = _core.SimOptions()
        o.loop = _core.Loop.plant
        o.integrator = _core.Integrator.exact
        o.speed, o.q = float(speed), float(q)
        o.output_rate = float(sample_rate_hz)
        o.sensor.quantise = False  # the harness quantises its own sample (below)
        if x0 is not None:
            o.x0 = np.asarray(x0, dtype=float)
        o.validate()
        sim = _core.Simulator(model.engine, o)
        sim.prepare()
        return sim

    def _switch(self, model) -> None:
        """Continue on ``model`` (the realisation at another Mach): a new simulator
        started at the current time and flight condition from the current state, every
        state by name, the aerodynamic lag states carried over as they are although
        their exponents are now the new Mach's (docs/scheduling.md: Mach segments)."""
        old = self.sim
        U = float(old.speed)
        new = self._simulator(model, U, 0.5 * float(old.density) * U * U, 1.0 / self.dt,
                              old.state())
        if list(new.state_names()) != list(old.state_names()):
            raise NumericalError(f"Mach segment at t = {old.time:g} s: the realisation at "
                                 f"M {model.mach:g} has other states ({new.state_names()}) "
                                 f"than the previous one ({old.state_names()})")
        new.set_time(old.time)
        self._done.append(old.history())
        self.sim, self.model = new, model

    def run(self, t_end: float, command: Callable, x_of_t: Callable, segments=()) -> dict:
        """Step to ``t_end`` [s] with command θ_cmd = ``command(t)`` [rad]; the
        controller at ``x_of_t(t)`` (its scheduling variable, recorded as ``"x"``).
        ``segments``: (t_start [s], model) in increasing time; from the first sample at
        or after t_start the plant continues on that model (:meth:`_switch`). Returns SI
        histories on the sample grid."""
        dt = self.dt
        ia, ic = self.sim.output_index("alpha"), self.sim.input_index("current")
        pending = list(segments)
        n_steps = int(round(t_end / dt))
        x = None
        cmd = np.zeros(n_steps + 1)
        xs = [None] * (n_steps + 1)
        update, du = 0, None
        if self.schedule is not None:
            du = self.schedule.update_interval
        for k in range(n_steps):
            t = k * dt
            while pending and pending[0][0] <= t * (1 + 1e-14) + 1e-14:
                self._switch(pending.pop(0)[1])
            sim = self.sim
            if du is not None and update * du <= t * (1 + 1e-14) + 1e-14:
                U, rho = _at(self.schedule, (update + 0.5) * du)
                sim.set_flight(U, rho)
                update += 1
            xs[k] = x_of_t(t)
            Ad, Bd, Cd, Dd = self.discrete(xs[k])
            if x is None:
                x = np.zeros(Ad.shape[0])
            c = command(t)
            meas = self._quantise(sim.output(ia))
            w = np.array([c if s == "theta_cmd" else meas for s in self.inputs])
            i = float(Cd[0] @ x + Dd[0] @ w)
            x = Ad @ x + Bd @ w
            if not math.isfinite(i):
                raise NumericalError(f"scheduled loop: controller output not finite at t = {t:g} s")
            sim.set_input(ic, min(self.i_max, max(-self.i_max, i)))
            sim.advance_to((k + 1) * dt)
            cmd[k] = c
        cmd[-1], xs[-1] = command(n_steps * dt), x_of_t(n_steps * dt)
        out = {key: [] for key in ("t", "alpha", "current", "z_q_h", "z_q_alpha")}
        for h in self._done + [self.sim.history()]:
            t = np.asarray(h.t)
            # a simulator continued at t_s records t_s again: keep the first one
            keep = t > out["t"][-1][-1] if out["t"] else np.ones(t.size, bool)
            for key in out:
                out[key].append(np.asarray(getattr(h, key))[keep])
        return {**{key: np.concatenate(v) for key, v in out.items()}, "command": cmd,
                "x": np.asarray(xs, dtype=float), "i_max": self.i_max}


def _fixed(controller: Controller):
    Kd = controller.discrete
    mats = tuple(np.atleast_2d(np.asarray(M, dtype=float)) for M in (Kd.A, Kd.B, Kd.C, Kd.D))
    return lambda q: mats


def run_trajectory(case: Case, controller, fs, t_end: float, *, command_deg: float = 1.0,
                   command_hz: float = 2.0) -> dict:
    """``controller`` (a ScheduledController or a fixed Controller) along the flight
    schedule ``fs`` with a sine command of ``command_deg`` at ``command_hz``; the
    histories and the metrics (RMS of α − θ_ref with θ_ref the case's W_model response
    to the command, peaks of |α|, |z_q|, |i| and the saturated fraction)."""

    def q_of_t(t):
        U, rho = _at(fs, t)
        return 0.5 * rho * U * U

    h = _fly(case, controller, fs, t_end, q_of_t, command_deg, command_hz)
    h["q"] = h["x"]
    return {**h, **trajectory_metrics(h, case)}


def _fly(case: Case, controller, fs, t_end, x_of_t, command_deg, command_hz, model=None,
         segments=()):
    """The harness run of ``controller`` (a schedule, evaluated at ``x_of_t(t)``, or a
    fixed Controller) along ``fs`` with the sine command (``segments``: Stepper.run)."""
    amp = command_deg * DEG
    discrete = (controller.discrete if isinstance(controller, BlendedBank)
                else _fixed(controller))
    U0, rho0 = _at(fs, 0.5 * fs.update_interval)
    stepper = Stepper(case, U0, 0.5 * rho0 * U0 * U0, controller.sample_rate_hz, discrete,
                      controller.inputs, fs, model=model)
    return stepper.run(t_end, lambda t: amp * math.sin(2 * math.pi * command_hz * t), x_of_t,
                       segments)


def theta_ref(case: Case, t, command):
    """W_model's response to the sampled command (held between samples)."""
    from scipy.signal import dlsim

    import control as ct

    Wd = ct.c2d(ct.ss(case.weights["W_model"]), float(t[1] - t[0]), method="zoh")
    _, y, _ = dlsim((np.asarray(Wd.A), np.asarray(Wd.B), np.asarray(Wd.C), np.asarray(Wd.D),
                     Wd.dt), command)
    return np.asarray(y)[:, 0]


def trajectory_metrics(h: dict, case: Case) -> dict:
    """Metrics of a trajectory run (non-finite values, of a diverged run, as None)."""
    alpha = h["alpha"]
    ref = theta_ref(case, h["t"], h["command"])

    def finite(x):
        x = float(x)
        return x if math.isfinite(x) else None

    with np.errstate(over="ignore", invalid="ignore"):
        max_pitch = finite(np.max(np.abs(alpha)) / DEG)
        return {"theta_ref": ref,
                "rms_error_deg": finite(np.sqrt(np.mean((alpha - ref) ** 2)) / DEG),
                "max_pitch_deg": max_pitch,
                "max_z_q_plunge": finite(np.max(np.abs(h["z_q_h"]))),
                "max_z_q_pitch": finite(np.max(np.abs(h["z_q_alpha"]))),
                "max_current_A": finite(np.max(np.abs(h["current"]))),
                "saturated_fraction": float(np.mean(np.abs(h["current"])
                                                    >= h["i_max"] * (1 - 1e-12))),
                "diverged": bool(max_pitch is None or max_pitch > SIM_DIVERGED_PITCH_DEG)}


def windowed_rms_deg(t, e, windows: int) -> tuple:
    """(window centres [s], RMS of e per window [deg])."""
    edges = np.linspace(t[0], t[-1], windows + 1)
    centres, rms = [], []
    for a, b in zip(edges[:-1], edges[1:]):
        m = (t >= a) & (t < b)
        centres.append(0.5 * (a + b))
        rms.append(float(np.sqrt(np.mean(e[m] ** 2))) / DEG if m.any() else math.nan)
    return np.asarray(centres), np.asarray(rms)
