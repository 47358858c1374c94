"""``asecli schedule``: design a gain schedule for a case, verify it against the case's
single robust design and write the files, figures and report (docs/scheduling.md)."""
from __future__ import annotations

import csv
import json
import math
from pathlib import Path
from typing import Optional, Sequence

import numpy as np

from ..io.cases import Case
from . import verify as v
from .design import design_schedule, point_design

__all__ = ["run_schedule", "FULL", "QUICK"]

DEG = 180.0 / math.pi
# Grid points inside each interval between design points, trajectory length [s].
FULL = {"grid": 6, "t_end": 10.0}
QUICK = {"grid": 2, "t_end": 2.0}
# Searched q along the line for the limits: this multiple of the last design point.
Q_MAX_FACTOR = 4.0


def _q_of(r) -> float:
    return r["q"]


def _worst(rows, who, at=_q_of, key="unstable_q"):
    """Worst frozen point of ``who`` ("scheduled"/"single"): an unstable point if any,
    else the largest performance norm; and the lowest bandwidth. ``at(row)`` locates a
    point (its q, or a dict such as {mach, altitude, q}); the unstable points are listed
    under ``key``."""
    def where(r):
        loc = at(r)
        return loc if isinstance(loc, dict) else {"q": loc}

    stable = [r for r in rows if r[who]["stable"]]
    perf = max(stable, key=lambda r: r[who]["performance_hinf"]) if stable else None
    bw = [r for r in stable if r[who]["bandwidth_hz"] is not None]
    low = min(bw, key=lambda r: r[who]["bandwidth_hz"]) if bw else None
    return {key: [at(r) for r in rows if not r[who]["stable"]], "evaluated": len(rows),
            "worst_performance": None if perf is None else
            {**where(perf), "performance_hinf": perf[who]["performance_hinf"]},
            "lowest_bandwidth": None if low is None else
            {**where(low), "bandwidth_hz": low[who]["bandwidth_hz"]}}


def _compare(rows, at=_q_of) -> dict:
    """Grid points where the schedule is better / worse than the single design."""
    both = [r for r in rows if r["scheduled"]["stable"] and r["single"]["stable"]]

    def count(key, better):
        b = sum(1 for r in both if better(r["scheduled"][key], r["single"][key]))
        return {"better": b, "compared": len(both)}

    lt = (lambda a, b: a is not None and b is not None and a < b)
    gt = (lambda a, b: a is not None and b is not None and a > b)
    return {"performance_lower": count("performance_hinf", lt),
            "bandwidth_higher": count("bandwidth_hz", gt),
            "z_q_pitch_lower": count("z_q_pitch_per_deg", lt),
            "stable_only_scheduled": [at(r) for r in rows if r["scheduled"]["stable"]
                                      and not r["single"]["stable"]],
            "stable_only_single": [at(r) for r in rows if r["single"]["stable"]
                                   and not r["scheduled"]["stable"]]}


def midpoint_check(case: Case, sched, q: float, q_dist, timeout: float) -> dict:
    """The schedule frozen at ``q`` against a direct design there (q_dist the
    neighbours' mean): relative L∞ distance of the controllers and both loops'
    nominal performance norms."""
    from .design import point_case

    return {"q": float(q), "q_dist": q_dist,
            **direct_comparison(case, sched.controller(q),
                                point_case(case, sched.line, q, q_dist), timeout)}


def direct_comparison(case: Case, Ks, direct_case: Case, timeout: float) -> dict:
    """The frozen schedule ``Ks`` against a direct design of ``direct_case`` at that
    case's design point: relative L∞ distance of the controllers and both loops'
    nominal performance norms and command bandwidths (the plant: ``direct_case``'s
    model, weights: ``case``'s)."""
    from ..lti.norms import linf_norm

    Kd = point_design(direct_case, timeout).reduced
    gap = linf_norm(Ks.continuous - Kd.continuous)[0] / linf_norm(Kd.continuous)[0]
    d = direct_case.design
    a, b = (v.frozen_point(case, K, d.speed, d.q, direct_case.model)
            for K in (Ks, Kd))
    return {"relative_linf_difference": float(gap),
            "performance_scheduled": a["performance_hinf"],
            "performance_direct": b["performance_hinf"],
            "bandwidth_scheduled_hz": a["bandwidth_hz"],
            "bandwidth_direct_hz": b["bandwidth_hz"]}


