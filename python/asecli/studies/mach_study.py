"""Flutter study of a compressible model across Mach numbers, written to a folder.

Per Mach: the aerodynamic model used, match point by both routes, μ-method on the
state space against p-k on the exact frequency-domain aerodynamics, and the indicial
functions; across Machs: the altitude–airspeed envelope with match points; for the
tabulated subsonic data the effect of the exponential reduction and of the corrected
M 0.5 φ'_cMq row; for supersonic Machs the pitch damping and first-order piston theory
against the exact linearised theory. PNG figures, JSON results, Markdown + HTML report.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from .. import _core
from ..errors import InvalidInput, NumericalError
from ..engine import validity
from ..engine.flutter import flutter
from ..engine.matchpoint import mach_envelope, matchpoint
from ..engine.model import Model, load_model
from ..progress import ProgressBar
from ..report.markdown import cell as fmt, write_report

ENVELOPE_ALTITUDES = np.arange(-30000.0, 40001.0, 2500.0)
REDUCED_TERMS = (2, 3, 4)
S_PLOT = np.linspace(0.0, 35.0, 351)   # the source's fitting window [semichords]
FUNCTIONS = ("c", "cM", "cq", "cMq")


def _variant(model: Model, mach: float, **aero) -> Model:
    """The model at its altitude and ``mach`` with [aero] options overridden."""
    data = _core.ModelData(model.data)
    data.flight.by_altitude = True
    data.flight.mach = float(mach)
    for k, v in aero.items():
        setattr(data.aero, k, v)
    return Model(data)


def _first_flutter(m: Model, method: str = "mu"):
    """First instability in q from vacuum at the model's airspeed U = M a(h)."""
    return flutter(m, vary="q", method=method, condition=m.condition(q=0.0))


def _mu_vs_pk(m: Model) -> dict:
    mu = _first_flutter(m).to_dict()
    pk = _first_flutter(m, "pk").to_dict()

    def pick(r):
        u = r["upper"]
        return None if u is None else {"q": u["q"], "frequency_hz": u["frequency_hz"],
                                       "mode": u["mode"]}
    a, b = pick(mu), pick(pk)
    rel = abs(a["q"] - b["q"]) / b["q"] if a and b else None
    return {"speed": mu["speed"], "density": mu["density"], "mu": a, "pk": b,
            "relative_difference": rel}


def _sample(e) -> np.ndarray:
    return np.array([e(s) for s in S_PLOT])


def _indicial_curves(m: Model) -> dict:
    sel = m.aero
    curves = {}
    for f in FUNCTIONS:
        panel = f"phi_{f}"
        fitted = getattr(sel.state_space, f)
        if sel.supersonic is not None:
            fn = getattr(_core.IndicialFunction, f)
            curves[f"{panel}: exact linear theory"] = (
                S_PLOT, np.array([sel.supersonic.value(fn, s) for s in S_PLOT]))
            curves[f"{panel}: {len(fitted.b)}-term fit"] = (S_PLOT, _sample(fitted))
        else:
            curves[f"{panel}: exact ({len(getattr(sel.exact, f).b)} terms)"] = (
                S_PLOT, _sample(getattr(sel.exact, f)))
            if sel.realisation != "exact":
                curves[f"{panel}: reduced"] = (S_PLOT, _sample(fitted))
    return curves


def _reduction_table(model: Model, mach: float) -> list:
    rows = []
    for fit, terms in [("exact", 3)] + [("reduced", n) for n in REDUCED_TERMS]:
        name = fit if fit == "exact" else f"reduced, {terms} terms"
        try:
            m = _variant(model, mach, fit=fit, fit_terms=terms)
        except NumericalError as e:  # a refit that does not converge is a result here
            rows.append({"realisation": name, "failed": str(e).split(":")[0]})
            continue
        r = _first_flutter(m).upper
        mp = matchpoint(m)
        rows.append({"realisation": name, "lags": _lag_count(m),
                     "residuals": dict(m.aero.residuals), "q_flutter": r.q if r else None,
                     "frequency_hz": r.frequency_hz if r else None,
                     "match_altitude": mp.altitude})
    return rows


def _lag_count(m: Model) -> int:
    lft = m.engine.dq_lft(m.flight().speed, 0.0)
    return len(lft.P.states) - 4


