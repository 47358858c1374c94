"""``simulate``: hybrid time simulation with freeplay, open loop (a model) or closed loop
(a case and a controller), one run or an LCO sweep beside the describing function."""
from __future__ import annotations

import math

from ..defaults import (FREEPLAYS_DEG, MAX_SIM_RUNS, PULSE_MS, SAMPLE_RATE_HZ, SIM_ATOL, SIM_MAX_STEPS,
                        SIM_RTOL, SIM_T_END_S)
from .common import (add_command, case_arg, degrees, emit, examples, load, output_options,
                     progress_bar)

EPILOG = examples(
    "asecli simulate data/models/model1.toml --q 500 --freeplay-deg 0.2 --pulse-moment 1 "
    "--pulse-ms 10 --t-end 40 --json",
    "asecli simulate data/models/model1.toml --q 500 --freeplay-deg 0.2 --integrator exact "
    "--csv h.csv --plot h.png",
    "asecli simulate --case 1 --controller out/case01/K.reduced.json --q 0 --freeplay-deg 0.05 "
    "--t-end 10",
    "asecli simulate data/cases/case01.toml --controller out/case01/K.reduced.json --command none "
    "--pulse-moment 1",
    "asecli simulate --case 1 --controller out/case01/K.reduced.json --command none "
    "--pulse-moment 1 --fault current_loss:0.5:1.5 --fault bias:2:0.1",
    "asecli simulate data/models/model1.toml --lco-sweep 300 700 9 --freeplay-deg "
    f"{degrees(FREEPLAYS_DEG)} --plot a.png") + """
exit codes: 0 success, 2 bad input, 3 numerical failure (partial CSV/plot/JSON still
written, marked "completed": false)."""


