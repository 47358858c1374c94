"""``asecli`` command line (spec 06 §6.4): parse, validate, call the library, print.

Exit codes: 0 success, 2 bad input, 3 numerical failure. Results go to stdout
(``--json``: JSON only); messages and progress bars to stderr.
"""
from __future__ import annotations

import argparse
import json
import sys

EPILOG_FLUTTER = """examples:
  asecli flutter data/models/model1.toml --json
  asecli flutter data/models/model1.toml --vary speed --method pk
  asecli flutter data/models/model1.toml --speed 20 --density 1.225 --range 0 3000
  asecli flutter data/models/model2.toml --altitude 0 --mach 0.6 --method pk
""" + """validity of the aerodynamic models:
  steady, quasi-steady, incompressible  incompressible theory (M < 0.3 strictly;
                                        speed searches stop at M 0.8 by default)
  compressible, indicial = auto         Mazelsky-Drischler tables at M 0.5/0.6/0.7,
                                        generic subsonic (Leishman) for 0 < M <= 0.8,
                                        supersonic linear theory for M >= 1.2;
                                        0.8 < M < 1.2 (transonic) is refused
  piston                                first-order piston theory, M >= 1.2
                                        (warned below M 1.6)
  A compressible model's --altitude/--mach also selects its aerodynamics."""


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors and exit code 2."""

    def error(self, message):
        sys.stderr.write(f"asecli {self.prog.split()[-1]}: error: {message}\n")
        sys.exit(2)


def _flight_options(p):
    g = p.add_argument_group("flight point (default: the model file's)")
    g.add_argument("--altitude", type=float, help="ISA altitude [m] (with --mach)")
    g.add_argument("--mach", type=float, help="Mach number (with --altitude)")
    g.add_argument("--speed", type=float, help="airspeed [m/s] (with --density)")
    g.add_argument("--density", type=float, help="air density [kg/m^3] (with --speed)")


def _build_parser():
    p = _Parser(prog="asecli", description="Aeroservoelastic analysis of all-movable fins: "
                "flutter searches, sweeps, envelopes and freeplay LCO.",
                formatter_class=argparse.RawDescriptionHelpFormatter,
                epilog="Run 'asecli COMMAND --help' for the options and examples of a command.")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    raw = argparse.RawDescriptionHelpFormatter

    f = sub.add_parser("flutter", help="first instability above/below the flight point",
                       epilog=EPILOG_FLUTTER, formatter_class=raw)
    f.add_argument("model")
    _flight_options(f)
    f.add_argument("--vary", choices=("q", "speed"), default="q",
                   help="q: dynamic pressure at fixed airspeed; speed: airspeed at fixed density")
    f.add_argument("--method", choices=("mu", "p", "pk", "k"), default="mu")
    f.add_argument("--range", nargs=2, type=float, metavar=("LO", "HI"),
                   help="bounds of the varied quantity (absolute q [Pa] or speed [m/s])")
    f.add_argument("--tolerance", type=float, default=0.01, help="on the varied quantity")
    f.add_argument("--algorithm", choices=("brent", "bisection"), default="brent")
    f.add_argument("--json", action="store_true")

    s = sub.add_parser("sweep", help="p-method eigenvalue sweep with mode tracking",
                       formatter_class=raw, epilog="""examples:
  asecli sweep data/models/model1.toml --vary q --start 0 --stop 1000 --points 1001 --plot s.png
  asecli sweep data/models/model1.toml --vary speed --start 5 --stop 40 --points 200 --csv s.csv""")
    s.add_argument("model")
    _flight_options(s)
    s.add_argument("--vary", choices=("q", "speed"), required=True)
    s.add_argument("--start", type=float, required=True, help="absolute q [Pa] or speed [m/s]")
    s.add_argument("--stop", type=float, required=True)
    s.add_argument("--points", type=int, default=1001)
    s.add_argument("--plot", metavar="FILE")
    s.add_argument("--csv", metavar="FILE")
    s.add_argument("--json", action="store_true")
    s.add_argument("--quiet", action="store_true", help="no progress bar")

    e = sub.add_parser("envelope", help="flutter envelope (altitude vs airspeed)",
                       formatter_class=raw, epilog="""examples:
  asecli envelope data/models/model1.toml --plot env.png
  asecli envelope data/models/model1.toml --alt-min -30000 --alt-max 20000 --alt-step 5000 --json""")
    e.add_argument("model")
    e.add_argument("--alt-min", type=float, default=-20000.0, help="[m]")
    e.add_argument("--alt-max", type=float, default=20000.0, help="[m]")
    e.add_argument("--alt-step", type=float, default=2000.0, help="[m]")
    e.add_argument("--mach", type=float, nargs="+",
                   help="Mach lines of a compressible/piston model (default: the model's Mach)")
    e.add_argument("--plot", metavar="FILE")
    e.add_argument("--json", action="store_true")
    e.add_argument("--quiet", action="store_true")

    mp = sub.add_parser("matchpoint", help="match point (Mach, altitude, speed) at fixed Mach",
                        formatter_class=raw, epilog="""examples:
  asecli matchpoint data/models/model2.toml --mach 0.6 --json
  asecli matchpoint data/models/model3.toml --mach 1.2""")
    mp.add_argument("model")
    mp.add_argument("--mach", type=float, help="Mach number (default: the model's)")
    mp.add_argument("--alt-min", type=float, default=-35000.0,
                    help="[m]; below 0 is the ISA continuation (default -35000)")
    mp.add_argument("--alt-max", type=float, default=40000.0, help="[m] (default 40000)")
    mp.add_argument("--json", action="store_true")

    c = sub.add_parser("lco", help="describing-function LCO search for pitch freeplay",
                       formatter_class=raw, epilog="""examples:
  asecli lco data/models/model1.toml --q 500 --freeplay-deg 0.2 --json
  asecli lco data/models/model1.toml --q 500 --freeplay-deg 0.1 --plot keq.png
  asecli lco data/models/model1.toml --q-sweep 200 700 26 --freeplay-deg 0.05 0.1 0.2 0.4 --plot a.png""")
    c.add_argument("model")
    _flight_options(c)
    grp = c.add_mutually_exclusive_group(required=True)
    grp.add_argument("--q", type=float, help="dynamic pressure [Pa] at the flight-point airspeed")
    grp.add_argument("--q-sweep", nargs=3, type=float, metavar=("LO", "HI", "N"),
                     help="LCO amplitude vs q on N points")
    c.add_argument("--freeplay-deg", type=float, nargs="+", required=True,
                   help="freeplay half-width δ [deg] (total gap 2δ)")
    c.add_argument("--plot", metavar="FILE")
    c.add_argument("--json", action="store_true")
    c.add_argument("--quiet", action="store_true")

    st = sub.add_parser("study", help="complete flutter study of a model, plots and report",
                        formatter_class=raw, epilog="""examples:
  asecli study data/models/model1.toml --out out/model1
  asecli study data/models/model2.toml --mach 0.5 0.6 0.7 --out out/model2""")
    st.add_argument("model")
    st.add_argument("--out", required=True, metavar="DIR")
    st.add_argument("--mach", type=float, nargs="+",
                    help="Mach numbers of a compressible model's study (default: the model's)")
    st.add_argument("--quiet", action="store_true")

    sy = sub.add_parser("synth", help="synthesise, reduce and save a case's controller",
                        formatter_class=raw, epilog="""examples:
  asecli synth data/cases/case01.toml --out K1.json
  asecli synth 1 --out K1.json --json          (a number names a bundled case file)""")
    sy.add_argument("case", help="case file, or 1-13 for the bundled data/cases/caseNN.toml")
    sy.add_argument("--out", metavar="K.json",
                    help="write the full-order controller here and the reduced one beside it "
                         "as K.reduced.json")
    sy.add_argument("--timeout", type=float, default=300.0,
                    help="wall-time limit of the synthesis worker [s] (default 300)")
    sy.add_argument("--json", action="store_true")
    sy.add_argument("--quiet", action="store_true")

    an = sub.add_parser("analyze", help="closed-loop analyses of a controller on its case",
                        formatter_class=raw, epilog="""examples:
  asecli analyze data/cases/case01.toml --controller K1.reduced.json --report out/case01
  asecli analyze 1 --controller K1.json --q 0 1000 4000 --json""")
    an.add_argument("case", help="case file, or 1-13 for the bundled data/cases/caseNN.toml")
    an.add_argument("--controller", required=True, metavar="K.json")
    an.add_argument("--report", metavar="DIR", help="write report.md/.html, PNGs, summary.json")
    an.add_argument("--q", type=float, nargs="+", metavar="Q",
                    help="dynamic pressures [Pa] of the command responses (default: spread "
                         "over the stable range)")
    an.add_argument("--q-range", type=float, nargs=2, metavar=("LO", "HI"),
                    help="searched range of absolute q [Pa] for the instability limits")
    an.add_argument("--mach", type=float, nargs="+",
                    help="Mach lines of a compressible case's stability map (default: the "
                         "design Mach)")
    an.add_argument("--json", action="store_true")
    an.add_argument("--quiet", action="store_true")

    rf = sub.add_parser("robust-flutter", help="robust flutter pressure under stiffness and "
                        "damping uncertainty (mixed μ)", formatter_class=raw, epilog="""examples:
  asecli robust-flutter data/models/model1.toml --stiffness-unc 0.1 --damping-unc 0.2 --json
  asecli robust-flutter data/models/model1.toml --controller K1.reduced.json --stiffness-unc 0.1""")
    rf.add_argument("model")
    _flight_options(rf)
    rf.add_argument("--controller", metavar="K.json", help="analyse the ASE loop with it")
    rf.add_argument("--stiffness-unc", type=float, default=0.0, metavar="F",
                    help="k_h and k_alpha each within ±F (multiplicative, W_k = F I)")
    rf.add_argument("--damping-unc", type=float, default=0.0, metavar="F",
                    help="c_h and c_alpha each within ±F of nominal (additive, W_c = F C0)")
    rf.add_argument("--grid-points", type=int, default=120, metavar="N",
                    help="frequencies of each μ sweep, 0.2-5 x the nominal flutter frequency "
                         "(default 120)")
    rf.add_argument("--json", action="store_true")
    rf.add_argument("--quiet", action="store_true")

    qs = sub.add_parser("qstudy", help="q-method knobs: limits vs q_cont (AP 1-6) and q_dist",
                        formatter_class=raw, epilog="""examples:
  asecli qstudy 1 --report out/case01-qstudy
  asecli qstudy data/cases/case01.toml --q-dist 500 1000 1500 2500 --json""")
    qs.add_argument("case", help="q-method case file, or its number (Model 1: 1-3)")
    qs.add_argument("--ap", type=int, nargs="+", choices=range(1, 7), metavar="N",
                    help="aerodynamic points of the q_cont study (default: 1-6)")
    qs.add_argument("--q-dist", type=float, nargs="+", metavar="Q",
                    help="q_dist values [Pa] (default: the case's × 1/3, 2/3, 1, 4/3)")
    qs.add_argument("--q-range", type=float, nargs=2, metavar=("LO", "HI"),
                    default=(-20000.0, 30000.0), help="searched absolute q [Pa]")
    qs.add_argument("--report", metavar="DIR")
    qs.add_argument("--json", action="store_true")
    qs.add_argument("--quiet", action="store_true")
    _add_simulate_parser(sub, raw)
    _add_case_parsers(sub, raw)
    return p


def _runner_options(p):
    p.add_argument("--report", metavar="DIR", help="write report.md/.html, PNGs and JSON here")
    p.add_argument("--quick", action="store_true",
                   help="coarser scans and shorter simulations (same synthesis)")
    p.add_argument("--force", action="store_true", help="recompute every stage (ignore the cache)")
    p.add_argument("--cache", metavar="DIR",
                   help="stage cache (default $ASECLI_CACHE or ~/.cache/asecli)")
    p.add_argument("--jobs", type=int, default=1, metavar="N",
                   help="worker processes for independent stages/cases (default 1)")
    p.add_argument("--reference", metavar="FILE",
                   help="TOML/JSON of reference values keyed like case_summary.json: adds "
                        "'ours vs reference' columns")
    p.add_argument("--timeout", type=float, default=600.0,
                   help="wall-time limit of each synthesis worker [s] (default 600)")
    p.add_argument("--json", action="store_true")
    p.add_argument("--quiet", action="store_true")


def _add_case_parsers(sub, raw):
    c = sub.add_parser("case", help="one case study end to end: synthesis, reduction, "
                       "analyses, simulations, report", formatter_class=raw, epilog="""examples:
  asecli case 1 --report out/case01
  asecli case 3 --report out/case03 --jobs 2 --reference published.toml
  asecli case data/cases/case10.toml --report out/case10 --quick""")
    c.add_argument("case", help="1-13 (bundled case) or a case file")
    _runner_options(c)
    r = sub.add_parser("reproduce", help="all case studies and the comparison report",
                       formatter_class=raw, epilog="""examples:
  asecli reproduce --report out/all --jobs 2
  asecli reproduce --report out/quick --quick --cases 1 4 10""")
    r.add_argument("--cases", type=int, nargs="+", metavar="N", help="subset of 1-13")
    _runner_options(r)


def _runner_setup(a):
    """Grid, cache and reference of ``case``/``reproduce``; the reference file is read
    before any computation so that a bad one is refused at once."""
    from .cache import StageCache
    from .case_study import FULL, QUICK

    if a.jobs < 1:
        from .errors import InvalidInput

        raise InvalidInput(f"--jobs {a.jobs}: must be >= 1")
    ref = None
    if a.reference:
        from .reference import load_reference

        ref = load_reference(a.reference)
    return QUICK if a.quick else FULL, StageCache(a.cache, force=a.force), ref


def cmd_case(a):
    from .case_study import run_case

    grid, cache, ref = _runner_setup(a)
    s = run_case(a.case, a.report, grid=grid, cache=cache, jobs=a.jobs, timeout=a.timeout,
                 reference=ref, progress=_stage(a))
    d, an = s["design"], s["analysis"]

    def lim(q, f):
        return "none in range" if q is None else f"{q:.1f} Pa at {f:.3f} Hz"

    lines = [f"case {s['case']} ({d['method']}-method, {d['type']}): controller "
             f"{d['controller_states']} → {d['reduced_states']} states, reduced weighted norm "
             f"{d['weighted_norm_reduced'] if d['weighted_norm_reduced'] is None else format(d['weighted_norm_reduced'], '.5g')}",
             f"upper instability {lim(an['q_upper'], an['f_upper_hz'])}, lower "
             f"{lim(an['q_lower'], an['f_lower_hz'])} (open loop "
             f"{lim(an['open_loop']['q_upper'], an['open_loop']['f_upper_hz'])})"]
    if "reference" in s:
        lines.append(f"reference: {s['reference']['checked']} values, "
                     f"{s['reference']['disagreements']} outside tolerance")
    if a.report:
        lines.append(f"report written to {a.report}")
    _emit(s, a.json, "\n".join(lines))


def cmd_reproduce(a):
    from .progress import ProgressBar
    from .reproduce import ALL_CASES, reproduce

    grid, cache, ref = _runner_setup(a)
    s = reproduce(a.report, cases=a.cases or ALL_CASES, grid=grid, cache=cache, jobs=a.jobs,
                  timeout=a.timeout, reference=ref,
                  progress=ProgressBar("reproduce", not a.quiet), say=_stage(a))
    lines = [f"{len(s['cases'])} cases ({s['grid']} grid) in {s['time_s']:.0f} s"]
    def q(x):
        return "none in range" if x is None else f"{x:.1f} Pa"

    lines += [f"  case {r['case']:2d}: " + (r["error"] if "error" in r else
              f"q upper {q(r['q_upper'])}, lower {q(r['q_lower'])}") for r in s["cases"]]
    if "reference" in s:
        lines.append(f"reference: {s['reference']['checked']} values, "
                     f"{s['reference']['disagreements']} outside tolerance")
    if a.report:
        lines.append(f"report written to {a.report}")
    _emit(s, a.json, "\n".join(lines))
    if s["failed"]:
        from .errors import NumericalError

        raise NumericalError(f"cases {s['failed']} failed (see the report)")


def _load(a, move=True):
    """The model of ``a.model``, moved to --altitude/--mach if it is compressible (its
    aerodynamics depend on the Mach) and ``move``; aero-data warnings go to stderr."""
    from .model import load_model

    m = load_model(a.model)
    if move and m.compressible and a.mach is not None:
        if a.altitude is None:
            from .errors import InvalidInput

            raise InvalidInput("--altitude and --mach must be given together")
        m = m.at_flight(a.altitude, a.mach)
    for w in m.warnings:
        sys.stderr.write(f"asecli {a.command}: warning: {w}\n")
    return m


def _condition(model, a):
    return model.condition(altitude=a.altitude, mach=a.mach, speed=a.speed, density=a.density)


def _emit(payload, as_json, text):
    if as_json:
        print(json.dumps(payload, indent=2, allow_nan=False))
    else:
        print(text)


def _fmt_instability(tag, x, unit_q="Pa"):
    if x is None:
        return f"{tag}: none in range"
    return (f"{tag}: q = {x['q']:.2f} {unit_q} (δq = {x['delta_q']:+.2f}), U = {x['speed']:.3f} "
            f"m/s, f = {x['frequency_hz']:.4f} Hz, mode {x['mode']}")


def cmd_flutter(a):
    from .flutter import flutter

    m = _load(a)
    r = flutter(m, vary=a.vary, method=a.method, condition=_condition(m, a), range=a.range,
                tolerance=a.tolerance, algorithm=a.algorithm).to_dict()
    text = "\n".join([f"{r['model']} ({r['regime']}: {r['aero']}), method {r['method']}, "
                      f"vary {r['vary']}: "
                      f"start U = {r['speed']:.3f} m/s, ρ = {r['density']:.5g} kg/m³, "
                      f"q0 = {r['q0']:.2f} Pa, range {r['range'][0]:.6g}…{r['range'][1]:.6g}",
                      _fmt_instability("upper", r["upper"]), _fmt_instability("lower", r["lower"])]
                     + [f"note: {n}" for n in r["notes"]])
    _emit(r, a.json, text)


def cmd_sweep(a):
    from .flutter import sweep
    from .progress import ProgressBar

    m = _load(a)
    r = sweep(m, vary=a.vary, start=a.start, stop=a.stop, points=a.points,
              condition=_condition(m, a), progress=ProgressBar("sweep", not a.quiet))
    if a.plot:
        from .plots import plot_sweep

        plot_sweep(r, a.plot)
    if a.csv:
        _write_sweep_csv(r, a.csv)
    d = r.to_dict()
    fl = d["flutter"]
    text = (f"{len(r.values)} points, {len(r.modes)} modes ({', '.join(x.label for x in r.modes)}); "
            + ("first damping zero crossing: " + _fmt_instability("flutter", fl)[9:]
               if fl else "no damping zero crossing in the sweep"))
    _emit(d, a.json, text)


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

    from .errors import InvalidInput
    from .progress import ProgressBar

    m = _load(a, move=False)
    if a.mach and not m.compressible:
        raise InvalidInput(f"envelope --mach needs Mach-dependent aerodynamics (regime "
                           f"compressible or piston); {a.model} has regime {m.regime}")
    if not (a.alt_step > 0 and a.alt_max >= a.alt_min):
        raise InvalidInput(f"--alt-min {a.alt_min} --alt-max {a.alt_max} --alt-step {a.alt_step}:"
                           " need alt-min <= alt-max and alt-step > 0")
    alts = np.arange(a.alt_min, a.alt_max + 0.5 * a.alt_step, a.alt_step)
    if m.compressible:
        from .matchpoint import mach_envelope

        r = mach_envelope(m, a.mach or [m.mach], alts,
                          progress=ProgressBar("envelope", not a.quiet))
        if a.plot:
            from .plots import plot_mach_envelope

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
        _emit(r.to_dict(), a.json, "\n".join(lines))
        return
    from .flutter import envelope

    r = envelope(m, alts, progress=ProgressBar("envelope", not a.quiet))
    if a.plot:
        from .plots import plot_envelope

        plot_envelope(r, a.plot)
    lines = [f"{p['altitude']:9.0f} m  U = {p['speed']:8.3f} m/s  q = {p['q']:9.2f} Pa  "
             f"f = {p['frequency_hz']:.3f} Hz  M = {p['mach']:.3f}" for p in r.points]
    _emit(r.to_dict(), a.json, "\n".join(lines))


def cmd_matchpoint(a):
    from .matchpoint import matchpoint

    m = _load(a, move=False)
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
    _emit(r, a.json, text)


def cmd_lco(a):
    from .errors import InvalidInput
    from .lco import keq_scan, lco, lco_vs_q
    from .progress import ProgressBar

    m = _load(a)
    cond = _condition(m, a)
    if a.q is not None:
        if len(a.freeplay_deg) != 1:
            raise InvalidInput("--q takes one --freeplay-deg value (use --q-sweep for several)")
        r = lco(m, a.q, a.freeplay_deg[0], condition=cond).to_dict()
        if a.plot:
            from .plots import plot_keq_scan

            plot_keq_scan(keq_scan(m, a.q, condition=cond), m.data.structure.k_alpha, a.plot,
                          title=f"{m.name}: modes vs k_eq at q = {a.q:g} Pa")
        lines = [f"q = {r['q']:.2f} Pa, freeplay ±{r['freeplay_deg']}°: {len(r['lco'])} LCO(s)"]
        lines += [f"  {'stable' if b['stable'] else 'unstable'} LCO: k_eq = {b['k_eq']:.4g} N m/rad,"
                  f" f = {b['frequency_hz']:.4f} Hz, amplitude {b['amplitude_deg']:.4f}° "
                  f"(pitch {b['pitch_amplitude_deg']:.4f}°)" for b in r["lco"]]
        if r["linear_unstable"]:
            lines.append("note: the linear system (no freeplay) is unstable at this q")
        _emit(r, a.json, "\n".join(lines))
        return
    lo, hi, n = a.q_sweep
    if not (n >= 2 and float(n).is_integer() and 0 <= lo < hi):
        raise InvalidInput(f"--q-sweep {lo} {hi} {n}: need 0 <= LO < HI and an integer N >= 2")
    import numpy as np

    qs = np.linspace(lo, hi, int(n))
    curves = lco_vs_q(m, qs, a.freeplay_deg, condition=cond,
                      progress=ProgressBar("lco", not a.quiet))
    if a.plot:
        from .plots import plot_lco_curves

        plot_lco_curves(curves, a.plot, title=f"{m.name}: DF LCO amplitude vs q")
    d = {"model": m.name, "speed": cond.speed, "curves": [c.to_dict() for c in curves]}
    lines = [f"freeplay {c.freeplay_deg}°: stable LCO at {sum(bool(x) for x in c.amplitude_deg)}"
             f" of {len(c.q)} q values" for c in curves]
    _emit(d, a.json, "\n".join(lines))


def cmd_study(a):
    from .errors import InvalidInput
    from .model import load_model

    if load_model(a.model).compressible:
        from .mach_study import run_mach_study

        out = run_mach_study(a.model, a.mach, a.out, quiet=a.quiet)
    elif a.mach:
        raise InvalidInput(f"study --mach needs a compressible model; {a.model} is "
                           "incompressible")
    else:
        from .study import run_study

        out = run_study(a.model, a.out, quiet=a.quiet)
    print(f"report written to {out}")


def _case_path(a):
    from pathlib import Path

    from .cases import bundled_case

    return bundled_case(int(a.case)) if a.case.isdigit() else Path(a.case)


def _case(a):
    from .cases import load_case

    return load_case(_case_path(a))


def _stage(a):
    if a.quiet:
        return None
    return lambda msg: sys.stderr.write(f"asecli {a.command}: {msg}\n")


def cmd_synth(a):
    from .design import design_controller, reduced_path

    d = design_controller(_case(a), timeout=a.timeout, progress=_stage(a))
    s = d.summary()
    if a.out:
        d.full.save(a.out)
        d.reduced.save(reduced_path(a.out))
        s["files"] = [str(a.out), str(reduced_path(a.out))]
    measure = (f"γ = {s['gamma']:.6g} (optimum in [{s['gamma_bracket'][0]:.6g}, "
               f"{s['gamma_bracket'][1]:.6g}])" if s["type"] == "hinf"
               else f"μ = {s['mu_peak']:.6g} after {len(s['iterations']) - 1} D-K steps"
               if s["type"] == "mu" else f"|T|2 = {s['h2_norm']:.6g}")
    nr = s["weighted_norm_reduced"]
    text = "\n".join([
        f"case {s['case']} ({s['method']}-method, {s['type']}): plant {s['plant_states']} states; "
        + measure,
        f"controller {s['controller_states']} states; reduced ({s['reduction']}) to "
        f"{s['reduced_states']}: weighted norm {'unstable loop' if nr is None else f'{nr:.6g}'}"]
        + [f"wrote {f}" for f in s.get("files", [])])
    _emit(s, a.json, text)


def cmd_analyze(a):
    from .controller import load_controller
    from .loop_report import analyze

    case = _case(a)
    K = load_controller(a.controller)
    if a.mach and not case.model.compressible:
        from .errors import InvalidInput

        raise InvalidInput(f"analyze --mach needs a compressible case; case {a.case} is "
                           f"{case.model.regime}")
    s = analyze(case, K, a.report, q_values=a.q or (), q_range=a.q_range, machs=a.mach,
                progress=_stage(a))

    def fmt(q, f):
        return "none in range" if q is None else f"{q:.1f} Pa at {f:.3f} Hz"

    lines = [f"case {s['case']}, controller {K.order} states, U = {s['speed']:.3f} m/s, "
             f"q0 = {s['q0']:.1f} Pa",
             f"upper instability: {fmt(s['q_upper'], s['f_upper_hz'])} "
             f"(p-method {fmt(s['p_method']['q_upper'], s['p_method']['f_upper_hz'])})",
             f"lower instability: {fmt(s['q_lower'], s['f_lower_hz'])} "
             f"(p-method {fmt(s['p_method']['q_lower'], s['p_method']['f_lower_hz'])})"]
    lines += [f"  q = {r['q']:8.1f} Pa: bandwidth "
              + ("unstable" if not r["stable"] else
                 f"{r['bandwidth_hz'] or float('nan'):.3f} Hz (-3 dB), "
                 f"{r['phase90_hz'] or float('nan'):.3f} Hz (90° lag)")
              for r in s["bandwidth_hz"]]
    if a.report:
        lines.append(f"report written to {a.report}")
    _emit(s, a.json, "\n".join(lines))


def cmd_robust_flutter(a):
    from .robust import robust_flutter

    m = _load(a)
    K = None
    if a.controller:
        from .analysis import check_signals
        from .controller import load_controller

        K = load_controller(a.controller)
        check_signals(K)
    cond = _condition(m, a)
    r = robust_flutter(m, stiffness=a.stiffness_unc, damping=a.damping_unc, controller=K,
                       speed=cond.speed, q0=cond.q, grid_points=a.grid_points,
                       progress=_stage(a)).to_dict()
    d = r["destabilising"]
    text = "\n".join([
        f"nominal flutter q = {r['nominal_q']:.2f} Pa ({r['nominal_frequency_hz']:.4f} Hz) at "
        f"U = {r['speed']:.3f} m/s" + (" with the controller" if K else ""),
        f"robust flutter q in [{r['robust_q_lower_bound']:.2f}, "
        + (f"{r['robust_q_upper_bound']:.2f}] Pa" if r["robust_q_upper_bound"] is not None
           else "?] Pa (no destabilising perturbation found)"),
        "destabilising: " + (", ".join(f"{k} {v:+.4f}" for k, v in d.items() if k != "q")
                             if d else "none")])
    _emit(r, a.json, text)


def cmd_qstudy(a):
    from .progress import ProgressBar
    from .q_study import MODEL1_AERO_POINTS, run_q_study, study_table

    points = [MODEL1_AERO_POINTS[i - 1] for i in (a.ap or range(1, 7))]
    s = run_q_study(_case_path(a), q_dists=a.q_dist or (), out=a.report, q_range=a.q_range,
                    points=points, progress=ProgressBar("qstudy", not a.quiet))
    lines = study_table(s["q_cont"], "label") + [""] + study_table(s["q_dist"], "q_dist", "Pa")
    if a.report:
        lines.append(f"report written to {a.report}")
    _emit(s, a.json, "\n".join(lines))


def _add_simulate_parser(sub, raw):
    sm = sub.add_parser("simulate", help="hybrid time simulation with freeplay (AE run or "
                        "closed loop), LCO and step metrics", formatter_class=raw,
                        epilog="""examples:
  asecli simulate data/models/model1.toml --q 500 --freeplay-deg 0.2 --pulse-moment 1 --pulse-ms 10 --t-end 40 --json
  asecli simulate data/models/model1.toml --q 500 --freeplay-deg 0.2 --integrator exact --csv h.csv --plot h.png
  asecli simulate --case 1 --controller K1.reduced.json --q 0 --freeplay-deg 0.05 --t-end 10
  asecli simulate data/cases/case01.toml --controller K1.reduced.json --command none --pulse-moment 1
  asecli simulate data/models/model1.toml --lco-sweep 300 700 9 --freeplay-deg 0.05 0.1 0.2 0.4 --plot a.png
