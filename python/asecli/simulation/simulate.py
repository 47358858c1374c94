"""Hybrid time simulation of the AE / ASE loop with pitch freeplay (docs/simulation.md).

A thin Python layer over the C++ engine (:func:`asecli._core.simulate`): it builds the
engine's options from engineering inputs, runs it, and post-processes the histories
(LCO detection with harmonic content, step metrics, the 1 % pulse sensitivity check).
SI units inside, degrees at the edges (``*_deg`` fields, the CSV columns).

- :func:`simulate_model`: open-loop AE run (shaft grounded, θ = 0) at ``q`` [Pa] at the
  flight-point airspeed, freeplay half-width ``freeplay_deg``, a moment pulse.
- :func:`simulate_case`: the closed loop of a case with a controller (discrete Tustin
  controller at its sample rate by default), freeplay, torque saturation, the quantised
  encoder with seeded ±1 LSB noise and a command step or pulse.
- :func:`lco_sweep`: LCO amplitude vs q from time simulation beside the
  describing-function prediction, with the DF error bound of :func:`df_tolerance_deg`.
- :func:`scipy_reference`: an independent slow integrator (scipy ``solve_ivp`` on the
  engine's per-mode matrices with event location) for validation and the benchmark.
"""
from __future__ import annotations

import dataclasses
import math
import numbers
import time
from pathlib import Path
from typing import Optional, Sequence

import numpy as np

from .. import _core
from ..errors import InvalidInput, NumericalError
from ..defaults import (FREEPLAYS_DEG, SAMPLE_RATE_HZ, SIM_DIVERGED_PITCH_DEG,
                        SIM_MAX_RECORD_BYTES)

__all__ = ["SimulationResult", "LcoReport", "SignalLco", "simulate_model", "simulate_case",
           "simulate_loop",
           "lco_sweep", "LcoSweep", "LcoSweepPoint", "df_tolerance_deg", "harmonics",
           "scipy_reference", "engine_controller", "HISTORY_COLUMNS"]

DEG = 180.0 / math.pi
# Pulse scale of the sensitivity check (docs/simulation.md) and the separation threshold as a
# fraction of the reference run's settled gap amplitude (or of max|gap| if it has none).
SENSITIVITY_SCALE = 1.01
SEPARATION_FRACTION = 0.1
# An oscillation below this fraction of the freeplay half-width counts as decayed.
DECAY_FRACTION = 1e-3
# Harmonics fitted in the LCO analysis (the freeplay nonlinearity is odd: 3, 5, 7 …).
N_HARMONICS = 9
# Crossing and FFT frequency estimates agreeing within this fraction: a clean oscillation.
FREQUENCY_AGREEMENT = 0.05
# A simulated closed-loop LCO is the DF branch of the same oscillation when their
# frequencies agree within this fraction (the DF's frequency error is far smaller).
DF_FREQUENCY_MATCH = 0.1

# (engine column, CSV/JSON name, scale SI → edge unit)
HISTORY_COLUMNS = (
    ("t", "t_s", 1.0), ("h", "h_m", 1.0), ("alpha", "alpha_deg", DEG),
    ("theta", "theta_deg", DEG), ("gap", "gap_deg", DEG),
    ("alpha_dot", "alpha_dot_deg_s", DEG), ("current", "current_A", 1.0),
    ("torque", "torque_Nm", 1.0), ("sensor", "sensor_deg", DEG),
    ("command", "command_deg", DEG), ("z_q_h", "z_q_h_N_per_Pa", 1.0),
    ("z_q_alpha", "z_q_alpha_Nm_per_Pa", 1.0), ("mode", "mode", 1),
)
_SIGNALS = [c[0] for c in HISTORY_COLUMNS]


# ----------------------------------------------------------------------------------
# Post-processing
# ----------------------------------------------------------------------------------
def _window(t, y, fraction):
    n = len(t)
    a = n - int(math.floor(fraction * n))
    return np.asarray(t[a:], float), np.asarray(y[a:], float)


def harmonics(t, y, frequency_hz, *, fraction=0.25, count=N_HARMONICS):
    """Least-squares Fourier fit of ``y`` over the last ``fraction`` of the record at the
    multiples of ``frequency_hz``: (mean, [amplitude of harmonic 1..count]). The window is
    cut to a whole number of periods so that the harmonics are orthogonal; harmonics at
    or above the record's Nyquist frequency are left out, and a window shorter than one
    period gives no harmonics."""
    tw, yw = _window(t, y, fraction)
    mean = float(np.mean(yw)) if len(yw) else 0.0
    if not (frequency_hz > 0) or len(tw) < 8:
        return mean, []
    period = 1.0 / frequency_hz
    periods = math.floor((tw[-1] - tw[0]) / period)
    # Under one period the harmonics are not separable; at or above the Nyquist
    # frequency of the record a harmonic aliases onto a lower one.
    nyquist = 0.5 * (len(tw) - 1) / (tw[-1] - tw[0])
    count = min(count, math.ceil(nyquist / frequency_hz) - 1)
    if periods < 1 or count < 1:
        return mean, []
    keep = tw >= tw[-1] - periods * period
    tw, yw = tw[keep], yw[keep]
    w = 2 * math.pi * frequency_hz * (tw - tw[0])
    cols = [np.ones_like(tw)]
    for k in range(1, count + 1):
        cols += [np.cos(k * w), np.sin(k * w)]
    X = np.column_stack(cols)
    # Normal equations: the columns are near-orthogonal over whole periods (well
    # conditioned), and this is ~100x cheaper than an SVD of the tall matrix.
    # (einsum, not BLAS: a threaded GEMM on a loaded machine can take seconds here)
    c = np.linalg.solve(np.einsum("ij,ik->jk", X, X), np.einsum("ij,i->j", X, yw))
    return float(c[0]), [float(math.hypot(c[2 * k - 1], c[2 * k])) for k in range(1, count + 1)]


