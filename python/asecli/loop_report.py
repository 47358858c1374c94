"""``asecli analyze``: the standard closed-loop analyses of a controller on its case
(spec 03 §3.4), with independent checks, written as a report and ``summary.json``."""
from __future__ import annotations

import json
import math
import time
from pathlib import Path
from types import SimpleNamespace
from typing import Optional, Sequence

import numpy as np

from . import analysis as an
from .cases import Case
from .controller import Controller
from .flutter import envelope, flutter
from .report import cell as fmt, write_report

__all__ = ["analyze", "compute", "render", "default_q_range", "loop_checks"]

# Searched q span on either side of the design point, in multiples of the larger of
# q0 and the open-loop flutter q at the design airspeed: a controller that suppresses
# flutter moves the limit up by a factor of several (case 1: 14×). Below q = 0 the
# search is the mathematical continuation (negative density), where a q-method
# design's robustness range q_cont ± q_dist already reaches.
SPAN_FACTOR = 20.0
# Freeplay half-widths [deg] of the LCO study (spec 03 §3.4 item 5) and its q grid size.
FREEPLAYS_DEG = (0.05, 0.1, 0.2, 0.4)
LCO_POINTS = 12
# Step runs (spec 03 §3.4 item 4): 1° command steps at these q [Pa] (incompressible; a
# compressible case runs at its design q), and the freeplay run of the LCO check.
STEP_Q = (0.0, 4000.0)
STEP_T_END = 3.0
LCO_SIM_FREEPLAY_DEG = 0.2
LCO_SIM_T_END = 10.0
# Altitude grid [m] of the compressible Mach lines (the match-point search range).
MACH_LINE_ALTITUDES = np.arange(-35000.0, 40001.0, 1000.0)


def default_q_range(case: Case, open_loop_q: Optional[float]) -> tuple:
    span = SPAN_FACTOR * max(case.design.q, open_loop_q or 0.0)
    return case.design.q - span, case.design.q + span


def loop_checks(case: Case, controller: Controller, *, dq=(-0.5, 0.5, 2.0)) -> dict:
    """Independent checks of the loop assembly and of the controller file:
    (1) the weighted closed loop's norm recomputed by a frequency sweep against the
    value in the controller's provenance; (2) δq closure of the closed loop against
    the plant rebuilt at q0 + δq and closed again (δq as fractions of q0)."""
    import control as ct

    from .design import d11
    from .synthesis import closed_loop, hinf_norm, sigma_max_sweep

    P = case.plant()
    cl = closed_loop(P.P, controller.continuous, P.n_meas, P.n_ctrl)
    stable = bool(np.max(np.linalg.eigvals(cl.A).real) < 0)
    syn = controller.provenance.get("synthesis", {})
    red = controller.provenance.get("reduction")
    stated = red.get("weighted_norm") if red else (
        syn.get("closed_loop_hinf_norm") if syn.get("method") == "hinf" else syn.get("h2_norm"))
    recomputed, by, hinf = math.inf, "unstable", math.inf
    if stable:
        if syn.get("method") == "h2":
            # SLICOT AB13BD here; the design reported the Gramian value.
            sp = ct.ss(cl.A, cl.B, cl.C, np.asarray(cl.D) - d11(P))
            recomputed = (float(ct.norm(sp, 2, print_warning=False)) if not np.any(sp.D)
                          else math.inf)
            by = "AB13BD, strictly proper part"
        else:
            recomputed = sigma_max_sweep(cl)[0]
            by = "σ̄ frequency sweep"
        hinf = hinf_norm(cl)
    U, q0 = case.design.speed, case.design.q
    base = an.controller_loop(case.model, controller, U, q0)
    closure = 0.0
    for f in dq:
        rebuilt = an.controller_loop(case.model, controller, U, q0 * (1 + f)).closed_a(0.0)
        lft = base.closed_a(q0 * f)
        closure = max(closure, float(np.max(np.abs(lft - rebuilt)) / np.max(np.abs(rebuilt))))
    return {"weighted_loop_stable": stable, "weighted_norm_stated": stated,
            "weighted_norm_recomputed": recomputed if math.isfinite(recomputed) else None,
            "recomputed_by": by, "weighted_hinf_norm": hinf if math.isfinite(hinf) else None,
            "lft_closure_max_rel_diff": closure}


