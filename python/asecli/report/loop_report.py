"""``asecli analyze``: the standard closed-loop analyses of a controller on its case
written as a report and ``summary.json`` (figures and Markdown of
:func:`asecli.closedloop.standard.compute` results)."""
from __future__ import annotations

import json
from pathlib import Path
from types import SimpleNamespace
from typing import Optional, Sequence

import numpy as np

from ..closedloop.standard import compute
from ..defaults import FREEPLAYS_DEG
from ..io.cases import Case
from ..io.controller import Controller
from .markdown import cell as fmt, write_report

__all__ = ["analyze", "render", "figures", "sections", "margin_rows"]


def analyze(case: Case, controller: Controller, out: Optional[Path] = None, *,
            q_values: Sequence[float] = (), q_range: Optional[Sequence[float]] = None,
            envelope_altitudes: Optional[Sequence[float]] = None,
            machs: Optional[Sequence[float]] = None, progress=None) -> dict:
    """Run the standard analyses; write the report into ``out`` when given. Returns the
    summary (also ``out/summary.json``)."""
    result = compute(case, controller, q_values=q_values, q_range=q_range,
                     envelope_altitudes=envelope_altitudes, machs=machs, progress=progress)
    if out is not None:
        render(Path(out), case, controller, result)
    return result["summary"]


def render(out: Path, case: Case, controller: Controller, result: dict) -> None:
    """Write ``summary.json``, the figures and the report of a :func:`compute` result."""
    from . import provenance
    from ..engine import validity

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    s = result["summary"]
    origin = provenance.collect([case.path, case.model_path])
    (out / "summary.json").write_text(json.dumps({**s, "provenance": origin}, indent=2,
                                                 allow_nan=False) + "\n")
    write_report(out, f"Closed-loop analysis, case {s['case']}",
                 [*sections(case, controller, s), "",
                  *validity.warnings_markdown(s.get("warnings", [])),
                  *provenance.markdown(origin)],
                 figures(out, result))


def _limits_view(s):
    """The μ-method limits of a summary as the objects the root-locus plot marks."""
    def one(q):
        return None if q is None else SimpleNamespace(q=q)

    return SimpleNamespace(upper=one(s["q_upper"]), lower=one(s["q_lower"]))


def _lco_curves(results):
    """Closed-loop DF results per q as the LcoCurve rows the LCO plot takes."""
    from ..engine.lco import LcoCurve

    curves = []
    for i, d in enumerate(FREEPLAYS_DEG):
        c = LcoCurve(d, [], [], [])
        for r in results:
            branches = r["lco"][i]["branches"]
            c.q.append(r["q"])
            c.amplitude_deg.append([x["amplitude_deg"] for x in branches if x["stable"]])
            c.unstable_amplitude_deg.append([x["amplitude_deg"] for x in branches
                                             if not x["stable"]])
        curves.append(c)
    return curves


def _lco_rows(results):
    rows = []
    for r in results:
        stable = [c for c in r["crossings"] if c["stable"]]
        if not stable:
            rows.append(f"| {r['q']:.1f} | none | – | " + " | ".join("–" for _ in FREEPLAYS_DEG)
                        + " |")
        for c in stable:
            amps = [next(x["amplitude_deg"] for x in per["branches"] if x["k_eq"] == c["k_eq"])
                    for per in r["lco"]]
            rows.append(f"| {r['q']:.1f} | {c['k_eq']:.4g} | {c['frequency_hz']:.3f} | "
                        + " | ".join(f"{a:.4f}" for a in amps) + " |")
    return rows


def _sim_rows(sim):
    rows = ["| q [Pa] | t_r5% [s] | t_s [s] | M_p [%] | e_ss [deg] | LCO (δ = 0.2°) | "
            "A(α−θ) [deg] | f [Hz] |", "|---|---|---|---|---|---|---|---|"]
    for r in sim["runs"]:
        st, lc = r["step"] or {}, r["lco"] or {}
        rows.append(f"| {r['q']:.1f} | {fmt(st.get('rise_time_s'), '.4f')} | "
                    f"{fmt(st.get('settling_time_s'), '.3f')} | "
                    f"{fmt(st.get('overshoot_pct'), '.2f')} | "
                    f"{fmt(st.get('ess_mean_deg'), '.4f')} | {lc.get('status', '–')} | "
                    f"{fmt(lc.get('amplitude_deg'), '.4f')} | {fmt(lc.get('frequency_hz'), '.3f')} |")
    if sim["skipped_q"]:
        rows += ["", f"Not run (outside the stable range): q = {sim['skipped_q']} Pa."]
    return rows



