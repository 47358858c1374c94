"""Dispersion campaigns: the campaign file, counter-based sampling, one sample alone
against its row and against `asecli flutter` on its written model, resume from
checkpoints, independence of the worker count and a worker killed on a real cluster."""
import json
import math
import os
import signal
import subprocess
import sys
import time
import tomllib

import numpy as np
import pytest

from conftest import MODELS, ROOT, run_cli

VENV_BIN = os.path.dirname(sys.executable)


def _campaign(tmp_path, *, samples=12, analyses=("flutter", "lco"), extra="", name="c.toml",
              disperse=None, flight="q = 500.0\nfreeplay_deg = 0.2\n"):
    disperse = disperse if disperse is not None else (
        '"structure.k_alpha" = { normal = 0.05 }\n'
        '"structure.k_h" = { uniform = 0.10 }\n'
        '"structure.c_alpha" = { uniform = [0.5, 2.0], scale = true }\n'
        'freeplay_deg = { uniform = [0.05, 0.4], absolute = true }\n')
    text = (f'[campaign]\nname = "test"\nsamples = {samples}\nseed = 1\n'
            f'analyses = {json.dumps(list(analyses))}\nlco_limit_deg = 1.5\n{extra}\n'
            f'[base]\nmodel = "{MODELS / "model1.toml"}"\n\n'
            f'[disperse]\n{disperse}\n[flight]\n{flight}')
    path = tmp_path / name
    path.write_text(text)
    return path


def _table(folder):
    import pyarrow.parquet as pq

    return pq.read_table(folder / "results.parquet").to_pylist()


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """The same 12-sample flutter + lco campaign run on 1 and on 2 local workers."""
    from asecli.campaign import run_campaign

    tmp = tmp_path_factory.mktemp("campaign")
    path = _campaign(tmp)
    out = {}
    for n in (1, 2):
        folder = tmp / f"w{n}"
        out[n] = (folder, run_campaign(path, folder, workers=n))
    return path, out


# ---------------------------------------------------------------- the campaign file

def test_campaign_format_page_matches_the_schema():
    from asecli.report import format_docs

    committed = (ROOT / "docs" / "campaign-format.md").read_text()
    assert committed.strip()
    assert format_docs.PAGES["campaign-format.md"]() == committed, (
        "docs/campaign-format.md is stale: run python -m asecli.report.format_docs docs")


@pytest.mark.parametrize("edit, key", [
    (("samples = 12", "sampels = 12"), "sampels"),
    (("samples = 12", "samples = 0"), "campaign.samples"),
    (('analyses = ["flutter", "lco"]', 'analyses = ["fluter"]'), "fluter"),
    (('"structure.k_alpha" = {', '"structure.k_alhpa" = {'), "structure.k_alhpa"),
    (("{ uniform = [0.5, 2.0], scale = true }", "{ uniform = [0.5, 2.0] }"),
     "structure.c_alpha"),
    (("{ normal = 0.05 }", "{ normal = -0.05 }"), "structure.k_alpha"),
    (("{ normal = 0.05 }", "{ normal = 0.05, scael = true }"), "scael"),
    (("q = 500.0", "q = -1.0"), "flight.q"),
    (("[flight]\n", "[fligth]\n"), "fligth"),
    (("[base]\n", "[base]\ncase = 1\n"), "base.case"),
])
def test_bad_campaign_file_exits_2_naming_the_key(tmp_path, edit, key):
    path = _campaign(tmp_path)
    text = path.read_text()
    assert edit[0] in text
    path.write_text(text.replace(edit[0], edit[1]))
    r = run_cli("campaign", path, "--report", tmp_path / "out", "--json")
    assert r.returncode == 2, r.stderr
    assert r.stdout == ""
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("asecli campaign: error:"), r.stderr
    assert key in lines[0], lines[0]
    assert "Traceback" not in r.stderr
    assert not (tmp_path / "out").exists()   # validated before any work


@pytest.mark.parametrize("args, word", [
    (("--sample", "12"), "sample 12"),
    (("--report", "OUT", "--workers", "0"), "workers"),
    (("--report", "OUT", "--sample", "1"), "--sample"),
    ((), "--report"),
])
def test_bad_options_exit_2_and_write_nothing(tmp_path, args, word):
    path = _campaign(tmp_path)
    out = tmp_path / "out"
    r = run_cli("campaign", path, *[out if a == "OUT" else a for a in args])
    assert r.returncode == 2 and r.stdout == ""
    assert len(r.stderr.strip().splitlines()) == 1 and word in r.stderr, r.stderr
    assert not out.exists()