exit codes: 0 success, 2 bad input, 3 numerical failure (partial CSV/plot/JSON still
written, marked "completed": false).""")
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
    sm.add_argument("--pulse-ms", type=float, default=10.0, metavar="MS", help="pulse length [ms]")
    sm.add_argument("--t-end", type=float, default=10.0, metavar="T", help="run length [s]")
    sm.add_argument("--integrator", choices=("cvode", "exact"), default="cvode")
    sm.add_argument("--output-rate", type=float, default=2500.0, metavar="HZ")
    sm.add_argument("--restitution", type=float, default=1.0,
                    help="contact coefficient of restitution (1 = no contact damper)")
    sm.add_argument("--rtol", type=float, default=1e-8)
    sm.add_argument("--atol", type=float, default=1e-10)
    sm.add_argument("--max-steps", type=int, default=100000, help="CVODE steps per output interval")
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
    sm.add_argument("--no-sensitivity", action="store_true",
                    help="skip the 1 %% pulse sensitivity rerun of non-settling runs")
    sm.add_argument("--lco-sweep", nargs=3, type=float, metavar=("LO", "HI", "N"),
                    help="LCO amplitude vs q on N points from simulation beside the DF")
    sm.add_argument("--csv", metavar="FILE", help="time histories (sweep: the points)")
    sm.add_argument("--plot", metavar="FILE")
    sm.add_argument("--json", action="store_true")
    sm.add_argument("--quiet", action="store_true")


def _simulate_target(a):
    """("model" | "case", path or number) of the simulate command's input."""
    from pathlib import Path

    from .errors import InvalidInput

    if a.case is not None and a.target is not None:
        raise InvalidInput("give the case either as MODEL|CASE or as --case, not both")
    spec = a.case if a.case is not None else a.target
    if spec is None:
        raise InvalidInput("simulate needs a model file, or a case (file, 1-13 or --case)")
    if spec.isdigit():
        return "case", int(spec)
    if a.case is not None:
        return "case", Path(spec)
    try:
        import tomllib

        top = tomllib.loads(Path(spec).read_text())
    except (OSError, ValueError, UnicodeDecodeError):
        top = {}  # load_model reports the problem
    return ("case" if "case" in top else "model"), Path(spec)


