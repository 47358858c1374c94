"""No traceback for any input: oversized runs refused before computing (exit 2 naming the
option and the limit), memory exhaustion and unexpected exceptions as one line (exit 3),
Ctrl-C as one line (exit 130) with the workers stopped and the cache still usable."""
import argparse
import json
import os
import signal
import subprocess
import time
from pathlib import Path

import pytest

from asecli.cli.common import run
from asecli.defaults import MAX_JOBS, MAX_SCAN_POINTS, MAX_SIM_RUNS, SIM_MAX_RECORD_BYTES
from asecli.errors import InvalidInput
from asecli.simulation.simulate import HISTORY_COLUMNS, record_bytes, simulate_model

from conftest import run_cli


def _one_error_line(r, code):
    assert r.returncode == code, (r.returncode, r.stderr)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    return lines[0]


def test_record_size_is_samples_times_signals_times_8_bytes_twice():
    # 10 s at 100 Hz: samples 0, 0.01, ..., 10 s = 1001, each column one double, twice
    assert record_bytes(10.0, 100.0) == 1001 * len(HISTORY_COLUMNS) * 8 * 2


def test_long_simulation_refused_before_computing(model1_path):
    line = _one_error_line(run_cli("simulate", model1_path, "--q", "500", "--freeplay-deg",
                                   "0.2", "--pulse-moment", "1", "--pulse-ms", "10",
                                   "--t-end", "1e6"), 2)
    assert "--t-end" in line and "--output-rate" in line
    assert f"{SIM_MAX_RECORD_BYTES / 1024**3:g} GiB" in line
    with pytest.raises(InvalidInput, match="limit"):
        simulate_model(str(model1_path), 500.0, 0.2, t_end=1e6)


def test_run_just_inside_the_limit_is_not_refused(model1_path):
    # the check must not refuse what fits: a 0.1 s run at a rate putting it near the limit
    rate = SIM_MAX_RECORD_BYTES / (len(HISTORY_COLUMNS) * 16) / 0.1 * 0.5
    from asecli.simulation.simulate import check_record_size

    check_record_size(0.1, rate)
    with pytest.raises(InvalidInput):
        check_record_size(0.1, 2.1 * rate)


@pytest.mark.parametrize("args, needle", [
    (["sweep", "{m}", "--vary", "q", "--start", "0", "--stop", "100", "--points",
      str(MAX_SCAN_POINTS + 1)], str(MAX_SCAN_POINTS)),
    (["envelope", "{m}", "--alt-step", "0.01"], str(MAX_SCAN_POINTS)),
    (["lco", "{m}", "--freeplay-deg", "0.1", "--q-sweep", "0", "100", "1e9"],
     str(MAX_SCAN_POINTS)),
    (["simulate", "{m}", "--lco-sweep", "300", "700", str(MAX_SIM_RUNS)], str(MAX_SIM_RUNS)),
    (["case", "1", "--jobs", str(MAX_JOBS + 1)], str(MAX_JOBS)),
])
def test_unbounded_counts_refused(args, needle, model1_path, tmp_path):
    args = [str(model1_path) if a == "{m}" else a for a in args]
    if args[0] == "case":
        args += ["--cache", str(tmp_path / "c")]
    line = _one_error_line(run_cli(*args), 2)
    assert needle in line
    assert not (tmp_path / "c").exists() or not any((tmp_path / "c").iterdir())


def _args(exc):
    def boom(_):
        raise exc

    return argparse.Namespace(command="demo", func=boom)


@pytest.mark.parametrize("exc, code, needle", [
    (MemoryError("std::bad_alloc"), 3, "out of memory"),
    (KeyError("x"), 3, "internal error: KeyError"),
    (ValueError("plain"), 3, "internal error: ValueError"),
    (KeyboardInterrupt(), 130, "interrupted"),
])
def test_run_maps_every_exception_to_one_line(exc, code, needle, capsys):
    from asecli.cli import interrupt

    interrupt._state["said"] = False  # the interrupt line is written once per process
    assert run(_args(exc)) == code
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("asecli demo: ") and needle in err[0], err
    if code == 3 and "internal" in needle:
        assert "report" in err[0]


def _children(pid):
    """Every descendant pid of ``pid`` (from /proc)."""
    parents = {}
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                stat = (d / "stat").read_text()
            except OSError:
                continue
            parents[int(d.name)] = int(stat.rsplit(")", 1)[1].split()[1])
    out, frontier = set(), {pid}
    while frontier:
        frontier = {p for p, pp in parents.items() if pp in frontier} - out
        out |= frontier
    return out


def _alive(pid):
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.slow
def test_sigint_stops_case_run_cleanly_and_cache_stays_usable(tmp_path):
    cache = tmp_path / "cache"
    env = dict(os.environ, PYTHONWARNINGS="ignore")
    with subprocess.Popen(["asecli", "case", "1", "--quick", "--cache", str(cache)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env) as p:
        first = p.stderr.readline()
        assert "design: computing" in first, first
        # wait until the stage's worker (and its synthesis worker) are running
        deadline = time.monotonic() + 60
        kids = set()
        while time.monotonic() < deadline and len(kids) < 2:
            time.sleep(0.2)
            kids = _children(p.pid)
        assert kids, "no worker process started"
        p.send_signal(signal.SIGINT)
        rest = p.stderr.read()
        assert p.wait(timeout=60) == 130
        assert rest.strip().splitlines() == ["asecli case: interrupted"], rest
    time.sleep(1.0)
    assert [k for k in kids if _alive(k)] == []

    again = run_cli("case", "1", "--quick", "--quiet", "--json", "--cache", cache)
    fresh = run_cli("case", "1", "--quick", "--quiet", "--json", "--cache", tmp_path / "fresh")
    assert again.returncode == 0 and fresh.returncode == 0, again.stderr + fresh.stderr

    def numbers(text):
        """The summary without run bookkeeping (timings, cache flags)."""
        drop = {"time_s", "stages", "wall_seconds", "stats", "provenance"}  # run-specific

        def clean(x):
            if isinstance(x, dict):
                return {k: clean(v) for k, v in x.items() if k not in drop}
            return [clean(v) for v in x] if isinstance(x, list) else x

        return clean(json.loads(text))

    assert numbers(again.stdout) == numbers(fresh.stdout)