def register(sub):
    sm = add_command(sub, "simulate", cmd_simulate,
                     help="hybrid time simulation with freeplay (AE run or closed loop), LCO "
                          "and step metrics", epilog=EPILOG)
    sm.add_argument("target", nargs="?", metavar="MODEL|CASE",
                    help="model file (open-loop AE run), or a case file / 1-13 (closed loop)")
    sm.add_argument("--case", metavar="N|FILE", help="closed loop of this case (with --controller)")
    sm.add_argument("--controller", metavar="K.json", help="controller file (closed loop)")
    sm.add_argument("--q", type=float, help="dynamic pressure [Pa] at the flight-point (case: "
                    "design) airspeed; default the model's (case: design) q")
    sm.add_argument("--freeplay-deg", type=float, nargs="+", metavar="D",
                    help="freeplay half-width δ [deg] (total gap 2δ; default 0 = linear; "
                         "several with --lco-sweep)")
    sm.add_argument("--pulse-moment", type=float, metavar="NM",
                    help="pitch moment pulse [N m] (default 1 for a model, 0 for a case)")
    sm.add_argument("--pulse-force", type=float, default=0.0, metavar="N",
                    help="plunge force pulse [N]")
    sm.add_argument("--pulse-ms", type=float, default=PULSE_MS, metavar="MS",
                    help="pulse length [ms]")
    sm.add_argument("--t-end", type=float, default=SIM_T_END_S, metavar="T", help="run length [s]")
    sm.add_argument("--schedule", metavar="CSV",
                    help="flight condition over time: CSV with columns t [s], speed [m/s], "
                         "density [kg/m^3] or altitude [m] (ISA), mach (optional); applied "
                         "every 10 ms (docs/simulation.md)")
    sm.add_argument("--integrator", choices=("cvode", "exact"), default="cvode",
                    help="cvode: CVODE BDF with contact root finding; exact: matrix exponential "
                         "between contact events")
    sm.add_argument("--output-rate", type=float, default=SAMPLE_RATE_HZ, metavar="HZ",
                    help="rate of the recorded samples [Hz]")
    sm.add_argument("--restitution", type=float, default=1.0,
                    help="contact coefficient of restitution (1 = no contact damper)")
    # None: no stop (the engine's limit is then infinite)
    sm.add_argument("--fin-stop-deg", type=float, default=None, metavar="DEG",
                    help="travel stop at ±DEG of fin pitch (default: none; docs/simulation.md: "
                         "Travel stops)")
    sm.add_argument("--shaft-stop-deg", type=float, default=None, metavar="DEG",
                    help="travel stop at ±DEG of the actuator output shaft, case mode only "
                         "(default: none)")
    sm.add_argument("--stop-stiffness", type=float, default=0.0, metavar="NM_PER_RAD",
                    help="stiffness of the travel stops [N m/rad] (default 0 = 100 k_alpha)")
    sm.add_argument("--stop-restitution", type=float, default=1.0,
                    help="coefficient of restitution of the travel stops (1 = no damper)")
    sm.add_argument("--rtol", type=float, default=SIM_RTOL, help="CVODE relative tolerance")
    sm.add_argument("--atol", type=float, default=SIM_ATOL,
                    help="CVODE absolute tolerance (SI state units)")
    sm.add_argument("--max-steps", type=int, default=SIM_MAX_STEPS,
                    help="CVODE steps per output interval")
    g = sm.add_argument_group("closed loop (case mode)")
    g.add_argument("--command", dest="command_kind", choices=("step", "pulse", "sine", "none"),
                   default="step", help="command signal (default step)")
    g.add_argument("--command-deg", type=float, default=1.0, help="command amplitude [deg]")
    g.add_argument("--command-start", type=float, default=0.0, help="[s]")
    g.add_argument("--command-ms", type=float, default=10.0, help="command pulse length [ms]")
    g.add_argument("--command-hz", type=float, default=1.0, help="sine command frequency [Hz]")
    g.add_argument("--no-quantise", action="store_true", help="ideal sensor (no quantiser)")
    g.add_argument("--noise-lsb", type=float, default=1.0, help="uniform sensor noise [±LSB]")
    g.add_argument("--seed", type=int, default=1, help="noise seed")
    g.add_argument("--no-saturation", action="store_true", help="no torque saturation")
    g.add_argument("--continuous", action="store_true",
                   help="continuous controller instead of the discrete (Tustin) one")
    g.add_argument("--fault", action="append", default=[], metavar="KIND:START[:END][:VALUE]",
                   help="timed fault, repeatable (END inf = permanent). Sensor (the encoder "
                        "the controller reads): stuck, dropout (reads 0), hold:..:PERIOD_S, "
                        "bias:..:DEG, noise_burst:..:RMS_DEG; actuator: current_loss, "
                        "stuck_current, jammed_shaft, torque_constant:..:FACTOR. E.g. "
                        "current_loss:0.5, stuck:1:1.2, bias:0.5:2:0.1 (docs/simulation.md: "
                        "Faults)")
    sm.add_argument("--no-sensitivity", action="store_true",
                    help="skip the 1 %% pulse sensitivity rerun of non-settling runs")
    sm.add_argument("--lco-sweep", nargs=3, type=float, metavar=("LO", "HI", "N"),
                    help="LCO amplitude vs q on N points from simulation beside the DF")
    sm.add_argument("--csv", metavar="FILE", help="time histories (sweep: the points)")
    sm.add_argument("--plot", metavar="FILE", help="write the time histories (sweep: the "
                    "amplitudes beside the DF) as a figure (PNG)")
    output_options(sm)


def _target(a):
    """("model", model file) or ("case", case as typed: file or 1-13) of the input."""
    from pathlib import Path

    from ..errors import InvalidInput

    if a.case is not None and a.target is not None:
        raise InvalidInput("give the case either as MODEL|CASE or as --case, not both")
    spec = a.case if a.case is not None else a.target
    if spec is None:
        raise InvalidInput("simulate needs a model file, or a case (file, 1-13 or --case)")
    if spec.isdigit() or a.case is not None:
        return "case", spec
    try:
        import tomllib

        top = tomllib.loads(Path(spec).read_text())
    except (OSError, ValueError, UnicodeDecodeError):
        top = {}  # load_model reports the problem
    return ("case" if "case" in top else "model"), spec


def _model(spec, command):
    from pathlib import Path

    return load(str(Path(spec)), command)


