"""The case runner on Dask: ``asecli case``/``reproduce`` with ``--scheduler`` on an
existing cluster (a real ``dask scheduler`` and ``dask worker`` on 127.0.0.1 started and
stopped here) give the numbers of the local ``--jobs`` run; bad cluster options are
refused with one line, exit 2."""
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from asecli.runner.cluster import WORKER_ENV

from conftest import run_cli

BIN = Path(sys.executable).parent  # the venv's dask scripts


def _numbers(text):
    """A summary without run bookkeeping (timings, cache flags, provenance)."""
    drop = {"time_s", "stages", "wall_seconds", "stats", "provenance"}

    def clean(x):
        if isinstance(x, dict):
            return {k: clean(v) for k, v in x.items() if k not in drop}
        return [clean(v) for v in x] if isinstance(x, list) else x

    return clean(json.loads(text))


@pytest.fixture
def scheduler(tmp_path):
    """The address of a one-worker Dask cluster (scheduler + ``--nthreads 1`` worker,
    BLAS at one thread as the docs tell users) running for the test."""
    from distributed import Client

    info = tmp_path / "scheduler.json"
    env = dict(os.environ, **WORKER_ENV)
    procs = []
    try:
        procs.append(subprocess.Popen(
            [BIN / "dask", "scheduler", "--host", "127.0.0.1", "--port", "0",
             "--no-dashboard", "--scheduler-file", info], env=env,
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        deadline = time.monotonic() + 60
        while not info.is_file() and time.monotonic() < deadline:
            time.sleep(0.2)
        assert info.is_file(), "the scheduler did not start"
        procs.append(subprocess.Popen(
            [BIN / "dask", "worker", "--nthreads", "1", "--nworkers", "1", "--no-dashboard",
             "--scheduler-file", info], env=env,
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        address = json.loads(info.read_text())["address"]
        with Client(address, timeout=30) as c:
            c.wait_for_workers(1, timeout=60)
            assert len(c.scheduler_info()["workers"]) == 1
        yield address
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in reversed(procs):
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()


@pytest.mark.slow
def test_case_on_existing_cluster_equals_local_run(scheduler, tmp_path):
    remote = run_cli("case", "1", "--quick", "--quiet", "--json", "--cache",
                     tmp_path / "remote", "--scheduler", scheduler)
    local = run_cli("case", "1", "--quick", "--quiet", "--json", "--cache",
                    tmp_path / "local", "--jobs", "1")
    assert remote.returncode == 0, remote.stderr
    assert local.returncode == 0, local.stderr
    r, l = json.loads(remote.stdout), json.loads(local.stdout)
    # every stage was computed (not a cache hit) on each side, and found limits
    assert not any(v["cached"] for v in r["stages"].values())
    assert not any(v["cached"] for v in l["stages"].values())
    assert r["analysis"]["q_upper"] is not None
    assert _numbers(remote.stdout) == _numbers(local.stdout)


@pytest.mark.parametrize("args, names", [
    (["case", "1", "--jobs", "2", "--scheduler", "tcp://127.0.0.1:8786"], "--scheduler"),
    (["reproduce", "--jobs", "1", "--scheduler", "tcp://127.0.0.1:8786"], "--scheduler"),
])
def test_jobs_and_scheduler_exclude_each_other(args, names):
    r = run_cli(*args)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and names in lines[0] and "--jobs" in lines[0], r.stderr


def test_unreachable_scheduler_is_one_line_exit_2(tmp_path):
    # port 1 on the loopback: nothing listens there, the connection is refused
    r = run_cli("case", "1", "--quick", "--cache", tmp_path / "c", "--scheduler",
                "tcp://127.0.0.1:1")
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert "cannot reach the Dask scheduler" in lines[-1], r.stderr
    assert "Traceback" not in r.stderr


@pytest.mark.slow
def test_a_stage_warning_is_reported_once_by_the_command(tmp_path):
    # Case 10's Mazelsky-Drischler M 0.5 data carry a warning (Model.warnings): the
    # analysis stage meets it in a worker, the command reports it; the worker prints
    # nothing of its own (no raw "AsecliWarning:" line with a source path).
    # As a user runs it: run_cli's PYTHONWARNINGS=ignore would hide a worker's print.
    env = {k: v for k, v in os.environ.items() if k != "PYTHONWARNINGS"}
    r = subprocess.run(["asecli", "case", "10", "--quick", "--quiet", "--json", "--cache",
                        str(tmp_path / "c")], capture_output=True, text=True, env=env,
                       timeout=300)
    assert r.returncode == 0, r.stderr
    found = json.loads(r.stdout)["warnings"]
    assert [w["code"] for w in found] == ["aero-model"], found
    lines = [x for x in r.stderr.splitlines() if x.strip()]
    assert lines == [f"asecli case: warning: {found[0]['message']}"], r.stderr


def _group(pgid):
    """{pid: parent pid} of the live processes of process group ``pgid``."""
    out = {}
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                fields = (d / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[2]) == pgid and fields[0] != "Z":
                out[int(d.name)] = int(fields[1])
    return out


@pytest.mark.slow
def test_terminal_ctrl_c_reaches_the_workers_too_and_they_stay_quiet(tmp_path):
    """A terminal's Ctrl-C goes to the whole process group, Dask workers included: once
    started they ignore it (the command shuts its cluster down), so stderr holds the one
    line and no process of the group is left."""
    import signal

    env = dict(os.environ, PYTHONWARNINGS="ignore")
    with subprocess.Popen(["asecli", "case", "1", "--quick", "--cache", tmp_path / "c"],
                          stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
                          start_new_session=True) as p:
        assert "design: computing" in p.stderr.readline()

        def computing():
            # a grandchild: the synthesis worker that the design stage's Dask worker
            # started, so that worker is past its start-up
            return any(pp not in (p.pid, os.getpid()) for pp in _group(p.pid).values())

        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not computing():
            time.sleep(0.1)
        assert computing(), "the design stage did not start in a worker"
        os.killpg(p.pid, signal.SIGINT)
        rest = p.stderr.read()
        assert p.wait(timeout=60) == 130
    assert rest.strip().splitlines() == ["asecli case: interrupted"], rest
    deadline = time.monotonic() + 10
    while _group(p.pid) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert _group(p.pid) == {}
