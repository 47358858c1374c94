"""Open-loop commands: ``flutter``, ``sweep``, ``envelope``, ``matchpoint``, ``lco`` and
``study``."""
from __future__ import annotations

import math
from pathlib import Path

from ..defaults import (CLEARANCE_G_REQUIRED as G_REQUIRED,
                        CLEARANCE_MARGIN_Q as MARGIN_Q, CLEARANCE_MARGIN_SPEED as MARGIN_SPEED,
                        FLUTTER_TOLERANCE, FREEPLAYS_DEG, MATCHPOINT_ALTITUDE_RANGE,
                        MAX_SCAN_POINTS)
from .common import (JSON_HELP, add_command, condition, degrees, emit, examples,
                     flight_options, load, output_options, progress_bar, report_folder_options)

MODEL_HELP = "model file (TOML; the bundled ones are data/models/model1-3.toml)"

AERO_VALIDITY = """validity of the aerodynamic models:
  steady, quasi-steady, incompressible  incompressible theory (M < 0.3 strictly;
                                        speed searches stop at M 0.8 by default)
  compressible, indicial = auto         Mazelsky-Drischler tables at M 0.5/0.6/0.7,
                                        generic subsonic (Leishman) for 0 < M <= 0.8,
                                        supersonic linear theory for M >= 1.2;
                                        0.8 < M < 1.2 (transonic) is refused
  piston                                first-order piston theory, M >= 1.2
                                        (warned below M 1.6)
  A compressible model's --altitude/--mach also selects its aerodynamics."""


