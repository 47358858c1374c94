"""A campaign on Dask: every sample not yet checkpointed is computed by a pure function
of (campaign, index), in tasks with deterministic keys; results are checkpointed by the
client as they arrive (``DIR/samples/NNNNNN.json``, written durably and sealed with a
checksum, :mod:`asecli.runner.durable`: a killed run leaves whole files only, and a file
damaged afterwards is recomputed, never read) and assembled in index order (then
flight-point order), so the table depends neither on the workers nor on the order in
which they finish.

Samples go to the workers in batches of consecutive indices (a few tasks per worker:
a sample can take less time than Dask spends on a task). Faults: a task whose worker
dies is rescheduled by Dask; a sample whose evaluation raises is tried once more and,
failing again, recorded as failed with its message. Such a failure comes from the run,
not from the sample, so its checkpoint is marked for retry and the next run computes it
again; a failure of the sample itself (a draw the loader
refuses, a numerical failure) is final.
"""
from __future__ import annotations

import json
from pathlib import Path

from ..runner.durable import Corrupt, seal, unseal, write_atomic
from .evaluate import (POINT_COLUMNS, blank_rows, evaluate_sample, result_columns,
                       result_rows, sample_result)
from .summary import summarise

__all__ = ["run_campaign", "read_checkpoints", "write_table", "read_table", "failed_row"]

SAMPLES_DIR = "samples"
RESULTS = "results.parquet"
SUMMARY = "summary.json"


def _checkpoint_path(folder: Path, k: int) -> Path:
    return folder / f"{k:06d}.json"


def read_checkpoints(campaign, folder) -> dict:
    """{index: result} (:func:`~asecli.campaign.evaluate.sample_result`) of the
    checkpoints in ``folder`` that belong to ``campaign`` (same digest) and are final;
    anything else is ignored and will be recomputed."""
    digest, rows = campaign.digest(), {}
    folder = Path(folder)
    for k in range(campaign.samples):
        try:
            c = unseal(_checkpoint_path(folder, k).read_text())
        except (OSError, UnicodeDecodeError, Corrupt):
            continue
        if isinstance(c, dict) and c.get("campaign") == digest and not c.get("retry"):
            rows[k] = c["row"]
    return rows


def _write_checkpoint(folder: Path, k: int, row: dict, digest: str, retry: bool) -> None:
    write_atomic(_checkpoint_path(folder, k), seal({"campaign": digest, "retry": retry,
                                                    "row": row}))


def failed_row(campaign, k: int, error) -> dict:
    """The result of sample ``k`` whose task failed with ``error`` (after its retry):
    every row of the sample failed with the message."""
    from ..errors import one_line

    rows = blank_rows(campaign, k)
    for row in rows:
        row.update(status="failed", message=f"{type(error).__name__}: {one_line(error)}")
    return sample_result(campaign, k, rows)


def _arrow_type(kind):
    import pyarrow as pa

    return {"float": pa.float64(), "int": pa.int64(), "bool": pa.bool_(),
            "str": pa.string()}[kind]


def write_table(path, campaign, rows: list) -> None:
    """``rows`` (index order) as Parquet: sample, the flight point, the dispersed values,
    the results, status and message, with the units in the column metadata."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    cols = _columns(campaign)
    fields = [pa.field(n, _arrow_type(kind), metadata={"unit": unit}) for n, kind, unit in cols]
    table = pa.table({n: pa.array([r[n] for r in rows], _arrow_type(kind))
                      for n, kind, _ in cols}, schema=pa.schema(fields))
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink)
    write_atomic(path, sink.getvalue().to_pybytes())


def _columns(campaign) -> list:
    """(name, kind, unit) of the results table's columns."""
    from .spec import parameter_unit

    return ([("sample", "int", "-")] + [(n, kind, unit) for n, kind, unit, _ in POINT_COLUMNS]
            + [(p, "float", parameter_unit(p)) for p in campaign.parameters]
            + [(n, kind, unit) for n, kind, unit, _ in result_columns(campaign)]
            + [("status", "str", "-"), ("message", "str", "-")])


def table_bytes(campaign) -> float:
    """Estimated memory [bytes] of a campaign's results: one row per sample and flight
    point, every value held as a Python object in its row (~70 B measured) and again in
    the Arrow table and the checkpoints read back, taken as ``TABLE_VALUE_BYTES`` each."""
    return campaign.samples * len(campaign.flight_points) * len(_columns(campaign)) \
        * TABLE_VALUE_BYTES