def cmd_simulate(a):
    from . import simulate as S
    from .errors import InvalidInput, NumericalError

    kind, spec = _simulate_target(a)
    fps = a.freeplay_deg or [0.0]
    if kind == "case" and a.controller is None:
        raise InvalidInput("a closed-loop simulation needs --controller K.json")
    if kind == "model" and a.controller is not None:
        raise InvalidInput("--controller needs a case (its design point and plant): "
                           "asecli simulate --case N|FILE --controller K.json")
    if a.lco_sweep:
        import numpy as np

        from .progress import ProgressBar

        lo, hi, n = a.lco_sweep
        if not (n >= 1 and float(n).is_integer() and 0 <= lo <= hi):
            raise InvalidInput(f"--lco-sweep {lo} {hi} {n}: need 0 <= LO <= HI and an integer N >= 1")
        if a.freeplay_deg is None:
            fps = [0.05, 0.1, 0.2, 0.4]
        kw = dict(t_end=a.t_end, pulse_ms=a.pulse_ms, integrator=a.integrator,
                  pulse_moment=a.pulse_moment, progress=ProgressBar("simulate", not a.quiet))
        qs = np.linspace(lo, hi, int(n))
        if kind == "case":
            r = S.lco_sweep(None, qs, fps, case=spec, controller=a.controller,
                            discrete=not a.continuous, **kw)
        else:
            r = S.lco_sweep(_load(argparse.Namespace(model=str(spec), command="simulate",
                                                     altitude=None, mach=None)), qs, fps, **kw)
        if a.plot:
            from .plots import plot_lco_sweep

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
        _emit(r.to_dict(), a.json, "\n".join(lines))
        return
    if len(fps) != 1:
        raise InvalidInput("--freeplay-deg takes one value (several only with --lco-sweep)")
    common = dict(freeplay_deg=fps[0], t_end=a.t_end, integrator=a.integrator,
                  output_rate=a.output_rate, restitution=a.restitution, rtol=a.rtol,
                  atol=a.atol, max_steps=a.max_steps, pulse_ms=a.pulse_ms,
                  pulse_force=a.pulse_force,
                  sensitivity=False if a.no_sensitivity else "auto")
    if kind == "case":
        r = S.simulate_case(spec, a.controller, a.q, command=a.command_kind,
                            command_deg=a.command_deg, command_start=a.command_start,
                            command_ms=a.command_ms, command_hz=a.command_hz,
                            pulse_moment=a.pulse_moment or 0.0, quantise=not a.no_quantise,
                            noise_lsb=a.noise_lsb, seed=a.seed, saturate=not a.no_saturation,
                            discrete=not a.continuous, **common)
    else:
        m = _load(argparse.Namespace(model=str(spec), command="simulate", altitude=None,
                                     mach=None))
        r = S.simulate_model(m, a.q, pulse_moment=1.0 if a.pulse_moment is None
                             else a.pulse_moment, **common)
    if a.csv:
        r.write_csv(a.csv)
    if a.plot:
        from .plots import plot_simulation

        plot_simulation(r, a.plot)
    d = r.to_dict()
    L, st = r.lco, r.step
    lines = [f"{r.model} {r.loop} run, {r.integrator}: q = {r.q:.2f} Pa, U = {r.speed:.3f} m/s, "
             f"δ = {r.freeplay_deg:g}°, {r.t_reached:g} of {r.t_end:g} s, "
             f"{d['steps']} steps, {d['events']} contact/saturation events, "
             f"{r.stats['wall_seconds']:.3f} s wall"]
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
                     f"M_p {st['overshoot_pct']:.3g} %, e_ss {st['ess_mean_deg']:.4f} ± "
                     f"{st['ess_half_pp_deg']:.4f}°, δαθ {st['max_spring_deflection_deg']:.4f}°, "
                     f"cr1-4 {st['cr1_A']:.3f} {st['cr2_A']:.3f} {st['cr3_A']:.3f} "
                     f"{st['cr4_A']:.3f} A")
    if r.sensitivity:
        ts = r.sensitivity["separation_time_s"]
        lines.append("sensitivity (pulse × 1.01): " + (f"trajectories separate at t = {ts:.4g} s"
                                                        if ts is not None else "no separation"))
    for f in (a.csv, a.plot):
        if f:
            lines.append(f"wrote {f}")
    _emit(d, a.json, "\n".join(lines))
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