def _fft_peak(t, y, fraction=0.25):
    """Frequency [Hz] of the largest peak of the Hann-windowed, zero-padded spectrum of
    the last ``fraction`` of the record (parabolic interpolation); (f, freqs, |Y|)."""
    tw, yw = _window(t, y, fraction)
    if len(tw) < 8:
        return 0.0, np.zeros(0), np.zeros(0)
    dt = (tw[-1] - tw[0]) / (len(tw) - 1)
    yw = (yw - yw.mean()) * np.hanning(len(yw))
    nfft = 1 << int(math.ceil(math.log2(8 * len(yw))))
    Y = np.abs(np.fft.rfft(yw, nfft))
    f = np.fft.rfftfreq(nfft, dt)
    i = int(np.argmax(Y[1:]) + 1) if len(Y) > 2 else 0
    peak = f[i]
    if 0 < i < len(Y) - 1 and Y[i] > 0:
        a, b, c = np.log(Y[i - 1] + 1e-300), np.log(Y[i]), np.log(Y[i + 1] + 1e-300)
        den = a - 2 * b + c
        if den < 0:
            peak = f[i] + 0.5 * (a - c) / den * (f[1] - f[0])
    # amplitude spectrum scaled to the sine amplitude (Hann coherent gain 0.5)
    return float(peak), f, Y * 2.0 / (0.5 * len(tw))


@dataclasses.dataclass
class SignalLco:
    """Settled oscillation of one signal over the last ``fraction`` of the run.
    Angles in degrees (h in metres). ``harmonics``: amplitudes of harmonics 1..N at the
    crossing frequency; ``distortion`` = (|mean| + Σ_{n≥2} a_n)/a_1."""

    amplitude: float
    mean: float
    frequency_hz: float            # the crossing frequency, or the FFT's when they differ
    crossing_frequency_hz: float   # from upward mid-range crossings (detect_lco)
    fft_frequency_hz: float        # largest spectral peak
    settled: bool
    decayed: bool
    growing: bool
    irregular: bool                # sustained but not periodic (crossings ≠ FFT peak)
    amplitude_first_half: float
    amplitude_second_half: float
    harmonics: list
    distortion: Optional[float]

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


def _signal_lco(t, y, scale, floor, fraction, rel_tol=0.05) -> SignalLco:
    m = _core.detect_lco(t, y, fraction, floor, rel_tol)
    f_fft, _, _ = _fft_peak(t, y, fraction)
    # Noise or chatter adds mid-range crossings: then the spectral peak is the fundamental.
    freq = (m.frequency_hz if m.frequency_hz > 0 and abs(m.frequency_hz - f_fft)
            <= FREQUENCY_AGREEMENT * f_fft else f_fft)
    mean, amps = harmonics(t, y, freq, fraction=fraction) if not m.decayed else (m.mean, [])
    dist = None
    if amps and amps[0] > 0:
        dist = (abs(mean) + sum(amps[1:])) / amps[0]
    growing = (not m.decayed and m.amplitude_second_half > (1 + rel_tol) * m.amplitude_first_half)
    # A periodic oscillation, growing or not, crosses its mid-range once per period; a
    # noise-driven or chattering one crosses at random, so the crossing rate departs
    # from the spectral peak.
    irregular = not (m.settled or m.decayed) and freq != m.frequency_hz
    return SignalLco(m.amplitude * scale, m.mean * scale, freq, m.frequency_hz, f_fft,
                     bool(m.settled),
                     bool(m.decayed), bool(growing), bool(irregular),
                     m.amplitude_first_half * scale,
                     m.amplitude_second_half * scale, [a * scale for a in amps], dist)


@dataclasses.dataclass
class LcoReport:
    """LCO from simulation (docs/simulation.md): ``amplitude_deg`` is the freeplay-spring
    deflection α − θ (the fin pitch in the AE run, θ = 0), ``pitch_amplitude_deg`` the fin
    pitch, both half peak-to-peak over the last ``fraction`` of the run; ``status`` one of
    "lco" (settled), "decayed", "irregular" (sustained but not periodic: noise or
    chatter), "growing", "not settled"; per-signal details (with the
    harmonic content) under ``signals`` {gap, alpha, h}."""

    settled: bool
    status: str
    amplitude_deg: float
    pitch_amplitude_deg: float
    plunge_amplitude_m: float
    frequency_hz: float
    fraction: float
    signals: dict

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["signals"] = {k: v.to_dict() for k, v in self.signals.items()}
        return d


def _lco_report(hist, delta, fraction) -> Optional[LcoReport]:
    t = hist["t"]
    if len(t) < 16:
        return None
    floor = max(1e-9, DECAY_FRACTION * delta)
    sig = {"gap": _signal_lco(t, hist["gap"], DEG, floor, fraction),
           "alpha": _signal_lco(t, hist["alpha"], DEG, floor, fraction),
           "h": _signal_lco(t, hist["h"], 1.0, 1e-9, fraction)}
    g = sig["gap"]
    status = ("lco" if g.settled else "decayed" if g.decayed else
              "irregular" if g.irregular else "growing" if g.growing else "not settled")
    return LcoReport(g.settled, status, g.amplitude, sig["alpha"].amplitude, sig["h"].amplitude,
                     g.frequency_hz, fraction, sig)


def _nan_to_none(x):
    return None if x is None or not math.isfinite(x) else float(x)


def _step_report(raw, amplitude, step_time, omega_n_hz) -> Optional[dict]:
    if len(raw.t) < 8:
        return None
    s = _core.step_metrics(raw, amplitude, step_time)
    return {"amplitude_deg": amplitude * DEG, "omega_n_hz": _nan_to_none(omega_n_hz),
            "rise_time_s": _nan_to_none(s.rise_time),
            "settling_time_s": _nan_to_none(s.settling_time),
            "overshoot_pct": s.overshoot_pct,
            "ess_mean_deg": s.ess_mean * DEG, "ess_half_pp_deg": s.ess_half_pp * DEG,
            "max_spring_deflection_deg": s.max_spring_deflection * DEG,
            "cr1_A": s.cr1, "cr2_A": s.cr2, "cr3_A": s.cr3, "cr4_A": s.cr4}