def _q_points(limits: an.Limits, q_values):
    if q_values:
        return [float(q) for q in q_values]
    lo = limits.lower.q if limits.lower else max(limits.q_range[0], 0.0)
    hi = limits.upper.q if limits.upper else limits.q_range[1]
    lo = max(lo, 0.0)
    return sorted({0.0 if lo == 0 else lo + 0.02 * (hi - lo), limits.q0,
                   *(lo + f * (hi - lo) for f in (0.25, 0.5, 0.75, 0.95))})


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


def compute(case: Case, controller: Controller, *, q_values: Sequence[float] = (),
            q_range: Optional[Sequence[float]] = None,
            envelope_altitudes: Optional[Sequence[float]] = None,
            machs: Optional[Sequence[float]] = None, lco_points: int = LCO_POINTS,
            locus_points: int = 241, mach_line_altitudes=MACH_LINE_ALTITUDES,
            simulate: bool = True, progress=None) -> dict:
    """The standard analyses as JSON-ready data: ``{"summary": ..., "plots": ...}``
    (``plots`` holds the root locus and the frequency responses the figures need), so
    that :func:`render` can redraw the report from a cached result."""
    say = progress or (lambda msg: None)
    t0 = time.perf_counter()
    an.check_signals(controller)
    if q_range is not None:
        an.check_range(q_range, case.design.q)
    model, U, q0 = case.model, case.design.speed, case.design.q
    cond = model.condition(speed=U, density=case.design.density)
    say("open-loop flutter at the design airspeed")
    open_loop = flutter(model, vary="q", method="mu", condition=cond,
                        range=(0.0, max(4 * q0, q0 + 5000.0))).to_dict()
    open_q = open_loop["upper"]["q"] if open_loop["upper"] else None
    rng = tuple(q_range) if q_range else default_q_range(case, open_q)
    say(f"instability limits with the controller on q in [{rng[0]:g}, {rng[1]:g}] Pa")
    mu = an.instability_limits(model, controller, U, q0, rng)
    p = an.rebuilt_limits(model, controller, U, q0, rng)
    rmu = an.real_mu_limits(model, controller, U, q0)
    qs = _q_points(mu, q_values)
    say(f"command → pitch responses at {len(qs)} dynamic pressures")
    responses = [an.command_response(model, controller, U, q) for q in qs]
    locus_q = np.linspace(rng[0], rng[1], locus_points)
    locus = an.root_locus(model, controller, U, q0, locus_q)
    checks = loop_checks(case, controller)
    lco_top = mu.upper.q if mu.upper else rng[1]
    lco_q = np.linspace(max(0.0, mu.lower.q if mu.lower else 0.0), lco_top, lco_points)
    say(f"describing-function LCO of the closed loop at {len(lco_q)} dynamic pressures")
    lco = [an.closed_loop_lco(model, controller, U, q, FREEPLAYS_DEG) for q in lco_q]
    if model.compressible:
        machs = list(machs) if machs else [model.mach]
        say(f"stability along the Mach lines {machs} with the controller")
        env = {"mach_lines": an.closed_loop_mach_lines(model, controller, machs,
                                                        mach_line_altitudes)}
    else:
        alts = list(envelope_altitudes) if envelope_altitudes is not None else \
            list(np.arange(-30000.0, 20001.0, 5000.0))
        say(f"envelopes with and without the controller at {len(alts)} altitudes")
        env = {"open_loop": envelope(model, alts).to_dict()["points"],
               "closed_loop": an.closed_loop_envelope(model, controller, alts, rng[1])}

    def lim(x):
        return None if x is None else x.q

    def freq(x):
        return None if x is None else x.frequency_hz

    sims = None
    if simulate:
        say("step responses and freeplay runs in time simulation")
        sims = _simulations(case, controller, mu)

    summary = {
        "case": case.number if case.number is not None else case.path.stem,
        "title": case.title, "controller_states": controller.order,
        "controller_name": controller.name, "speed": U, "q0": q0,
        "q_range": list(rng),
        "q_upper": lim(mu.upper), "f_upper_hz": freq(mu.upper),
        "q_lower": lim(mu.lower), "f_lower_hz": freq(mu.lower),
        "unstable_at_design": mu.unstable_at_design,
        "p_method": {"q_upper": lim(p.upper), "f_upper_hz": freq(p.upper),
                     "q_lower": lim(p.lower), "f_lower_hz": freq(p.lower)},
        "real_mu": {"q_upper": rmu["upper"] and rmu["upper"]["q"],
                    "f_upper_hz": rmu["upper"] and rmu["upper"]["frequency_hz"],
                    "q_lower": rmu["lower"] and rmu["lower"]["q"],
                    "f_lower_hz": rmu["lower"] and rmu["lower"]["frequency_hz"]},
        "open_loop": {"q_upper": open_q,
                      "f_upper_hz": open_loop["upper"]["frequency_hz"] if open_q else None},
        "bandwidth_hz": [r.to_dict() for r in responses],
        "checks": checks,
        "lco_describing_function": lco,
        "envelope": env,
        "simulation": sims,
        "time_s": time.perf_counter() - t0,
    }
    plots = {"locus": {"q": [float(q) for q in locus_q],
                       "modes": [{"label": m.label,
                                  "re": np.real(m.eigenvalues).tolist(),
                                  "im": np.imag(m.eigenvalues).tolist()} for m in locus.modes]},
             "responses": [{**r.to_dict(), "frequency_hz": r.frequency_hz.tolist(),
                            "magnitude": r.magnitude.tolist(), "phase_deg": r.phase_deg.tolist()}
                           for r in responses]}
    return {"summary": summary, "plots": plots}


