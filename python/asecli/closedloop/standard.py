"""The standard closed-loop analyses of a controller on its case (computation only):
instability limits by three routes, root locus, command bandwidth, envelopes or Mach
lines, describing-function LCO, time simulations and independent checks of the loop.
:mod:`asecli.report.loop_report` draws and writes them."""
from __future__ import annotations

import math
import time
from typing import Optional, Sequence

import numpy as np

from . import analysis as an
from .margins import margins_summary, nyquist_data
from ..defaults import FREEPLAYS_DEG, STEP_Q
from ..engine import validity
from ..engine.flutter import envelope, flutter
from ..io.cases import Case
from ..io.controller import Controller

__all__ = ["compute", "default_q_range", "loop_checks"]

# Searched q span on either side of the design point, in multiples of the larger of
# q0 and the open-loop flutter q at the design airspeed: a controller that suppresses
# flutter moves the limit up by a factor of several (case 1: 14×). Below q = 0 the
# search is the mathematical continuation (negative density), where a q-method
# design's robustness range q_cont ± q_dist already reaches.
SPAN_FACTOR = 20.0
# Freeplay half-widths [deg] of the LCO study (docs/user-guide.md: Closed-loop analyses) and its q grid size.
LCO_POINTS = 12
# Step runs (docs/user-guide.md: Closed-loop analyses): 1° command steps at these q [Pa] (incompressible; a
# compressible case runs at its design q), and the freeplay run of the LCO check.
STEP_T_END = 3.0
LCO_SIM_FREEPLAY_DEG = 0.2
LCO_SIM_T_END = 10.0
# Altitude grid [m] of the compressible Mach lines (the match-point search range).
MACH_LINE_ALTITUDES = np.arange(-35000.0, 40001.0, 1000.0)


def open_loop_flutter(case: Case) -> dict:
    """Open-loop (AE model) μ-method flutter search in q at the design airspeed, on
    [0, max(4 q0, q0 + 5000 Pa)]: the FlutterResult dict."""
    q0 = case.design.q
    cond = case.model.condition(speed=case.design.speed, density=case.design.density)
    return flutter(case.model, vary="q", method="mu", condition=cond,
                   range=(0.0, max(4 * q0, q0 + 5000.0))).to_dict()


def default_q_range(case: Case, open_loop_q: Optional[float]) -> tuple:
    span = SPAN_FACTOR * max(case.design.q, open_loop_q or 0.0)
    return case.design.q - span, case.design.q + span


def loop_checks(case: Case, controller: Controller, *, dq=(-0.5, 0.5, 2.0)) -> dict:
    """Independent checks of the loop assembly and of the controller file:
    (1) the weighted closed loop's norm recomputed by a frequency sweep against the
    value in the controller's provenance; (2) δq closure of the closed loop against
    the plant rebuilt at q0 + δq and closed again (δq as fractions of q0)."""
    import control as ct

    from ..synthesis.design import d11
    from ..lti.abscissa import spectral_abscissa
    from ..lti.norms import hinf_norm, sigma_max_sweep
    from ..synthesis.riccati import closed_loop

    P = case.plant()
    cl = closed_loop(P.P, controller.continuous, P.n_meas, P.n_ctrl)
    stable = bool(spectral_abscissa(cl.A) < 0)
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


def compute(case: Case, controller: Controller, *, q_values: Sequence[float] = (),
            q_range: Optional[Sequence[float]] = None,
            envelope_altitudes: Optional[Sequence[float]] = None,
            machs: Optional[Sequence[float]] = None, lco_points: int = LCO_POINTS,
            locus_points: int = 241, mach_line_altitudes=MACH_LINE_ALTITUDES,
            simulate: bool = True, progress=None) -> dict:
    """The standard analyses as JSON-ready data: ``{"summary": ..., "plots": ...}``
    (``plots`` holds the root locus and the frequency responses the figures need), so
    that :func:`render` can redraw the report from a cached result."""
    # The warnings of every analysis below (aerodynamic model, validity ranges), kept in the
    # summary: a cached result or one computed in a worker carries them to its report.
    with validity.collecting() as found:
        say = progress or (lambda msg: None)
        t0 = time.perf_counter()
        an.check_signals(controller)
        if q_range is not None:
            an.check_range(q_range, case.design.q)
        model, U, q0 = case.model, case.design.speed, case.design.q
        say("open-loop flutter at the design airspeed")
        open_loop = open_loop_flutter(case)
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
        say("loop margins at the actuator input and at the sensor")
        margins = margins_summary(case, controller, mu)
        nyquist = [nyquist_data(model, controller, U, q) for q in
                   sorted({q0, *(r["q"] for r in margins["vs_q"][::3])})]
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
        "margins": margins,
        "lco_describing_function": lco,
        "envelope": env,
        "simulation": sims,
        "warnings": found,
        "time_s": time.perf_counter() - t0,
    }
    plots = {"locus": {"q": [float(q) for q in locus_q],
                       "modes": [{"label": m.label,
                                  "re": np.real(m.eigenvalues).tolist(),
                                  "im": np.imag(m.eigenvalues).tolist()} for m in locus.modes]},
             "responses": [{**r.to_dict(), "frequency_hz": r.frequency_hz.tolist(),
                            "magnitude": r.magnitude.tolist(), "phase_deg": r.phase_deg.tolist()}
                           for r in responses],
             "nyquist": nyquist}
    return {"summary": summary, "plots": plots}


def _simulations(case, controller, limits) -> dict:
    """Time simulations of the loop (ase::sim, exact path; discrete controller, torque
    saturation, quantised sensor): a 1° step without freeplay (docs/simulation.md metrics)
    and a 1° command pulse with 0.2° freeplay (LCO detection) at each q of STEP_Q that
    lies inside the stable range."""
    from ..simulation.simulate import simulate_case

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