# ----------------------------------------------------------------------------------
# Results
# ----------------------------------------------------------------------------------
@dataclasses.dataclass
class SimulationResult:
    """One run. ``history``: time histories in SI (rad, m, A, N m; arrays keyed by the
    engine's names t, h, alpha, theta, gap, alpha_dot, current, torque, sensor, command,
    z_q_h, z_q_alpha, mode) at the output rate, with left limits at held-input updates
    (controller samples, pulse edges). ``completed`` False marks a partial result: a
    numerical failure stopped the run at ``t_reached`` and ``message`` says why.
    ``diverged``: the fin pitch travel ``max_pitch_deg`` (max |α|) exceeds
    SIM_DIVERGED_PITCH_DEG or the oscillation grows (LCO status "growing"); the step
    metrics that would be percentages of a divergence are then None."""

    model: str
    loop: str
    integrator: str
    q: float
    speed: float
    freeplay_deg: float
    t_end: float
    output_rate_hz: float
    completed: bool
    message: str
    t_reached: float
    stats: dict
    events: list           # [(t, from_mode, to_mode)]
    history: dict
    lco: Optional[LcoReport]
    step: Optional[dict]
    sensitivity: Optional[dict]
    settings: dict
    wall_seconds: float
    diverged: bool = False
    max_pitch_deg: float = 0.0

    @property
    def partial(self) -> bool:
        return not self.completed

    def columns(self) -> list:
        """[(CSV name, array in edge units)] of the time histories."""
        return [(name, np.asarray(self.history[k]) * s) for k, name, s in HISTORY_COLUMNS]

    def write_csv(self, path) -> Path:
        path = Path(path)
        cols = self.columns()
        data = np.column_stack([c for _, c in cols])
        fmt = ["%.10g"] * (len(cols) - 1) + ["%d"]
        header = ",".join(n for n, _ in cols)
        comments = "" if self.completed else f"# PARTIAL: {self.message}\n"
        np.savetxt(path, data, delimiter=",", header=comments + header, comments="", fmt=fmt)
        return path

    def raise_if_failed(self):
        if not self.completed:
            raise NumericalError(self.message)

    def to_dict(self) -> dict:
        """The ``asecli simulate --json`` record (no histories)."""
        return {"model": self.model, "loop": self.loop, "integrator": self.integrator,
                "q": self.q, "speed": self.speed, "freeplay_deg": self.freeplay_deg,
                "t_end": self.t_end, "t_reached": self.t_reached,
                "output_rate_hz": self.output_rate_hz, "completed": self.completed,
                "partial": self.partial, "message": self.message,
                "steps": self.stats["steps"], "events": self.stats["events"],
                "stats": self.stats,
                "first_events": [{"t": t, "from": _core.mode_name(a), "to": _core.mode_name(b)}
                                 for t, a, b in self.events[:10]],
                "lco": self.lco.to_dict() if self.lco else None,
                "step": self.step, "sensitivity": self.sensitivity,
                "settings": self.settings, "wall_seconds": self.wall_seconds,
                "diverged": self.diverged, "max_pitch_deg": _nan_to_none(self.max_pitch_deg),
                "diverged_pitch_limit_deg": SIM_DIVERGED_PITCH_DEG}


def _stats(s) -> dict:
    return {k: getattr(s, k) for k in ("steps", "rhs_evals", "jac_evals", "error_test_failures",
                                       "convergence_failures", "reinits", "events", "samples",
                                       "matrix_exponentials", "wall_seconds")}


def _history(raw) -> dict:
    return {k: np.asarray(getattr(raw, k)) for k in _SIGNALS}


# ----------------------------------------------------------------------------------
# Option building
# ----------------------------------------------------------------------------------
def _finite(name, v, *, lo=None, positive=False):
    if not (isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)):
        raise InvalidInput(f"{name} = {v!r}: must be a finite number")
    if positive and not v > 0:
        raise InvalidInput(f"{name} = {v}: must be > 0")
    if lo is not None and v < lo:
        raise InvalidInput(f"{name} = {v}: must be >= {lo}")
    return float(v)


def _integer(name, v, lo, hi):
    """``v`` checked to be an integer in [lo, hi]: the range of the engine's field, which
    refuses a larger Python int with a TypeError of its own."""
    if isinstance(v, bool) or not isinstance(v, numbers.Integral) or not lo <= v <= hi:
        raise InvalidInput(f"{name} = {v!r}: must be an integer in [{lo}, {hi}]")
    return int(v)


def record_bytes(t_end: float, output_rate: float) -> float:
    """Memory [bytes] of the recorded history of a run of ``t_end`` [s] sampled at
    ``output_rate`` [Hz]: every engine column, 8 B a value, held twice (the engine's
    record and the Python copy)."""
    return record_samples(t_end, output_rate) * len(_SIGNALS) * 8 * 2


def record_samples(t_end: float, output_rate: float) -> float:
    """Recorded samples of a run (a float: ``inf`` when the product overflows, which
    :func:`math.floor` would raise on)."""
    n = t_end * output_rate
    return math.floor(n) + 1.0 if math.isfinite(n) else math.inf


def check_record_size(t_end: float, output_rate: float) -> None:
    """Refuse a run whose recorded history would exceed ``SIM_MAX_RECORD_BYTES``."""
    need = record_bytes(t_end, output_rate)
    if need > SIM_MAX_RECORD_BYTES:
        raise InvalidInput(
            f"t_end {t_end:g} s at output rate {output_rate:g} Hz records "
            f"{record_samples(t_end, output_rate):.3g} samples of {len(_SIGNALS)} signals "
            f"({need / 1024**3:.3g} GiB), above the limit of "
            f"{SIM_MAX_RECORD_BYTES / 1024**3:g} GiB: shorten --t-end or lower --output-rate")


def _integrator(name):
    try:
        return {"cvode": _core.Integrator.cvode, "exact": _core.Integrator.exact}[name]
    except KeyError:
        raise InvalidInput(f"integrator {name!r}: must be 'cvode' or 'exact'") from None


def _base_options(loop, integrator, speed, q, t_end, output_rate, freeplay_deg, restitution,
                  rtol, atol, max_steps, max_step):
    o = _core.SimOptions()
    o.loop = loop
    o.integrator = _integrator(integrator)
    o.speed = _finite("speed [m/s]", speed, positive=True)
    o.q = _finite("q [Pa]", q, lo=0.0)
    o.t_end = _finite("t_end [s]", t_end, positive=True)
    o.output_rate = _finite("output rate [Hz]", output_rate, positive=True)
    check_record_size(o.t_end, o.output_rate)
    o.freeplay.delta = math.radians(_finite("freeplay [deg]", freeplay_deg, lo=0.0))
    o.freeplay.restitution = _finite("restitution", restitution)
    o.cvode.rtol = _finite("rtol", rtol, positive=True)
    o.cvode.atol = _finite("atol", atol, positive=True)
    o.cvode.max_steps = _integer("max_steps", max_steps, 1, 2**63 - 1)  # a C long
    o.cvode.max_step = _finite("max_step [s]", max_step, lo=0.0)
    return o


