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
from .schedule import FlightLine, ScheduledController

__all__ = ["frozen_point", "frozen_grid", "grid_q", "line_limits", "trajectory_schedule",
           "Stepper", "run_trajectory", "ENVELOPE_POINTS"]

DEG = math.pi / 180.0
# Airspeeds of the envelope scan along the line (sign changes of the spectral abscissa
# between them are refined by bisection).
ENVELOPE_POINTS = 400


def grid_q(q_nodes, per_interval: int) -> np.ndarray:
    """The design points and ``per_interval`` evenly spaced points inside each interval."""
    if per_interval < 0:
        raise InvalidInput(f"--grid {per_interval}: must be >= 0")
    out = [q_nodes[0]]
    for a, b in zip(q_nodes[:-1], q_nodes[1:]):
        out += list(np.linspace(a, b, per_interval + 2)[1:])
    out[-1] = q_nodes[-1]
    return np.asarray(out, dtype=float)


def frozen_point(case: Case, controller: Controller, speed: float, q: float) -> dict:
    """Closed-loop measures of ``controller`` frozen at (``speed``, ``q``): stability,
    spectral abscissa [1/s], nominal performance H∞ norm, −3 dB command bandwidth [Hz]
    and peak |z_q| after a 1° command step (plunge [N/Pa], pitch [N m/Pa])."""
    lft = an.controller_loop(case.model, controller, speed, q)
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
    gp = generalised_plant(case.model, speed, q, case.method, case.weights)
    cl = closed_loop(gp.P, controller.continuous, gp.n_meas, gp.n_ctrl)
    perf = gp.channels[-1]
    ins, outs = list(cl.input_labels), list(cl.output_labels)
    sub = cl[[outs.index(o) for o in perf.outputs], [ins.index(i) for i in perf.inputs]]
    row["performance_hinf"] = float(hinf_norm(sub))
    row["bandwidth_hz"] = an.command_response(case.model, controller, speed, q).bandwidth_hz
    j = list(P.input_labels).index("theta_cmd")
    rows = [list(P.output_labels).index(s) for s in ("z_q_h", "z_q_alpha")]
    (zh, _), (za, _) = _step_peaks(A, np.asarray(P.B)[:, j], np.asarray(P.C)[rows],
                                   np.asarray(P.D)[rows, j])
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

    ``discrete(q)`` returns the controller's Tustin (A, B, C, D) at dynamic pressure q.
    Per sample t_k (as ``ase::sim`` does in ``Loop::ClosedLoop``): the flight condition
    is updated when an update instant is due; the encoder reading is α(t_k) rounded to
    the LSB (std::round, no noise); the output i = C x + D w and the state x ← A x + B w
    with w = (θ_cmd(t_k), α_meas); the current sat(i) is held until t_{k+1}.
    """

    def __init__(self, case: Case, speed: float, q: float, sample_rate_hz: float,
                 discrete: Callable, inputs, schedule=None):
        self.model = case.model
        o = _core.SimOptions()
        o.loop = _core.Loop.plant
        o.integrator = _core.Integrator.exact
        o.speed, o.q = float(speed), float(q)
        o.output_rate = float(sample_rate_hz)
        o.sensor.quantise = False  # the harness quantises its own sample (below)
        o.validate()
        self.sim = _core.Simulator(self.model.engine, o)
        self.sim.prepare()
        self.dt = 1.0 / float(sample_rate_hz)
        self.discrete, self.inputs, self.schedule = discrete, list(inputs), schedule
        act = self.model.engine.data.actuator
        self.i_max = act.T_peak / act.k_T
        self.lsb = self.model.engine.data.sensor.resolution

    def _quantise(self, a: float) -> float:
        n = a / self.lsb
        return self.lsb * math.copysign(math.floor(abs(n) + 0.5), n)  # std::round

    def run(self, t_end: float, command: Callable, q_of_t: Callable) -> dict:
        """Step to ``t_end`` [s] with command θ_cmd = ``command(t)`` [rad]; the
        controller at ``q_of_t(t)`` [Pa]. Returns SI histories on the sample grid."""
        sim, dt = self.sim, self.dt
        ia, ic = sim.output_index("alpha"), sim.input_index("current")
        n_steps = int(round(t_end / dt))
        x = None
        cmd = np.zeros(n_steps + 1)
        qk = np.zeros(n_steps + 1)
        update, du = 0, None
        if self.schedule is not None:
            du = self.schedule.update_interval
        for k in range(n_steps):
            t = k * dt
            if du is not None and update * du <= t * (1 + 1e-14) + 1e-14:
                U, rho = _at(self.schedule, (update + 0.5) * du)
                sim.set_flight(U, rho)
                update += 1
            q = q_of_t(t)
            Ad, Bd, Cd, Dd = self.discrete(q)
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
            cmd[k], qk[k] = c, q
        cmd[-1], qk[-1] = command(n_steps * dt), q_of_t(n_steps * dt)
        h = sim.history()
        return {"t": np.asarray(h.t), "alpha": np.asarray(h.alpha),
                "current": np.asarray(h.current), "z_q_h": np.asarray(h.z_q_h),
                "z_q_alpha": np.asarray(h.z_q_alpha), "command": cmd, "q": qk,
                "i_max": self.i_max}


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
    amp = command_deg * DEG

    def q_of_t(t):
        U, rho = _at(fs, t)
        return 0.5 * rho * U * U

    discrete = (controller.discrete if isinstance(controller, ScheduledController)
                else _fixed(controller))
    U0, rho0 = _at(fs, 0.5 * fs.update_interval)
    stepper = Stepper(case, U0, 0.5 * rho0 * U0 * U0, controller.sample_rate_hz, discrete,
                      controller.inputs, fs)
    h = stepper.run(t_end, lambda t: amp * math.sin(2 * math.pi * command_hz * t), q_of_t)
    return {**h, **trajectory_metrics(h, case)}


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