def register(sub):
    f = add_command(sub, "flutter", cmd_flutter,
                    help="first instability above/below the flight point",
                    epilog=examples(
                        "asecli flutter data/models/model1.toml --json",
                        "asecli flutter data/models/model1.toml --vary speed --method pk",
                        "asecli flutter data/models/model1.toml --speed 20 --density 1.225 "
                        "--range 0 3000",
                        "asecli flutter data/models/model2.toml --altitude 0 --mach 0.6 "
                        "--method pk") + "\n" + AERO_VALIDITY)
    f.add_argument("model", help=MODEL_HELP)
    flight_options(f)
    f.add_argument("--vary", choices=("q", "speed"), default="q",
                   help="q: dynamic pressure at fixed airspeed; speed: airspeed at fixed density")
    f.add_argument("--method", choices=("mu", "p", "pk", "k"), default="mu",
                   help="mu: μ-method on the δq LFT; p: p-method on the rebuilt model; pk, k: "
                        "frequency-domain methods on the exact aerodynamic transfer")
    f.add_argument("--range", nargs=2, type=float, metavar=("LO", "HI"),
                   help="bounds of the varied quantity (absolute q [Pa] or speed [m/s])")
    f.add_argument("--tolerance", type=float, default=FLUTTER_TOLERANCE,
                   help="on the varied quantity")
    f.add_argument("--algorithm", choices=("brent", "bisection"), default="brent",
                   help="refinement of the bracketed crossing")
    f.add_argument("--json", action="store_true", help=JSON_HELP)

    s = add_command(sub, "sweep", cmd_sweep, help="p-method eigenvalue sweep with mode tracking",
                    epilog=examples(
                        "asecli sweep data/models/model1.toml --vary q --start 0 --stop 1000 "
                        "--points 1001 --plot s.png",
                        "asecli sweep data/models/model1.toml --vary speed --start 5 --stop 40 "
                        "--points 200 --csv s.csv"))
    s.add_argument("model", help=MODEL_HELP)
    flight_options(s)
    s.add_argument("--vary", choices=("q", "speed"), required=True,
                   help="q: dynamic pressure at fixed airspeed; speed: airspeed at fixed density")
    s.add_argument("--start", type=float, required=True, help="absolute q [Pa] or speed [m/s]")
    s.add_argument("--stop", type=float, required=True, help="absolute q [Pa] or speed [m/s]")
    s.add_argument("--points", type=int, default=1001, help="sweep points, ends included")
    s.add_argument("--plot", metavar="FILE", help="write the sweep figure (PNG)")
    s.add_argument("--csv", metavar="FILE",
                   help="write each mode's frequency, damping ratio and eigenvalue per point")
    c = s.add_argument_group("flutter clearance (defaults: MIL-A-8870C)")
    c.add_argument("--clearance", action="store_true",
                   help="check the clearance criterion: pass/fail line and JSON 'clearance'")
    c.add_argument("--limit-speed", type=float, metavar="U",
                   help="limit airspeed [m/s] of --vary speed (default: the flight point's; "
                        "implies --clearance)")
    c.add_argument("--limit-q", type=float, metavar="Q",
                   help="limit dynamic pressure [Pa] of --vary q (default: the flight point's; "
                        "implies --clearance)")
    c.add_argument("--margin-speed", type=float, default=MARGIN_SPEED, metavar="F",
                   help="required flutter speed / limit speed (--vary speed)")
    c.add_argument("--margin-q", type=float, default=MARGIN_Q, metavar="F",
                   help="required flutter q / limit q (--vary q)")
    c.add_argument("--g-required", type=float, default=G_REQUIRED, metavar="G",
                   help="least structural damping g = 2 zeta of every mode up to the limit")
    c.add_argument("--vg-plot", metavar="FILE",
                   help="write the V-g/V-f (q-g/q-f) figure with the clearance lines (PNG; "
                        "implies --clearance)")
    s.add_argument("--json", action="store_true", help=JSON_HELP)
    s.add_argument("--quiet", action="store_true", help="no progress bar")

    e = add_command(sub, "envelope", cmd_envelope, help="flutter envelope (altitude vs airspeed)",
                    epilog=examples(
                        "asecli envelope data/models/model1.toml --plot env.png",
                        "asecli envelope data/models/model1.toml --alt-min -30000 --alt-max "
                        "20000 --alt-step 5000 --json"))
    e.add_argument("model", help=MODEL_HELP)
    e.add_argument("--alt-min", type=float, default=-20000.0, help="[m]")
    e.add_argument("--alt-max", type=float, default=20000.0, help="[m]")
    e.add_argument("--alt-step", type=float, default=2000.0, help="[m]")
    e.add_argument("--mach", type=float, nargs="+",
                   help="Mach lines of a compressible/piston model (default: the model's Mach)")
    e.add_argument("--plot", metavar="FILE", help="write the envelope figure (PNG)")
    output_options(e)

    lo, hi = MATCHPOINT_ALTITUDE_RANGE
    mp = add_command(sub, "matchpoint", cmd_matchpoint,
                     help="match point (Mach, altitude, speed) at fixed Mach",
                     epilog=examples("asecli matchpoint data/models/model2.toml --mach 0.6 --json",
                                     "asecli matchpoint data/models/model3.toml --mach 1.2"))
    mp.add_argument("model", help=MODEL_HELP)
    mp.add_argument("--mach", type=float, help="Mach number (default: the model's)")
    mp.add_argument("--alt-min", type=float, default=lo,
                    help=f"[m]; below 0 is the ISA continuation (default {lo:g})")
    mp.add_argument("--alt-max", type=float, default=hi, help=f"[m] (default {hi:g})")
    mp.add_argument("--json", action="store_true", help=JSON_HELP)

    c = add_command(sub, "lco", cmd_lco, help="describing-function LCO search for pitch freeplay",
                    epilog=examples(
                        "asecli lco data/models/model1.toml --q 500 --freeplay-deg 0.2 --json",
                        "asecli lco data/models/model1.toml --q 500 --freeplay-deg 0.1 "
                        "--plot keq.png",
                        "asecli lco data/models/model1.toml --q-sweep 200 700 26 --freeplay-deg "
                        f"{degrees(FREEPLAYS_DEG)} --plot a.png"))
    c.add_argument("model", help=MODEL_HELP)
    flight_options(c)
    grp = c.add_mutually_exclusive_group(required=True)
    grp.add_argument("--q", type=float, help="dynamic pressure [Pa] at the flight-point airspeed")
    grp.add_argument("--q-sweep", nargs=3, type=float, metavar=("LO", "HI", "N"),
                     help="LCO amplitude vs q on N points")
    c.add_argument("--freeplay-deg", type=float, nargs="+", required=True,
                   help="freeplay half-width δ [deg] (total gap 2δ)")
    c.add_argument("--plot", metavar="FILE",
                   help="write the k_eq scan (--q) or the amplitude curves (--q-sweep) (PNG)")
    output_options(c)

    st = add_command(sub, "study", cmd_study,
                     help="complete flutter study of a model, plots and report",
                     epilog=examples(
                         "asecli study data/models/model1.toml --out out/model1",
                         "asecli study data/models/model2.toml --mach 0.5 0.6 0.7 --out "
                         "out/model2"))
    st.add_argument("model", help=MODEL_HELP)
    st.add_argument("--out", metavar="DIR",
                    help="report folder (default out/<model file name without .toml>)")
    report_folder_options(st, "out", default=lambda a: f"out/{Path(a.model).stem}")
    st.add_argument("--mach", type=float, nargs="+",
                    help="Mach numbers of a compressible model's study (default: the model's)")
    st.add_argument("--quiet", action="store_true", help="no progress messages on stderr")