def _stops(o, fin_stop_deg, shaft_stop_deg, stiffness, restitution, settings):
    """Travel stops on the fin pitch and the output shaft (docs/simulation.md: Travel
    stops): limits in degrees (inf = none), one stiffness [N m/rad] (0 = 100 k_α) and
    coefficient of restitution for both; recorded in ``settings`` when any is on."""
    for stop, name, deg in ((o.stops.fin, "fin stop", fin_stop_deg),
                            (o.stops.shaft, "shaft stop", shaft_stop_deg)):
        deg = float(deg)
        if math.isnan(deg) or not deg > 0:
            raise InvalidInput(f"{name} {deg} deg: must be > 0 (inf = no stop)")
        stop.limit = math.radians(deg)
        stop.stiffness = _finite("stop stiffness [N m/rad]", stiffness, lo=0.0)
        stop.restitution = _finite("stop restitution", restitution)
    if o.stops.fin.enabled or o.stops.shaft.enabled:
        settings.update({"fin_stop_deg": o.stops.fin.enabled and float(fin_stop_deg) or None,
                         "shaft_stop_deg": o.stops.shaft.enabled and float(shaft_stop_deg)
                         or None,
                         "stop_stiffness_Nm_per_rad": float(stiffness),
                         "stop_restitution": float(restitution)})


def _pulse(moment, ms, start, force):
    moment = _finite("pulse moment [N m]", moment)
    force = _finite("pulse force [N]", force)
    if moment == 0 and force == 0:
        return []
    return [_core.Pulse(_finite("pulse start [s]", start, lo=0.0),
                        _finite("pulse duration [ms]", ms, positive=True) * 1e-3, force, moment)]


SCHEDULE_UPDATE_S = 0.01  # [s] set_flight interval of a flight schedule (FlightSchedule)


def read_schedule(path) -> "_core.FlightSchedule":
    """A flight schedule from a CSV file with a header row: columns ``t`` [s] (strictly
    increasing), ``speed`` [m/s] (> 0), ``density`` [kg/m^3] (>= 0) or ``altitude`` [m]
    (ISA density), and ``mach`` (optional; empty cells = not applicable). Raises
    InvalidInput naming the file, row and column of the first bad value."""
    import csv

    path = str(path)
    try:
        with open(path, newline="") as f:
            rows = list(csv.reader(f))
    except OSError as e:
        raise InvalidInput(f"schedule {path}: cannot read ({e.strerror})") from None
    if not rows:
        raise InvalidInput(f"schedule {path}: empty file (header t,speed,density|altitude[,mach])")
    head = [h.strip().lower() for h in rows[0]]
    dens = "density" if "density" in head else "altitude" if "altitude" in head else None
    missing = [c for c in ("t", "speed") if c not in head] + ([] if dens else ["density or altitude"])
    if missing:
        raise InvalidInput(f"schedule {path}: header {','.join(head)} lacks {', '.join(missing)}"
                           " (columns t [s], speed [m/s], density [kg/m^3] or altitude [m], mach)")
    cols = {c: head.index(c) for c in ("t", "speed", dens, "mach") if c in head}
    data = {c: [] for c in cols}
    for n, row in enumerate(rows[1:], start=2):
        if not any(x.strip() for x in row):
            continue
        for c, j in cols.items():
            cell = row[j].strip() if j < len(row) else ""
            if c == "mach" and cell == "":
                data[c].append(math.nan)
                continue
            try:
                v = float(cell)
            except ValueError:
                raise InvalidInput(f"schedule {path} line {n}: {c} {cell!r} is not a number") from None
            if not math.isfinite(v):
                raise InvalidInput(f"schedule {path} line {n}: {c} = {cell} must be finite")
            data[c].append(v)
    if not data["t"]:
        raise InvalidInput(f"schedule {path}: no data rows")
    t = data["t"]
    for n in range(1, len(t)):
        if not t[n] > t[n - 1]:
            raise InvalidInput(f"schedule {path} line {n + 2}: t = {t[n]:g} s must be greater "
                               f"than the previous {t[n - 1]:g} s")
    fs = _core.FlightSchedule()
    fs.t = t
    fs.speed = data["speed"]
    fs.density = data["density"] if dens == "density" else [
        _core.isa(_finite(f"schedule {path}: altitude [m]", h)).density for h in data["altitude"]]
    if "mach" in data:
        fs.mach = data["mach"]
    fs.update_interval = SCHEDULE_UPDATE_S
    try:
        _core.SimOptions.validate(_with_schedule(fs))
    except InvalidInput as e:
        raise InvalidInput(f"schedule {path}: {e}") from None
    return fs


def _with_schedule(fs):
    o = _core.SimOptions()
    o.schedule = fs
    return o


def _schedule(schedule):
    """A FlightSchedule from a path (read_schedule) or a FlightSchedule (None: none)."""
    if schedule is None or isinstance(schedule, _core.FlightSchedule):
        return schedule
    return read_schedule(schedule)


def _model(model):
    from ..engine.model import Model, load_model

    return model if isinstance(model, Model) else load_model(model)


def engine_controller(controller, *, discrete=True) -> "_core.Controller":
    """The engine's controller of a :class:`~asecli.io.controller.Controller`: the Tustin
    discrete one at its sample rate (``discrete``) or the continuous one; signals mapped
    theta_cmd → command, alpha_meas → alpha_meas (the encoder), u → current (the engine's
    ``engine_signal_name``, which its C++ controller-file reader uses too)."""
    from ..closedloop.analysis import check_signals
    from ..lti.convert import to_engine_controller

    check_signals(controller)
    K = controller.discrete if discrete else controller.continuous
    return to_engine_controller(K, inputs=[_core.engine_signal_name(s) for s in K.input_labels],
                                outputs=[_core.engine_signal_name(s) for s in K.output_labels])


