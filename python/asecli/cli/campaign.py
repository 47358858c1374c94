"""``asecli campaign``: a dispersion campaign on Dask (docs/user-guide.md: Campaigns;
docs/campaign-format.md), or one of its samples recomputed alone."""
from __future__ import annotations

from .common import add_command, emit, examples, output_options, progress_bar, \
    report_folder_options


def register(sub):
    p = add_command(sub, "campaign", cmd_campaign,
                    help="Monte Carlo dispersion campaign (flutter, DF LCO, simulation per "
                         "sample) on a local or existing Dask cluster",
                    epilog=examples(
                        "asecli campaign dispersion.toml --report out/disp --workers 2",
                        "asecli campaign dispersion.toml --report out/disp "
                        "--scheduler tcp://10.0.0.5:8786",
                        "asecli campaign dispersion.toml --sample 17 --json",
                        "asecli campaign dispersion.toml --sample 17 --model-out s17.toml"))
    p.add_argument("campaign", help="campaign file (TOML, docs/campaign-format.md)")
    p.add_argument("--report", metavar="DIR",
                   help="write results.parquet, summary.json, report.md/.html and the "
                        "per-sample checkpoints here (a rerun computes only what is missing)")
    report_folder_options(p)
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, metavar="N",
                       help="local Dask worker processes (default: one per core)")
    where.add_argument("--scheduler", metavar="ADDRESS",
                       help="run on the existing Dask cluster of this scheduler "
                            "(tcp://host:port) instead of local workers")
    p.add_argument("--sample", type=int, metavar="K",
                   help="recompute sample K alone in this process and print its row (its "
                        "rows, one per flight point, with [flight] points)")
    p.add_argument("--model-out", metavar="FILE",
                   help="with --sample: write the sample's model file here")
    output_options(p)


def _check(a):
    from ..errors import InvalidInput

    if a.sample is None:
        if a.report is None:
            raise InvalidInput("give --report DIR (the campaign's outputs) or --sample K")
        if a.model_out is not None:
            raise InvalidInput("--model-out needs --sample K")
    elif a.report is not None or a.workers is not None or a.scheduler is not None:
        raise InvalidInput("--sample K runs one sample in this process: it takes no "
                           "--report, --workers or --scheduler")


def cmd_campaign(a):
    from ..campaign import evaluate_sample, load_campaign
    from ..engine.model import load_model
    from ..engine.validity import model_warnings

    _check(a)
    spec = load_campaign(a.campaign)
    model_warnings(load_model(spec.model_path))  # the base model's, reported once
    if a.sample is not None:
        row = evaluate_sample(spec, a.sample)
        if a.model_out is not None:
            from pathlib import Path

            from ..campaign.evaluate import sample_model_text

            Path(a.model_out).write_text(sample_model_text(spec, a.sample))
        from ..campaign.evaluate import result_rows

        emit(row, a.json, "\n\n".join("\n".join(f"{k}: {v}" for k, v in r.items())
                                      for r in result_rows(row)))
        return
    from ..campaign import run_campaign

    s = run_campaign(spec, a.report, workers=a.workers, scheduler=a.scheduler,
                     progress=progress_bar(a))
    rows = f", {s['rows']} rows" if s["rows"] != s["samples"] else ""
    lines = [f"campaign {s['campaign']}: {s['samples']} samples{rows} ({s['ok']} ok, "
             f"{s['failed']} failed; {s['computed']} computed, {s['reused']} from "
             f"checkpoints)"]
    lines += [f"P({p['event']}) = {p['estimate']:.4g}, 95 % [{p['ci95'][0]:.4g}, "
              f"{p['ci95'][1]:.4g}]" for p in s["probabilities"].values()
              if p["estimate"] is not None]
    lines.append(f"report: {a.report}/report.html; table: {a.report}/{s['files']['results']}")
    emit(s, a.json, "\n".join(lines))