def _fmt_instability(tag, x, unit_q="Pa"):
    if x is None:
        return f"{tag}: none in range"
    return (f"{tag}: q = {x['q']:.2f} {unit_q} (δq = {x['delta_q']:+.2f} {unit_q}), "
            f"U = {x['speed']:.3f} "
            f"m/s, f = {x['frequency_hz']:.4f} Hz, mode {x['mode']}")


def _fmt_boundary(side, r):
    """One side of a flutter result; "none" says what was searched and from what start."""
    x = r[side]
    start = "unstable" if r["unstable_at_start"] else "stable"
    if x is None:
        q, unit, fmt = (r["q0"], "Pa", ".2f") if r["vary"] == "q" else (r["speed"], "m/s", ".3f")
        lo, hi = (q, r["range"][1]) if side == "upper" else (r["range"][0], q)
        return (f"{side}: no boundary for {r['vary']} in [{lo:{fmt}}, {hi:{fmt}}] {unit} "
                f"(start point {start})")
    becomes = " (becomes stable)" if r["unstable_at_start"] else ""
    return _fmt_instability(side, x) + becomes


def cmd_flutter(a):
    from ..engine.flutter import flutter
    from ..engine.model import describe_conversion

    m = load(a.model, a.command, a.altitude, a.mach)
    r = flutter(m, vary=a.vary, method=a.method, condition=condition(m, a), range=a.range,
                tolerance=a.tolerance, algorithm=a.algorithm).to_dict()
    r["converted_inputs"] = m.converted_inputs()
    r["modes"] = m.natural_frequencies_hz()  # in-vacuo natural frequencies [Hz]
    r["states"] = m.state_count()
    r["finite_span"] = m.finite_span()  # None unless [aero] finite_span is set
    r["aero_reduction"] = red = m.aero_reduction()  # None unless [aero] reduction is set
    if red:
        for side in ("upper", "lower"):
            x = r[side]
            k = x and 2 * math.pi * x["frequency_hz"] * red["semichord"] / x["speed"]
            if k and k > red["k_max"]:
                r["notes"].append(f"{side}: its reduced frequency k = {k:.3g} is above the aero "
                                  f"reduction's k_max = {red['k_max']:g}: the fit error "
                                  "reported does not cover it (raise [aero] k_max)")
    text = "\n".join([f"{r['model']} ({r['regime']}: {r['aero']}), method {r['method']}, "
                      f"vary {r['vary']}: "
                      f"start U = {r['speed']:.3f} m/s, ρ = {r['density']:.5g} kg/m³, "
                      f"q0 = {r['q0']:.2f} Pa, range {r['range'][0]:.6g}…{r['range'][1]:.6g} "
                      f"{'Pa' if r['vary'] == 'q' else 'm/s'}",
                      _fmt_boundary("upper", r), _fmt_boundary("lower", r)]
                     + [f"note: {n}" for n in r["notes"]]
                     + [describe_conversion(c) for c in r["converted_inputs"]]
                     + ([f"beam modes: {', '.join(f'{f:.4g}' for f in r['modes'])} Hz; "
                         f"{r['states']} states"] if m.is_beam else [])
                     + ([f"aero reduction: {red['form']}, {red['lags']} lags, "
                         f"{red['unreduced_states']} → {red['states']} states, fit error "
                         f"{red['fit_error']:.2e} (largest at k = {red['fit_error_k']:.3g}, "
                         f"k ≤ {red['k_max']:g})"] if red else []))
    emit(r, a.json, text)