def test_example_campaign_loads():
    from asecli.campaign import load_campaign

    spec = load_campaign(ROOT / "examples" / "campaign" / "model1-dispersion.toml")
    assert spec.samples == 200 and spec.parameters == [
        "structure.k_alpha", "structure.k_h", "structure.c_alpha", "freeplay_deg"]


def test_misspelt_key_gets_a_suggestion(tmp_path):
    path = _campaign(tmp_path)
    path.write_text(path.read_text().replace("samples = 12", "sampels = 12"))
    r = run_cli("campaign", path, "--sample", "0")
    assert "did you mean 'samples'?" in r.stderr


# ---------------------------------------------------------------- sampling

KS_LEVEL = 0.01   # each KS test rejects a true distribution with probability 1 %


def test_generated_parameters_follow_their_distributions(tmp_path):
    """2000 draws (seed 1) of each kind of dispersion against its distribution by the
    Kolmogorov-Smirnov test at the 1 % level; the same test rejects a normal 20 % wider
    and a uniform 20 % wider, so it can fail."""
    from scipy import stats

    from asecli.campaign import load_campaign
    from asecli.campaign.sampling import sample_values

    n = 2000
    spec = load_campaign(_campaign(tmp_path, samples=n))
    k_alpha, k_h, c_alpha = 55.2, 10000.0, 0.093   # model1.toml's nominal values
    draws = [sample_values(spec, k) for k in range(n)]
    col = {p: np.array([d[p] for d in draws]) for p in spec.parameters}
    expected = {
        "structure.k_alpha": stats.norm(loc=k_alpha, scale=0.05 * k_alpha),
        "structure.k_h": stats.uniform(loc=0.9 * k_h, scale=0.2 * k_h),
        "structure.c_alpha": stats.uniform(loc=0.5 * c_alpha, scale=1.5 * c_alpha),
        "freeplay_deg": stats.uniform(loc=0.05, scale=0.35),
    }
    for p, dist in expected.items():
        assert len(col[p]) == n
        assert stats.kstest(col[p], dist.cdf).pvalue > KS_LEVEL, p
    wider = stats.norm(loc=k_alpha, scale=0.06 * k_alpha)
    assert stats.kstest(col["structure.k_alpha"], wider.cdf).pvalue < KS_LEVEL
    wider = stats.uniform(loc=0.88 * k_h, scale=0.24 * k_h)
    assert stats.kstest(col["structure.k_h"], wider.cdf).pvalue < KS_LEVEL


def test_sample_depends_on_seed_and_index_alone(tmp_path):
    """Sample k is the k-th child of SeedSequence(seed).spawn: drawn here from the
    spawned sequence, in file order, one variate per parameter."""
    from asecli.campaign import load_campaign
    from asecli.campaign.sampling import draw

    spec = load_campaign(_campaign(tmp_path, samples=50))
    children = np.random.SeedSequence(1).spawn(50)
    for k in (0, 17, 49):
        g = np.random.Generator(np.random.PCG64(children[k]))
        ours = draw(spec, k)
        theirs = [g.standard_normal(), g.random(), g.random(), g.random()]
        assert ours == theirs


def test_non_physical_draw_fails_that_sample_only(tmp_path):
    """A stiffness drawn <= 0 (σ = 200 %) is refused by the model loader: that sample is
    failed with the loader's message naming the key, the others are ok."""
    from asecli.campaign import evaluate_sample, load_campaign

    spec = load_campaign(_campaign(
        tmp_path, samples=40, disperse='"structure.k_alpha" = { normal = 2.0 }\n'))
    rows = [evaluate_sample(spec, k) for k in range(40)]
    bad = [r for r in rows if r["structure.k_alpha"] <= 0]
    good = [r for r in rows if r["structure.k_alpha"] > 0]
    assert bad and good
    assert all(r["status"] == "failed" and "k_alpha" in r["message"] and r["q_flutter"] is None
               for r in bad)
    assert all(r["status"] == "ok" for r in good)


# ---------------------------------------------------------------- one sample alone

def test_sample_alone_equals_its_row(runs, tmp_path):
    path, out = runs
    folder, summary = out[1]
    table = _table(folder)
    assert len(table) == 12 and summary["ok"] == 12
    for k in (0, 7):
        r = run_cli("campaign", path, "--sample", k, "--json")
        assert r.returncode == 0, r.stderr
        row = json.loads(r.stdout)
        assert row.pop("warnings") == []
        assert str((MODELS / "model1.toml").resolve()) in row.pop("provenance")["inputs"]
        assert row == table[k]
        assert row["q_flutter"] is not None and row["lco_amplitude_deg"] is not None