def _run(engine, build, name, loop, freeplay_deg, settings, *, fraction, sensitivity,
         step=None, omega_n_hz=None) -> SimulationResult:
    """``build(scale)``: the engine options with the initiating pulse (else the command)
    scaled by ``scale``."""
    t0 = time.perf_counter()
    opts = build(1.0)
    raw = _core.simulate(engine, opts)
    hist = _history(raw)
    lco = _lco_report(hist, opts.freeplay.delta, fraction)
    step_rep = None
    if step is not None and lco is not None:
        step_rep = _step_report(raw, step[0], step[1], omega_n_hz)
    sens = None
    check = sensitivity is True or (sensitivity == "auto" and lco is not None
                                    and lco.status in ("not settled", "irregular"))
    if check and raw.completed and lco is not None:
        sens = _sensitivity(engine, build, hist, lco)
    t_reached = float(hist["t"][-1]) if len(hist["t"]) else 0.0
    max_pitch, diverged = _divergence(hist, lco)
    if step_rep is not None:
        step_rep["diverged"] = diverged
        if diverged:  # metrics of a response that has left the linear fin behind
            step_rep.update(rise_time_s=None, settling_time_s=None, overshoot_pct=None,
                            ess_mean_deg=None, ess_half_pp_deg=None)
    return SimulationResult(
        name, loop, "cvode" if opts.integrator == _core.Integrator.cvode else "exact",
        float(opts.q), float(opts.speed), float(freeplay_deg), float(opts.t_end),
        float(opts.output_rate), bool(raw.completed), raw.message, t_reached, _stats(raw.stats),
        [(e.t, e.from_mode, e.to_mode) for e in raw.events], hist, lco, step_rep, sens,
        settings, time.perf_counter() - t0, diverged, max_pitch)


def _divergence(hist, lco) -> tuple:
    """(max |α| [deg], diverged): pitch travel beyond SIM_DIVERGED_PITCH_DEG or a growing
    oscillation."""
    alpha = np.asarray(hist["alpha"])
    travel = float(np.max(np.abs(alpha)) * DEG) if alpha.size else 0.0
    if not math.isfinite(travel):
        return travel, True
    growing = lco is not None and lco.status == "growing"
    return travel, bool(travel > SIM_DIVERGED_PITCH_DEG or growing)


def _sensitivity(engine, build, hist, lco) -> dict:
    """Rerun with the initiating pulse (else the command) scaled by 1.01 and report when
    the gap histories separate by more than SEPARATION_FRACTION of the settled gap
    amplitude (of max|gap| when there is none)."""
    o2 = build(SENSITIVITY_SCALE)
    scaled = "pulse" if len(o2.pulses) else "command"
    raw2 = _core.simulate(engine, o2)
    g1 = hist["gap"]
    g2 = np.asarray(raw2.gap)
    n = min(len(g1), len(g2))
    ref = lco.amplitude_deg / DEG or float(np.max(np.abs(g1)))
    thr = SEPARATION_FRACTION * ref if ref > 0 else 1e-12
    ts = _core.separation_time(hist["t"][:n], g1[:n], g2[:n], thr)
    return {"scale": SENSITIVITY_SCALE, "scaled": scaled, "threshold_deg": thr * DEG,
            "separation_time_s": _nan_to_none(ts),
            "max_difference_deg": float(np.max(np.abs(g1[:n] - g2[:n]))) * DEG,
            "rerun_completed": bool(raw2.completed)}


# ----------------------------------------------------------------------------------
# Public runs
# ----------------------------------------------------------------------------------
def simulate_model(model, q: Optional[float] = None, freeplay_deg: float = 0.0,
                   pulse_moment: float = 1.0, pulse_ms: float = 10.0, t_end: float = 10.0, *,
                   pulse_force: float = 0.0, pulse_start: float = 0.0,
                   speed: Optional[float] = None, integrator: str = "cvode",
                   output_rate: float = SAMPLE_RATE_HZ, restitution: float = 1.0,
                   rtol: float = 1e-8, atol: float = 1e-10, max_steps: int = 100000,
                   max_step: float = 0.0, x0=None, sensitivity="auto",
                   lco_fraction: float = 0.25, schedule=None,
                   fin_stop_deg: float = math.inf, stop_stiffness: float = 0.0,
                   stop_restitution: float = 1.0) -> SimulationResult:
    """Open-loop AE run (shaft grounded, θ = 0; the freeplay acts on α) at dynamic
    pressure ``q`` [Pa] at the flight point's airspeed (``speed`` overrides it; default q:
    the flight point's), freeplay half-width ``freeplay_deg`` (0 = linear spring), a
    rectangular pitch-moment pulse ``pulse_moment`` [N m] of ``pulse_ms`` [ms].
    ``sensitivity``: "auto" reruns with the pulse × 1.01 when the run neither settles to
    an LCO nor decays nor grows; True always, False never. A numerical failure returns a
    partial result (``completed`` False); bad input raises InvalidInput. ``schedule``: a
    flight-condition CSV (:func:`read_schedule`) or a ``_core.FlightSchedule``, applied
    from t = 0 (docs/simulation.md: Time-varying flight condition). ``fin_stop_deg``:
    a travel stop at ±that pitch (stiffness ``stop_stiffness`` [N m/rad], 0 = 100 k_α;
    ``stop_restitution``; docs/simulation.md: Travel stops)."""
    m = _model(model)
    stop_settings = {}
    sched = _schedule(schedule)
    cond = m.flight()
    U = cond.speed if speed is None else speed
    qq = cond.q if q is None else q
    def build(scale):
        o = _base_options(_core.Loop.aeroelastic, integrator, U, qq, t_end, output_rate,
                          freeplay_deg, restitution, rtol, atol, max_steps, max_step)
        o.pulses = _pulse(scale * pulse_moment, pulse_ms, pulse_start, scale * pulse_force)
        if x0 is not None:
            o.x0 = np.asarray(x0, float)
        if sched is not None:
            o.schedule = sched
        _stops(o, fin_stop_deg, math.inf, stop_stiffness, stop_restitution, stop_settings)
        o.validate()
        return o

    build(1.0)
    settings = {"pulse_moment_Nm": float(pulse_moment), "pulse_force_N": float(pulse_force),
                "pulse_ms": float(pulse_ms), "pulse_start_s": float(pulse_start),
                "restitution": float(restitution), "rtol": float(rtol), "atol": float(atol),
                **stop_settings}
    return _run(m.engine, build, m.name, "aeroelastic", freeplay_deg, settings,
                fraction=_finite("lco fraction", lco_fraction, positive=True),
                sensitivity=sensitivity)


