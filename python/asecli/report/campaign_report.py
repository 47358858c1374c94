"""The report of a dispersion campaign (report.md/.html): summary and probability
tables, sensitivity ranking, histograms of the results and scatter plots of each result
against each dispersed parameter. Presentation only: it reads the rows and the summary."""
from __future__ import annotations

from pathlib import Path

from . import provenance
from .markdown import cell, write_report
from .plots import _pyplot, _save

__all__ = ["write_campaign_report"]


def _numeric_results(campaign):
    from ..campaign.evaluate import result_columns

    return [(n, unit) for n, kind, unit, _ in result_columns(campaign)
            if kind == "float"]


def _label(name, unit):
    return f"{name} [{unit}]" if unit not in ("-", "") else name


def _histograms(out, campaign, ok, results) -> list:
    plt = _pyplot()
    figures = []
    for name, unit in results:
        v = [r[name] for r in ok if r[name] is not None]
        if not v:
            continue
        fig, ax = plt.subplots(figsize=(5, 3.2))
        ax.hist(v, bins=min(30, max(5, len(v) // 5)), color="tab:blue", edgecolor="white")
        ax.set_xlabel(_label(name, unit))
        ax.set_ylabel("samples")
        _save(plt, fig, out / f"hist_{name}.png")
        figures.append((f"hist_{name}.png", f"Distribution of {_label(name, unit)} over "
                        f"the {len(v)} successful samples that have one ({len(ok)} "
                        "successful in all)."))
    return figures


def _scatters(out, campaign, ok, results) -> list:
    from ..campaign.spec import parameter_unit

    plt = _pyplot()
    figures = []
    params = campaign.parameters
    for name, unit in results:
        have = [r for r in ok if r[name] is not None]
        if not have or not params:
            continue
        fig, axes = plt.subplots(1, len(params), figsize=(3.2 * len(params), 3.0),
                                 sharey=True, squeeze=False)
        for ax, p in zip(axes[0], params):
            ax.plot([r[p] for r in have], [r[name] for r in have], ".", ms=4,
                    color="tab:blue")
            ax.set_xlabel(_label(p, parameter_unit(p)))
        axes[0][0].set_ylabel(_label(name, unit))
        _save(plt, fig, out / f"scatter_{name}.png")
        figures.append((f"scatter_{name}.png",
                        f"{name} against each dispersed parameter, one dot per sample."))
    return figures


def _sensitivity_figure(out, summary) -> list:
    if not summary["sensitivity"]:
        return []
    plt = _pyplot()
    names = list(summary["sensitivity"])
    params = sorted({e["parameter"] for v in summary["sensitivity"].values() for e in v})
    fig, ax = plt.subplots(figsize=(6, 0.5 + 0.45 * len(params) * len(names)))
    y, labels = 0, []
    for name in names:
        rho = {e["parameter"]: e["spearman"] for e in summary["sensitivity"][name]}
        for p in params:
            ax.barh(y, rho.get(p, 0.0), color="tab:red" if rho.get(p, 0) < 0 else "tab:blue")
            labels.append(f"{name} ~ {p}")
            y += 1
    ax.set_yticks(range(len(labels)), labels, fontsize=7)
    ax.set_xlim(-1, 1)
    ax.axvline(0, color="black", lw=0.5)
    ax.set_xlabel("Spearman rank correlation")
    _save(plt, fig, out / "sensitivity.png")
    return [("sensitivity.png", "Sensitivity: Spearman rank correlation of each result "
             "with each dispersed parameter (blue positive, red negative).")]


def _probability_row(p) -> str:
    return (f"| {p['event']} | {p['count']} / {p['n']} | {cell(p['estimate'], '.4f')} | "
            f"[{p['ci95'][0]:.4f}, {p['ci95'][1]:.4f}] |")


def _flight(campaign) -> str:
    if not campaign.points:
        return f"q = {campaign.q:g} Pa"
    return f"{len(campaign.points)} points (rows per sample and point)"


def _base(campaign) -> list:
    if not campaign.closed_loop:
        return [f"| base model | `{campaign.model_path}` |"]
    K = campaign.controller_path or "the case's reduced design"
    return [f"| case (closed loop) | {campaign.loop['case']} (`{campaign.case_path}`) |",
            f"| plant model | `{campaign.model_path}` |", f"| controller | {K} |"]


def write_campaign_report(out: Path, campaign, rows: list, summary: dict) -> None:
    """Write ``out/report.md``, ``report.html`` and their figures."""
    out = Path(out)
    ok = [r for r in rows if r["status"] == "ok"]
    results = _numeric_results(campaign)
    lines = ["| quantity | value |", "|---|---|",
             f"| samples | {summary['samples']}" + (
                 f" × {len(summary['points'])} points = {summary['rows']} rows"
                 if summary["rows"] != summary["samples"] else "")
             + f" (ok {summary['ok']}, failed {summary['failed']}) |",
             f"| seed | {campaign.seed} |", f"| analyses | {', '.join(campaign.analyses)} |",
             f"| flight | {_flight(campaign)} |", *_base(campaign), ""]
    if summary["probabilities"]:
        several = len(summary["points"]) > 1
        lines += ["## Probabilities" + (" over the envelope" if several else ""), "",
                  "| event | count / n | estimate | 95 % interval (Wilson) |",
                  "|---|---|---|---|"]
        lines += [_probability_row(p) for p in summary["probabilities"].values()]
        lines.append("")
        if several:
            lines += ["## Probabilities per flight point", "",
                      "| point | flight | event | count / n | estimate | 95 % interval "
                      "(Wilson) |", "|---|---|---|---|---|---|"]
            for pt in summary["points"]:
                flight = ", ".join(f"{k} = {v:g}" for k, v in pt["flight"].items())
                lines += [f"| {pt['point']} | {flight} " + _probability_row(p)
                          for p in pt["probabilities"].values()]
            lines.append("")
    if summary["percentiles"]:
        lines += ["## Percentiles", "", "| quantity | n | min | p5 | p50 | p95 | max |",
                  "|---|---|---|---|---|---|---|"]
        for name, s in summary["percentiles"].items():
            lines.append(f"| {name} | {s['n']} | " + " | ".join(
                cell(s[k], '.5g') for k in ("min", "p5", "p50", "p95", "max")) + " |")
        lines.append("")
    if summary["sensitivity"]:
        lines += ["## Sensitivity ranking", "",
                  "Spearman rank correlation of each result with each dispersed parameter, "
                  "largest magnitude first.", "", "| result | rank | parameter | ρ |",
                  "|---|---|---|---|"]
        for name, ranking in summary["sensitivity"].items():
            for i, e in enumerate(ranking, 1):
                lines.append(f"| {name} | {i} | {e['parameter']} | {e['spearman']:+.3f} |")
        lines.append("")
    if summary["worst"]:
        lines += ["## Worst samples", "", "Recompute one with `asecli campaign FILE "
                  "--sample K --json`.", "", "| result | samples (value) |", "|---|---|"]
        for name, worst in summary["worst"].items():
            lines.append(f"| {name} | " + ", ".join(
                f"{w['sample']} ({w[name]:.5g})" for w in worst) + " |")
        lines.append("")
    if summary["failures"]:
        lines += ["## Failed samples", "", "| sample | message |", "|---|---|"]
        lines += [f"| {f['sample']} | {f['message']} |" for f in summary["failures"]]
        lines.append("")
    tables_end = len(lines)   # the figures follow every table
    lines += provenance.markdown(summary["provenance"])
    figures = (_histograms(out, campaign, ok, results) + _scatters(out, campaign, ok, results)
               + _sensitivity_figure(out, summary))
    write_report(out, f"Campaign {campaign.name}", lines, figures, gallery_at=tables_end)