def _metrics(run) -> dict:
    keys = ("rms_error_deg", "max_pitch_deg", "max_z_q_plunge", "max_z_q_pitch",
            "max_current_A", "saturated_fraction", "diverged")
    return {k: run[k] for k in keys}


def run_schedule(case: Case, points: Sequence[float], out, *,
                 q_dists: Optional[Sequence[float]] = None, grid: int = FULL["grid"],
                 t_end: float = FULL["t_end"], command_deg: float = 1.0,
                 command_hz: float = 2.0, q_max: Optional[float] = None,
                 check_midpoints: bool = True, timeout: float = 300.0,
                 progress=None) -> dict:
    """Design, verify and write everything into ``out``; returns the summary (SI, the
    ``asecli schedule --json`` record)."""
    say = progress or (lambda msg: None)
    designs, sched = design_schedule(case, points, q_dists, timeout=timeout, progress=say)
    midpoints = []
    if check_midpoints:
        for a, b in zip(designs[:-1], designs[1:]):
            qm = 0.5 * (a.case.design.q + b.case.design.q)
            say(f"direct design at the midpoint q = {qm:.1f} Pa (interpolation check)")
            midpoints.append(midpoint_check(case, sched, qm, 0.5 * (
                a.q_dist + b.q_dist) if a.q_dist is not None else None, timeout))
    say(f"single robust design of the case (q = {case.design.q:.1f} Pa)")
    single = point_design(case, timeout).reduced
    qs = v.grid_q(sched.q, grid)
    say(f"frozen-point checks at {len(qs)} dynamic pressures, both controllers")
    rows = v.frozen_grid(case, sched, single, qs, progress=lambda k, n: (
        say(f"frozen point {k}/{n}") if k % 10 == 0 and k < n else None))
    q_max = Q_MAX_FACTOR * float(sched.q[-1]) if q_max is None else float(q_max)
    say(f"instability limits along the line up to q = {q_max:.0f} Pa")
    lim_s = v.line_limits(case, sched.controller(sched.q[0]), sched.controller(sched.q[-1]),
                          sched.q[0], sched.q[-1], sched.line, q_max)
    lim_1 = v.line_limits(case, single, single, case.design.q, case.design.q, sched.line,
                          q_max)
    say(f"trajectory: q {sched.q[0]:.0f} → {sched.q[-1]:.0f} Pa in {t_end:g} s, "
        f"{command_deg:g}° sine at {command_hz:g} Hz, both controllers")
    fs = v.trajectory_schedule(sched.line, sched.q[0], sched.q[-1], t_end)
    runs = {who: v.run_trajectory(case, K, fs, t_end, command_deg=command_deg,
                                  command_hz=command_hz)
            for who, K in (("scheduled", sched), ("single", single))}

    out = Path(out)
    (out / "points").mkdir(parents=True, exist_ok=True)
    files = [sched.save(out / "schedule.json")]
    for d in designs:
        files.append(d.design.reduced.save(out / "points" / f"K_q{d.case.design.q:.0f}.json"))
    files.append(single.save(out / "K_single.json"))
    files.append(_write_grid_csv(rows, out / "grid.csv"))
    files.append(_write_schedule_csv(fs, out / "trajectory.csv"))
    files.append(_write_runs_csv(runs, out / "trajectory_runs.csv"))
    summary = {
        "case": case.number if case.number is not None else case.path.stem,
        "title": case.title, "method": case.method,
        "flight_line": sched.line.to_dict(),
        "points": sched.points, "order": sched.order,
        "single_design": {"q": case.design.q, "speed": case.design.speed,
                          "q_dist": case.q_dist, "states": single.order},
        "grid": {"points": len(rows), "per_interval": grid, "rows": rows,
                 "scheduled": _worst(rows, "scheduled"), "single": _worst(rows, "single"),
                 "comparison": _compare(rows)},
        "limits": {"scheduled": lim_s, "single": lim_1, "q_max": q_max},
        "midpoints": midpoints,
        "trajectory": {"q_start": float(sched.q[0]), "q_end": float(sched.q[-1]),
                       "t_end": t_end, "command_deg": command_deg, "command_hz": command_hz,
                       "altitude": sched.line.altitude,
                       "scheduled": _metrics(runs["scheduled"]),
                       "single": _metrics(runs["single"])},
    }
    files += _figures(summary, runs, out)
    (out / "verification.json").write_text(json.dumps(summary, indent=1, allow_nan=False)
                                           + "\n")
    files.append(out / "verification.json")
    _report(summary, out)
    summary["files"] = [str(f) for f in files] + [str(out / "report.md")]
    return summary


