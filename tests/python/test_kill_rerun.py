"""Crash safety of ``asecli case``: two runs of one case on one cache directory at once
both finish with the same summary and leave only valid entries; kill -9 at seeded random
times, then a rerun, gives exactly the summary of an uninterrupted run.

Cost: the two concurrent runs compute every stage (case 1, quick grid) and are the
uninterrupted reference. The kills then run on a copy of their cache without the last stage
(simulations), so that each killed run is short while still crossing every phase where the
runner touches the cache: loading and checking entries, starting the cluster, computing and
storing a stage, printing the summary. The killed runs share their cache (each rerun
resumes what the killed one left), put back to that copy whenever a run finished before
its kill."""
import json
import os
import random
import shutil
import signal
import subprocess
import time

import pytest

from asecli.runner.cache import verified_files

KILL_REPEATS = 20
AFTER_STORE_EVERY = 4   # every 4th kill waits for the last stage to be stored
SEED = 15
KILLED_COMMANDS = (("case", "1", "--quick"),)
CONCURRENT_RUNS = 2
# Bookkeeping of a run, not results: timings (at any depth: a stage's own computing
# time), cache hits and the command line typed.
BOOKKEEPING = {"time_s", "stages", "provenance"}


def _strip(x):
    if isinstance(x, dict):
        return {k: _strip(v) for k, v in x.items() if k not in BOOKKEEPING}
    return [_strip(v) for v in x] if isinstance(x, list) else x


def _results(summary_text):
    s = json.loads(summary_text)
    assert s["analysis"]["q_upper"] is not None    # a real result, not an empty summary
    return _strip(s)


def _cmd(cache, *extra):
    return ["asecli", *KILLED_COMMANDS[0], "--quiet", "--json", "--cache", str(cache), *extra]


def _env():
    return dict(os.environ, PYTHONWARNINGS="ignore")


def _run(cache, *extra):
    p = subprocess.run(_cmd(cache, *extra), capture_output=True, text=True, env=_env(),
                       timeout=600)
    assert p.returncode == 0, p.stderr
    return p.stdout


def _entries(cache):
    return sorted(p for stage in cache.iterdir() if stage.is_dir()
                  for p in stage.iterdir())


def _assert_all_valid(cache):
    """Every entry passes its manifest; no temporary or discarded directory is left
    visible as an entry (they start with a dot and are never loaded)."""
    for e in _entries(cache):
        if not e.name.startswith("."):
            verified_files(e)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """Uninterrupted runs: :data:`CONCURRENT_RUNS` runs of the case started at once on one
    empty cache directory (alternately with one worker and one BLAS thread, and with two
    of each); returns (their summaries, the cache)."""
    cache = tmp_path_factory.mktemp("ref") / "cache"
    extra = [(), ("--jobs", "2")]
    envs = [_env(), dict(_env(), OMP_NUM_THREADS="2", OPENBLAS_NUM_THREADS="2")]
    procs = [subprocess.Popen(_cmd(cache, *extra[i % 2]), stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True, env=envs[i % 2])
             for i in range(CONCURRENT_RUNS)]
    outs = [p.communicate(timeout=900) for p in procs]
    for p, (_, err) in zip(procs, outs):
        assert p.returncode == 0, err
    return [out for out, _ in outs], cache


def test_concurrent_runs_on_one_cache_agree_and_leave_valid_entries(reference):
    """Both concurrent runs succeed with the same results; the cache holds one valid entry
    per stage and nothing else visible."""
    outs, cache = reference
    assert len(outs) == CONCURRENT_RUNS >= 2
    first = _results(outs[0])
    assert all(_results(o) == first for o in outs[1:])
    names = sorted(e.parent.name for e in _entries(cache) if not e.name.startswith("."))
    assert names == ["aero_error", "analysis", "design", "simulations"]
    _assert_all_valid(cache)


def test_kill_9_at_random_times_then_rerun_gives_the_uninterrupted_summary(reference,
                                                                          tmp_path):
    outs, ref_cache = reference
    want = _results(outs[0])
    partial = tmp_path / "partial"
    shutil.copytree(ref_cache, partial)
    sims = partial / "simulations"
    assert sims.is_dir() and len(list(sims.iterdir())) == 1
    shutil.rmtree(sims)
    # the length of the run the kills interrupt
    probe = tmp_path / "probe"
    shutil.copytree(partial, probe)
    t0 = time.monotonic()
    assert _results(_run(probe)) == want
    span = time.monotonic() - t0

    rng = random.Random(SEED)
    cache = tmp_path / "cache"
    shutil.copytree(partial, cache)
    kills, stages_at_kill = 0, []

    def stored(c):
        sims = c / "simulations"
        return sims.is_dir() and any(not e.name.startswith(".") for e in sims.iterdir())

    while kills < KILL_REPEATS:
        p = subprocess.Popen(_cmd(cache), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             text=True, env=_env(), start_new_session=True)
        try:
            if kills % AFTER_STORE_EVERY == AFTER_STORE_EVERY - 1:
                # the phase after the last store (summary, exit), whose length a timed
                # kill would only hit by chance on a loaded machine: kill once it begins
                while not stored(cache) and p.poll() is None:
                    time.sleep(0.005)
                out, err = p.communicate(timeout=rng.uniform(0.0, 0.2))
            else:
                out, err = p.communicate(timeout=rng.uniform(0.0, span))
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)   # the command and its workers, mid-flight
            p.communicate()
            kills += 1
            sims = cache / "simulations"
            stages_at_kill.append(len([e for e in sims.iterdir() if not e.name.startswith(".")]
                                      if sims.is_dir() else []))
            _assert_all_valid(cache)
            continue
        assert p.returncode == 0, err
        assert _results(out) == want
        shutil.rmtree(cache)
        shutil.copytree(partial, cache)
    # the kills fell both before and after the last stage was stored
    assert 0 in stages_at_kill and len(set(stages_at_kill)) > 1, stages_at_kill
    assert _results(_run(cache)) == want
    _assert_all_valid(cache)