def cmd_simulate(a):
    from ..errors import InvalidInput

    kind, spec = _target(a)
    if kind == "case" and a.controller is None:
        raise InvalidInput("a closed-loop simulation needs --controller K.json")
    if kind == "model" and a.controller is not None:
        raise InvalidInput("--controller needs a case (its design point and plant): "
                           "asecli simulate --case N|FILE --controller K.json")
    if a.lco_sweep and a.schedule:
        raise InvalidInput("--schedule does not combine with --lco-sweep (each sweep point "
                           "is one frozen flight condition)")
    stops = a.fin_stop_deg is not None or a.shaft_stop_deg is not None
    if a.lco_sweep and stops:
        raise InvalidInput("--fin-stop-deg/--shaft-stop-deg do not combine with --lco-sweep "
                           "(the sweep's amplitudes are of the freeplay LCO without stops)")
    if a.fault and kind == "model":
        raise InvalidInput("--fault needs a case: the model run has neither the actuator nor "
                           "the encoder in its loop (asecli simulate --case N|FILE "
                           "--controller K.json --fault ...)")
    if a.fault and a.lco_sweep:
        raise InvalidInput("--fault does not combine with --lco-sweep (the sweep's amplitudes "
                           "are of the fault-free LCO)")
    if kind == "model" and a.shaft_stop_deg is not None:
        raise InvalidInput("--shaft-stop-deg needs a case: the model run grounds the shaft "
                           "(theta = 0)")
    if a.lco_sweep:
        _lco_sweep(a, kind, spec)
    else:
        _single_run(a, kind, spec)


def _lco_sweep(a, kind, spec):
    import numpy as np

    from ..errors import InvalidInput
    from ..simulation.simulate import lco_sweep

    lo, hi, n = a.lco_sweep
    if not (n >= 1 and float(n).is_integer() and 0 <= lo <= hi):
        raise InvalidInput(f"--lco-sweep {lo} {hi} {n}: need 0 <= LO <= HI and an integer N >= 1")
    fps = list(FREEPLAYS_DEG) if a.freeplay_deg is None else a.freeplay_deg
    if n * len(fps) > MAX_SIM_RUNS:
        raise InvalidInput(f"--lco-sweep N {n:g} × {len(fps)} freeplays = {n * len(fps):g} runs: "
                           f"above the limit of {MAX_SIM_RUNS} runs; fewer points or freeplays")
    kw = dict(t_end=a.t_end, pulse_ms=a.pulse_ms, integrator=a.integrator,
              pulse_moment=a.pulse_moment, progress=progress_bar(a))
    qs = np.linspace(lo, hi, int(n))
    if kind == "case":
        r = lco_sweep(None, qs, fps, case=case_arg(spec), controller=a.controller,
                      discrete=not a.continuous, **kw)
    else:
        r = lco_sweep(_model(spec, a.command), qs, fps, **kw)
    if a.plot:
        from ..report.plots import plot_lco_sweep

        plot_lco_sweep(r, a.plot)
    if a.csv:
        _write_rows_csv(a.csv, [p.to_dict() for p in r.points])
    lines = [f"{r.model} ({r.loop}), {r.t_end:g} s runs ({r.integrator}):"]
    for p in r.points:
        df = ", ".join(f"{x:.4f}" for x in p.df_stable_deg) or "none"
        lines.append(f"  q = {p.q:8.2f} Pa  δ = {p.freeplay_deg:g}°  sim {p.status:11s} "
                     f"{p.amplitude_deg:9.4f}°  DF stable {df}"
                     + (f"  (|Δ| {abs(p.amplitude_deg - p.df_match_deg):.4f}° <= bound "
                        f"{p.tolerance_deg:.4f}°: {p.agrees})" if p.agrees is not None else "")
                     + ("  (no DF branch at this frequency)" if p.predicted is False else ""))
    emit(r.to_dict(), a.json, "\n".join(lines))


