"""``asecli schedule CASE --mach … --altitude …``: a compressible case's gain schedule over
Mach × altitude, verified against its single robust design (docs/scheduling.md: Mach ×
altitude), with the files, figures and report."""
from __future__ import annotations

import csv
import json
import math
from pathlib import Path
from typing import Optional, Sequence

import numpy as np

from ..defaults import MAX_SCAN_POINTS
from ..errors import InvalidInput
from ..io.cases import Case
from . import verify as v
from .design import design_mach_altitude, envelope_case, point_design
from .envelope import check_nodes, isa_point
from .study import (Q_MAX_FACTOR, _compare, _fmt, _metrics, _worst, _write_schedule_csv,
                    direct_comparison)

__all__ = ["run_envelope_schedule", "FULL", "QUICK", "validate_grid"]

DEG = 180.0 / math.pi
# Grid points inside each interval of an axis with two or more nodes, trajectory [s].
FULL = {"grid": 3, "t_end": 10.0}
QUICK = {"grid": 1, "t_end": 2.0}
# Mach range of one aerodynamic segment of a Mach-ramp trajectory (each run is repeated
# with twice the range per segment to measure what the segmentation moves).
MACH_PER_SEGMENT = 0.005
# The segmented run counts as converged when halving the segments moves α by at most
# this many encoder LSBs: the quantiser's dither separates runs by about one LSB anyway
# (docs/scheduling.md), so a smaller difference cannot be told from it.
SEGMENT_LSB_TOLERANCE = 2.0


def segment_check(fine: dict, coarse: dict, n_fine: int, n_coarse: int, lsb: float) -> dict:
    """What halving the number of Mach segments moves in a run: max|Δα| (relative to
    max|α|, and in degrees against the encoder LSB ``lsb`` [rad]), the change of the RMS
    tracking error and of the peak current, and whether the run is converged
    (max|Δα| <= SEGMENT_LSB_TOLERANCE LSB)."""
    d = float(np.max(np.abs(fine["alpha"] - coarse["alpha"])))

    def diff(key):
        a, b = fine[key], coarse[key]
        return None if a is None or b is None else float(abs(a - b))

    return {"segments": n_fine, "segments_coarse": n_coarse,
            "max_alpha_difference_rel": d / float(np.max(np.abs(fine["alpha"]))),
            "max_alpha_difference_deg": d * DEG, "lsb_deg": lsb * DEG,
            "converged": bool(d <= SEGMENT_LSB_TOLERANCE * lsb),
            "rms_error_difference_deg": diff("rms_error_deg"),
            "max_current_difference_A": diff("max_current_A")}


def _at(r) -> dict:
    return {"mach": r["mach"], "altitude": r["altitude"], "q": r["q"]}


def _axis(nodes, per_interval: int) -> np.ndarray:
    return v.grid_q(nodes, per_interval) if len(nodes) > 1 else np.asarray(nodes, float)


def validate_grid(case: Case, machs, altitudes) -> None:
    """Every Mach of the frozen grid must have aerodynamics in the engine (no transonic
    gap inside the grid): checked before any design (InvalidInput naming the Mach)."""
    for m in machs:
        try:
            case.model.at_flight(float(altitudes[0]), float(m))
        except InvalidInput as e:
            raise InvalidInput(f"--mach: the grid between the Mach nodes reaches M {m:g}, "
                               f"which the engine refuses: {e}") from None


def _single(case: Case, designs, timeout: float):
    """The case's single robust design: a grid node's own design when the node is the
    case's design point with the case's q_dist (the same case, so the same design),
    else designed."""
    for d in designs:
        c = d.case
        if (c.design.mach == case.design.mach and c.design.altitude == case.design.altitude
                and (d.q_dist is None or d.q_dist == case.q_dist)):
            return d.design.reduced, True
    return point_design(case, timeout).reduced, False