def cmd_sweep(a):
    from ..engine.flutter import sweep

    m = load(a.model, a.command, a.altitude, a.mach)
    r = sweep(m, vary=a.vary, start=a.start, stop=a.stop, points=a.points,
              condition=condition(m, a), progress=progress_bar(a))
    if a.plot:
        from ..report.plots import plot_sweep

        plot_sweep(r, a.plot)
    if a.csv:
        _write_sweep_csv(r, a.csv)
    d = r.to_dict()
    fl = d["flutter"]
    text = (f"{len(r.values)} points, {len(r.modes)} modes ({', '.join(x.label for x in r.modes)}); "
            + ("first damping zero crossing: " + _fmt_instability("flutter", fl)[9:]
               if fl else "no damping zero crossing in the sweep"))
    if a.clearance or a.vg_plot or a.limit_q is not None or a.limit_speed is not None:
        d["clearance"] = _clearance(a, m, r)
        text += "\n" + _clearance_line(d["clearance"])
    emit(d, a.json, text)


def _clearance(a, m, r):
    from ..engine.clearance import Criterion, clearance

    cond = condition(m, a)
    limit = (a.limit_q if a.limit_q is not None else cond.q) if r.vary == "q" else \
        (a.limit_speed if a.limit_speed is not None else cond.speed)
    other = a.limit_speed if r.vary == "q" else a.limit_q
    if other is not None:
        from ..errors import InvalidInput

        raise InvalidInput(f"--limit-{'speed' if r.vary == 'q' else 'q'} does not apply to "
                           f"--vary {r.vary}; use --limit-{'q' if r.vary == 'q' else 'speed'}")
    c = clearance(r, limit, Criterion(a.margin_speed, a.margin_q, a.g_required))
    if a.vg_plot:
        from ..report.plots import plot_vg

        plot_vg(r, c, a.vg_plot)
    return c


def _clearance_line(c):
    key = c["criterion"]["applies_to"]
    unit = "Pa" if key == "q" else "m/s"
    margin = c["criterion"]["margin_q" if key == "q" else "margin_speed"]
    fl = c[f"flutter_{key}"]
    g = c["min_g_below_limit"]
    head = (f"clearance {'PASS' if c['pass'] else 'FAIL'} (MIL-A-8870C defaults: flutter "
            f"{key} >= {margin:g} x limit {c[f'limit_{key}']:.6g} {unit} = "
            f"{c[f'required_flutter_{key}']:.6g} {unit}; g >= {c['criterion']['g_required']:g} "
            f"up to the limit): flutter {key} "
            + ("none in the sweep" if fl is None else f"{fl:.6g} {unit}")
            + (", no oscillatory mode" if g is None else
               f", least g = {g:.4f} ({c['min_g_mode']} at {c[f'min_g_at_{key}']:.6g} {unit})"))
    return "\n".join([head, *(f"  fails: {x}" for x in c["reasons"])])