def _flat(r, who):
    p = r[who]
    return [p["stable"], p["abscissa"], p["performance_hinf"], p["bandwidth_hz"],
            p["z_q_plunge_per_deg"], p["z_q_pitch_per_deg"]]


def _write_grid_csv(rows, path):
    cols = ["stable", "abscissa_per_s", "performance_hinf", "bandwidth_hz",
            "z_q_plunge_N_per_Pa_per_deg", "z_q_pitch_Nm_per_Pa_per_deg"]
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["q_Pa", "speed_m_s", "mach", "design_point"]
                   + [f"scheduled_{c}" for c in cols] + [f"single_{c}" for c in cols])
        for r in rows:
            w.writerow([r["q"], r["speed"], r["mach"], r["design_point"],
                        *_flat(r, "scheduled"), *_flat(r, "single")])
    return path


def _write_schedule_csv(fs, path):
    """The flight schedule in the format of ``asecli simulate --schedule``."""
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["t", "speed", "density", "mach"])
        for row in zip(fs.t, fs.speed, fs.density, fs.mach):
            w.writerow([repr(float(x)) for x in row])
    return path


def _write_runs_csv(runs, path):
    s, o = runs["scheduled"], runs["single"]
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["t_s", "q_Pa", "command_deg", "theta_ref_deg", "alpha_scheduled_deg",
                    "alpha_single_deg", "current_scheduled_A", "current_single_A",
                    "z_q_pitch_scheduled_Nm_per_Pa", "z_q_pitch_single_Nm_per_Pa"])
        for k in range(len(s["t"])):
            w.writerow([s["t"][k], s["q"][k], s["command"][k] * DEG, s["theta_ref"][k] * DEG,
                        s["alpha"][k] * DEG, o["alpha"][k] * DEG, s["current"][k],
                        o["current"][k], s["z_q_alpha"][k], o["z_q_alpha"][k]])
    return path


def _figures(summary, runs, out):
    from ..report.plots import _legend, _pyplot, _save

    plt = _pyplot()
    rows = summary["grid"]["rows"]
    q = np.array([r["q"] for r in rows])
    design_q = [p["q"] for p in summary["points"]]

    def series(who, key):
        return np.array([np.nan if r[who][key] is None else r[who][key] for r in rows],
                        dtype=float)

    fig, axes = plt.subplots(2, 2, figsize=(12, 7.5), sharex=True)
    panels = (("abscissa", "largest Re λ of the loop [1/s]"),
              ("performance_hinf", "nominal performance ‖T(d→e)‖∞ [-]"),
              ("bandwidth_hz", "command bandwidth θ_cmd→α, −3 dB [Hz]"),
              ("z_q_pitch_per_deg", "peak |z_q| pitch after 1° step [N m/Pa]"))
    for ax, (key, label) in zip(axes.flat, panels):
        ax.plot(q, series("scheduled", key), "o-", ms=3, label="scheduled (frozen at q)")
        ax.plot(q, series("single", key), "s--", ms=3, label="single robust design")
        for x in design_q:
            ax.axvline(x, color="0.8", lw=0.8, zorder=0)
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    axes.flat[0].axhline(0.0, color="k", lw=0.8)
    axes.flat[0].plot([], [], color="0.8", label="design points")
    for ax in axes[-1]:
        ax.set_xlabel("dynamic pressure q [Pa] (constant altitude "
                      f"{summary['flight_line']['altitude']:g} m)")
    _legend(fig, *axes.flat)
    _save(plt, fig, out / "grid.png", f"Case {summary['case']}: frozen-point checks along the "
                                      "flight line")

    s, o = runs["scheduled"], runs["single"]
    fig, (a1, a2, a3) = plt.subplots(3, 1, figsize=(11, 8.5), sharex=True)
    a1.plot(s["t"], s["q"], color="k", label="q(t)")
    a1.set_ylabel("dynamic pressure q [Pa]")
    a2.plot(s["t"], s["theta_ref"] * DEG, color="k", lw=1, label="θ_ref (W_model)")
    a2.plot(s["t"], s["alpha"] * DEG, label="α scheduled")
    a2.plot(o["t"], o["alpha"] * DEG, "--", label="α single design")
    a2.set_ylabel("fin pitch α [deg]")
    for run, label, style in ((s, "scheduled", "-"), (o, "single design", "--")):
        c, r = v.windowed_rms_deg(run["t"], run["alpha"] - run["theta_ref"], 20)
        a3.plot(c, r, style, marker="o", ms=3, label=f"RMS(α − θ_ref), {label}")
    a3.set_ylabel("tracking error RMS per window [deg]")
    a3.set_xlabel("time t [s]")
    for ax in (a1, a2, a3):
        ax.grid(True, alpha=0.3)
    _legend(fig, a1, a2, a3)
    _save(plt, fig, out / "trajectory.png", f"Case {summary['case']}: accelerating at "
                                            "constant altitude, exact-integrator harness")
    return [out / "grid.png", out / "trajectory.png"]