def _midpoints(case: Case, sched, designs, timeout: float, say) -> list:
    """Direct designs at the interval midpoints (one axis varying) or cell centres
    against the schedule frozen there (q_dist the mean of the corners')."""
    M, H, nb = sched.mach, sched.altitude, sched.altitude.size
    ms = [0.5 * (a + b) for a, b in zip(M[:-1], M[1:])] if M.size > 1 else [float(M[0])]
    hs = [0.5 * (a + b) for a, b in zip(H[:-1], H[1:])] if H.size > 1 else [float(H[0])]
    out = []
    for i, m in enumerate(ms):
        for j, h in enumerate(hs):
            corners = [designs[(i + di) * nb + j + dj]
                       for di in ((0, 1) if M.size > 1 else (0,))
                       for dj in ((0, 1) if H.size > 1 else (0,))]
            qd = (None if corners[0].q_dist is None else
                  float(np.mean([c.q_dist for c in corners])))
            say(f"direct design at M {m:g}, h = {h:g} m (interpolation check)")
            direct = envelope_case(case, m, h, qd)
            out.append({"mach": float(m), "altitude": float(h), "q": direct.design.q,
                        "q_dist": qd,
                        **direct_comparison(case, sched.controller((m, h)), direct, timeout)})
    return out


def run_envelope_schedule(case: Case, machs: Sequence[float], altitudes: Sequence[float],
                          out, *, q_dists: Optional[Sequence[float]] = None,
                          grid: int = FULL["grid"], t_end: float = FULL["t_end"],
                          command_deg: float = 1.0, command_hz: float = 2.0,
                          q_factor: float = Q_MAX_FACTOR, check_midpoints: bool = True,
                          timeout: float = 300.0, progress=None) -> dict:
    """Design the grid, verify it and write everything into ``out``; returns the summary
    (SI, the ``asecli schedule --json`` record)."""
    say = progress or (lambda msg: None)
    if grid < 0:
        raise InvalidInput(f"--grid {grid}: must be >= 0")
    if not (math.isfinite(t_end) and t_end > 0):
        raise InvalidInput(f"--t-end {t_end}: must be > 0 s")
    gm = _axis(check_nodes(machs, "--mach", positive=True), grid)
    gh = _axis(check_nodes(altitudes, "--altitude", positive=False), grid)
    if gm.size * gh.size > MAX_SCAN_POINTS:
        raise InvalidInput(f"--grid {grid}: {gm.size} x {gh.size} frozen points, more than "
                           f"the {MAX_SCAN_POINTS} of one grid")
    validate_grid(case, gm, gh)
    designs, sched = design_mach_altitude(case, machs, altitudes, q_dists, timeout=timeout,
                                          progress=say)
    midpoints = _midpoints(case, sched, designs, timeout, say) if check_midpoints else []
    say(f"single robust design of the case (M {case.design.mach:g}, h = "
        f"{case.design.altitude:g} m)")
    single, reused = _single(case, designs, timeout)
    n = gm.size * gh.size
    say(f"frozen-point checks at {n} (Mach, altitude) points, both controllers")
    rows = v.frozen_envelope_grid(case, sched, single, gm, gh, progress=lambda k, n: (
        say(f"frozen point {k}/{n}") if k % 10 == 0 and k < n else None))
    h_lo, h_hi = float(sched.altitude[0]), float(sched.altitude[-1])
    say(f"instability limits along the Mach lines, q up to {q_factor:g} x the lowest node's")
    limits = [{"scheduled": v.mach_line_limits(case, sched.controller((m, h_lo)),
                                               sched.controller((m, h_hi)), m, h_lo, h_hi,
                                               q_factor),
               "single": v.mach_line_limits(case, single, single, m, h_lo, h_hi, q_factor)}
              for m in sched.mach]
    descents = {}
    if sched.altitude.size > 1:
        for m in sched.mach:
            say(f"trajectory at M {m:g}: h {h_hi:g} → {h_lo:g} m in {t_end:g} s, "
                f"{command_deg:g}° sine at {command_hz:g} Hz, both controllers")
            descents[float(m)] = {who: v.run_altitude_trajectory(
                case, K, m, h_hi, h_lo, t_end, command_deg=command_deg, command_hz=command_hz)
                for who, K in (("scheduled", sched), ("single", single))}
    accels, checks = {}, {}
    if sched.mach.size > 1:
        m0, m1 = float(sched.mach[0]), float(sched.mach[-1])
        n = max(2, math.ceil((m1 - m0) / MACH_PER_SEGMENT - 1e-9))
        say(f"aerodynamics of the accelerations over M {m0:g}-{m1:g}")
        accel_model = v.mach_continuous_model(case.model, m0, m1)
        models = {}

        def model_at(h, m):
            if (h, m) not in models:
                models[(h, m)] = accel_model.at_flight(h, m)
            return models[(h, m)]

        def fly(K, h, k):
            return v.run_mach_trajectory(case, K, h, m0, m1, t_end, k,
                                         command_deg=command_deg, command_hz=command_hz,
                                         model_at=model_at)

        lsb = case.model.engine.data.sensor.resolution
        for h in map(float, sched.altitude):
            say(f"trajectory at h = {h:g} m: M {m0:g} → {m1:g} in {t_end:g} s in {n} Mach "
                f"segments (and {n // 2} for the check), both controllers")
            accels[h] = {"scheduled": fly(sched, h, n), "single": fly(single, h, n)}
            checks[h] = segment_check(accels[h]["scheduled"], fly(sched, h, n // 2), n,
                                      n // 2, lsb)

    out = Path(out)
    (out / "points").mkdir(parents=True, exist_ok=True)
    files = [sched.save(out / "schedule.json")]
    for d in designs:
        files.append(d.design.reduced.save(
            out / "points" / f"K_M{d.case.design.mach:g}_h{d.case.design.altitude:g}.json"))
    files.append(single.save(out / "K_single.json"))
    files.append(_write_grid_csv(rows, out / "grid.csv"))
    files.append(_write_limits_csv(limits, out / "limits.csv"))
    if descents or accels:
        (out / "trajectories").mkdir(exist_ok=True)
        for m in descents:
            fs = v.altitude_trajectory_schedule(m, h_hi, h_lo, t_end)
            files.append(_write_schedule_csv(fs, out / "trajectories" / f"M{m:g}.csv"))
        for h in accels:
            fs = v.mach_trajectory_schedule(h, sched.mach[0], sched.mach[-1], t_end)
            files.append(_write_schedule_csv(fs, out / "trajectories" / f"h{h:g}.csv"))
        files.append(_write_runs_csv(descents, accels, out / "trajectory_runs.csv"))
    summary = {
        "case": case.number if case.number is not None else case.path.stem,
        "title": case.title, "method": case.method, "variable": "mach_altitude",
        "grid_nodes": {"mach": sched.mach.tolist(), "altitude": sched.altitude.tolist()},
        "points": [{**p, "mach": m, "altitude": h}
                   for p, (m, h) in zip(sched.points, sched.nodes)],
        "order": sched.order,
        "single_design": {"mach": case.design.mach, "altitude": case.design.altitude,
                          "q": case.design.q, "speed": case.design.speed,
                          "q_dist": case.q_dist, "states": single.order,
                          "is_grid_node_design": reused},
        "grid": {"points": len(rows), "per_interval": grid,
                 "mach": gm.tolist(), "altitude": gh.tolist(), "rows": rows,
                 "scheduled": _worst(rows, "scheduled", _at, "unstable"),
                 "single": _worst(rows, "single", _at, "unstable"),
                 "comparison": _compare(rows, _at)},
        "limits": {"per_mach": limits, "q_factor": q_factor},
        "midpoints": midpoints,
        "trajectory": {
            "t_end": t_end, "command_deg": command_deg, "command_hz": command_hz,
            "constant_mach": None if not descents else {
                "altitude_start": h_hi, "altitude_end": h_lo,
                "runs": [{"mach": m, "q_start": isa_point(m, h_hi)["q"],
                          "q_end": isa_point(m, h_lo)["q"],
                          "scheduled": _metrics(r["scheduled"]),
                          "single": _metrics(r["single"])} for m, r in descents.items()]},
            "constant_altitude": None if not accels else {
                "mach_start": float(sched.mach[0]), "mach_end": float(sched.mach[-1]),
                "mach_per_segment": MACH_PER_SEGMENT,
                "aero": _range_aero(accel_model),
                "runs": [{"altitude": h, "q_start": isa_point(sched.mach[0], h)["q"],
                          "q_end": isa_point(sched.mach[-1], h)["q"],
                          "segment_check": checks[h], "scheduled": _metrics(r["scheduled"]),
                          "single": _metrics(r["single"])} for h, r in accels.items()]}},
    }
    files += _figures(summary, descents, accels, out)
    (out / "verification.json").write_text(json.dumps(summary, indent=1, allow_nan=False)
                                           + "\n")
    files.append(out / "verification.json")
    _report(summary, out)
    summary["files"] = [str(f) for f in files] + [str(out / "report.md")]
    return summary


def _range_aero(model) -> dict:
    """The accelerations' aerodynamics: the realisation and, for a Mach-continuous fit,
    its range and the worst of its Mach samples' fit reports per function."""
    a = model.aero
    out = {"description": a.description, "realisation": a.realisation}
    e = a.range_exponents
    if e is not None:
        out.update({"mach_range": [e.mach_min, e.mach_max], "mach_samples": len(e.machs),
                    "exponents": {n: list(b) for n, b in zip(_FUNCTIONS, e.beta)},
                    "worst": {n: {"frequency_error": r.frequency_error,
                                  "time_residual": r.time_residual,
                                  "lag_error": r.lag_error, "initial_error": r.initial_error}
                              for n, r in zip(_FUNCTIONS, e.worst)}})
    return out


_FUNCTIONS = ("phi_c", "phi_cM", "phi_cq", "phi_cMq")
_COLS = ["stable", "abscissa_per_s", "performance_hinf", "bandwidth_hz",
         "z_q_plunge_N_per_Pa_per_deg", "z_q_pitch_Nm_per_Pa_per_deg"]
_KEYS = ["stable", "abscissa", "performance_hinf", "bandwidth_hz", "z_q_plunge_per_deg",
         "z_q_pitch_per_deg"]


def _write_grid_csv(rows, path):
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["mach", "altitude_m", "q_Pa", "speed_m_s", "density_kg_m3",
                    "design_point", "aero"] + [f"scheduled_{c}" for c in _COLS]
                   + [f"single_{c}" for c in _COLS])
        for r in rows:
            w.writerow([r["mach"], r["altitude"], r["q"], r["speed"], r["density"],
                        r["design_point"], r["aero"]]
                       + [r["scheduled"][k] for k in _KEYS] + [r["single"][k] for k in _KEYS])
    return path


def _write_limits_csv(limits, path):
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["mach", "controller", "side", "altitude_m", "speed_m_s", "q_Pa",
                    "unstable_at_start", "searched_bottom_m", "searched_top_m"])
        for lim in limits:
            for who in ("scheduled", "single"):
                L = lim[who]
                for side in ("below", "above"):
                    b = L[side] or {}
                    w.writerow([L["mach"], who, side, b.get("altitude"), b.get("speed"),
                                b.get("q"), L["unstable_at_start"][side], *L["searched"]])
    return path