def _write_sweep_csv(r, path):
    import csv

    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        unit = "q_Pa" if r.vary == "q" else "speed_m_s"
        header = [unit]
        for i, m in enumerate(r.modes):
            header += [f"mode{i}_{m.label}_frequency_hz", f"mode{i}_{m.label}_damping_ratio",
                       f"mode{i}_{m.label}_real", f"mode{i}_{m.label}_imag"]
        w.writerow(header)
        for j, x in enumerate(r.values):
            row = [x]
            for m in r.modes:
                row += [m.frequency_hz[j], m.damping_ratio[j], m.eigenvalues[j].real,
                        m.eigenvalues[j].imag]
            w.writerow(row)


def cmd_envelope(a):
    import numpy as np

    from ..errors import InvalidInput

    m = load(a.model, a.command)
    if a.mach and not m.compressible:
        raise InvalidInput(f"envelope --mach needs Mach-dependent aerodynamics (regime "
                           f"compressible or piston); {a.model} has regime {m.regime}")
    if not (a.alt_step > 0 and a.alt_max >= a.alt_min):
        raise InvalidInput(f"--alt-min {a.alt_min} --alt-max {a.alt_max} --alt-step {a.alt_step}:"
                           " need alt-min <= alt-max and alt-step > 0")
    if (a.alt_max - a.alt_min) / a.alt_step + 1 > MAX_SCAN_POINTS:
        raise InvalidInput(f"--alt-step {a.alt_step:g}: more than {MAX_SCAN_POINTS} altitudes "
                           "between --alt-min and --alt-max (the limit); use a larger step")
    alts = np.arange(a.alt_min, a.alt_max + 0.5 * a.alt_step, a.alt_step)
    if m.compressible:
        from ..engine.matchpoint import mach_envelope

        r = mach_envelope(m, a.mach or [m.mach], alts, progress=progress_bar(a))
        if a.plot:
            from ..report.plots import plot_mach_envelope

            plot_mach_envelope(r, a.plot)
        lines = []
        for ln in r.lines:
            mp = ln["match"]
            lines.append(f"M {ln['mach']:g} ({ln['aero']['description']}): "
                         + (f"match point {mp['altitude']:.0f} m, U = {mp['speed']:.2f} m/s, "
                            f"q = {mp['q']:.0f} Pa, f = {mp['frequency_hz']:.3f} Hz"
                            if mp["altitude"] is not None else "no match point in range"))
            lines += [f"  {p['altitude']:9.0f} m  U = {p['speed']:8.2f} m/s  q = {p['q']:10.1f} Pa"
                      f"  f = {p['frequency_hz']:.3f} Hz" for p in ln["points"]]
        emit(r.to_dict(), a.json, "\n".join(lines))
        return
    from ..engine.flutter import envelope

    r = envelope(m, alts, progress=progress_bar(a))
    if a.plot:
        from ..report.plots import plot_envelope

        plot_envelope(r, a.plot)
    lines = [f"{p['altitude']:9.0f} m  U = {p['speed']:8.3f} m/s  q = {p['q']:9.2f} Pa  "
             f"f = {p['frequency_hz']:.3f} Hz  M = {p['mach']:.3f}" for p in r.points]
    emit(r.to_dict(), a.json, "\n".join(lines))


def cmd_matchpoint(a):
    from ..engine.matchpoint import matchpoint

    m = load(a.model, a.command)
    r = matchpoint(m, a.mach, altitude_range=(a.alt_min, a.alt_max)).to_dict()
    if r["altitude"] is None:
        text = f"{r['model']} M {r['mach']:g}: " + "; ".join(r["notes"])
    else:
        text = "\n".join(
            [f"{r['model']} M {r['mach']:g} ({r['aero']['description']}): match point at "
             f"{r['altitude']:.1f} m, U = {r['speed']:.3f} m/s, ρ = {r['density']:.5g} kg/m³, "
             f"q = {r['q']:.1f} Pa, f = {r['frequency_hz']:.4f} Hz, mode {r['mode']}",
             f"iteration {r['iteration']['altitude']:.1f} m in {r['iteration']['iterations']} "
             f"steps; root solve {r['root']['altitude']:.1f} m; agreement "
             f"{r['agreement_m']:.2f} m"] + [f"note: {n}" for n in r["notes"]])
    emit(r, a.json, text)