def _controller_obj(controller):
    from ..io.controller import Controller, load_controller

    return controller if isinstance(controller, Controller) else load_controller(controller)


def simulate_case(case, controller, q: Optional[float] = None, **options) -> SimulationResult:
    """Closed loop of ``case`` (a Case, a case file or a bundled case number) with
    ``controller`` (a Controller or a controller file) at ``q`` [Pa] at the design
    airspeed (default: the design q): the discrete (Tustin, the file's sample rate)
    controller with ZOH, or the continuous one (``discrete`` False); freeplay, torque
    saturation (``saturate``), the encoder quantiser with ±``noise_lsb`` LSB uniform
    noise of seed ``seed`` (``quantise``), a command ``command`` ("step", "pulse", "sine"
    or "none") of ``command_deg`` starting at ``command_start`` [s] (pulse length
    ``command_ms``, sine frequency ``command_hz``), a limiter on command amplitude/rate,
    and optionally a moment pulse on the fin. Step metrics (docs/simulation.md) for a step
    command, with ω_n the closed loop's −3 dB bandwidth at q (continuous controller;
    ``bandwidth`` False skips it). ``options``: the keywords of :func:`simulate_loop`."""
    from ..io.cases import as_case

    c = as_case(case)
    return simulate_loop(c.model, controller, c.design.speed, c.design.q if q is None else q,
                         label=c.number if c.number is not None else str(c.path), **options)


def simulate_loop(model, controller, speed: float, q: float, *, label=None,
                  freeplay_deg: float = 0.0, t_end: float = 10.0, command: str = "step",
                  command_deg: float = 1.0, command_start: float = 0.0,
                  command_ms: float = 10.0, command_hz: float = 1.0,
                  pulse_moment: float = 0.0, pulse_ms: float = 10.0,
                  pulse_start: float = 0.0, pulse_force: float = 0.0,
                  quantise: bool = True, noise_lsb: float = 1.0, seed: int = 1,
                  saturate: bool = True, discrete: bool = True,
                  max_command_deg: float = math.inf, max_rate_deg_s: float = math.inf,
                  integrator: str = "cvode", output_rate: float = SAMPLE_RATE_HZ,
                  restitution: float = 1.0, rtol: float = 1e-8, atol: float = 1e-10,
                  max_steps: int = 100000, max_step: float = 0.0, sensitivity="auto",
                  bandwidth: bool = True, lco_fraction: float = 0.25,
                  schedule=None, fin_stop_deg: float = math.inf,
                  shaft_stop_deg: float = math.inf, stop_stiffness: float = 0.0,
                  stop_restitution: float = 1.0, faults=()) -> SimulationResult:
    """The closed loop of :func:`simulate_case` on the plant ``model`` (a Model or a
    model file with an [actuator] table) at airspeed ``speed`` [m/s] and dynamic
    pressure ``q`` [Pa], e.g. a case's plant with dispersed parameters; ``label`` names
    the case in the settings. Travel stops at ±``fin_stop_deg`` of pitch and
    ±``shaft_stop_deg`` of output shaft angle (inf = none; ``stop_stiffness`` [N m/rad],
    0 = 100 k_α; ``stop_restitution``; docs/simulation.md: Travel stops). ``faults``:
    timed sensor and actuator faults (:class:`~asecli.simulation.faults.FaultSpec`, or
    ``KIND:START[:END][:VALUE]`` strings; docs/simulation.md: Faults)."""
    from .faults import fault_specs

    model = _model(model)
    specs = fault_specs(faults)
    stop_settings = {}
    K = _controller_obj(controller)
    U, qq = speed, q
    sched = _schedule(schedule)
    Ke = engine_controller(K, discrete=discrete)
    if command not in ("step", "pulse", "sine", "none"):
        raise InvalidInput(f"command {command!r}: must be step, pulse, sine or none")
    amp = math.radians(_finite("command [deg]", command_deg))

    def build(scale):
        o = _base_options(_core.Loop.closed_loop, integrator, U, qq, t_end, output_rate,
                          freeplay_deg, restitution, rtol, atol, max_steps, max_step)
        o.has_controller = True
        o.controller = Ke
        o.saturate = bool(saturate)
        o.sensor.quantise = bool(quantise)
        o.sensor.noise_lsb = _finite("noise [LSB]", noise_lsb, lo=0.0)
        o.sensor.seed = _integer("seed", seed, 0, 2**64 - 1)  # a std::uint64_t
        o.limiter.max_amplitude = math.radians(max_command_deg)  # (inf stays inf)
        o.limiter.max_rate = math.radians(max_rate_deg_s)
        kinds = _core.CommandSignal.Kind
        cmd = _core.CommandSignal()
        if command != "none":
            if amp == 0:
                raise InvalidInput("command amplitude 0 deg: give a non-zero --command-deg "
                                   "(or command 'none')")
            cmd.kind = getattr(kinds, command)
            cmd.amplitude = amp * (1.0 if pulse_on else scale)
            cmd.start = _finite("command start [s]", command_start, lo=0.0)
            if command == "pulse":
                cmd.duration = _finite("command pulse [ms]", command_ms, positive=True) * 1e-3
            if command == "sine":
                cmd.frequency = _finite("command frequency [Hz]", command_hz, positive=True)
        o.command = cmd
        o.pulses = _pulse(scale * pulse_moment, pulse_ms, pulse_start, scale * pulse_force)
        if sched is not None:
            o.schedule = sched
        _stops(o, fin_stop_deg, shaft_stop_deg, stop_stiffness, stop_restitution,
               stop_settings)
        o.faults = [f.to_engine() for f in specs]
        o.validate()
        return o

    pulse_on = bool(pulse_moment or pulse_force)
    build(1.0)
    omega = None
    if command == "step" and bandwidth:
        from ..closedloop.analysis import command_response

        omega = command_response(model, K, U, qq).bandwidth_hz
        omega = math.nan if omega is None else omega
    settings = {"case": label, "controller": K.name, "controller_states": K.order,
                "discrete": bool(discrete),
                "sample_rate_hz": K.sample_rate_hz if discrete else None,
                "command": command, "command_deg": float(command_deg),
                "command_start_s": float(command_start), "quantise": bool(quantise),
                "noise_lsb": float(noise_lsb), "seed": seed, "saturate": bool(saturate),
                "pulse_moment_Nm": float(pulse_moment), "pulse_ms": float(pulse_ms),
                "restitution": float(restitution), "rtol": float(rtol), "atol": float(atol),
                **stop_settings}
    if specs:
        settings["faults"] = [f.to_dict() for f in specs]
    step = (amp, float(command_start)) if command == "step" else None
    return _run(model.engine, build, model.name, "closed_loop", freeplay_deg, settings,
                fraction=_finite("lco fraction", lco_fraction, positive=True),
                sensitivity=sensitivity, step=step, omega_n_hz=omega)


