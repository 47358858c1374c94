"""``asecli reproduce``: every case study (:mod:`asecli.runner.case_study`) and the comparison
across controller types and flutter-suppression methods: linear stability, linear
performance and nonlinear (LCO) tables, and the flutter-envelope overlays of all
controllers per regime. Each case is one task on Dask workers held to one BLAS thread
(:mod:`asecli.runner.cluster`: a local cluster of ``jobs`` worker processes, or an
existing scheduler); the tables are assembled in case order, so the report does not
depend on ``jobs``, on the cluster or on the order in which cases finish."""
from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Optional, Sequence

from ..report.case_report import reference_rows, stage_note
from ..runner.case_study import FULL, Grid, run_case
from ..runner.cluster import dask_client
from ..runner.cache import StageCache
from ..defaults import MAX_JOBS
from ..errors import InvalidInput, NumericalError
from ..report.markdown import cell as fmt, write_report

__all__ = ["reproduce", "ALL_CASES"]

ALL_CASES = tuple(range(1, 14))


def _case_job(task) -> dict:
    number, out, grid, root, force, timeout = task
    sub = None if out is None else Path(out) / f"case{number:02d}"
    try:
        return run_case(number, sub, grid=grid, cache=StageCache(Path(root), force=force),
                        timeout=timeout, isolate=False)
    except (NumericalError, ArithmeticError) as e:
        return {"case": number, "error": f"numerical failure: {e}"}
    except Exception as e:  # noqa: BLE001 — one case's defect must not stop the others
        return {"case": number, "error": f"{type(e).__name__}: {e}"}


def reproduce(out: Optional[Path] = None, *, cases: Sequence[int] = ALL_CASES,
              grid: Grid = FULL, cache: Optional[StageCache] = None, jobs: int = 1,
              timeout: float = 600.0, reference=None, progress=None, say=None,
              scheduler: Optional[str] = None) -> dict:
    """Run ``cases`` (bundled numbers) and, with ``out``, write each case's report in
    ``out/caseNN`` and the comparison report in ``out``. A case whose computation fails
    (or whose worker Dask gives up on) is reported as such and the others still run.
    The cases run on a local cluster of ``jobs`` workers, or on the existing cluster of
    ``scheduler`` (``tcp://host:port``; its workers must see ``out`` and the cache).
    ``progress(done, total)`` and ``say(message)`` report on the run."""
    cases = list(cases)
    if not cases or any(not (isinstance(n, int) and n in ALL_CASES) for n in cases):
        raise InvalidInput(f"cases {cases}: each must be one of 1-13")
    if not (isinstance(jobs, int) and 1 <= jobs <= MAX_JOBS):
        raise InvalidInput(f"jobs = {jobs!r}: must be an integer in [1, {MAX_JOBS}]")
    if scheduler is not None and jobs != 1:
        raise InvalidInput("jobs and scheduler exclude each other: an existing cluster has "
                           "its own workers")
    cache = cache or StageCache()
    say = say or (lambda msg: None)
    t0 = time.perf_counter()
    args = (None if out is None else str(out), grid, str(cache.root), cache.force, timeout)
    results = {}
    with dask_client(None if scheduler else jobs, scheduler) as client:
        from distributed import as_completed

        number = {client.submit(_case_job, (n, *args), pure=False): n for n in cases}
        for k, fut in enumerate(as_completed(number)):
            try:
                r = fut.result()
            except Exception as e:  # noqa: BLE001 — e.g. KilledWorker: the others go on
                r = {"case": number[fut], "error": f"{type(e).__name__}: {e}"}
            results[r["case"]] = r
            say(f"case {r['case']}: " + (r["error"] if "error" in r else "done (" + ", ".join(
                f"{st} {stage_note(v)}" for st, v in r["stages"].items()) + ")"))
            if progress:
                progress(k + 1, len(cases))
    summaries = [results[n] for n in cases]
    summary = {"grid": grid.name, "cases": [_row(s) for s in summaries],
               "failed": [s["case"] for s in summaries if "error" in s],
               "time_s": time.perf_counter() - t0}
    if reference is not None:
        from ..io.reference import compare

        per = [compare(s, reference) for s in summaries if "error" not in s]
        summary["reference"] = {"file": reference["file"], "source": reference["source"],
                                "checked": sum(p["checked"] for p in per),
                                "disagreements": sum(p["disagreements"] for p in per),
                                "rows": [r for p in per for r in p["rows"]]}
    if out is not None:
        _write(Path(out), summary, summaries)
    return summary


