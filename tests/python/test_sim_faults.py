"""Faults through Python and the CLI (the physics is tested against hand-derived and
independent expectations in tests/cpp/test_sim_faults.cpp): the CLI form parses to the
engine's SI fault, the keyword reaches the engine (current 0 over a current loss, the
reading frozen over a stuck sensor, true α + bias over a bias), and bad values or
unsupported runs exit 2 with one line naming the option."""
import json
import math

import numpy as np
import pytest

from asecli.errors import InvalidInput
from asecli.simulation import simulate as S
from asecli.simulation.faults import FaultSpec, fault_specs, parse_fault

RATE = 2500.0  # output rate = the case controller's sample rate: reading k = sample at t[k-1]


@pytest.mark.parametrize("text, kind, start, end, value, si", [
    ("current_loss:0.5", "current_loss", 0.5, math.inf, 0.0, 0.0),
    ("stuck:0.2:0.4", "stuck", 0.2, 0.4, 0.0, 0.0),
    ("bias:0.5:0.1", "bias", 0.5, math.inf, 0.1, math.radians(0.1)),
    ("noise_burst:1:inf:0.02", "noise_burst", 1.0, math.inf, 0.02, math.radians(0.02)),
    ("torque_constant:1:2:0.7", "torque_constant", 1.0, 2.0, 0.7, 0.7),
    ("hold:0:1:0.004", "hold", 0.0, 1.0, 0.004, 0.004),
])
def test_cli_form_parses_to_the_engine_fault(text, kind, start, end, value, si):
    f = parse_fault(text)
    assert (f.kind, f.start, f.end, f.value) == (kind, start, end, value)
    e = f.to_engine()
    assert (e.name, e.start, e.end, e.value) == (kind, start, end, si)
    assert parse_fault(f.label()) == f
    assert fault_specs([text, f, {"kind": kind, "start": start, "end": end, "value": value}]) \
        == [f, f, f]


@pytest.mark.parametrize("text, what", [
    ("bias:0.5", "VALUE: bias [deg]"), ("current_loss:1:2:3", "current_loss:START[:END]"),
    ("jam:1", "must be one of"), ("hold:0:0", "period"), ("stuck:2:1", "after start"),
    ("dropout:-1", "start"), ("stuck:x", "numbers"), ("noise_burst:0:1:-2", "must be >= 0"),
    ("bias:0:1:nan", "not a number"), ("bias:0:1:inf", "finite")])
def test_bad_fault_forms_are_refused(text, what):
    with pytest.raises(InvalidInput, match=what.replace("[", r"\[").replace("]", r"\]")):
        parse_fault(text)


def test_fault_keywords_reach_the_engine(case1):
    case, K = case1
    kw = dict(q=0.0, t_end=0.5, command="step", command_deg=1.0, quantise=False,
              noise_lsb=0.0, sensitivity=False, bandwidth=False, integrator="exact")
    r = S.simulate_case(case, K, faults=["current_loss:0.2:0.3", "stuck:0.1:0.15",
                                         "bias:0.35:0.4:0.1"], **kw)
    assert r.completed, r.message
    h = r.history
    k = lambda t: int(round(t * RATE))  # noqa: E731
    cur, sen, alpha = h["current"], h["sensor"], h["alpha"]
    # Current loss: no current over (0.2, 0.3] (the outputs are left limits), some before.
    assert np.all(cur[k(0.2) + 1:k(0.3) + 1] == 0.0)
    assert np.abs(cur[k(0.2)]) > 0 and np.abs(cur[k(0.3) + 2]) > 0
    # Stuck sensor: the first reading of the window (the sample at 0.1 s) held to the bit.
    assert np.all(sen[k(0.1) + 1:k(0.15) + 1] == alpha[k(0.1)])
    assert np.ptp(alpha[k(0.1):k(0.15)]) > 0  # the fin moved meanwhile
    # Bias: true α (no quantiser, no noise) + 0.1° in radians over the window.
    i = np.arange(k(0.35) + 1, k(0.4) + 1)
    assert np.array_equal(sen[i], alpha[i - 1] + math.radians(0.1))
    assert np.array_equal(sen[k(0.4) + 2:], alpha[k(0.4) + 1:-1])
    assert [f["kind"] for f in r.settings["faults"]] == ["current_loss", "stuck", "bias"]
    assert r.settings["faults"][2]["value_unit"] == "bias [deg]"
    free = S.simulate_case(case, K, **kw)
    assert "faults" not in free.settings
    assert np.array_equal(free.history["alpha"][:k(0.1) + 1], alpha[:k(0.1) + 1])


def test_cli_faults(cli, controller_file, model1_path):
    ok = cli("simulate", "--case", 1, "--controller", controller_file, "--q", 0, "--t-end",
             0.3, "--integrator", "exact", "--fault", "jammed_shaft:0.1:0.2", "--fault",
             "torque_constant:0.2:0.5", "--no-sensitivity", "--json")
    assert ok.returncode == 0, ok.stderr
    d = json.loads(ok.stdout)
    assert [f["kind"] for f in d["settings"]["faults"]] == ["jammed_shaft", "torque_constant"]
    for target, args, what in (
            (["--case", 1, "--controller", controller_file], ["--fault", "bias:0.5"], "--fault"),
            (["--case", 1, "--controller", controller_file], ["--fault", "stuck:1:0.5"],
             "--fault"),
            ([model1_path], ["--fault", "current_loss:0.1"], "needs a case"),
            (["--case", 1, "--controller", controller_file],
             ["--fault", "stuck:0.1", "--lco-sweep", "0", "10", "2"], "--lco-sweep")):
        bad = cli("simulate", *target, "--t-end", 0.2, *args)
        assert bad.returncode == 2, bad.stderr
        lines = bad.stderr.strip().splitlines()
        assert len(lines) == 1 and what in lines[0], bad.stderr


def test_faultspec_checks_on_construction():
    with pytest.raises(InvalidInput, match="kind must be one of"):
        FaultSpec("stuck_sensor", 0.0)
    with pytest.raises(InvalidInput, match="takes no value"):
        FaultSpec("jammed_shaft", 0.0, value=1.0)
    with pytest.raises(InvalidInput, match="not a number"):
        FaultSpec("stuck", "0")