def test_written_sample_model_gives_the_same_flutter_q(runs, tmp_path):
    """`--sample K --model-out FILE`, then `asecli flutter FILE` (and `--vary speed`) at
    the campaign's flight point (the model's airspeed, the density of [flight] q) finds
    the row's q_flutter (and flutter_speed)."""
    path, out = runs
    table = _table(out[1][0])
    k = 5
    model = tmp_path / "s5.toml"
    r = run_cli("campaign", path, "--sample", k, "--model-out", model)
    assert r.returncode == 0, r.stderr
    written = tomllib.loads(model.read_text())
    for p in ("k_alpha", "k_h", "c_alpha"):
        assert written["structure"][p] == table[k][f"structure.{p}"]
    import asecli

    speed = asecli.load_model(model).flight().speed
    density = 2.0 * 500.0 / speed**2
    r = run_cli("flutter", model, "--speed", repr(speed), "--density", repr(density), "--json")
    assert r.returncode == 0, r.stderr
    upper = json.loads(r.stdout)["upper"]
    assert upper is not None and table[k]["q_flutter"] is not None
    assert math.isclose(upper["q"], table[k]["q_flutter"], rel_tol=1e-9)
    r = run_cli("flutter", model, "--vary", "speed", "--speed", repr(speed), "--density",
                repr(density), "--json")
    assert r.returncode == 0, r.stderr
    upper = json.loads(r.stdout)["upper"]
    assert upper is not None and table[k]["flutter_speed"] is not None
    assert math.isclose(upper["speed"], table[k]["flutter_speed"], rel_tol=1e-9)


# ---------------------------------------------------------------- outputs

def test_outputs_and_summary(runs):
    path, out = runs
    folder, summary = out[2]
    table = _table(folder)
    assert [r["sample"] for r in table] == list(range(12))
    for f in ("summary.json", "report.html", "report.md", "hist_q_flutter.png",
              "scatter_lco_amplitude_deg.png", "sensitivity.png"):
        assert (folder / f).is_file(), f
    s = json.loads((folder / "summary.json").read_text())
    assert set(s["provenance"]["inputs"]) == {str(path.resolve()),
                                              str((MODELS / "model1.toml").resolve())}
    q = np.array([r["q_flutter"] for r in table])
    assert math.isclose(s["percentiles"]["q_flutter"]["p50"], float(np.median(q)))
    p = s["probabilities"]["lco_amplitude_above_limit"]
    count = sum(r["lco_amplitude_deg"] > 1.5 for r in table)
    assert p["count"] == count and p["n"] == 12
    # The Wilson interval's ends solve |p_hat - p| = z sqrt(p (1 - p) / n).
    z, ph = 1.959963984540054, count / 12
    for end in p["ci95"]:
        if 0 < end < 1:
            assert math.isclose(abs(ph - end), z * math.sqrt(end * (1 - end) / 12),
                                rel_tol=1e-9)
    assert s["worst"]["q_flutter"][0]["q_flutter"] == q.min()
    # Spearman by hand: Pearson correlation of the ranks (no ties in continuous draws).
    rank = lambda v: np.argsort(np.argsort(v))  # noqa: E731
    ka = np.array([r["structure.k_alpha"] for r in table])
    rho = np.corrcoef(rank(ka), rank(q))[0, 1]
    ours = {e["parameter"]: e["spearman"] for e in s["sensitivity"]["q_flutter"]}
    assert math.isclose(ours["structure.k_alpha"], rho, rel_tol=1e-9)


def test_one_and_two_workers_give_identical_tables(runs):
    _, out = runs
    one, two = _table(out[1][0]), _table(out[2][0])
    assert len(one) == 12 and one == two


def test_rerun_computes_only_the_missing_samples(runs):
    from asecli.campaign import run_campaign

    path, out = runs
    folder = out[1][0]
    before = _table(folder)
    for k in (2, 9, 11):
        (folder / "samples" / f"{k:06d}.json").unlink()
    s = run_campaign(path, folder, workers=1)
    assert s["computed"] == 3 and s["reused"] == 9
    assert _table(folder) == before
    s = run_campaign(path, folder, workers=1)   # complete: nothing to compute
    assert s["computed"] == 0 and s["reused"] == 12