def _write_runs_csv(descents, accels, path):
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["trajectory", "t_s", "mach", "altitude_m", "q_Pa", "command_deg",
                    "theta_ref_deg", "alpha_scheduled_deg", "alpha_single_deg",
                    "current_scheduled_A", "current_single_A",
                    "z_q_pitch_scheduled_Nm_per_Pa", "z_q_pitch_single_Nm_per_Pa"])
        for kind, runs in (("constant_mach", descents), ("constant_altitude", accels)):
            for r in runs.values():
                s, o = r["scheduled"], r["single"]
                for k in range(len(s["t"])):
                    w.writerow([kind, s["t"][k], s["mach"][k], s["altitude"][k], s["q"][k],
                                s["command"][k] * DEG, s["theta_ref"][k] * DEG,
                                s["alpha"][k] * DEG, o["alpha"][k] * DEG, s["current"][k],
                                o["current"][k], s["z_q_alpha"][k], o["z_q_alpha"][k]])
    return path


def _figures(summary, descents, accels, out):
    from ..report.plots import _legend, _pyplot, _save

    plt = _pyplot()
    rows = summary["grid"]["rows"]
    machs = sorted({r["mach"] for r in rows})
    fig, axes = plt.subplots(2, 2, figsize=(12, 7.5), sharex=True)
    panels = (("abscissa", "largest Re λ of the loop [1/s]"),
              ("performance_hinf", "nominal performance ‖T(d→e)‖∞ [-]"),
              ("bandwidth_hz", "command bandwidth θ_cmd→α, −3 dB [Hz]"),
              ("z_q_pitch_per_deg", "peak |z_q| pitch after 1° step [N m/Pa]"))
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for ax, (key, label) in zip(axes.flat, panels):
        for c, m in enumerate(machs):
            line = sorted((r for r in rows if r["mach"] == m), key=lambda r: r["q"])
            q = [r["q"] for r in line]
            col = colours[c % len(colours)]
            for who, style, what in (("scheduled", "o-", "scheduled"),
                                     ("single", "s--", "single design")):
                y = [np.nan if r[who][key] is None else r[who][key] for r in line]
                ax.plot(q, y, style, ms=3, color=col, label=f"M {m:.3g}, {what}")
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    axes.flat[0].axhline(0.0, color="k", lw=0.8)
    for ax in axes[-1]:
        ax.set_xlabel("dynamic pressure q [Pa] (along each Mach line: altitude varies)")
    _legend(fig, *axes.flat)
    _save(plt, fig, out / "grid.png", f"Case {summary['case']}: frozen-point checks over "
                                      "Mach × altitude")
    files = [out / "grid.png"]
    for runs, name, label, title in (
            (descents, "trajectory.png", "M {:g}", "descending at constant Mach"),
            (accels, "trajectory_accel.png", "h = {:g} m",
             "accelerating at constant altitude (Mach segments)")):
        if runs:
            _save(plt, _trajectory_figure(plt, runs, label, colours), out / name,
                  f"Case {summary['case']}: {title}, exact-integrator harness")
            files.append(out / name)
    return files


