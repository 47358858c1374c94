"""The cost of aerodynamic-model errors (docs/aero-error.md): a case's controller on its
design model, on the same fin with the aerodynamics realised by fits of increasing order,
and with the exact aerodynamics, which no finite state space holds.

Every limit is an absolute dynamic pressure at the design airspeed. The design and fit
rows are today's closed-loop limits (the p-method: the plant rebuilt in state space at
every q, :func:`asecli.closedloop.analysis.rebuilt_limits`); the exact row is the engine's
frequency-domain route (:func:`asecli.closedloop.analysis.frequency_limits`: the neutral
points of det(I − q Q(jω) G(jω)) and a Nyquist count), run once more with the design
model's own transfer as the check that both routes see the same physics.
"""
from __future__ import annotations

import time
from typing import Optional, Sequence

from .. import _core
from ..closedloop import analysis as an
from ..engine.model import Model
from ..io.cases import Case
from ..io.controller import Controller
from ..report.markdown import cell

__all__ = ["FIT_ORDERS", "fit_orders", "aero_error", "table_lines", "ROUTE_TOLERANCE_PA",
           "ROUTE_TOLERANCE_REL"]

# Fit orders of the table: exponentials per function ([aero] fit_terms, 1-8). The
# supersonic fit imposes the lag and the initial value, so it needs two terms at least.
FIT_ORDERS = tuple(range(1, 9))
SUPERSONIC_MIN_TERMS = 2
# The design model's transfer through the frequency route against its state-space
# limits: both refine far below 0.05 Pa, but at high q the eigenvalue routes themselves
# (μ-method, p-method, real-μ sweep) spread by up to 7e-7 |q| in round-off (case 12,
# 4.3e5 Pa: 0.3 Pa; docs/aero-error.md).
ROUTE_TOLERANCE_PA = 0.05
ROUTE_TOLERANCE_REL = 1e-6


def fit_orders(model: Model, orders: Optional[Sequence[int]] = None) -> list:
    """The fit orders that apply to ``model``'s regime: Wagner-function fits
    (incompressible), refits of the subsonic indicial set, supersonic fits (from two
    terms); none for the regimes without lag states (steady, quasi-steady, piston)."""
    wanted = list(FIT_ORDERS if orders is None else orders)
    if model.regime == "incompressible" or (model.regime == "compressible"
                                            and model.aero.source != "supersonic-linear"):
        return wanted
    if model.regime == "compressible":
        return [n for n in wanted if n >= SUPERSONIC_MIN_TERMS]
    return []


def _refit(model: Model, terms: int) -> Model:
    """The same fin with its aerodynamics refitted to ``terms`` exponentials."""
    data = _core.ModelData(model.data)
    data.aero.fit = "reduced"
    data.aero.fit_terms = int(terms)
    return Model(data)


def _shift(q, ref):
    return None if q is None or ref is None or ref == 0 else 100.0 * (q - ref) / abs(ref)


def _limits_row(kind: str, aero: str, order, upper, lower, unstable: bool, design) -> dict:
    row = {"kind": kind, "aero": aero, "order": order, "unstable_at_design": bool(unstable),
           "q_upper": upper and upper.q, "f_upper_hz": upper and upper.frequency_hz,
           "q_lower": lower and lower.q, "f_lower_hz": lower and lower.frequency_hz}
    if design is not None:
        row["shift_upper_pct"] = _shift(row["q_upper"], design["q_upper"])
        row["shift_lower_pct"] = _shift(row["q_lower"], design["q_lower"])
    return row


def required_range(case: Case) -> tuple:
    """The q range [Pa] a design must keep stable: from q = 0 (no airflow; below is the
    mathematical continuation) up to q0 + q_dist for a q-method design (the robustness
    range it was synthesised for), up to its design point q0 otherwise."""
    extra = case.q_dist if case.method == "q" and case.q_dist else 0.0
    return 0.0, case.design.q + extra


def _covers(limits: dict, lo: float, hi: float) -> bool:
    return (not limits["unstable_at_design"]
            and (limits["q_lower"] is None or limits["q_lower"] < lo)
            and (limits["q_upper"] is None or limits["q_upper"] > hi))


def _margin(case: Case, design: dict, exact: dict) -> dict:
    """The verdict on the design's margin with the exact aerodynamics: "kept" when the
    loop stays stable over :func:`required_range`, "lost" when the design model holds it
    and the exact aerodynamics do not, "not held by the design model" when neither does;
    with the share of the design model's distance q_upper − q0 (q0 − q_lower) that
    remains [%]."""
    q0 = case.design.q
    lo, hi = required_range(case)

    def kept(qx, qd):
        return None if qx is None or qd is None or qd == q0 else 100.0 * (qx - q0) / (qd - q0)

    verdict = ("kept" if _covers(exact, lo, hi) else
               "lost" if _covers(design, lo, hi) else "not held by the design model")
    return {"required_range": [lo, hi], "verdict": verdict, "lost": verdict == "lost",
            "upper_margin_kept_pct": kept(exact["q_upper"], design["q_upper"]),
            "lower_margin_kept_pct": kept(exact["q_lower"], design["q_lower"])}


