"""Controller commands: ``synth``, ``analyze``, ``margins``, ``robust-flutter`` and ``qstudy``."""
from __future__ import annotations

from ..defaults import MU_GRID_POINTS, QSTUDY_Q_RANGE, SYNTHESIS_TIMEOUT_S
from .common import (add_command, case_path, condition, emit, examples, flight_options, load,
                     load_case, output_options, progress_bar, report_folder_options, stage)

CASE_HELP = "case file, or 1-13 for the bundled data/cases/caseNN.toml"


def register(sub):
    sy = add_command(sub, "synth", cmd_synth,
                     help="synthesise, reduce and save a case's controller",
                     epilog=examples("asecli synth 1 --json          (a number names a "
                                     "bundled case file; writes out/case01/K.json)",
                                     "asecli synth data/cases/case01.toml --out "
                                     "out/h1/K.json"))
    sy.add_argument("case", help=CASE_HELP)
    sy.add_argument("--out", metavar="K.json",
                    help="write the full-order controller here and the reduced one beside it "
                         "as K.reduced.json (default out/caseNN/K.json, or out/<case file "
                         "name>/K.json)")
    sy.add_argument("--timeout", type=float, default=SYNTHESIS_TIMEOUT_S,
                    help="wall-time limit of the synthesis worker [s] "
                         f"(default {SYNTHESIS_TIMEOUT_S:g})")
    sy.add_argument("--objective", choices=("hinf", "h2", "mixed"),
                    help="replace the case's [synthesis] objective: hinf / h2 (SLICOT "
                         "Riccati designs) or mixed (LMI H2/H∞, docs/mixed.md)")
    trade = sy.add_mutually_exclusive_group()
    trade.add_argument("--h2-weight", type=float, metavar="W",
                       help="mixed: minimise γ∞ + W·|T2|2² (replaces the case's trade-off)")
    trade.add_argument("--hinf-bound", type=float, metavar="G",
                       help="mixed: minimise |T2|2 subject to γ∞ <= G (replaces the case's "
                            "trade-off)")
    output_options(sy)

    an = add_command(sub, "analyze", cmd_analyze,
                     help="closed-loop analyses of a controller on its case",
                     epilog=examples("asecli analyze data/cases/case01.toml --controller "
                                     "out/case01/K.reduced.json --report out/case01-analysis",
                                     "asecli analyze 1 --controller out/case01/K.json --q 0 "
                                     "1000 4000 --json"))
    an.add_argument("case", help=CASE_HELP)
    an.add_argument("--controller", required=True, metavar="K.json",
                    help="controller file (JSON, as written by 'asecli synth')")
    an.add_argument("--report", metavar="DIR", help="write report.md/.html, PNGs, summary.json")
    report_folder_options(an)
    an.add_argument("--q", type=float, nargs="+", metavar="Q",
                    help="dynamic pressures [Pa] of the command responses (default: spread "
                         "over the stable range)")
    an.add_argument("--q-range", type=float, nargs=2, metavar=("LO", "HI"),
                    help="searched range of absolute q [Pa] for the instability limits")
    an.add_argument("--mach", type=float, nargs="+",
                    help="Mach lines of a compressible case's stability map (default: the "
                         "design Mach)")
    output_options(an)

    mg = add_command(sub, "margins", cmd_margins,
                     help="gain, phase and disk margins of the loop broken at the actuator "
                          "input and at the sensor",
                     epilog=examples("asecli margins 1 --controller out/case01/K.reduced.json",
                                     "asecli margins 1 --controller out/case01/K.json --q 0 "
                                     "414.6 2000 --json --plot out/case01/margins"))
    mg.add_argument("case", help=CASE_HELP)
    mg.add_argument("--controller", required=True, metavar="K.json",
                    help="controller file (JSON, as written by 'asecli synth')")
    mg.add_argument("--q", type=float, nargs="+", metavar="Q",
                    help="dynamic pressures [Pa] of the margins at both breaks (default: the "
                         "case's design q)")
    mg.add_argument("--plot", metavar="PREFIX",
                    help="write PREFIX_nyquist_nichols.png (Nyquist and Nichols plots at the "
                         "--q values)")
    output_options(mg)

    rf = add_command(sub, "robust-flutter", cmd_robust_flutter,
                     help="robust flutter pressure under stiffness and damping uncertainty "
                          "(mixed μ)",
                     epilog=examples("asecli robust-flutter data/models/model1.toml "
                                     "--stiffness-unc 0.1 --damping-unc 0.2 --json",
                                     "asecli robust-flutter data/models/fin_beam.toml "
                                     "--stiffness-unc 0.05 --grid-points 30",
                                     "asecli robust-flutter data/models/model1.toml --controller "
                                     "out/case01/K.reduced.json --stiffness-unc 0.1"))
    rf.add_argument("model", help="model file (TOML)")
    flight_options(rf)
    rf.add_argument("--controller", metavar="K.json", help="analyse the ASE loop with it")
    rf.add_argument("--stiffness-unc", type=float, default=0.0, metavar="F",
                    help="k_h and k_alpha each within ±F (multiplicative, W_k = F I); a beam "
                         "or mode file: each mode's generalised stiffness k_eta<i> and a "
                         "pivoted fin's k_shaft")
    rf.add_argument("--damping-unc", type=float, default=0.0, metavar="F",
                    help="c_h and c_alpha each within ±F of nominal (additive, W_c = F C0); a "
                         "beam or mode file: each damped mode's c_eta<i>")
    rf.add_argument("--grid-points", type=int, default=MU_GRID_POINTS, metavar="N",
                    help="frequencies of each μ sweep, 0.2-5 x the nominal flutter frequency "
                         f"(default {MU_GRID_POINTS}), and that frequency itself")
    output_options(rf)

    qs = add_command(sub, "qstudy", cmd_qstudy,
                     help="q-method knobs: limits vs q_cont (AP 1-6) and q_dist",
                     epilog=examples("asecli qstudy 1 --report out/case01-qstudy",
                                     "asecli qstudy data/cases/case01.toml --q-dist 500 1000 "
                                     "1500 2500 --json"))
    qs.add_argument("case", help="q-method case file, or its number (Model 1: 1-3)")
    qs.add_argument("--ap", type=int, nargs="+", choices=range(1, 7), metavar="N",
                    help="aerodynamic points of the q_cont study (default: 1-6)")
    qs.add_argument("--q-dist", type=float, nargs="+", metavar="Q",
                    help="q_dist values [Pa] (default: the case's × 1/3, 2/3, 1, 4/3)")
    qs.add_argument("--q-range", type=float, nargs=2, metavar=("LO", "HI"),
                    default=QSTUDY_Q_RANGE, help="searched absolute q [Pa]")
    qs.add_argument("--report", metavar="DIR", help="write report.md/.html, a figure and "
                    "summary.json here")
    report_folder_options(qs)
    output_options(qs)