def _m4_effect(model: Model) -> list:
    rows = []
    for corrected in (False, True):
        m = _variant(model, 0.5, indicial="mazelsky-drischler", corrected_m4=corrected)
        r = _first_flutter(m).upper
        mp = matchpoint(m)
        rows.append({"row": "corrected" if corrected else "published",
                     "phi_cMq_initial": m.aero.exact.cMq.initial_value,
                     "q_flutter": r.q if r else None,
                     "frequency_hz": r.frequency_hz if r else None,
                     "match_altitude": mp.altitude})
    return rows


def _supersonic(model: Model, mach: float) -> dict:
    m = _variant(model, mach)
    exact_damping = m.aero.supersonic.pitch_damping()
    fit_damping = _core.indicial_pitch_damping(m.aero.state_space)
    piston = _variant(model, mach)
    data = _core.ModelData(piston.data)
    data.regime = "piston"
    piston = Model(data)
    rm = _first_flutter(m).upper
    rp = _first_flutter(piston).upper
    return {"mach": mach, "pitch_damping_exact": exact_damping,
            "pitch_damping_fit": fit_damping,
            "q_flutter_linear_theory": rm.q if rm else None,
            "mode_linear_theory": rm.mode if rm else None,
            "q_flutter_piston": rp.q if rp else None,
            "mode_piston": rp.mode if rp else None,
            "piston_warnings": piston.warnings}



def run_mach_study(model_path, machs, out_dir, quiet=False) -> Path:
    from ..report.plots import plot_indicial, plot_mach_envelope

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    model = load_model(model_path)
    if not model.compressible:
        raise InvalidInput(f"{model.name}: the Mach study needs regime compressible or piston")
    machs = [float(x) for x in (machs or [model.mach])]

    def log(msg):
        if not quiet:
            print(msg, file=sys.stderr, flush=True)

    with validity.collecting() as found:
        log(f"Mach lines and match points at M {', '.join(f'{x:g}' for x in machs)}")
        env = mach_envelope(model, machs, ENVELOPE_ALTITUDES,
                            progress=ProgressBar("envelope", not quiet))
        plot_mach_envelope(env, out / "envelope.png")
        (out / "envelope.json").write_text(json.dumps(env.to_dict(), indent=2, allow_nan=False))

        per_mach, figures = [], []
        bar = ProgressBar("per-Mach checks", not quiet)
        for i, mach in enumerate(machs):
            m = _variant(model, mach)
            entry = {"mach": mach, "aero": m.aero_info(), "lags": _lag_count(m),
                     "match": next(ln["match"] for ln in env.lines if ln["mach"] == mach),
                     "mu_vs_pk": _mu_vs_pk(m)}
            name = f"indicial_M{mach:g}.png"
            plot_indicial(_indicial_curves(m), out / name,
                          title=f"{model.name}: indicial functions (EA notation) at M {mach:g}")
            figures.append((name, f"Indicial functions at M {mach:g}"))
            if m.aero.source in ("mazelsky-drischler", "generic-subsonic"):
                entry["reduction"] = _reduction_table(model, mach)
            if mach >= 1.0:
                entry["supersonic"] = _supersonic(model, mach)
            per_mach.append(entry)
            bar(i + 1, len(machs))
        summary = {"model": model.name, "regime": model.regime, "source": str(model_path),
                   "machs": per_mach}
        if any(abs(x - 0.5) < 1e-9 for x in machs) and model.data.aero.indicial in (
                "auto", "mazelsky-drischler"):
            log("effect of the corrected M 0.5 phi'_cMq row")
            summary["m4_correction"] = _m4_effect(model)
    summary["warnings"] = found
    from ..report import provenance

    summary["provenance"] = provenance.collect([model_path])
    (out / "summary.json").write_text(json.dumps(summary, indent=2, allow_nan=False))
    write_report(out, f"Compressible flutter study: {model.name}",
                 _markdown(summary) + ["", *validity.warnings_markdown(found),
                                       *provenance.markdown(summary["provenance"])],
                 [("envelope.png", "Flutter envelope: one line per Mach, match points")]
                 + figures)
    return out / "report.html"


