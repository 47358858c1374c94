"""Statistics of a campaign's results table: percentiles, probabilities with 95 %
Wilson score intervals, worst samples and a sensitivity ranking (Spearman rank
correlation of each result with each dispersed parameter). Failed samples are counted
and left out of every statistic. Percentiles, worst samples and sensitivities are over
the rows of every flight point; probabilities per point and over the envelope."""
from __future__ import annotations

import math

import numpy as np

from .evaluate import result_columns

__all__ = ["wilson_interval", "spearman", "summarise"]

Z95 = 1.959963984540054   # standard normal quantile at 0.975
PERCENTILES = (5, 50, 95)
WORST = 5                 # samples listed per result


def wilson_interval(count: int, n: int, z: float = Z95) -> tuple:
    """The Wilson score interval of a binomial proportion ``count``/``n``; it stays
    inside [0, 1] and is not degenerate at 0 or n, unlike the normal approximation."""
    if n == 0:
        return (0.0, 1.0)
    p = count / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return (max(0.0, centre - half), min(1.0, centre + half))


def spearman(x, y) -> float | None:
    """Spearman's rank correlation of ``x`` and ``y`` (ties share their mean rank); None
    for fewer than 3 pairs or a constant sequence."""
    from scipy.stats import spearmanr

    x, y = np.asarray(x, float), np.asarray(y, float)
    if len(x) < 3 or np.ptp(x) == 0 or np.ptp(y) == 0:
        return None
    return float(spearmanr(x, y).statistic)


def _probability(count, n, event) -> dict:
    lo, hi = wilson_interval(count, n)
    return {"event": event, "count": count, "n": n,
            "estimate": count / n if n else None, "ci95": [lo, hi], "interval": "Wilson"}


def _events(campaign, q_label) -> list:
    """[(name, event text, predicate of a row)] of the campaign's probabilities at one
    flight point of dynamic pressure label ``q_label``."""
    out = []
    if "flutter" in campaign.analyses:
        out.append(("q_flutter_below_q_design", f"q_flutter < q_design = {q_label}",
                    lambda r: bool(r["flutter_below_design"])))
    if "lco" in campaign.analyses and campaign.lco_limit_deg is not None:
        lim = campaign.lco_limit_deg
        out.append(("lco_amplitude_above_limit", f"DF LCO amplitude > {lim:g} deg",
                    lambda r: (r["lco_amplitude_deg"] or 0.0) > lim))
    if "simulate" in campaign.analyses:
        out.append(("simulation_diverged", "time-domain run diverged",
                    lambda r: bool(r["sim_diverged"])))
    return out


# Over the envelope: the event at one flight point at least.
ENVELOPE = {"q_flutter_below_q_design": ("flutter_inside_envelope",
                                         "flutter inside the envelope (at or beyond "
                                         "flutter at a flight point)"),
            "lco_amplitude_above_limit": ("lco_amplitude_above_limit_in_envelope",
                                          "DF LCO amplitude above the limit at a flight "
                                          "point"),
            "simulation_diverged": ("simulation_diverged_in_envelope",
                                    "a time-domain run diverged at a flight point")}


def _points(campaign, rows) -> list:
    """Per flight point: the point as given and its probabilities over its rows."""
    out = []
    for i, point in enumerate(campaign.flight_points):
        ok = [r for r in rows if r["point"] == i and r["status"] == "ok"]
        qs = {r["q"] for r in ok}
        label = f"{qs.pop():g} Pa" if len(qs) == 1 else "the point's q"
        out.append({"point": i, "flight": point.to_dict(), "ok": len(ok),
                    "probabilities": {name: _probability(sum(map(hit, ok)), len(ok), event)
                                      for name, event, hit in _events(campaign, label)}})
    return out


def _envelope(campaign, rows) -> dict:
    """Probabilities of each event at one flight point at least, over the samples whose
    every point succeeded."""
    by_sample = {}
    for r in rows:
        by_sample.setdefault(r["sample"], []).append(r)
    whole = [rs for rs in by_sample.values() if all(r["status"] == "ok" for r in rs)]
    out = {}
    for name, _, hit in _events(campaign, ""):
        key, event = ENVELOPE[name]
        out[key] = _probability(sum(any(map(hit, rs)) for rs in whole), len(whole), event)
    return out


def summarise(campaign, rows: list) -> dict:
    """The ``summary.json`` statistics of ``rows`` (one per sample and flight point, in
    index order). With one flight point, ``probabilities`` are that point's; with
    several, they are over the envelope (the event at one point at least, over the
    samples whose every point succeeded), and ``points`` gives each point's."""
    ok = [r for r in rows if r["status"] == "ok"]
    n_points = len(campaign.flight_points)
    out = {"campaign": campaign.name, "samples": len(rows) // n_points, "rows": len(rows),
           "ok": len(ok), "failed": len(rows) - len(ok), "seed": campaign.seed,
           "analyses": list(campaign.analyses), "parameters": campaign.parameters,
           "q_design": campaign.q, "closed_loop": campaign.closed_loop,
           "percentiles": {}, "probabilities": {}, "points": _points(campaign, rows),
           "worst": {}, "sensitivity": {},
           "failures": [{"sample": r["sample"], "point": r["point"], "message": r["message"]}
                        for r in rows if r["status"] != "ok"][:20]}
    if campaign.closed_loop:
        out["case"] = campaign.loop["case"]
    numeric = [(name, unit) for name, kind, unit, _ in result_columns(campaign)
               if kind == "float"]
    columns = campaign.parameters + [n for n, _ in numeric]
    for name in columns:
        v = np.array([r[name] for r in ok if r[name] is not None], float)
        if len(v):
            out["percentiles"][name] = {"n": len(v), "min": float(v.min()),
                                        "mean": float(v.mean()), "max": float(v.max()),
                                        **{f"p{p}": float(np.percentile(v, p))
                                           for p in PERCENTILES}}
    out["probabilities"] = (out["points"][0]["probabilities"] if n_points == 1
                            else _envelope(campaign, rows))
    if "flutter" in campaign.analyses:
        out["worst"]["q_flutter"] = _worst(ok, "q_flutter", lowest=True)
    if "lco" in campaign.analyses:
        out["worst"]["lco_amplitude_deg"] = _worst(ok, "lco_amplitude_deg", lowest=False)
    for name, _ in numeric:
        ranking = []
        for p in campaign.parameters:
            pairs = [(r[p], r[name]) for r in ok if r[name] is not None]
            rho = spearman(*zip(*pairs)) if len(pairs) >= 3 else None
            if rho is not None:
                ranking.append({"parameter": p, "spearman": rho})
        if ranking:
            out["sensitivity"][name] = sorted(ranking, key=lambda e: -abs(e["spearman"]))
    return out


def _worst(ok, name, lowest) -> list:
    have = sorted((r for r in ok if r[name] is not None), key=lambda r: r[name],
                  reverse=not lowest)
    return [{"sample": r["sample"], "point": r["point"], name: r[name]}
            for r in have[:WORST]]