def render(out: Path, case: Case, controller: Controller, result: dict) -> None:
    """Write ``summary.json``, the figures and the report of a :func:`compute` result."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    s = result["summary"]
    (out / "summary.json").write_text(json.dumps(s, indent=2, allow_nan=False) + "\n")
    write_report(out, f"Closed-loop analysis, case {s['case']}",
                 sections(case, controller, s), figures(out, result))


def _limits_view(s):
    """The μ-method limits of a summary as the objects the root-locus plot marks."""
    def one(q):
        return None if q is None else SimpleNamespace(q=q)

    return SimpleNamespace(upper=one(s["q_upper"]), lower=one(s["q_lower"]))


def _simulations(case, controller, limits) -> dict:
    """Time simulations of the loop (ase::sim, exact path; discrete controller, torque
    saturation, quantised sensor): a 1° step without freeplay (spec 04 §4.4 metrics)
    and a 1° command pulse with 0.2° freeplay (LCO detection) at each q of STEP_Q that
    lies inside the stable range."""
    from .simulate import simulate_case

    lo = limits.lower.q if limits.lower else -math.inf
    hi = limits.upper.q if limits.upper else math.inf
    qs = [case.design.q] if case.model.compressible else [q for q in STEP_Q if lo < q < hi]
    runs = []
    for q in qs:
        step = simulate_case(case, controller, q, t_end=STEP_T_END, command="step",
                             command_deg=1.0, integrator="exact", sensitivity=False)
        fp = simulate_case(case, controller, q, freeplay_deg=LCO_SIM_FREEPLAY_DEG,
                           t_end=LCO_SIM_T_END, command="pulse", command_deg=1.0,
                           integrator="exact", sensitivity=False, bandwidth=False)
        runs.append({"q": q, "step": step.step, "step_completed": step.completed,
                     "freeplay_deg": LCO_SIM_FREEPLAY_DEG,
                     "lco": fp.lco.to_dict() if fp.lco else None,
                     "lco_completed": fp.completed})
    return {"integrator": "exact", "runs": runs,
            "skipped_q": [q for q in STEP_Q if q not in qs] if not case.model.compressible
            else []}


def _lco_curves(results):
    """Closed-loop DF results per q as the LcoCurve rows the LCO plot takes."""
    from .lco import LcoCurve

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