def _markdown(s) -> list:
    md = [f"Model file `{s['source']}`, regime {s['regime']}. Altitudes below sea level use the "
          "ISA continuation (a match point there means flutter-free in the real atmosphere).",
          "", "## Match points (both routes)", "",
          "| M | aerodynamics | lags | altitude [m] (root) | iteration [m] | U [m/s] | q [Pa] "
          "| f [Hz] | mode |", "|---|---|---|---|---|---|---|---|---|"]
    for e in s["machs"]:
        mp = e["match"]
        it = mp["iteration"]["altitude"] if mp["iteration"] else None
        md.append(f"| {e['mach']:g} | {e['aero']['description']} | {e['lags']} | "
                  f"{fmt(mp['altitude'])} | {fmt(it)} | {fmt(mp['speed'], '.2f')} | "
                  f"{fmt(mp['q'], '.0f')} | {fmt(mp['frequency_hz'], '.3f')} | "
                  f"{mp['mode'] or '—'} |")
    md += ["", "## State space (μ-method) against exact frequency-domain aerodynamics (p-k)",
           "", "First flutter q from vacuum at U = M a(h) of the model's altitude.", "",
           "| M | U [m/s] | q μ [Pa] | f μ [Hz] | q p-k [Pa] | f p-k [Hz] | rel. diff |",
           "|---|---|---|---|---|---|---|"]
    for e in s["machs"]:
        c = e["mu_vs_pk"]
        mu, pk = c["mu"] or {}, c["pk"] or {}
        md.append(f"| {e['mach']:g} | {c['speed']:.2f} | {fmt(mu.get('q'), '.0f')} | "
                  f"{fmt(mu.get('frequency_hz'), '.3f')} | {fmt(pk.get('q'), '.0f')} | "
                  f"{fmt(pk.get('frequency_hz'), '.3f')} | "
                  f"{fmt(c['relative_difference'], '.2%')} |")
    red = [e for e in s["machs"] if "reduction" in e]
    if red:
        md += ["", "## Effect of the exponential reduction", "",
               "φ_cM, φ_cq, φ_cMq refit on s ∈ [0, 35] with b0 fixed (the source's method); "
               "residual = Σ(fit − exact)² on 351 samples.", "",
               "| M | realisation | lags | residual φ_cM / φ_cq / φ_cMq | q_f [Pa] | f [Hz] "
               "| match altitude [m] |", "|---|---|---|---|---|---|---|"]
        for e in red:
            for r in e["reduction"]:
                if "failed" in r:
                    md.append(f"| {e['mach']:g} | {r['realisation']} | — | fit did not converge "
                              f"({r['failed']}) | — | — | — |")
                    continue
                res = " / ".join(f"{r['residuals'][k]:.2e}" for k in ("phi_cM", "phi_cq", "phi_cMq")
                                 ) if r["residuals"] else "—"
                md.append(f"| {e['mach']:g} | {r['realisation']} | {r['lags']} | {res} | "
                          f"{fmt(r['q_flutter'], '.0f')} | {fmt(r['frequency_hz'], '.3f')} | "
                          f"{fmt(r['match_altitude'])} |")
    if "m4_correction" in s:
        md += ["", "## The M 0.5 φ'_cMq row (Table M-4)", "",
               "The published row fails piston theory at s = 0 (−1/(24πM) = −0.0265); the "
               "corrected row keeps b0 and the β's and changes the amplitudes minimally.", "",
               "| row | φ_cMq(0) (EA) | q_f [Pa] | f [Hz] | match altitude [m] |",
               "|---|---|---|---|---|"]
        for r in s["m4_correction"]:
            md.append(f"| {r['row']} | {r['phi_cMq_initial']:.4f} | {fmt(r['q_flutter'], '.0f')} "
                      f"| {fmt(r['frequency_hz'], '.3f')} | {fmt(r['match_altitude'])} |")
    sup = [e["supersonic"] for e in s["machs"] if "supersonic" in e]
    if sup:
        md += ["", "## Supersonic: pitch damping and piston theory", "",
               "C_mq + C_mα̇ per α̇c/(2U), positive = destabilising; first flutter q from vacuum "
               "at U = M a(h) of the model's altitude, μ-method.", "",
               "| M | pitch damping exact | fit | q_f linear theory [Pa] (mode) | "
               "q_f piston [Pa] (mode) |", "|---|---|---|---|---|"]
        for x in sup:
            md.append(f"| {x['mach']:g} | {x['pitch_damping_exact']:+.3f} | "
                      f"{x['pitch_damping_fit']:+.3f} | {fmt(x['q_flutter_linear_theory'], '.0f')}"
                      f" ({x['mode_linear_theory'] or '—'}) | {fmt(x['q_flutter_piston'], '.0f')}"
                      f" ({x['mode_piston'] or '—'}) |")
    warnings = sorted({w for e in s["machs"] for w in e["aero"]["warnings"]})
    if warnings:
        md += ["", "## Warnings", ""] + [f"- {w}" for w in warnings]
    return md
