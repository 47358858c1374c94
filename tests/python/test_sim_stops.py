"""Travel stops through Python and the CLI (the physics is tested in
tests/cpp/test_sim_stops.cpp): the keyword arguments reach the engine's options, a run
touches the stop and stays within it plus the single-inertia penetration, and bad values
exit 2 with one line."""
import math

import numpy as np
import pytest

from asecli import _core
from asecli.errors import InvalidInput
from asecli.simulation import simulate as S


def test_fin_stop_keywords_reach_the_engine(model1):
    kw = dict(q=500.0, freeplay_deg=0.2, pulse_moment=5.0, t_end=0.5, sensitivity=False)
    free = S.simulate_model(model1, **kw)
    peak_free = np.max(np.abs(free.history["alpha"]))
    stop = 0.5 * math.degrees(peak_free)  # the pulse drives the fin well past it
    r = S.simulate_model(model1, fin_stop_deg=stop, stop_restitution=0.5, **kw)
    # The same run built by hand on the engine's options: bit for bit.
    o = _core.SimOptions()
    o.loop = _core.Loop.aeroelastic
    o.speed = model1.flight().speed
    o.q = 500.0
    o.t_end = 0.5
    o.freeplay.delta = math.radians(0.2)
    o.pulses = [_core.Pulse(0.0, 0.01, 0.0, 5.0)]
    o.stops.fin.limit = math.radians(stop)
    o.stops.fin.restitution = 0.5
    raw = _core.simulate(model1.engine, o)
    assert np.array_equal(r.history["alpha"], np.asarray(raw.alpha))
    modes = np.asarray(r.history["mode"], int)
    assert np.any((modes // 15) % 5 != 0), "the run never touched the stop"
    # Within the stop plus the impact penetration v √(J/k_s) (ε < 1: less), J = I_α,
    # k_s = 100 k_α (the default), v the largest pitch rate of the run.
    st = model1.data.structure
    v = np.max(np.abs(r.history["alpha_dot"]))
    pen = v * math.sqrt(st.I_alpha / (100 * st.k_alpha))
    peak = np.max(np.abs(r.history["alpha"]))
    assert math.radians(stop) < peak <= math.radians(stop) + pen
    assert r.settings["fin_stop_deg"] == stop
    assert "fin_stop_deg" not in free.settings


@pytest.mark.parametrize("kw, what", [({"fin_stop_deg": -1.0}, "fin stop"),
                                      ({"fin_stop_deg": 5.0, "stop_restitution": 0.0},
                                       "restitution"),
                                      ({"fin_stop_deg": 5.0, "stop_stiffness": -1.0},
                                       "stiffness")])
def test_bad_stop_values_are_refused(model1, kw, what):
    with pytest.raises(InvalidInput, match=what):
        S.simulate_model(model1, t_end=0.1, sensitivity=False, **kw)


def test_cli_stops(cli, model1_path, tmp_path):
    ok = cli("simulate", model1_path, "--t-end", "0.2", "--fin-stop-deg", "0.01",
             "--no-sensitivity", "--json")
    assert ok.returncode == 0, ok.stderr
    assert '"fin_stop_deg": 0.01' in ok.stdout
    for args, what in ((["--shaft-stop-deg", "1"], "needs a case"),
                       (["--fin-stop-deg", "0"], "fin stop")):
        bad = cli("simulate", model1_path, "--t-end", "0.2", *args)
        assert bad.returncode == 2, bad.stderr
        lines = bad.stderr.strip().splitlines()
        assert len(lines) == 1 and what in lines[0], bad.stderr
