"""Dispersion campaigns (docs/campaign-format.md, docs/user-guide.md: Campaigns):
Monte Carlo samples of a model's parameters, each run through the chosen analyses on
Dask, checkpointed per sample and summarised.

- :func:`load_campaign` reads and validates a campaign file (:mod:`.spec`);
- :func:`evaluate_sample` computes one sample, a pure function of (campaign, index)
  (:mod:`.sampling`, :mod:`.evaluate`);
- :func:`run_campaign` runs every missing sample on a Dask cluster and writes
  ``results.parquet``, ``summary.json`` and the report (:mod:`.run`).
"""
from __future__ import annotations

__all__ = ["load_campaign", "evaluate_sample", "run_campaign"]


def load_campaign(path):
    """The validated :class:`~asecli.campaign.spec.Campaign` of the TOML file ``path``;
    InvalidInput naming the key for a bad file."""
    from .spec import load_campaign as load

    return load(path)


def evaluate_sample(spec, k: int) -> dict:
    """The results row of sample ``k`` of campaign ``spec`` (a Campaign or a file path):
    ``sample``, every dispersed value (SI), every result, ``status`` ("ok" / "failed")
    and ``message``. Depends on (campaign, k) only."""
    from .evaluate import evaluate_sample as evaluate

    return evaluate(_spec(spec), k)


def run_campaign(spec_or_path, out_dir, *, workers=None, scheduler=None,
                 progress=None) -> dict:
    """Run every sample of the campaign not yet checkpointed in ``out_dir`` on a Dask
    cluster (a LocalCluster of ``workers`` processes, or the existing ``scheduler``),
    then write ``out_dir/results.parquet``, ``summary.json`` and ``report.md/.html``.
    ``progress(done, total)`` is called as samples finish. Returns the summary dict."""
    from .run import run_campaign as run

    return run(_spec(spec_or_path), out_dir, workers=workers, scheduler=scheduler,
               progress=progress)


def _spec(spec_or_path):
    from .spec import Campaign

    return spec_or_path if isinstance(spec_or_path, Campaign) else load_campaign(spec_or_path)