def margin_rows(m) -> list:
    """Markdown of the loop margins of a summary (nothing for a summary without them)."""
    if not m:
        return []

    def row(label, r):
        return (f"| {label} | {r['closed_loop_stable']} | {fmt(r['gm_up_db'], '.2f')} "
                f"({fmt(r['gm_up_hz'], '.2f')}) | {fmt(r['gm_down_db'], '.2f')} "
                f"({fmt(r['gm_down_hz'], '.2f')}) | {fmt(r['pm_deg'], '.2f')} "
                f"({fmt(r['pm_hz'], '.2f')}) | {r['disk_margin']:.4f} | "
                f"{fmt(r['disk_gain_margin_db'], '.2f')} | {r['disk_phase_margin_deg']:.2f} |")

    head = ["| loop | closed loop stable | GM up [dB] (f [Hz]) | GM down [dB] (f [Hz]) | "
            "PM [deg] (f [Hz]) | disk margin α | disk GM [±dB] | disk PM [±deg] |",
            "|---|---|---|---|---|---|---|---|"]
    lines = ["## Loop margins", "",
             "Loop broken at the actuator current input (L = −K G) and at the sensor "
             "(L = −G K), negative-feedback convention; gain margins up and down (the open "
             "loop may be unstable), disk margin balanced (skew 0).", "", *head]
    for r in m["at_q"]:
        lines += [row(f"q = {r['q']:.1f} Pa, actuator input", r["actuator_input"]),
                  row(f"q = {r['q']:.1f} Pa, sensor", r["sensor"])]
    if m["vs_q"]:
        lines += ["", "Over q inside the closed-loop limits (actuator input):", "", *head]
        lines += [row(f"q = {r['q']:.1f} Pa", r) for r in m["vs_q"]]
    return lines + [""]


def figures(out: Path, result: dict) -> list:
    """Draw the analysis figures of a :func:`compute` result into ``out``; returns
    (file, caption) pairs."""
    from .plots import (plot_command_responses, plot_lco_curves, plot_loop_envelope,
                        plot_loop_mach_lines, plot_root_locus)

    s, plots = result["summary"], result["plots"]
    locus = SimpleNamespace(modes=[SimpleNamespace(
        label=m["label"], eigenvalues=np.asarray(m["re"]) + 1j * np.asarray(m["im"]))
        for m in plots["locus"]["modes"]])
    locus_q = plots["locus"]["q"]
    responses = [SimpleNamespace(**{k: (np.asarray(v) if isinstance(v, list) else v)
                                    for k, v in r.items()}) for r in plots["responses"]]
    mu = _limits_view(s)
    figs = [("root_locus.png", "Closed-loop root locus over q"),
            ("command_response.png", "Command → pitch frequency responses")]
    plot_root_locus(locus, locus_q, out / figs[0][0], mu,
                    title=f"Case {s['case']}: closed-loop eigenvalues, U = {s['speed']:.2f} m/s")
    plot_command_responses(responses, out / figs[1][0],
                           title=f"Case {s['case']}: θ_cmd → α")
    if plots.get("nyquist"):
        from .plots import plot_nyquist_nichols

        figs.append(("nyquist_nichols.png", "Nyquist and Nichols plots of the loop broken at "
                     "the actuator current input (L = −K G)"))
        plot_nyquist_nichols(plots["nyquist"], out / figs[-1][0],
                             title=f"Case {s['case']}: loop transfer at the actuator input")
    figs.append(("lco.png", "Describing-function LCO amplitude vs q (closed loop)"))
    plot_lco_curves(_lco_curves(s["lco_describing_function"]), out / figs[-1][0],
                    title=f"Case {s['case']}: closed-loop DF LCO (freeplay in the transmission)")
    if s["envelope"] and "mach_lines" in s["envelope"]:
        figs.append(("mach_lines.png", "Stability along Mach lines with and without controller"))
        plot_loop_mach_lines(s["envelope"]["mach_lines"], out / figs[-1][0],
                             title=f"Case {s['case']}: closed-loop boundaries per Mach")
    elif s["envelope"]:
        figs.append(("envelope.png", "Flutter envelope with and without controller"))
        plot_loop_envelope(s["envelope"], out / figs[-1][0],
                           title=f"Case {s['case']}: stability boundaries")
    return figs