# ----------------------------------------------------------------------------------
# DF vs simulation
# ----------------------------------------------------------------------------------
def df_tolerance_deg(amplitude_deg: float, freeplay_deg: float, distortion: float) -> float:
    """Bound on |A_sim − A_DF| [deg] from the describing function's first-harmonic
    approximation (docs/simulation.md §DF check). With the simulated gap
    x = x̄ + Σ a_n sin(nωt + φ_n) and distortion D = (|x̄| + Σ_{n≥2} a_n)/a_1, the
    dead-zone force is k-Lipschitz, so its true first harmonic differs from the DF's
    k_eq(a_1)·a_1 by at most (4/π) k D a_1, i.e. |Δk_eq| ≤ (4/π) k D. The neutral-stability
    condition of the linear part is exact for the first harmonic, so the amplitude error
    is Δk_eq / (dk_eq/dA) with A dk_eq/dA = (4/π) k r √(1 − r²), r = δ/A: a relative
    error D / (r √(1 − r²)); half peak-to-peak differs from a_1 by at most D a_1 more."""
    A, d = float(amplitude_deg), float(freeplay_deg)
    if not (A > d > 0) or distortion is None or not math.isfinite(distortion):
        return math.inf
    r = d / A
    return A * distortion * (1.0 / (r * math.sqrt(1.0 - r * r)) + 1.0)


@dataclasses.dataclass
class LcoSweepPoint:
    q: float
    freeplay_deg: float
    status: str                    # of the simulation (LcoReport.status)
    amplitude_deg: float           # simulated, α − θ, half peak-to-peak
    pitch_amplitude_deg: float
    frequency_hz: float
    distortion: Optional[float]
    df_stable_deg: list            # DF stable LCO amplitudes at this q
    df_unstable_deg: list
    df_match_deg: Optional[float]  # DF stable amplitude nearest to the simulated one
    tolerance_deg: Optional[float]  # df_tolerance_deg at that point
    agrees: Optional[bool]
    completed: bool
    # Closed loop: frequencies of the DF stable branches, and whether the simulated LCO
    # is one of them (a branch within DF_FREQUENCY_MATCH in frequency); a loop can have
    # several attracting oscillations, and the first-harmonic balance may miss some.
    df_stable_hz: Optional[list] = None
    predicted: Optional[bool] = None

    def to_dict(self) -> dict:
        return {k: (_nan_to_none(v) if isinstance(v, float) else v)
                for k, v in dataclasses.asdict(self).items()}


@dataclasses.dataclass
class LcoSweep:
    model: str
    loop: str
    speed: float
    t_end: float
    integrator: str
    points: list

    def to_dict(self) -> dict:
        return {"model": self.model, "loop": self.loop, "speed": self.speed,
                "t_end": self.t_end, "integrator": self.integrator,
                "points": [p.to_dict() for p in self.points]}

    @classmethod
    def from_dict(cls, d: dict) -> "LcoSweep":
        """Inverse of :meth:`to_dict` (non-finite numbers come back as None)."""
        return cls(d["model"], d["loop"], d["speed"], d["t_end"], d["integrator"],
                   [LcoSweepPoint(**p) for p in d["points"]])

    def curve(self, freeplay_deg):
        return [p for p in self.points if p.freeplay_deg == freeplay_deg]


