"""The harness stepping interface through the binding (docs/simulation.md: Harness
stepping): outputs by index into a caller's array, recording modes, state blobs as bytes,
set_flight. The numerical checks of these live in tests/cpp/test_sim_realtime.cpp; here
the Python contract: types, errors, and agreement with the name-based calls."""
import math

import numpy as np
import pytest

import asecli
from asecli import _core
from asecli.errors import InvalidInput

TICK = 1.0 / 2500


@pytest.fixture(scope="module")
def m1():
    from conftest import MODELS

    return asecli.load_model(MODELS / "model1.toml")


def _plant(m1, recording=None, delta_deg=0.2):
    o = _core.SimOptions()
    o.loop = _core.Loop.plant
    o.integrator = _core.Integrator.exact
    o.q = 500.0
    o.freeplay.delta = math.radians(delta_deg)
    if recording is not None:
        o.recording = recording
    return o


def _drive(sim, k0, k1):
    i = sim.input_index("current")
    for k in range(k0 + 1, k1 + 1):
        sim.set_input(i, 0.6 * math.sin(0.02 * k))
        sim.advance_to((k + 0.3 * math.sin(k)) * TICK)


def test_outputs_by_index_into_a_caller_array(m1):
    sim = _core.Simulator(m1.engine, _plant(m1))
    sim.prepare()
    _drive(sim, 0, 200)
    names = sim.output_names()
    buf = np.zeros(len(names))
    assert sim.read_outputs(buf) is buf
    by_name = sim.outputs()
    assert [buf[i] for i in range(len(names))] == [by_name[n] for n in names]
    assert sim.output(sim.output_index("alpha")) == by_name["alpha"]
    assert np.array_equal(sim.read_outputs(), buf)
    with pytest.raises(InvalidInput):
        sim.read_outputs(np.zeros(3, dtype=np.float32))  # never a silent converted copy
    with pytest.raises(InvalidInput):
        sim.output_index("nope")
    with pytest.raises(InvalidInput):
        sim.set_input(0, float("nan"))


def test_ring_recording_keeps_the_last_samples(m1):
    full = _core.Simulator(m1.engine, _plant(m1))
    ring = _core.Simulator(m1.engine, _plant(m1, _core.Recording(_core.Recording.Kind.ring, 50)))
    for s in (full, ring):
        for k in range(1, 301):
            s.set_input(2, 0.6 * math.sin(0.02 * k))
            s.advance_to(k * TICK)
    hf, hr = full.history(), ring.history()
    assert len(hf.t) == 301 and len(hr.t) == 50
    assert np.array_equal(hr.t, hf.t[-50:])
    assert np.array_equal(hr.alpha, hf.alpha[-50:])
    none = _core.Simulator(m1.engine, _plant(m1, _core.Recording(_core.Recording.Kind.none)))
    none.advance_to(0.1)
    assert len(none.history().t) == 0


def test_state_blob_is_bytes_and_replays(m1):
    sim = _core.Simulator(m1.engine, _plant(m1))
    sim.prepare()
    _drive(sim, 0, 400)
    blob = sim.save_state()
    assert isinstance(blob, bytes) and blob[:8] == b"ASESIMST"
    _drive(sim, 400, 900)
    first = np.array(sim.history().alpha)
    x1 = np.array(sim.state())
    sim.restore_state(blob)
    _drive(sim, 400, 900)
    assert np.array_equal(np.array(sim.state()), x1)
    assert np.array_equal(np.array(sim.history().alpha), first)
    bad = bytearray(blob)
    bad[len(bad) // 2] ^= 1
    with pytest.raises(InvalidInput, match="checksum"):
        sim.restore_state(bytes(bad))
    with pytest.raises(InvalidInput):
        sim.restore_state(b"not a state")


def test_set_flight_frozen_equals_built_there(m1):
    U = m1.engine.data.flight.resolved_speed
    rho = 0.8
    o = _plant(m1)
    there = _plant(m1)
    there.speed, there.q = U, 0.5 * rho * U * U
    a, b = _core.Simulator(m1.engine, o), _core.Simulator(m1.engine, there)
    a.set_flight(U, rho)
    assert a.speed == U and a.density == pytest.approx(rho, rel=1e-15)
    for s in (a, b):
        for k in range(1, 501):
            s.set_input(2, 0.6 * math.sin(0.02 * k))
            s.advance_to(k * TICK)
    assert np.array_equal(a.history().alpha, b.history().alpha)
    with pytest.raises(InvalidInput):
        a.set_flight(-1.0, 1.0)


def test_schedule_csv_drives_the_run_and_bad_files_exit_2(m1, tmp_path):
    import subprocess
    import sys

    from conftest import MODELS

    from asecli.simulation.simulate import read_schedule, simulate_model

    U = m1.engine.data.flight.resolved_speed
    good = tmp_path / "traj.csv"
    good.write_text(f"t,speed,altitude,mach\n0,{U},0,\n1,{1.2 * U},1000,\n")
    fs = read_schedule(good)
    assert list(fs.t) == [0.0, 1.0] and fs.density[1] == pytest.approx(_core.isa(1000.0).density)
    assert math.isnan(fs.mach[0])
    # Constant schedule = the run built at that condition (bit for bit).
    const = tmp_path / "const.csv"
    const.write_text(f"t,speed,density\n0,{U},0.9\n")
    a = simulate_model(m1, 0.5 * 0.9 * U * U, 0.2, t_end=0.5, speed=U, integrator="exact",
                       sensitivity=False)
    b = simulate_model(m1, None, 0.2, t_end=0.5, integrator="exact", sensitivity=False,
                       schedule=const)
    assert np.array_equal(a.history["alpha"], b.history["alpha"])
    cases = {"t,speed\n0,10\n": "density or altitude",
             f"t,speed,density\n0,{U},1\n0,{U},1\n": "line 3",
             f"t,speed,density\n0,{U},nan\n": "finite",
             f"t,speed,density\n0,{U},x\n": "not a number",
             "t,speed,density\n0,-1,1\n": "speed"}
    for text, needle in cases.items():
        f = tmp_path / "bad.csv"
        f.write_text(text)
        out = subprocess.run([sys.executable, "-m", "asecli", "simulate",
                              str(MODELS / "model1.toml"), "--t-end", "0.1", "--schedule", str(f)],
                             capture_output=True, text=True, timeout=120)
        assert out.returncode == 2, (text, out.stderr)
        assert needle in out.stderr and len(out.stderr.strip().splitlines()) == 1, out.stderr