def _first(items, pred):
    return next((x for x in items if pred(x)), None)


# Agreement of the three routes to an instability limit (μ-method, rebuilt p-method,
# real-μ sweep): their own tolerances are far below this.
ROUTE_TOLERANCE_PA = 1.0
ROUTE_TOLERANCE_REL = 1e-3
MAX_PHYSICAL_DEG = 90.0


def route_spread(a: dict):
    """(largest |Δq| [Pa] of the p-method and real-μ limits from the μ-method's, all
    routes agree): a limit found by one route and not by another disagrees, unless it
    lies outside the searched q range (the real-μ sweep has no range)."""
    spread, agree = 0.0, True
    lo, hi = a["q_range"]
    for side in ("upper", "lower"):
        q = a[f"q_{side}"]
        for other in (a["p_method"][f"q_{side}"], a["real_mu"][f"q_{side}"]):
            if q is None and other is not None:
                agree &= not (lo <= other <= hi)
            elif q is not None and other is None:
                agree = False
            elif q is not None:
                d = abs(other - q)
                spread = max(spread, d)
                agree &= d <= ROUTE_TOLERANCE_PA + ROUTE_TOLERANCE_REL * abs(q)
    return spread, agree


def _row(s: dict) -> dict:
    """One case's entries of the comparison tables."""
    if "error" in s:
        return {"case": s["case"], "error": s["error"]}
    d, a, sim = s["design"], s["analysis"], s["simulations"]
    measure = {"hinf": d.get("gamma"), "h2": d.get("h2_norm"), "mu": d.get("mu_peak")}[d["type"]]
    ol = a["open_loop"]["q_upper"]
    ideal = _first(sim["steps"], lambda r: r["sensor"] == "ideal")
    fps = [r for r in sim["steps"] if r["freeplay_deg"] > 0]
    fp = _first(fps, lambda r: r["freeplay_deg"] == max(x["freeplay_deg"] for x in fps))
    df = [b["amplitude_deg"] for r in a["lco_describing_function"] for per in r["lco"]
          if per["freeplay_deg"] == 0.2 for b in per["branches"] if b["stable"]]
    # Near a linear stability limit the DF's stable branch runs off to any amplitude:
    # beyond ±90° of pitch it describes no fin.
    physical = [x for x in df if x <= MAX_PHYSICAL_DEG]
    sweep = sim["lco_sweep"]["points"] if sim["lco_sweep"] else []
    ideal_near = [r for r in sim["near_limit"] if r["sensor"] == "ideal"]
    near = ideal_near[-1] if ideal_near else None   # the furthest above the limit
    bw = [r for r in a["bandwidth_hz"] if r["stable"]]
    spread, agree = route_spread(a)
    return {
        "case": s["case"], "model": s["settings"]["model"], "method": d["method"],
        "type": d["type"], "controller_states": d["controller_states"],
        "reduced_states": d["reduced_states"], "design_measure": measure,
        "weighted_norm_reduced": d["weighted_norm_reduced"],
        "q0": a["q0"], "q_upper": a["q_upper"], "f_upper_hz": a["f_upper_hz"],
        "q_lower": a["q_lower"], "f_lower_hz": a["f_lower_hz"], "open_loop_q_flutter": ol,
        "upper_over_open_loop": a["q_upper"] / ol if a["q_upper"] is not None and ol else None,
        "routes_max_dq": spread, "routes_agree": agree,
        "real_mu_q_upper": a["real_mu"]["q_upper"], "real_mu_q_lower": a["real_mu"]["q_lower"],
        "bandwidth_low_q_hz": bw[0]["bandwidth_hz"] if bw else None,
        "bandwidth_low_q": bw[0]["q"] if bw else None,
        "step_q": ideal and ideal["q"],
        "rise_time_s": ideal and ideal["step"] and ideal["step"]["rise_time_s"],
        "settling_time_s": ideal and ideal["step"] and ideal["step"]["settling_time_s"],
        "overshoot_pct": ideal and ideal["step"] and ideal["step"]["overshoot_pct"],
        "ess_deg": ideal and ideal["step"] and ideal["step"]["ess_mean_deg"],
        "df_lco_min_deg": min(physical) if physical else None,
        "df_lco_max_deg": max(physical) if physical else None,
        "df_lco_beyond_90deg": len(df) - len(physical),
        "sim_freeplay_status": fp and fp["lco"] and fp["lco"]["status"],
        "sim_freeplay_amplitude_deg": fp and fp["lco"] and fp["lco"]["amplitude_deg"],
        "sweep_lco_points": sum(p["status"] == "lco" for p in sweep),
        "sweep_agreeing": sum(bool(p["agrees"]) for p in sweep),
        "sweep_unpredicted": sum(p.get("predicted") is False for p in sweep),
        "near_limit_status": near and near["lco"] and near["lco"]["status"],
        "near_limit_factor": near and near["factor"],
        "compressible": "mach_lines" in a["envelope"],
    }