def _single_run(a, kind, spec):
    from ..errors import InvalidInput, NumericalError
    from ..simulation.simulate import simulate_case, simulate_model

    fps = a.freeplay_deg or [0.0]
    if len(fps) != 1:
        raise InvalidInput("--freeplay-deg takes one value (several only with --lco-sweep)")
    common = dict(freeplay_deg=fps[0], t_end=a.t_end, integrator=a.integrator,
                  output_rate=a.output_rate, restitution=a.restitution, rtol=a.rtol,
                  atol=a.atol, max_steps=a.max_steps, pulse_ms=a.pulse_ms,
                  pulse_force=a.pulse_force,
                  sensitivity=False if a.no_sensitivity else "auto",
                  schedule=a.schedule,
                  fin_stop_deg=math.inf if a.fin_stop_deg is None else a.fin_stop_deg,
                  stop_stiffness=a.stop_stiffness, stop_restitution=a.stop_restitution)
    if kind == "case":
        from ..simulation.faults import parse_fault

        common["shaft_stop_deg"] = (math.inf if a.shaft_stop_deg is None
                                    else a.shaft_stop_deg)
        faults = []
        for text in a.fault:
            try:
                faults.append(parse_fault(text))
            except InvalidInput as e:
                raise InvalidInput(f"--{e}") from None  # "--fault 'TEXT': why"
        common["faults"] = faults
        r = simulate_case(case_arg(spec), a.controller, a.q, command=a.command_kind,
                          command_deg=a.command_deg, command_start=a.command_start,
                          command_ms=a.command_ms, command_hz=a.command_hz,
                          pulse_moment=a.pulse_moment or 0.0, quantise=not a.no_quantise,
                          noise_lsb=a.noise_lsb, seed=a.seed, saturate=not a.no_saturation,
                          discrete=not a.continuous, **common)
    else:
        r = simulate_model(_model(spec, a.command), a.q,
                           pulse_moment=1.0 if a.pulse_moment is None else a.pulse_moment,
                           **common)
    if a.csv:
        r.write_csv(a.csv)
    if a.plot:
        from ..report.plots import plot_simulation

        plot_simulation(r, a.plot)
    d = r.to_dict()
    L, st = r.lco, r.step
    lines = [f"{r.model} {r.loop} run, {r.integrator}: q = {r.q:.2f} Pa, U = {r.speed:.3f} m/s, "
             f"δ = {r.freeplay_deg:g}°, {r.t_reached:g} of {r.t_end:g} s, "
             f"{d['steps']} steps, {d['events']} contact/saturation events, "
             f"{r.stats['wall_seconds']:.3f} s wall"
             + (f"; flight condition from {a.schedule} (q and U above: the options', "
                "replaced from t = 0)" if a.schedule else "")]
    if L:
        lines.append(f"LCO: {L.status}; amplitude α − θ {L.amplitude_deg:.5g}°, pitch "
                     f"{L.pitch_amplitude_deg:.5g}°, f = {L.frequency_hz:.4f} Hz"
                     + (f", harmonics (deg) {', '.join(f'{x:.3g}' for x in L.signals['gap'].harmonics[:5])}"
                        if L.signals["gap"].harmonics else ""))
    if st:
        def fmt(x, unit):
            return "—" if x is None else f"{x:.4g}{unit}"
        lines.append(f"step {st['amplitude_deg']:g}°: ω_n {fmt(st['omega_n_hz'], ' Hz')}, t_r5% "
                     f"{fmt(st['rise_time_s'], ' s')}, t_s {fmt(st['settling_time_s'], ' s')}, "
                     f"M_p {fmt(st['overshoot_pct'], ' %')}, e_ss {fmt(st['ess_mean_deg'], '°')}"
                     f" ± {fmt(st['ess_half_pp_deg'], '°')}, "
                     f"δαθ {st['max_spring_deflection_deg']:.4f}°, "
                     f"cr1-4 {st['cr1_A']:.3f} {st['cr2_A']:.3f} {st['cr3_A']:.3f} "
                     f"{st['cr4_A']:.3f} A")
    if r.diverged:
        travel = "non-finite" if d["max_pitch_deg"] is None else f"{d['max_pitch_deg']:.4g}°"
        lines.append(f"DIVERGED: pitch travel {travel} (limit "
                     f"{d['diverged_pitch_limit_deg']:g}°)"
                     + (", oscillation growing" if L and L.status == "growing" else "")
                     + "; step metrics not reported")
    if r.settings.get("faults"):
        lines.append("faults: " + ", ".join(a.fault))
    if r.sensitivity:
        ts = r.sensitivity["separation_time_s"]
        lines.append("sensitivity (pulse × 1.01): " + (f"trajectories separate at t = {ts:.4g} s"
                                                        if ts is not None else "no separation"))
    for f in (a.csv, a.plot):
        if f:
            lines.append(f"wrote {f}")
    emit(d, a.json, "\n".join(lines))
    if not r.completed:
        raise NumericalError(f"{r.message} (partial result up to t = {r.t_reached:g} s)")


def _write_rows_csv(path, rows):
    import csv

    with open(path, "w", newline="") as fh:
        keys = list(rows[0]) if rows else []
        w = csv.writer(fh)
        w.writerow(keys)
        for row in rows:
            w.writerow([";".join(f"{x:.8g}" for x in v) if isinstance(v, list) else v
                        for v in (row[k] for k in keys)])