def cmd_synth(a):
    from pathlib import Path

    from ..synthesis.design import design_controller, reduced_path

    overrides = _synth_overrides(a)
    if overrides:
        from ..io.cases import load_case as load_case_file

        case = load_case_file(case_path(a.case), overrides)
    else:
        case = load_case(a.case)
    d = design_controller(case, timeout=a.timeout, progress=stage(a))
    s = d.summary()
    if a.out is None:  # under out/ (git-ignored), never loose in the working directory
        label = f"case{case.number:02d}" if case.number is not None else Path(case.path).stem
        a.out = Path("out") / label / "K.json"
    if a.out:
        Path(a.out).parent.mkdir(parents=True, exist_ok=True)
        d.full.save(a.out)
        d.reduced.save(reduced_path(a.out))
        s["files"] = [str(a.out), str(reduced_path(a.out))]
    measure = (f"γ = {s['gamma']:.6g} (optimum in [{s['gamma_bracket'][0]:.6g}, "
               f"{s['gamma_bracket'][1]:.6g}])" if s["type"] == "hinf"
               else f"μ = {s['mu_peak']:.6g} after {len(s['iterations']) - 1} D-K steps"
               if s["type"] == "mu" else d.result.summary() if s["type"] == "mixed"
               else f"|T|2 = {s['h2_norm']:.6g}")
    nr = s["weighted_norm_reduced"]
    text = "\n".join([
        f"case {s['case']} ({s['method']}-method, {s['type']}): plant {s['plant_states']} states; "
        + measure,
        f"controller {s['controller_states']} states; reduced ({s['reduction']}) to "
        f"{s['reduced_states']}: weighted norm {'unstable loop' if nr is None else f'{nr:.6g}'}"]
        + [f"wrote {f}" for f in s.get("files", [])])
    emit(s, a.json, text)


def _synth_overrides(a) -> dict:
    """Case-file overrides of ``synth --objective/--h2-weight/--hinf-bound``; a trade-off
    given here replaces the file's (the other key is removed), and ``--objective hinf|h2``
    on a mixed case file designs that controller for the same plant."""
    from ..errors import InvalidInput

    out = {}
    if a.objective:
        out["synthesis.objective"] = a.objective
    if a.objective in ("hinf", "h2"):
        # the file's mixed-design keys belong to the objective replaced here
        for key in ("hinf_channels", "h2_channels", "hinf_bound", "h2_weight"):
            out[f"synthesis.{key}"] = None
    for flag, key, other in (("h2_weight", "h2_weight", "hinf_bound"),
                             ("hinf_bound", "hinf_bound", "h2_weight")):
        value = getattr(a, flag)
        if value is not None:
            if not (value > 0 and value < float("inf")):
                raise InvalidInput(f"--{flag.replace('_', '-')} = {value:g}: must be a finite "
                                   "number > 0")
            out[f"synthesis.{key}"], out[f"synthesis.{other}"] = value, None
    return out


def cmd_analyze(a):
    from ..report.loop_report import analyze
    from ..io.controller import load_controller

    case = load_case(a.case)
    K = load_controller(a.controller)
    if a.mach and not case.model.compressible:
        from ..errors import InvalidInput

        raise InvalidInput(f"analyze --mach needs a compressible case; case {a.case} is "
                           f"{case.model.regime}")
    s = analyze(case, K, a.report, q_values=a.q or (), q_range=a.q_range, machs=a.mach,
                progress=stage(a))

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
    lines += ["loop margins:", *_margins_lines(s["margins"])]
    if a.report:
        lines.append(f"report written to {a.report}")
    emit(s, a.json, "\n".join(lines))