def _trajectory_figure(plt, runs, label, colours):
    from ..report.plots import _legend

    fig, (a1, a2, a3) = plt.subplots(3, 1, figsize=(11, 8.5), sharex=True)
    for c, (key, r) in enumerate(runs.items()):
        s, o = r["scheduled"], r["single"]
        col, tag = colours[c % len(colours)], label.format(key)
        a1.plot(s["t"], s["q"], color=col, label=f"q(t), {tag}")
        a2.plot(s["t"], s["alpha"] * DEG, color=col, label=f"α scheduled, {tag}")
        a2.plot(o["t"], o["alpha"] * DEG, "--", color=col, label=f"α single, {tag}")
        for run, who, style in ((s, "scheduled", "-"), (o, "single", "--")):
            cc, rr = v.windowed_rms_deg(run["t"], run["alpha"] - run["theta_ref"], 20)
            a3.plot(cc, rr, style, marker="o", ms=3, color=col,
                    label=f"RMS(α − θ_ref), {who}, {tag}")
    first = next(iter(runs.values()))["scheduled"]
    a2.plot(first["t"], first["theta_ref"] * DEG, color="k", lw=1, label="θ_ref (W_model)")
    a1.set_ylabel("dynamic pressure q [Pa]")
    a2.set_ylabel("fin pitch α [deg]")
    a3.set_ylabel("tracking error RMS per window [deg]")
    a3.set_xlabel("time t [s]")
    for ax in (a1, a2, a3):
        ax.grid(True, alpha=0.3)
    _legend(fig, a1, a2, a3)
    return fig