_TYPES = ("hinf", "h2", "mu")
_TYPE_NAME = {"hinf": "H∞", "h2": "H2", "mu": "μ"}


def _limit(r, side) -> str:
    q, beyond = r[f"q_{side}"], r[f"real_mu_q_{side}"]
    if q is None and beyond is not None:
        return f"beyond the range (real-μ: {beyond:.1f})"
    return fmt(q)


def _tables(rows) -> list:
    ok = [r for r in rows if "error" not in r]
    lines = ["## Linear stability (absolute q at the design airspeed, reduced controllers)", "",
             "| case | model | method | type | states (full → reduced) | q upper [Pa] | "
             "f upper [Hz] | q lower [Pa] | f lower [Hz] | open-loop q_F [Pa] | upper / q_F | "
             "μ / p / real-μ: max Δq [Pa] |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    lines += [f"| {r['case']} | {r['model']} | {r['method']} | {_TYPE_NAME[r['type']]} | "
              f"{r['controller_states']} → {r['reduced_states']} | {_limit(r, 'upper')} | "
              f"{fmt(r['f_upper_hz'], '.3f')} | {_limit(r, 'lower')} | {fmt(r['f_lower_hz'], '.3f')} | "
              f"{fmt(r['open_loop_q_flutter'])} | {fmt(r['upper_over_open_loop'], '.2f')} | "
              f"{r['routes_max_dq']:.2g}{'' if r['routes_agree'] else ' DISAGREE'} |"
              for r in ok]
    m1 = {(r["method"], r["type"]): r for r in ok if not r["compressible"]}
    if m1:
        lines += ["", "Upper instability q / open-loop flutter q, incompressible cases "
                  "(method × controller type):", "",
                  "| method | " + " | ".join(_TYPE_NAME[t] for t in _TYPES) + " |",
                  "|---|---|---|---|"]
        for meth in ("q", "g", "gq"):
            lines.append(f"| {meth} | " + " | ".join(
                fmt(m1[(meth, t)]["upper_over_open_loop"], ".2f") if (meth, t) in m1 else "–"
                for t in _TYPES) + " |")
    lines += ["", "## Linear performance", "",
              "| case | design measure | reduced weighted norm | bandwidth [Hz] (at q [Pa]) | "
              "step at q [Pa] | t_r5% [s] | t_s [s] | M_p [%] | e_ss [deg] |",
              "|---|---|---|---|---|---|---|---|---|"]
    lines += [f"| {r['case']} | {fmt(r['design_measure'], '.5g')} | "
              f"{fmt(r['weighted_norm_reduced'], '.5g')} | {fmt(r['bandwidth_low_q_hz'], '.3f')} "
              f"({fmt(r['bandwidth_low_q'], '.0f')}) | {fmt(r['step_q'], '.0f')} | "
              f"{fmt(r['rise_time_s'], '.4f')} | {fmt(r['settling_time_s'], '.3f')} | "
              f"{fmt(r['overshoot_pct'], '.2f')} | {fmt(r['ess_deg'], '.4f')} |" for r in ok]
    lines += ["", "The design measure is γ (H∞), ‖T‖₂ (H2) or the μ peak (D-K).", "",
              "## Nonlinear behaviour", "",
              "DF: the closed loop's stable LCO branches at freeplay 0.2°. Step: the 1° step "
              "with the quantised sensor and the largest freeplay of the grid, at the first "
              "step q. Sweep: simulated LCOs (all freeplays and q), how many lie within "
              "the DF's first-harmonic error bound, and how many oscillate at a frequency "
              "where the DF has no stable branch (another attractor). Above the limit: the "
              "ideal-sensor step furthest above q_upper.", "",
              "| case | DF stable LCO over the scanned q [deg] | step with freeplay: oscillation | "
              "A(α−θ) [deg] | LCO sweep: sim LCOs / agreeing with DF / not predicted by DF | "
              "above the limit (× q_upper) |",
              "|---|---|---|---|---|---|"]
    lines += [f"| {r['case']} | {fmt(r['df_lco_min_deg'], '.3f')} … {fmt(r['df_lco_max_deg'], '.3f')}"
              + (f" ({r['df_lco_beyond_90deg']} beyond 90° omitted)" if r["df_lco_beyond_90deg"]
                 else "") + " | "
              f"{fmt(r['sim_freeplay_status'])} | {fmt(r['sim_freeplay_amplitude_deg'], '.4f')} | "
              f"{r['sweep_lco_points']} / {r['sweep_agreeing']} / {r['sweep_unpredicted']} | "
              f"{fmt(r['near_limit_status'])} ({fmt(r['near_limit_factor'], 'g')}) |" for r in ok]
    failed = [r for r in rows if "error" in r]
    if failed:
        lines += ["", "## Failed cases", "", *(f"- case {r['case']}: {r['error']}" for r in failed)]
    return lines