def check_table_size(campaign) -> None:
    """Refuse, before computing, a campaign whose results would exceed
    ``CAMPAIGN_MAX_TABLE_BYTES`` in memory."""
    from ..defaults import CAMPAIGN_MAX_TABLE_BYTES
    from ..errors import InvalidInput

    need = table_bytes(campaign)
    if need > CAMPAIGN_MAX_TABLE_BYTES:
        n = len(campaign.flight_points)
        raise InvalidInput(
            f"campaign.samples = {campaign.samples} × {n} flight point{'s' * (n != 1)} = "
            f"{campaign.samples * n:.3g} result rows of {len(_columns(campaign))} values: about "
            f"{need / 1024**3:.3g} GiB in memory, above the limit of "
            f"{CAMPAIGN_MAX_TABLE_BYTES / 1024**3:g} GiB; fewer samples or flight points")


def read_table(path) -> list:
    """The rows of a results table written by :func:`write_table`."""
    import pyarrow.parquet as pq

    return pq.read_table(path).to_pylist()


# Memory of one value of the results table, as estimated by table_bytes [bytes].
TABLE_VALUE_BYTES = 100

# Tasks per worker thread: enough for the load to balance and for checkpoints to come
# often, few enough that Dask's cost per task (~10 ms) is small against the samples'
# (a Model 1 flutter + LCO sample computes in ~3 ms).
TASKS_PER_WORKER = 4
MAX_BATCH = 64


def evaluate_batch(campaign, ks) -> list:
    """[(k, result, None) or (k, None, error)] for the samples ``ks`` in one task. A sample
    whose evaluation raises is tried once more here (the retry a task of its own would
    get) before its error is returned, so one failing sample leaves the rest standing."""
    out = []
    for k in ks:
        try:
            out.append((k, evaluate_sample(campaign, k), None))
        except Exception:  # noqa: BLE001 - tried again; the second error is kept
            try:
                out.append((k, evaluate_sample(campaign, k), None))
            except Exception as e:  # noqa: BLE001 - recorded: the campaign completes
                out.append((k, None, e))
    return out


def _batches(missing: list, threads: int) -> list:
    size = max(1, min(MAX_BATCH, -(-len(missing) // (TASKS_PER_WORKER * max(1, threads)))))
    return [missing[i:i + size] for i in range(0, len(missing), size)]


def _compute(campaign, missing, folder, workers, scheduler, progress, done) -> int:
    from distributed import as_completed

    from ..runner.cluster import dask_client

    digest = campaign.digest()
    total = campaign.samples
    with dask_client(workers, scheduler) as client:
        # Only once the cluster is up: a refused --workers or scheduler writes nothing.
        folder.mkdir(parents=True, exist_ok=True)
        threads = sum(client.nthreads().values())
        futures = {client.submit(evaluate_batch, campaign, ks,
                                 key=f"asecli-campaign-{digest[:16]}-{ks[0]}-{ks[-1]}"): ks
                   for ks in _batches(missing, threads)}
        for fut in as_completed(futures):
            try:
                results = fut.result()
            except Exception as e:  # noqa: BLE001 - the task's worker died past Dask's limit
                results = [(k, None, e) for k in futures[fut]]
            for k, row, error in results:
                # A failure of the run, not of the sample (a draw the loader refuses is an
                # ordinary failed row): marked for retry, so the next run computes it.
                retry = error is not None
                row = failed_row(campaign, k, error) if retry else row
                _write_checkpoint(folder, k, row, digest, retry)
                done[k] = row
            if progress is not None:
                progress(len(done), total)
    return len(missing)


def run_campaign(campaign, out_dir, *, workers=None, scheduler=None, progress=None) -> dict:
    """See :func:`asecli.campaign.run_campaign`. The summary gains ``computed`` (samples
    computed by this run), ``reused`` (read from checkpoints) and ``files``."""
    check_table_size(campaign)
    out = Path(out_dir)
    folder = out / SAMPLES_DIR
    done = read_checkpoints(campaign, folder)
    missing = [k for k in range(campaign.samples) if k not in done]
    reused = len(done)
    if progress is not None:
        progress(len(done), campaign.samples)
    computed = (_compute(campaign, missing, folder, workers, scheduler, progress, done)
                if missing else 0)
    rows = [row for k in range(campaign.samples) for row in result_rows(done[k])]
    out.mkdir(parents=True, exist_ok=True)
    write_table(out / RESULTS, campaign, rows)
    from ..report.provenance import collect

    summary = {**summarise(campaign, rows), "computed": computed, "reused": reused,
               "files": {"results": RESULTS, "summary": SUMMARY, "report": "report.html",
                         "checkpoints": SAMPLES_DIR},
               "provenance": collect([p for p in (campaign.source, campaign.model_path,
                                                  campaign.case_path,
                                                  campaign.controller_path) if p])}
    from ..report.campaign_report import write_campaign_report

    write_campaign_report(out, campaign, rows, summary)
    write_atomic(out / SUMMARY, json.dumps(summary, indent=2, allow_nan=False) + "\n")
    return summary