def cmd_margins(a):
    from ..closedloop.margins import case_margins, nyquist_data
    from ..io.controller import load_controller

    case = load_case(a.case)
    K = load_controller(a.controller)
    say = stage(a)
    if say:
        say("closed-loop limits and loop margins")
    s = case_margins(case, K, a.q or ())
    if a.plot:
        from pathlib import Path

        from ..report.plots import plot_nyquist_nichols

        path = Path(f"{a.plot}_nyquist_nichols.png")
        path.parent.mkdir(parents=True, exist_ok=True)
        plot_nyquist_nichols([nyquist_data(case.model, K, s["speed"], r["q"])
                              for r in s["at_q"]], path,
                             title=f"Case {case.number or case.path.stem}: loop transfer at "
                                   "the actuator input")
        s["files"] = [str(path)]
    lines = [f"case {case.number or case.path.stem}, controller {K.order} states, "
             f"U = {s['speed']:.3f} m/s, q0 = {s['q0']:.1f} Pa", *_margins_lines(s)]
    lines += [f"wrote {f}" for f in s.get("files", [])]
    emit(s, a.json, "\n".join(lines))


def _margins_lines(summary: dict) -> list:
    """Terminal lines of a :func:`asecli.closedloop.margins.margins_summary`, every number
    with its unit."""
    def fmt(x, spec, unit):
        return "none" if x is None else f"{x:{spec}} {unit}"

    def line(label, r):
        if not r["closed_loop_stable"]:
            return f"  {label}: closed loop unstable (no margins)"
        return (f"  {label}: GM up {fmt(r['gm_up_db'], '.2f', 'dB')} at "
                f"{fmt(r['gm_up_hz'], '.3f', 'Hz')}, GM down {fmt(r['gm_down_db'], '.2f', 'dB')}"
                f" at {fmt(r['gm_down_hz'], '.3f', 'Hz')}, PM {fmt(r['pm_deg'], '.2f', 'deg')} "
                f"at {fmt(r['pm_hz'], '.3f', 'Hz')}; disk margin α = {r['disk_margin']:.4f} "
                f"(±{fmt(r['disk_gain_margin_db'], '.2f', 'dB')}, "
                f"±{r['disk_phase_margin_deg']:.2f} deg)")

    out = []
    for r in summary["at_q"]:
        out += [f"q = {r['q']:.1f} Pa:", line("actuator input", r["actuator_input"]),
                line("sensor", r["sensor"])]
    lo, hi = summary["q_limits"]
    out.append("over q inside the closed-loop limits "
               f"[{fmt(lo, '.1f', 'Pa')}, {fmt(hi, '.1f', 'Pa')}] (actuator input):")
    rows = [line(f"q = {r['q']:8.1f} Pa", r) for r in summary["vs_q"]]
    return out + (rows or ["  none (the design point is unstable)"])


def cmd_robust_flutter(a):
    from ..mu.robust import robust_flutter

    m = load(a.model, a.command, a.altitude, a.mach)
    K = None
    if a.controller:
        from ..closedloop.analysis import check_signals
        from ..io.controller import load_controller

        K = load_controller(a.controller)
        check_signals(K)
    cond = condition(m, a)
    r = robust_flutter(m, stiffness=a.stiffness_unc, damping=a.damping_unc, controller=K,
                       speed=cond.speed, q0=cond.q, grid_points=a.grid_points,
                       progress=stage(a)).to_dict()
    d = r["destabilising"]
    text = "\n".join([
        f"nominal flutter q = {r['nominal_q']:.2f} Pa ({r['nominal_frequency_hz']:.4f} Hz) at "
        f"U = {r['speed']:.3f} m/s" + (" with the controller" if K else ""),
        f"robust flutter q in [{r['robust_q_lower_bound']:.2f}, "
        + (f"{r['robust_q_upper_bound']:.2f}] Pa" if r["robust_q_upper_bound"] is not None
           else "?] Pa (no destabilising perturbation found)"),
        "uncertain parameters: " + (", ".join(r["parameters"]) or "none"),
        "destabilising: " + (", ".join(f"{k} {v:+.4f}" for k, v in d.items() if k != "q")
                             if d else "none")])
    emit(r, a.json, text)


def cmd_qstudy(a):
    from ..closedloop.q_study import MODEL1_AERO_POINTS, run_q_study, study_table

    points = [MODEL1_AERO_POINTS[i - 1] for i in (a.ap or range(1, 7))]
    s = run_q_study(case_path(a.case), q_dists=a.q_dist or (), out=a.report,
                    q_range=a.q_range, points=points, progress=progress_bar(a))
    lines = study_table(s["q_cont"], "label") + [""] + study_table(s["q_dist"], "q_dist", "Pa")
    if a.report:
        lines.append(f"report written to {a.report}")
    emit(s, a.json, "\n".join(lines))