def _fmt(x, spec=".4g", unit=""):
    if x is None:
        return "–"
    if isinstance(x, bool):
        return "yes" if x else "no"
    return f"{x:{spec}}{(' ' + unit) if unit else ''}"


def _limit_text(lim, side):
    b = lim[side]
    if b is None:
        lo, hi = lim["searched"]
        return f"none in [{lo:.0f}, {hi:.0f}] Pa"
    return f"{b['q']:.1f} Pa (U = {b['speed']:.2f} m/s)"


def _report(s, out):
    from ..report.markdown import write_report

    g, lim, tr = s["grid"], s["limits"], s["trajectory"]
    ws, w1 = g["scheduled"], g["single"]
    cmp_ = g["comparison"]

    def worst_perf(w):
        p = w["worst_performance"]
        return "–" if p is None else f"{p['performance_hinf']:.4g} at q = {p['q']:.0f} Pa"

    def low_bw(w):
        p = w["lowest_bandwidth"]
        return "–" if p is None else f"{p['bandwidth_hz']:.3f} Hz at q = {p['q']:.0f} Pa"

    ts, t1 = tr["scheduled"], tr["single"]
    mid_rows = [f"| {m['q']:.1f} | {m['relative_linf_difference']:.4f} | "
                f"{_fmt(m['performance_scheduled'])} | {_fmt(m['performance_direct'])} | "
                f"{_fmt(m['bandwidth_scheduled_hz'], '.3f')} | "
                f"{_fmt(m['bandwidth_direct_hz'], '.3f')} |" for m in s["midpoints"]]
    mid_rows = mid_rows or ["| (not run: --quick) | | | | | |"]
    lines = [
        f"Case {s['case']} ({s['method']}-method), {len(s['points'])} H∞ design points on the "
        f"constant-altitude line h = {s['flight_line']['altitude']:g} m "
        f"(ρ = {s['flight_line']['density']:.4g} kg/m³), their reduced controllers blended "
        f"with weights linear in q (a bank of {s['order']} states); against the case's single "
        f"robust design (q = {s['single_design']['q']:.1f} Pa, q_dist = "
        f"{_fmt(s['single_design']['q_dist'], '.0f', 'Pa')}).", "",
        "| quantity | scheduled | single robust design |", "|---|---|---|",
        f"| frozen points evaluated | {ws['evaluated']} | {w1['evaluated']} |",
        f"| unstable frozen points | {len(ws['unstable_q'])} | {len(w1['unstable_q'])} |",
        f"| worst nominal performance ‖T(d→e)‖∞ | {worst_perf(ws)} | {worst_perf(w1)} |",
        f"| lowest command bandwidth | {low_bw(ws)} | {low_bw(w1)} |",
        f"| lower instability limit on the line | {_limit_text(lim['scheduled'], 'lower')} | "
        f"{_limit_text(lim['single'], 'lower')} |",
        f"| upper instability limit on the line | {_limit_text(lim['scheduled'], 'upper')} | "
        f"{_limit_text(lim['single'], 'upper')} |",
        f"| trajectory RMS(α − θ_ref) | {_fmt(ts['rms_error_deg'], '.4f', 'deg')} | "
        f"{_fmt(t1['rms_error_deg'], '.4f', 'deg')} |",
        f"| trajectory max pitch | {_fmt(ts['max_pitch_deg'], '.3f', 'deg')} | "
        f"{_fmt(t1['max_pitch_deg'], '.3f', 'deg')} |",
        f"| trajectory max z_q pitch | {_fmt(ts['max_z_q_pitch'], '.4g', 'N m/Pa')} | "
        f"{_fmt(t1['max_z_q_pitch'], '.4g', 'N m/Pa')} |",
        f"| trajectory max current | {_fmt(ts['max_current_A'], '.3f', 'A')} | "
        f"{_fmt(t1['max_current_A'], '.3f', 'A')} |",
        f"| trajectory diverged | {_fmt(ts['diverged'])} | {_fmt(t1['diverged'])} |", "",
        "## Where scheduling wins or loses", "",
        f"At {cmp_['performance_lower']['better']} of {cmp_['performance_lower']['compared']} "
        "frozen points where both loops are stable the schedule has the lower nominal "
        f"performance norm, at {cmp_['bandwidth_higher']['better']} the higher command "
        f"bandwidth, at {cmp_['z_q_pitch_lower']['better']} the lower z_q peak. Stable only "
        f"with the schedule: {_qlist(cmp_['stable_only_scheduled'])}; only with the single "
        f"design: {_qlist(cmp_['stable_only_single'])}.", "",
        "## Interpolation check at the midpoints", "",
        "A direct design at each interval's midpoint against the schedule frozen there.", "",
        "| q [Pa] | ‖K_sched − K_direct‖∞ / ‖K_direct‖∞ | ‖T(d→e)‖∞ scheduled | "
        "direct | bandwidth scheduled [Hz] | direct [Hz] |", "|---|---|---|---|---|---|",
        *mid_rows, "",
        "## Design points", "",
        "| q [Pa] | U [m/s] | Mach | q_dist [Pa] | γ | weighted norm (reduced) |",
        "|---|---|---|---|---|---|",
        *[f"| {p['q']:.1f} | {p['speed']:.3f} | {p['mach']:.4f} | {_fmt(p['q_dist'], '.0f')} | "
          f"{_fmt(p['gamma'], '.5g')} | {_fmt(p['weighted_norm_reduced'], '.5g')} |"
          for p in s["points"]], "",
        "## Method", "",
        "Frozen points: each controller (the schedule frozen at q) closed with the unweighted "
        "ASE plant at (U(q), q) on the line; the nominal performance is the H∞ norm of the "
        "case's performance channel (d_F, d_M, d_n, d_cmd → e_per, e_act, the case's weights). "
        "Limits: beyond the first and last design points the schedule holds its end designs; "
        "the engine's closed-loop envelope search in airspeed at the line's altitude. "
        f"Trajectory: q ramped {tr['q_start']:.0f} → {tr['q_end']:.0f} Pa in {tr['t_end']:g} s "
        f"with a {tr['command_deg']:g}° sine command at {tr['command_hz']:g} Hz, Loop::Plant "
        "stepped by the harness with the exact integrator at 2500 Hz, every design running "
        "and their outputs blended at the trajectory's q(t_k) at every sample "
        "(docs/scheduling.md).",
        "", "Files: `schedule.json` (the scheduled controller), `points/K_q*.json` (the "
        "design points as controller files), `K_single.json`, `grid.csv`, `trajectory.csv` "
        "(the flight schedule, usable with `asecli simulate --schedule`), "
        "`trajectory_runs.csv`, `verification.json`."]
    write_report(out, f"Gain-scheduled H∞, case {s['case']}", lines,
                 [("grid.png", "Frozen-point stability (largest real part), nominal "
                   "performance, command bandwidth and z_q peak along the flight line; "
                   "grey lines: design points."),
                  ("trajectory.png", "Accelerating trajectory: q(t), fin pitch against the "
                   "W_model reference, and the tracking-error RMS in 20 windows.")])


def _qlist(qs):
    return "none" if not qs else ", ".join(f"{q:.0f}" for q in qs) + " Pa"
