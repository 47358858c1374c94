"""Same inputs, same outputs bit for bit: a sample of the commands with a ``--json`` result
run under one and under two BLAS/OpenMP threads (and, where the command has them, one and
two Dask workers) print the same JSON. The only fields allowed to differ are the run's
bookkeeping (:data:`BOOKKEEPING`: wall times and the command line as typed), named in
docs/reliability.md. ``asecli case`` is checked across ``--jobs`` and BLAS threads by
tests/python/test_kill_rerun.py (two concurrent runs against an uninterrupted one)."""
import json
import os
import subprocess

import pytest

from conftest import MODELS

M1 = str(MODELS / "model1.toml")
BLAS_THREADS = (1, 2)
WORKER_COUNTS = (1, 2)
# Fields that describe the run, not its result: wall times, and the provenance's command
# line (it names the worker count given).
BOOKKEEPING = {"wall_seconds", "time_s", "command"}
WORKERS = "{workers}"   # replaced by each worker count, for the commands that have them

COMMANDS = (
    ("flutter", M1, "--json"),
    ("flutter", M1, "--method", "pk", "--json"),
    ("sweep", M1, "--vary", "q", "--start", "100", "--stop", "900", "--points", "120",
     "--json"),
    ("lco", M1, "--q-sweep", "300", "700", "4", "--freeplay-deg", "0.1", "0.2", "--json"),
    ("simulate", M1, "--q", "500", "--freeplay-deg", "0.2", "--t-end", "2", "--json"),
    ("simulate", M1, "--lco-sweep", "400", "600", "2", "--freeplay-deg", "0.2", "--t-end", "3",
     "--json"),
    ("campaign", "{campaign}", "--report", "{out}", "--workers", WORKERS, "--json"),
)


def _strip(x):
    if isinstance(x, dict):
        return {k: _strip(v) for k, v in x.items() if k not in BOOKKEEPING}
    return [_strip(v) for v in x] if isinstance(x, list) else x


def _campaign(tmp_path):
    p = tmp_path / "c.toml"
    p.write_text('[campaign]\nname = "det"\nsamples = 8\nseed = 3\nanalyses = ["flutter", '
                 '"lco"]\nlco_limit_deg = 1.5\n'
                 f'[base]\nmodel = "{M1}"\n'
                 '[disperse]\n"structure.k_alpha" = { normal = 0.05 }\n'
                 'freeplay_deg = { uniform = [0.05, 0.4], absolute = true }\n'
                 '[flight]\nq = 500.0\n')
    return p


def _run(args, threads):
    env = dict(os.environ, PYTHONWARNINGS="ignore", OMP_NUM_THREADS=str(threads),
               OPENBLAS_NUM_THREADS=str(threads), MKL_NUM_THREADS=str(threads))
    p = subprocess.run(["asecli", *args], capture_output=True, text=True, env=env,
                       timeout=600)
    assert p.returncode == 0, p.stderr
    return p.stdout


@pytest.mark.parametrize("command", COMMANDS, ids=lambda c: c[0])
def test_same_json_across_blas_threads_and_workers(command, tmp_path):
    campaign = _campaign(tmp_path)
    outs = []
    for threads, workers in zip(BLAS_THREADS, WORKER_COUNTS):
        args = [a.format(campaign=campaign, out=tmp_path / f"out{threads}", workers=workers)
                for a in command]
        outs.append(_run(args, threads))
    a, b = (json.loads(o) for o in outs)
    assert a and a == json.loads(outs[0])
    if not any(k in outs[0] for k in BOOKKEEPING):
        assert outs[0] == outs[1]          # bit for bit, the text itself
    assert _strip(a) == _strip(b)
    # a float compared by == above is the same double: JSON writes the shortest repr that
    # reads back to the same bits, so equal parsed values are equal bits
    assert json.dumps(_strip(a), sort_keys=True) == json.dumps(_strip(b), sort_keys=True)