def lco_sweep(model=None, q_values: Sequence[float] = (),
              freeplay_deg: Sequence[float] = FREEPLAYS_DEG,
              *, case=None, controller=None, t_end: float = 60.0,
              pulse_moment: Optional[float] = None, pulse_ms: float = 10.0,
              integrator: str = "exact", discrete: bool = True, progress=None) -> LcoSweep:
    """LCO amplitude vs q from time simulation beside the describing function.

    Open loop (``model``): :func:`simulate_model` against :func:`asecli.lco.lco_vs_q`.
    Closed loop (``case`` and ``controller``): :func:`simulate_case` without command,
    quantiser or noise (the DF models neither) against
    :func:`asecli.closedloop.analysis.closed_loop_lco` (continuous controller; the simulation uses
    the discrete one unless ``discrete`` False). The initiating moment pulse defaults to
    5 N m × δ/0.2° for 10 ms: the loop is positively homogeneous in (δ, state, input), so
    scaling the pulse with δ starts every freeplay from the same relative amplitude
    (above the unstable DF branch of Model 1 at 500 Pa, below the stable one)."""
    from ..engine.lco import lco_vs_q

    qs = [float(_finite("q [Pa]", q, lo=0.0)) for q in q_values]
    if not qs:
        raise InvalidInput("lco_sweep: no q values")
    fps = [float(_finite("freeplay [deg]", d, positive=True)) for d in freeplay_deg]
    closed = case is not None or controller is not None
    if closed and (case is None or controller is None):
        raise InvalidInput("lco_sweep: a closed-loop sweep needs both a case and a controller")
    if closed:
        from ..closedloop.analysis import closed_loop_lco
        from ..io.cases import as_case

        c, K = as_case(case), _controller_obj(controller)
        m, speed = c.model, c.design.speed
        df = {}
        for q in qs:
            r = closed_loop_lco(m, K, speed, q, fps)
            for entry in r["lco"]:
                df[(q, entry["freeplay_deg"])] = (
                    [b["amplitude_deg"] for b in entry["branches"] if b["stable"]],
                    [b["amplitude_deg"] for b in entry["branches"] if not b["stable"]],
                    [float(b["frequency_hz"]) for b in entry["branches"] if b["stable"]])
    else:
        m = _model(model)
        speed = m.flight().speed
        curves = lco_vs_q(m, qs, fps)
        df = {(q, cu.freeplay_deg): (cu.amplitude_deg[i], cu.unstable_amplitude_deg[i], None)
              for cu in curves for i, q in enumerate(cu.q)}
    points = []
    total, done = len(qs) * len(fps), 0
    for d in fps:
        pm = 5.0 * d / 0.2 if pulse_moment is None else pulse_moment
        for q in qs:
            if closed:
                r = simulate_case(c, K, q, freeplay_deg=d, t_end=t_end, command="none",
                                  pulse_moment=pm, pulse_ms=pulse_ms, quantise=False,
                                  noise_lsb=0.0, integrator=integrator, discrete=discrete,
                                  sensitivity=False, bandwidth=False)
            else:
                r = simulate_model(m, q, d, pm, pulse_ms, t_end, integrator=integrator,
                                   sensitivity=False)
            stable, unstable, freqs = df[(q, d)]
            L = r.lco
            match = tol = agrees = predicted = None
            if L is not None and L.status == "lco" and stable:
                same = [a for i, a in enumerate(stable) if freqs is None or abs(
                    freqs[i] - L.frequency_hz) <= DF_FREQUENCY_MATCH * L.frequency_hz]
                predicted = bool(same)
                if same:
                    match = min(same, key=lambda a: abs(a - L.amplitude_deg))
                    tol = df_tolerance_deg(match, d, L.signals["gap"].distortion)
                    agrees = bool(abs(L.amplitude_deg - match) <= tol)
            points.append(LcoSweepPoint(
                q, d, L.status if L else "failed", L.amplitude_deg if L else math.nan,
                L.pitch_amplitude_deg if L else math.nan, L.frequency_hz if L else math.nan,
                L.signals["gap"].distortion if L else None, list(stable), list(unstable),
                match, tol, agrees, r.completed, freqs, predicted if freqs is not None else None))
            done += 1
            if progress:
                progress(done, total)
    return LcoSweep(m.name, "closed_loop" if closed else "aeroelastic", float(speed),
                    float(t_end), integrator, points)


# ----------------------------------------------------------------------------------
# Independent reference integrator (validation, bench)
# ----------------------------------------------------------------------------------
def scipy_reference(model, q: Optional[float] = None, freeplay_deg: float = 0.0,
                    pulses: Sequence = (), t_end: float = 1.0, *, output_rate: float = SAMPLE_RATE_HZ,
                    rtol: float = 1e-8, atol: float = 1e-10, method: str = "BDF",
                    restitution: float = 1.0, speed: Optional[float] = None) -> dict:
    """The open-loop AE run integrated by scipy's ``solve_ivp`` (``method``, the same
    tolerances as CVODE) on the engine's per-mode matrices (``_core.FreeplaySystem``:
    ż = A_m z + E_m u + f_m), with terminal events on the mode's guards and a restart in
    the target mode at each one. Shares only the mode matrices with the engine (not the
    integrator, event location or output logic). ``pulses``: (start, duration, force,
    moment) tuples. Returns {"t", "alpha", "gap", "h", "events": [t], "rhs_evals"}."""
    from scipy.integrate import solve_ivp

    m = _model(model)
    cond = m.flight()
    o = _base_options(_core.Loop.aeroelastic, "cvode", cond.speed if speed is None else speed,
                      cond.q if q is None else q, t_end, output_rate, freeplay_deg, restitution,
                      rtol, atol, 100000, 0.0)
    o.pulses = [_core.Pulse(*p) for p in pulses]
    sys_ = _core.FreeplaySystem(m.engine, o)
    n_out = int(round(t_end * output_rate))
    t_out = np.arange(n_out + 1) / output_rate
    rows = {k: np.asarray(sys_.signal_row(k)) for k in ("alpha", "h")}
    modes = {}

    def mode(i):
        if i not in modes:
            M = sys_.mode(i)
            modes[i] = (np.asarray(M.A), np.asarray(M.E), np.asarray(M.f), sys_.guards(i))
        return modes[i]

    def held(t):
        u = np.zeros(sys_.n_inputs)
        for p in pulses:
            if p[0] <= t < p[0] + p[1]:
                u[0] += p[2]
                u[1] += p[3]
        return u

    breaks = sorted({0.0, float(t_end)} | {b for p in pulses for b in (p[0], p[0] + p[1])
                                           if 0.0 < b < t_end})
    z = np.zeros(sys_.n_states)
    out = np.full((len(t_out), sys_.n_states), np.nan)
    out[0] = z
    cur = sys_.initial_mode(z, held(0.0))
    events, nfev = [], 0
    for a, b in zip(breaks[:-1], breaks[1:]):
        u = held(0.5 * (a + b))
        t = a
        while t < b:
            A, E, f, guards = mode(cur)
            c = E @ u + f

            def fun(_t, y, A=A, c=c):
                return A @ y + c

            evs = []
            for g in guards:
                gc, gd = np.asarray(g.c), float(np.asarray(g.e) @ u + g.d)

                def ev(_t, y, gc=gc, gd=gd):
                    return gc @ y + gd
                ev.terminal = True
                ev.direction = g.direction
                evs.append(ev)
            sol = solve_ivp(fun, (t, b), z, method=method, jac=A, rtol=rtol, atol=atol,
                            events=evs or None, dense_output=True)
            nfev += sol.nfev
            if sol.status == -1:
                raise NumericalError(f"solve_ivp failed at t = {t:.6g} s: {sol.message}")
            t_stop = float(sol.t[-1])
            sel = (t_out > t) & (t_out <= t_stop)
            if sel.any():
                out[sel] = sol.sol(t_out[sel]).T
            z = sol.y[:, -1]
            if sol.status == 1:
                i = min((te[0], i) for i, te in enumerate(sol.t_events) if te.size)[1]
                cur = guards[i].target
                events.append(t_stop)
            t = t_stop if sol.status == 1 else b
    alpha = out @ rows["alpha"]
    return {"t": t_out, "alpha": alpha, "gap": alpha, "h": out @ rows["h"], "events": events,
            "rhs_evals": nfev}