COMMANDS = {"case": cmd_case, "reproduce": cmd_reproduce, "synth": cmd_synth, "analyze": cmd_analyze, "qstudy": cmd_qstudy,
            "simulate": cmd_simulate,
            "robust-flutter": cmd_robust_flutter, "flutter": cmd_flutter, "sweep": cmd_sweep,
            "envelope": cmd_envelope, "matchpoint": cmd_matchpoint, "lco": cmd_lco,
            "study": cmd_study}


def _one_line(e) -> str:
    # Library messages may list several problems on indented lines.
    return "; ".join(part.strip(" -") for part in str(e).splitlines() if part.strip())


def main(argv=None) -> int:
    args = _build_parser().parse_args(argv)
    from .errors import InvalidInput, NumericalError

    try:
        COMMANDS[args.command](args)
    except InvalidInput as e:
        sys.stderr.write(f"asecli {args.command}: error: {_one_line(e)}\n")
        return 2
    except (NumericalError, ArithmeticError) as e:
        sys.stderr.write(f"asecli {args.command}: numerical failure: {_one_line(e)}\n")
        return 3
    except ValueError as e:  # e.g. NaN refused by json.dumps(allow_nan=False)
        if "JSON compliant" in str(e):
            sys.stderr.write(f"asecli {args.command}: numerical failure: non-finite result\n")
            return 3
        raise
    except OSError as e:
        sys.stderr.write(f"asecli {args.command}: error: {e.filename or ''}: {e.strerror}\n")
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