def aero_error(case: Case, controller: Controller, *, q_range: Optional[Sequence[float]] = None,
               orders: Optional[Sequence[int]] = None, progress=None) -> dict:
    """The table of one case: its controller's closed-loop limits on the design model,
    with fits of each order of :func:`fit_orders` and with the exact aerodynamics, the
    shift of each from the design model's limits [%], the frequency route's check on the
    design model, and the margin verdict (:func:`required_range`). ``q_range`` [Pa]
    defaults to the standard analyses' range. JSON-ready."""
    from ..closedloop.standard import default_q_range, open_loop_flutter

    say = progress or (lambda msg: None)
    t0 = time.perf_counter()
    an.check_signals(controller)
    model, U, q0 = case.model, case.design.speed, case.design.q
    if q_range is None:
        ol = open_loop_flutter(case)
        q_range = default_q_range(case, ol["upper"]["q"] if ol["upper"] else None)
    lo, hi = an.check_range(q_range, q0)
    say("closed-loop limits on the design model")
    d = an.rebuilt_limits(model, controller, U, q0, (lo, hi))
    design = _limits_row("design", model.aero.description, model.aero.terms or None, d.upper,
                         d.lower, d.unstable_at_design, None)
    say("frequency-domain route with the design model's transfer, and exact")
    chk = an.frequency_limits(model, controller, U, q0, (lo, hi), exact=False)
    ex = an.frequency_limits(model, controller, U, q0, (lo, hi))
    check = _limits_row("check", model.aero.description, None, chk.upper, chk.lower,
                        chk.unstable_at_design, design)
    both = [k for k in ("q_upper", "q_lower") if check[k] is not None and design[k] is not None]
    deviation = max((abs(check[k] - design[k]) for k in both), default=0.0)
    agree = (all((check[k] is None) == (design[k] is None) for k in ("q_upper", "q_lower"))
             and check["unstable_at_design"] == design["unstable_at_design"]
             and all(abs(check[k] - design[k])
                     <= ROUTE_TOLERANCE_PA + ROUTE_TOLERANCE_REL * abs(design[k]) for k in both))
    rows = []
    for n in fit_orders(model, orders):
        say(f"closed-loop limits with the {n}-term fit")
        m = _refit(model, n)
        r = an.rebuilt_limits(m, controller, U, q0, (lo, hi))
        rows.append(_limits_row("fit", m.aero.description, n, r.upper, r.lower,
                                r.unstable_at_design, design))
    exact = _limits_row("exact", _exact_name(model), None, ex.upper, ex.lower,
                        ex.unstable_at_design, design)
    for row in rows:
        row["error_upper_pct"] = _shift(row["q_upper"], exact["q_upper"])
        row["error_lower_pct"] = _shift(row["q_lower"], exact["q_lower"])
    return {"case": case.number if case.number is not None else case.path.stem,
            "controller_states": controller.order, "speed": U, "q0": q0, "q_range": [lo, hi],
            "method": case.method, "design": design, "fits": rows, "exact": exact,
            "route_check": {"q_upper": check["q_upper"], "q_lower": check["q_lower"],
                            "max_dq": deviation, "agree": bool(agree),
                            "tolerance_pa": ROUTE_TOLERANCE_PA,
                            "tolerance_rel": ROUTE_TOLERANCE_REL},
            "margin": _margin(case, design, exact), "time_s": time.perf_counter() - t0}


def _exact_name(model: Model) -> str:
    a = model.aero
    if model.regime in ("incompressible", "steady", "quasi-steady"):
        return "exact Theodorsen"
    if model.regime == "piston":
        return "piston theory (no lags: the design model itself)"
    if a.source == "supersonic-linear":
        return f"exact linearised supersonic functions at M {a.mach:g}"
    return f"all-terms indicial transfer ({a.source}) at M {a.mach:g}"


def table_lines(r: dict) -> list:
    """Markdown lines of one case's table (and its verdict)."""
    def row(label, x):
        return (f"| {label} | {cell(x['q_lower'])} | {cell(x['q_upper'])} | "
                f"{cell(x.get('shift_lower_pct'), '+.2f')} | {cell(x.get('shift_upper_pct'), '+.2f')}"
                f" | {'yes' if x['unstable_at_design'] else 'no'} |")

    lines = [f"Case {r['case']} ({r['method']}-method, {r['controller_states']}-state controller), "
             f"U = {r['speed']:.3f} m/s, q0 = {r['q0']:.1f} Pa, searched q in "
             f"[{r['q_range'][0]:.0f}, {r['q_range'][1]:.0f}] Pa.", "",
             "| aerodynamics | q lower [Pa] | q upper [Pa] | shift lower [%] | shift upper [%] "
             "| unstable at q0 |", "|---|---|---|---|---|---|",
             row(f"design: {r['design']['aero']}", r["design"])]
    lines += [row(f"fit, n = {x['order']}", x) for x in r["fits"]]
    lines.append(row(f"exact: {r['exact']['aero']}", r["exact"]))
    c, m = r["route_check"], r["margin"]
    lo, hi = m["required_range"]
    need = f"[{lo:.0f}, {hi:.0f}] Pa" + (" = [0, q0 + q_dist]" if r["method"] == "q" else
                                         " = [0, q0]")
    kept = ", ".join(f"{side} {cell(m[f'{side}_margin_kept_pct'], '.1f')} %"
                     for side in ("lower", "upper"))
    lines += ["", f"Frequency route with the design model's own transfer: max |Δq| = "
              f"{c['max_dq']:.2g} Pa from the state-space limits"
              f"{'' if c['agree'] else ' — DISAGREE'}.",
              f"Margin with the exact aerodynamics: {m['verdict'].upper() if m['lost'] else m['verdict']} "
              f"(criterion: stable over {need}); distance from q0 to the limits kept: {kept}."]
    return lines