def test_failure_of_the_run_is_retried_by_the_next_run(runs, tmp_path):
    """A sample whose task failed twice (a worker fault, not the sample) is in the table
    as failed with its message, and its checkpoint is marked for retry: the next run
    computes it again."""
    import shutil

    from asecli.campaign import load_campaign, run_campaign
    from asecli.campaign.run import failed_row, read_table
    from asecli.runner.durable import seal

    path, out = runs
    folder = tmp_path / "copy"
    shutil.copytree(out[1][0], folder)
    spec = load_campaign(path)
    good = json.loads((folder / "samples" / "000004.json").read_text())
    row = failed_row(spec, 4, RuntimeError("worker lost"))
    assert row["status"] == "failed" and row["message"] == "RuntimeError: worker lost"
    assert row["structure.k_alpha"] == good["row"]["structure.k_alpha"]
    (folder / "samples" / "000004.json").write_text(seal(
        {"campaign": spec.digest(), "retry": True, "row": row}))
    s = run_campaign(spec, folder, workers=1)
    assert s["computed"] == 1 and s["failed"] == 0
    assert read_table(folder / "results.parquet")[4] == good["row"]


def test_checkpoints_of_another_campaign_are_not_reused(runs, tmp_path):
    """Same folder, different flight q: every sample is recomputed."""
    from asecli.campaign import load_campaign, run_campaign
    import dataclasses

    path, out = runs
    folder = out[2][0]
    spec = dataclasses.replace(load_campaign(path), q=450.0, samples=3)
    s = run_campaign(spec, tmp_path / "other", workers=1)
    assert s["computed"] == 3
    from asecli.campaign.run import read_checkpoints

    assert read_checkpoints(spec, folder / "samples") == {}


# ---------------------------------------------------------------- a real cluster

def _wait_for(predicate, timeout, what):
    end = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > end:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.01)


@pytest.mark.slow
def test_killed_worker_on_a_real_cluster(tmp_path):
    """`dask scheduler` + two `dask worker` processes on 127.0.0.1; one worker is killed
    once samples are being checkpointed; the campaign completes and its table equals
    the one of a single local worker."""
    from asecli.campaign import run_campaign

    # Runs of 30 s of simulated time make each sample long enough (~0.2 s) to kill a
    # worker part-way through 24 samples.
    path = _campaign(tmp_path, samples=24, analyses=("flutter", "lco", "simulate"),
                     extra="", flight="q = 500.0\nfreeplay_deg = 0.2\n")
    path.write_text(path.read_text() + "\n[simulate]\nt_end = 30.0\n")
    reference = tmp_path / "ref"
    run_campaign(path, reference, workers=1)

    sched_file = tmp_path / "scheduler.json"
    procs = []
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1",
               MKL_NUM_THREADS="1", PYTHONWARNINGS="ignore")
    try:
        procs.append(subprocess.Popen(
            [f"{VENV_BIN}/dask", "scheduler", "--host", "127.0.0.1", "--port", "0",
             "--no-dashboard", "--dashboard-address", "127.0.0.1:0",
             "--scheduler-file", str(sched_file)],
            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        _wait_for(sched_file.exists, 60, "the scheduler file")
        _wait_for(lambda: json.loads(sched_file.read_text() or "{}").get("address"), 60,
                  "the scheduler address")
        address = json.loads(sched_file.read_text())["address"]
        workers = [subprocess.Popen(
            [f"{VENV_BIN}/dask", "worker", "--nthreads", "1", "--nworkers", "1",
             "--no-nanny", "--no-dashboard", "--host", "127.0.0.1",
             "--scheduler-file", str(sched_file)],
            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL) for _ in range(2)]
        procs += workers
        from distributed import Client

        with Client(address, timeout=30) as c:
            c.wait_for_workers(2, timeout=60)
        folder = tmp_path / "cluster"
        run = subprocess.Popen(["asecli", "campaign", str(path), "--report", str(folder),
                                "--scheduler", address, "--json"], env=env,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        procs.append(run)
        samples = folder / "samples"
        _wait_for(lambda: samples.is_dir() and len(list(samples.glob("*.json"))) >= 3, 120,
                  "the first checkpoints")
        workers[0].send_signal(signal.SIGKILL)
        workers[0].wait(10)
        done_at_kill = len(list(samples.glob("*.json")))
        assert run.poll() is None and done_at_kill < 24   # killed part-way
        stdout, stderr = run.communicate(timeout=240)
        assert run.returncode == 0, stderr
        summary = json.loads(stdout)
        assert summary["ok"] == 24 and summary["computed"] == 24
        assert _table(folder) == _table(reference)
    finally:
        for p in reversed(procs):
            if p.poll() is None:
                p.terminate()
                try:
                    p.wait(10)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait()