def sections(case: Case, controller: Controller, s: dict) -> list:
    """The report's Markdown lines for an analysis summary."""
    c = s["checks"]
    lines = [
        f"{case.title}. Controller `{controller.name}`, {controller.order} states. Design point "
        f"{case.design.label or ''} h = {case.design.altitude:.0f} m, M = {case.design.mach:.4f}, "
        f"U = {s['speed']:.3f} m/s, q0 = {s['q0']:.1f} Pa.", "",
        "## Instability limits (absolute q, design airspeed)", "",
        "| | q upper [Pa] | f upper [Hz] | q lower [Pa] | f lower [Hz] |", "|---|---|---|---|---|",
        f"| μ-method, closed loop | {fmt(s['q_upper'])} | {fmt(s['f_upper_hz'], '.3f')} | "
        f"{fmt(s['q_lower'])} | {fmt(s['f_lower_hz'], '.3f')} |",
        f"| p-method (plant rebuilt), closed loop | {fmt(s['p_method']['q_upper'])} | "
        f"{fmt(s['p_method']['f_upper_hz'], '.3f')} | {fmt(s['p_method']['q_lower'])} | "
        f"{fmt(s['p_method']['f_lower_hz'], '.3f')} |",
        f"| real-μ frequency sweep (no q scan; range unbounded) | {fmt(s['real_mu']['q_upper'])} | "
        f"{fmt(s['real_mu']['f_upper_hz'], '.3f')} | {fmt(s['real_mu']['q_lower'])} | "
        f"{fmt(s['real_mu']['f_lower_hz'], '.3f')} |",
        f"| μ-method, open loop (AE model) | {fmt(s['open_loop']['q_upper'])} | "
        f"{fmt(s['open_loop']['f_upper_hz'], '.3f')} | – | – |", "",
        f"Searched q range: {s['q_range'][0]:g} … {s['q_range'][1]:g} Pa; q < 0 is the "
        "mathematical continuation (negative density)"
        + (" (the design point itself is unstable)" if s["unstable_at_design"] else "") + ".", "",
        "## Command → pitch bandwidth", "",
        "| q [Pa] | stable | DC gain | −3 dB [Hz] | 90° lag [Hz] |", "|---|---|---|---|---|",
        *(f"| {r['q']:.1f} | {r['stable']} | {fmt(r['dc_gain'], '.4f')} | "
          f"{fmt(r['bandwidth_hz'], '.3f')} | {fmt(r['phase90_hz'], '.3f')} |"
          for r in s["bandwidth_hz"]), "",
        *margin_rows(s.get("margins")),
        "## Independent checks", "",
        "| check | value |", "|---|---|",
        f"| weighted loop stable | {c['weighted_loop_stable']} |",
        f"| weighted norm in the controller file | {fmt(c['weighted_norm_stated'], '.6g')} |",
        f"| weighted norm recomputed ({c['recomputed_by']}) | "
        f"{fmt(c['weighted_norm_recomputed'], '.6g')} |",
        f"| δq closure vs rebuilt plant, max rel. diff of A | {c['lft_closure_max_rel_diff']:.2e} |",
        "", "## Describing-function LCO (freeplay in the transmission)", "",
        "| q [Pa] | stable LCO k_eq [N m/rad] | f [Hz] | "
        + " | ".join(f"A({d}°) [deg]" for d in FREEPLAYS_DEG) + " |",
        "|---|---|---|" + "---|" * len(FREEPLAYS_DEG),
        *_lco_rows(s["lco_describing_function"])]
    if s["simulation"] is not None:
        lines += ["", "## Time simulation (exact path, discrete controller)", "",
                  *_sim_rows(s["simulation"])]
    return lines