def _pt(p) -> str:
    return f"M {p['mach']:.4g}, h = {p['altitude']:.0f} m (q = {p['q']:.0f} Pa)"


def _side(L, side) -> str:
    if L["unstable_at_start"][side]:
        return "unstable at the end node"
    b = L[side]
    if b is None:
        lo, hi = L["searched"]
        return f"none in h ∈ [{lo:.0f}, {hi:.0f}] m"
    return f"h = {b['altitude']:.0f} m (q = {b['q']:.0f} Pa)"


def _report(s, out):
    from ..report.markdown import write_report

    g, tr = s["grid"], s["trajectory"]
    ws, w1, cmp_ = g["scheduled"], g["single"], g["comparison"]

    def worst(w, key, spec):
        p = w[key]
        if p is None:
            return "–"
        val = p["performance_hinf"] if key == "worst_performance" else p["bandwidth_hz"]
        return f"{val:{spec}} at {_pt(p)}"

    nodes = s["grid_nodes"]
    sd = s["single_design"]
    lines = [
        f"Case {s['case']} ({s['method']}-method), {len(s['points'])} H∞ design points on the "
        f"grid Mach {nodes['mach']} × altitude {nodes['altitude']} m, their reduced "
        f"controllers blended with bilinear weights in (Mach, altitude) (a bank of "
        f"{s['order']} states); against the case's single robust design (M {sd['mach']:g}, "
        f"h = {sd['altitude']:g} m, q = {sd['q']:.0f} Pa, q_dist = "
        f"{_fmt(sd['q_dist'], '.0f', 'Pa')}).", "",
        "| quantity | scheduled | single robust design |", "|---|---|---|",
        f"| frozen points evaluated | {ws['evaluated']} | {w1['evaluated']} |",
        f"| unstable frozen points | {len(ws['unstable'])} | {len(w1['unstable'])} |",
        f"| worst nominal performance ‖T(d→e)‖∞ | {worst(ws, 'worst_performance', '.4g')} | "
        f"{worst(w1, 'worst_performance', '.4g')} |",
        f"| lowest command bandwidth [Hz] | {worst(ws, 'lowest_bandwidth', '.3f')} | "
        f"{worst(w1, 'lowest_bandwidth', '.3f')} |", "",
        f"At {cmp_['performance_lower']['better']} of {cmp_['performance_lower']['compared']} "
        "frozen points where both loops are stable the schedule has the lower nominal "
        f"performance norm, at {cmp_['bandwidth_higher']['better']} the higher command "
        f"bandwidth, at {cmp_['z_q_pitch_lower']['better']} the lower z_q peak. Stable only "
        f"with the schedule: {len(cmp_['stable_only_scheduled'])} points; only with the "
        f"single design: {len(cmp_['stable_only_single'])}.", "",
        "## Instability limits along the Mach lines", "",
        "Below the lowest altitude node (higher q) and above the highest (lower q) the "
        "schedule holds its end designs; the first instability at each design Mach, with "
        "the single design searched from the same altitudes.", "",
        "| Mach | scheduled, below | single, below | scheduled, above | single, above |",
        "|---|---|---|---|---|",
        *[f"| {L['scheduled']['mach']:g} | {_side(L['scheduled'], 'below')} | "
          f"{_side(L['single'], 'below')} | {_side(L['scheduled'], 'above')} | "
          f"{_side(L['single'], 'above')} |" for L in s["limits"]["per_mach"]], "",
        "## Trajectories", "",
        f"{tr['command_deg']:g}° sine command at {tr['command_hz']:g} Hz for {tr['t_end']:g} s, "
        "both controllers; the schedule evaluated at the trajectory's (M(t), h(t)) every "
        "sample.", ""]
    head = ("| RMS(α − θ_ref) sched / single [deg] | max current sched / single [A] | "
            "max z_q pitch sched / single [N m/Pa] | diverged |")

    def cells(r):
        a, b = r["scheduled"], r["single"]
        return (f"{_fmt(a['rms_error_deg'], '.4f')} / {_fmt(b['rms_error_deg'], '.4f')} | "
                f"{_fmt(a['max_current_A'], '.3f')} / {_fmt(b['max_current_A'], '.3f')} | "
                f"{_fmt(a['max_z_q_pitch'], '.4g')} / {_fmt(b['max_z_q_pitch'], '.4g')} | "
                f"{_fmt(a['diverged'])} / {_fmt(b['diverged'])} |")

    cm, ca = tr["constant_mach"], tr["constant_altitude"]
    if cm:
        lines += [f"Descents at constant Mach, altitude {cm['altitude_start']:g} → "
                  f"{cm['altitude_end']:g} m:", "", "| Mach | q [Pa] " + head,
                  "|---|---|---|---|---|---|",
                  *[f"| {r['mach']:g} | {r['q_start']:.0f} → {r['q_end']:.0f} | " + cells(r)
                    for r in cm["runs"]], ""]
    if ca:
        lines += [f"Accelerations at constant altitude, M {ca['mach_start']:g} → "
                  f"{ca['mach_end']:g}, the aerodynamic realisation piecewise constant in "
                  f"Mach segments of {ca['mach_per_segment']:g} (lag states carried across; "
                  "the segmentation check: the same run with half the segments); "
                  f"aerodynamics: {ca['aero']['description']}.", "",
                  "| h [m] | q [Pa] | segments | ‖Δα‖∞, half the segments [deg] "
                  "(converged: ≤ 2 LSB) " + head,
                  "|---|---|---|---|---|---|---|---|",
                  *[f"| {r['altitude']:g} | {r['q_start']:.0f} → {r['q_end']:.0f} | "
                    f"{r['segment_check']['segments']} | "
                    f"{r['segment_check']['max_alpha_difference_deg']:.3g} "
                    f"({'yes' if r['segment_check']['converged'] else 'NO'}) | " + cells(r)
                    for r in ca["runs"]], ""]
        if not all(r["segment_check"]["converged"] for r in ca["runs"]):
            lines += ["**Not converged**: halving the segments moves α by more than two "
                      "encoder LSBs, so these accelerations do not verify the schedule: the "
                      "segments are too long, or the realisation is not continuous in Mach "
                      "over this range (docs/scheduling.md, Mach segments).", ""]
    mid = [f"| {m['mach']:.4g} | {m['altitude']:.0f} | {m['relative_linf_difference']:.4f} | "
           f"{_fmt(m['performance_scheduled'])} | {_fmt(m['performance_direct'])} | "
           f"{_fmt(m['bandwidth_scheduled_hz'], '.3f')} | {_fmt(m['bandwidth_direct_hz'], '.3f')} |"
           for m in s["midpoints"]] or ["| (not run: --quick) | | | | | | |"]
    lines += ["", "## Interpolation check", "",
              "A direct design at each interval's midpoint (cell centre) against the schedule "
              "frozen there.", "",
              "| Mach | h [m] | ‖K_sched − K_direct‖∞ / ‖K_direct‖∞ | ‖T(d→e)‖∞ scheduled | "
              "direct | bandwidth scheduled [Hz] | direct [Hz] |", "|---|---|---|---|---|---|---|",
              *mid, "", "## Design points", "",
              "| Mach | h [m] | q [Pa] | U [m/s] | q_dist [Pa] | γ | aerodynamics |",
              "|---|---|---|---|---|---|---|",
              *[f"| {p['mach']:g} | {p['altitude']:g} | {p['q']:.0f} | {p['speed']:.2f} | "
                f"{_fmt(p['q_dist'], '.0f')} | {_fmt(p['gamma'], '.5g')} | {p['aero']} |"
                for p in s["points"]], "",
              "Frozen points: each controller (the schedule frozen at (M, h)) closed with the "
              "unweighted ASE plant at U = M a(h), q = ½ρ(h)U², the aerodynamics the engine's "
              "at that Mach (grid.csv names them per point). Files: `schedule.json`, "
              "`points/K_M*_h*.json`, `K_single.json`, `grid.csv`, `limits.csv`, "
              "`trajectories/M*.csv`, `trajectories/h*.csv` (the flight schedules; those at "
              "constant Mach run with `asecli simulate --schedule`), `trajectory_runs.csv`, "
              "`verification.json`."]
    figs = [("grid.png", "Frozen-point stability, nominal performance, command bandwidth and "
             "z_q peak against q, one line per Mach (altitude varies along it).")]
    if cm:
        figs.append(("trajectory.png", "Constant-Mach descents: q(t), fin pitch against the "
                     "W_model reference, tracking-error RMS in 20 windows."))
    if ca:
        figs.append(("trajectory_accel.png", "Constant-altitude accelerations in Mach "
                     "segments: q(t), fin pitch against the W_model reference, "
                     "tracking-error RMS in 20 windows."))
    write_report(out, f"Gain-scheduled H∞ over Mach × altitude, case {s['case']}", lines, figs)