def cmd_lco(a):
    from ..engine.lco import keq_scan, lco, lco_vs_q
    from ..errors import InvalidInput

    m = load(a.model, a.command, a.altitude, a.mach)
    cond = condition(m, a)
    if a.q is not None:
        if len(a.freeplay_deg) != 1:
            raise InvalidInput("--q takes one --freeplay-deg value (use --q-sweep for several)")
        r = lco(m, a.q, a.freeplay_deg[0], condition=cond).to_dict()
        if a.plot:
            from ..report.plots import plot_keq_scan

            plot_keq_scan(keq_scan(m, a.q, condition=cond),
                          m.shaft_stiffness("the describing-function LCO"), a.plot,
                          title=f"{m.name}: modes vs k_eq at q = {a.q:g} Pa")
        n_lco = sum(b["kind"] == "lco" for b in r["lco"])
        n_static = len(r["lco"]) - n_lco
        lines = [f"q = {r['q']:.2f} Pa, freeplay ±{r['freeplay_deg']}°: {n_lco} LCO(s)"
                 + (f", {n_static} static (divergence-like) branch(es)" if n_static else "")]
        lines += [f"  {'stable' if b['stable'] else 'unstable'} "
                  + ("LCO" if b["kind"] == "lco" else "static (divergence-like) branch, not an LCO")
                  + f": k_eq = {b['k_eq']:.4g} N m/rad, f = {b['frequency_hz']:.4f} Hz, "
                  f"amplitude {b['amplitude_deg']:.4f}° (freeplay spring deflection α − θ; "
                  f"fin pitch α {b['pitch_amplitude_deg']:.4f}°)" for b in r["lco"]]
        if r["linear_unstable"]:
            lines.append("note: the linear system (no freeplay) is unstable at this q")
        emit(r, a.json, "\n".join(lines))
        return
    lo, hi, n = a.q_sweep
    if not (2 <= n <= MAX_SCAN_POINTS and float(n).is_integer() and 0 <= lo < hi):
        raise InvalidInput(f"--q-sweep {lo} {hi} {n}: need 0 <= LO < HI and an integer N in "
                           f"[2, {MAX_SCAN_POINTS}]")
    import numpy as np

    qs = np.linspace(lo, hi, int(n))
    curves = lco_vs_q(m, qs, a.freeplay_deg, condition=cond, progress=progress_bar(a))
    if a.plot:
        from ..report.plots import plot_lco_curves

        plot_lco_curves(curves, a.plot, title=f"{m.name}: DF LCO amplitude vs q")
    d = {"model": m.name, "speed": cond.speed, "curves": [c.to_dict() for c in curves]}
    lines = [f"freeplay {c.freeplay_deg}°: stable LCO at {sum(bool(x) for x in c.amplitude_deg)}"
             f" of {len(c.q)} q values ({lo:g}…{hi:g} Pa)"
             + (f"; static (divergence-like) branch at "
                f"{sum(bool(x) for x in c.static_amplitude_deg)}"
                if any(c.static_amplitude_deg) else "") for c in curves]
    emit(d, a.json, "\n".join(lines))


def cmd_study(a):
    from ..engine.model import load_model
    from ..errors import InvalidInput

    if load_model(a.model).compressible:
        from ..studies.mach_study import run_mach_study

        out = run_mach_study(a.model, a.mach, a.out, quiet=a.quiet)
    elif a.mach:
        raise InvalidInput(f"study --mach needs a compressible model; {a.model} is "
                           "incompressible")
    else:
        from ..studies.study import run_study

        out = run_study(a.model, a.out, quiet=a.quiet)
    print(f"report written to {out}")