def _aero_error_lines(summaries) -> list:
    """The aerodynamic-model error section: each case's table (docs/aero-error.md)."""
    from ..studies.aero_error import table_lines

    ok = [s for s in summaries if "error" not in s]
    if not ok:
        return []
    lost = [str(s["case"]) for s in ok if s["aero_error"]["margin"]["lost"]]
    lines = ["", "## Aerodynamic-model errors", "",
             "Each reduced controller's closed-loop limits on its design model, with the "
             "aerodynamics refitted to n exponentials, and with the exact aerodynamics "
             "(frequency-domain route, docs/aero-error.md); shifts against the design model. "
             "Designs whose margin the exact aerodynamics take: "
             + (", ".join(lost) if lost else "none") + "."]
    for s in ok:
        lines += ["", f"### Case {s['case']}", "", *table_lines(s["aero_error"])]
    return lines


def _overlays(out: Path, summaries) -> list:
    from ..report.plots import plot_envelope_overlay, plot_mach_line_overlay

    figs, ok = [], [s for s in summaries if "error" not in s]
    for model in sorted({s["settings"]["model"] for s in ok}):
        group = [s for s in ok if s["settings"]["model"] == model]
        loops = [(f"case {s['case']} ({s['design']['method']}, "
                  f"{_TYPE_NAME[s['design']['type']]})", s["analysis"]["envelope"]) for s in group]
        name = f"envelopes_{model}.png".replace(" ", "_")
        if "mach_lines" in loops[0][1]:
            plot_mach_line_overlay([(lb, env["mach_lines"]) for lb, env in loops], out / name,
                                   title=f"{model}: closed-loop instability per Mach line")
        else:
            plot_envelope_overlay(loops[0][1]["open_loop"],
                                  [(lb, env["closed_loop"]) for lb, env in loops], out / name,
                                  title=f"{model}: flutter envelopes, all controllers")
        figs.append((name, f"{model}: envelopes of all controllers"))
    return figs


def _write(out: Path, summary: dict, summaries) -> None:
    from ..io.cases import bundled_case
    from ..report import provenance

    out.mkdir(parents=True, exist_ok=True)
    origin = provenance.collect([bundled_case(r["case"]) for r in summary["cases"]])
    (out / "reproduce_summary.json").write_text(json.dumps({**summary, "provenance": origin},
                                                           indent=2, allow_nan=False) + "\n")
    lines = [f"{len(summaries)} cases, {summary['grid']} grid. Each case's own report is in "
             "`caseNN/report.html`.", "", *_tables(summary["cases"]),
             *_aero_error_lines(summaries)]
    if "reference" in summary:
        lines += ["", "## Comparison with reference values", "",
                  *reference_rows(summary["reference"])]
    lines += ["", *provenance.markdown(origin)]
    write_report(out, "asecli case studies: comparison", lines, _overlays(out, summaries))
