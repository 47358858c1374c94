"""FMI 2.0 co-simulation FMUs (docs/fmu.md), checked by an outside implementation: FMPy's
validator and master algorithm against ``asecli simulate`` (same LCO amplitude and
frequency to 0.1 %, the closed loop's whole history), the binary's dependencies (ldd),
a run where asecli is not importable, and the FMU state against a re-run."""
import json
import os
import subprocess
import sys
import zipfile

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")

STEP = 0.0004           # communication step [s] (2500 Hz, the simulator's output rate)
T_END = 5.0             # long enough for Model 1's LCO to settle (status "lco")
Q, FP = 500.0, 0.2      # the freeplay pulse run of docs/simulation.md


@pytest.fixture(scope="module")
def ae_fmu(tmp_path_factory):
    from conftest import MODELS, run_cli

    out = tmp_path_factory.mktemp("fmu") / "model1.fmu"
    r = run_cli("export-fmu", MODELS / "model1.toml", "--q", Q, "--freeplay-deg", FP, "-o", out)
    assert r.returncode == 0, r.stderr
    return out


@pytest.fixture(scope="module")
def closed(tmp_path_factory):
    """Case 1's reduced H-infinity controller as `asecli synth 1` writes it (the file the
    C++ consumer test also runs)."""
    from conftest import ROOT, run_cli

    k = ROOT / "data" / "controllers" / "case01-K.reduced.json"
    out = tmp_path_factory.mktemp("fmu_cl") / "case1.fmu"
    r = run_cli("export-fmu", "1", "--loop", "closed", "--controller", k, "--freeplay-deg",
                0.05, "-o", out)
    assert r.returncode == 0, r.stderr
    return out, k


def _pulse():
    return np.array([(0.0, 1.0), (0.01, 1.0), (0.01, 0.0), (T_END, 0.0)],
                    dtype=[("time", float), ("M_ext", float)])


def _lco(r, freeplay_deg):
    from asecli.simulation.simulate import _lco_report

    return _lco_report({"t": r["time"], "gap": r["gap"], "alpha": r["alpha"], "h": r["h"]},
                       np.radians(freeplay_deg), 0.25)


def test_validates_and_has_the_simulator_variables(ae_fmu):
    from fmpy.model_description import read_model_description
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(ae_fmu)) == []
    md = read_model_description(str(ae_fmu))
    by = {v.name: v for v in md.modelVariables}
    assert [v.name for v in md.modelVariables if v.causality == "input"] == ["F_ext", "M_ext"]
    outs = [v.name for v in md.modelVariables if v.causality == "output"]
    assert outs[:4] == ["h", "alpha", "theta", "gap"] and "mode" in outs
    for p in ("q", "speed", "altitude", "mach", "freeplay_deg", "restitution", "integrator"):
        assert by[p].causality == "parameter", p
    assert float(by["q"].start) == Q and float(by["freeplay_deg"].start) == FP
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    names = zipfile.ZipFile(ae_fmu).namelist()
    assert {"binaries/linux64/asecli_sim.so", "resources/model.toml",
            "documentation/licenses/FMI2-LICENSE.txt"} <= set(names)


def test_binary_needs_only_the_c_library(ae_fmu, tmp_path):
    so = tmp_path / "asecli_sim.so"
    so.write_bytes(zipfile.ZipFile(ae_fmu).read("binaries/linux64/asecli_sim.so"))
    out = subprocess.run(["ldd", str(so)], capture_output=True, text=True, check=True).stdout
    libs = [line.split()[0] for line in out.splitlines() if line.strip()]
    assert libs, out
    allowed = ("linux-vdso", "libc.so", "libm.so", "ld-linux", "/lib64/ld-linux")
    assert all(lib.startswith(allowed) for lib in libs), out


def test_freeplay_pulse_run_reproduces_asecli_simulate(ae_fmu, cli, model1_path):
    """The FMU under FMPy's master at 0.4 ms steps against ``asecli simulate`` (the same
    LCO metrics of cpp/sim/metrics on both histories)."""
    from fmpy import simulate_fmu

    r = simulate_fmu(str(ae_fmu), stop_time=T_END, output_interval=STEP, step_size=STEP,
                     input=_pulse(), output=["gap", "alpha", "h"])
    ref = cli("simulate", model1_path, "--q", Q, "--freeplay-deg", FP, "--pulse-moment", 1,
              "--pulse-ms", 10, "--t-end", T_END, "--no-sensitivity", "--json")
    assert ref.returncode == 0, ref.stderr
    want = json.loads(ref.stdout)["lco"]
    got = _lco(r, FP)
    assert want["status"] == "lco" and got.status == "lco"
    assert got.amplitude_deg > FP  # a real LCO, beyond the freeplay edge
    assert got.amplitude_deg == pytest.approx(want["amplitude_deg"], rel=1e-3)
    assert got.frequency_hz == pytest.approx(want["frequency_hz"], rel=1e-3)


def test_pivoted_beam_fin_fmu_reproduces_asecli_simulate(cli, tmp_path):
    """A [beam] fin on its shaft (data/models/fin_beam.toml, freeplay at the shaft) as an
    FMU: FMPy's validator accepts it, and under FMPy's master a moment pulse settles into
    the same LCO as ``asecli simulate`` (the stable branch of the DF, near 0.71°, 3.15 Hz)."""
    from conftest import MODELS
    from fmpy import simulate_fmu
    from fmpy.validation import validate_fmu

    model, pulse = MODELS / "fin_beam.toml", 5.0  # [N m] enough to reach the stable LCO
    fmu = tmp_path / "fin_beam.fmu"
    r = cli("export-fmu", model, "--q", Q, "--freeplay-deg", FP, "-o", fmu)
    assert r.returncode == 0, r.stderr
    assert validate_fmu(str(fmu)) == []
    u = np.array([(0.0, 0.0, pulse), (0.01, 0.0, pulse), (0.01, 0.0, 0.0), (T_END, 0.0, 0.0)],
                 dtype=[("time", float), ("F_ext", float), ("M_ext", float)])
    run = simulate_fmu(str(fmu), stop_time=T_END, output_interval=STEP, step_size=STEP,
                       input=u, output=["gap", "alpha", "h"])
    ref = cli("simulate", model, "--q", Q, "--freeplay-deg", FP, "--pulse-moment", pulse,
              "--pulse-ms", 10, "--t-end", T_END, "--no-sensitivity", "--json")
    assert ref.returncode == 0, ref.stderr
    want = json.loads(ref.stdout)["lco"]
    got = _lco(run, FP)
    assert want["status"] == "lco" and got.status == "lco"
    assert got.amplitude_deg > 2 * FP  # the stable LCO, well beyond the freeplay edge
    assert got.amplitude_deg == pytest.approx(want["amplitude_deg"], rel=1e-3)
    assert got.frequency_hz == pytest.approx(want["frequency_hz"], rel=1e-3)


def test_closed_loop_fmu_reproduces_asecli_simulate_case(closed, cli, tmp_path):
    """Case 1 with its controller, 0.05° freeplay, quantised noisy encoder, 1° step: the
    FMU's history equals ``asecli simulate --case 1``'s (same sample instants, noise seed)."""
    from fmpy import simulate_fmu

    fmu, k = closed
    amp, t_end = np.radians(1.0), 3.0
    cmd = np.array([(0.0, amp), (t_end, amp)], dtype=[("time", float), ("command", float)])
    r = simulate_fmu(str(fmu), stop_time=t_end, output_interval=STEP, step_size=STEP,
                     input=cmd, output=["gap", "alpha", "h"])
    csv = tmp_path / "cl.csv"
    ref = cli("simulate", "--case", 1, "--controller", k, "--freeplay-deg", 0.05, "--t-end",
              t_end, "--no-sensitivity", "--json", "--csv", csv)
    assert ref.returncode == 0, ref.stderr
    want = json.loads(ref.stdout)["lco"]
    hist = np.genfromtxt(csv, delimiter=",", names=True)
    assert len(hist) == len(r)
    alpha = np.radians(hist["alpha_deg"])
    assert np.max(np.abs(alpha)) > np.radians(0.9)  # the fin follows the step
    # The CSV holds 8 significant digits.
    assert np.max(np.abs(r["alpha"] - alpha)) < 1e-7 * np.max(np.abs(alpha))
    got = _lco(r, 0.05)
    assert got.amplitude_deg == pytest.approx(want["amplitude_deg"], rel=1e-3)
    assert got.frequency_hz == pytest.approx(want["frequency_hz"], rel=1e-3)


def test_fault_slots_reproduce_asecli_simulate_with_the_same_faults(closed, cli, tmp_path):
    """Case 1's closed-loop FMU with a current loss and an encoder bias set in its fault
    slots (kind codes 6 and 4) equals ``asecli simulate --case 1 --fault ...``: the same
    history, no current over the loss window."""
    from fmpy import simulate_fmu
    from fmpy.model_description import read_model_description

    fmu, k = closed
    by = {v.name: v for v in read_model_description(str(fmu)).modelVariables}
    for n in (1, 2):
        for field in ("kind", "start", "end", "value"):
            assert float(by[f"fault{n}_{field}"].start) == 0.0  # empty slots by default
    amp, t_end = np.radians(1.0), 1.2
    cmd = np.array([(0.0, amp), (t_end, amp)], dtype=[("time", float), ("command", float)])
    r = simulate_fmu(str(fmu), stop_time=t_end, output_interval=STEP, step_size=STEP,
                     input=cmd, output=["alpha", "current"],
                     start_values={"fault1_kind": 6, "fault1_start": 0.5, "fault1_end": 0.8,
                                   "fault2_kind": 4, "fault2_start": 0.2, "fault2_end": 0.6,
                                   "fault2_value": 0.05})
    csv = tmp_path / "faults.csv"
    ref = cli("simulate", "--case", 1, "--controller", k, "--freeplay-deg", 0.05, "--t-end",
              t_end, "--fault", "current_loss:0.5:0.8", "--fault", "bias:0.2:0.6:0.05",
              "--no-sensitivity", "--csv", csv)
    assert ref.returncode == 0, ref.stderr
    hist = np.genfromtxt(csv, delimiter=",", names=True)
    assert len(hist) == len(r)
    alpha = np.radians(hist["alpha_deg"])
    assert np.max(np.abs(r["alpha"] - alpha)) < 1e-7 * np.max(np.abs(alpha))
    lost = (r["time"] > 0.5 + STEP / 2) & (r["time"] < 0.8 - STEP / 2)
    assert lost.sum() > 500 and np.all(r["current"][lost] == 0.0)
    assert np.abs(r["current"][~lost]).max() > 0
    # The same run without the faults differs: the faults acted in both.
    free = simulate_fmu(str(fmu), stop_time=t_end, output_interval=STEP, step_size=STEP,
                        input=cmd, output=["alpha"])
    assert np.max(np.abs(free["alpha"] - r["alpha"])) > 1e-3 * np.max(np.abs(alpha))


def test_bad_fault_slot_fails_initialisation(closed, capfd):
    """An unknown kind code fails the initialisation; the FMU's log names the parameter."""
    from fmpy import simulate_fmu

    with pytest.raises(Exception, match="fmi2ExitInitializationMode"):
        simulate_fmu(str(closed[0]), stop_time=0.01, step_size=STEP,
                     start_values={"fault1_kind": 12})
    assert "fault1_kind = 12: must be an integer 0..9" in capfd.readouterr().out


def test_runs_where_asecli_is_not_installed(ae_fmu, tmp_path):
    """A fresh interpreter that cannot import asecli, in an empty folder, with no
    ASE_DATA_DIR or library path: the FMU runs from its own files."""
    script = (
        "import sys\n"
        "sys.modules['asecli'] = None\n"  # import asecli fails
        "import numpy as np\n"
        "from fmpy import simulate_fmu\n"
        f"r = simulate_fmu({str(ae_fmu)!r}, stop_time=0.2, output_interval={STEP}, "
        f"step_size={STEP}, input=np.array([(0.0, 1.0), (0.01, 1.0), (0.01, 0.0), (0.2, 0.0)], "
        "dtype=[('time', float), ('M_ext', float)]), output=['alpha'])\n"
        "print(float(np.max(np.abs(r['alpha']))))\n")
    env = {k: v for k, v in os.environ.items()
           if k not in ("ASE_DATA_DIR", "LD_LIBRARY_PATH", "PYTHONPATH")}
    env["PYTHONWARNINGS"] = "ignore"
    p = subprocess.run([sys.executable, "-c", script], cwd=tmp_path, env=env,
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    assert float(p.stdout.split()[-1]) > 0


def _instance(path, tmp_path):
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(str(path))
    unzipdir = extract(str(path), unzipdir=str(tmp_path / "x"))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir,
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="t")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    vr = {v.name: v.valueReference for v in md.modelVariables}
    return fmu, vr


def test_fmu_state_restores_the_run_bit_for_bit(ae_fmu, tmp_path):
    from fmpy.fmi1 import FMICallException

    fmu, vr = _instance(ae_fmu, tmp_path)
    t = 0.0

    def run(n):
        nonlocal t
        ys = []
        for _ in range(n):
            fmu.doStep(currentCommunicationPoint=t, communicationStepSize=STEP)
            t += STEP
            ys.append(fmu.getReal([vr["gap"], vr["alpha"]]))
        return ys

    fmu.setReal([vr["M_ext"]], [1.0])
    run(25)
    fmu.setReal([vr["M_ext"]], [0.0])
    run(500)
    state = fmu.getFMUstate()
    blob = fmu.serializeFMUstate(state)
    t_saved = t
    first = run(500)
    # Straight back (the held input is part of the state), then via the serialised bytes.
    fmu.setFMUstate(state)
    t = t_saved
    assert run(500) == first
    restored = fmu.deSerializeFMUstate(blob)
    fmu.setFMUstate(restored)
    t = t_saved
    assert run(500) == first
    bad = bytearray(blob)
    bad[len(bad) // 2] ^= 0x5A
    corrupt = fmu.deSerializeFMUstate(bytes(bad))
    with pytest.raises(FMICallException):
        fmu.setFMUstate(corrupt)
    # FMI 2.0: after the error, a stored state is the way on.
    fmu.setFMUstate(state)
    t = t_saved
    assert run(500) == first
    for s in (state, restored, corrupt):
        fmu.freeFMUstate(s)
    fmu.terminate()
    fmu.freeInstance()


@pytest.mark.parametrize("args, expect", [
    (("--loop", "closed"), "--controller"),
    (("--loop", "aeroelastic", "--controller", "K.json"), "--loop closed"),
    (("--restitution", "2"), "restitution"),
    (("--freeplay-deg", "-1"), "freeplay_deg"),
])
def test_cli_bad_input_exit_2(cli, model1_path, tmp_path, args, expect):
    r = cli("export-fmu", model1_path, *args, "-o", tmp_path / "x.fmu")
    assert r.returncode == 2, r.stderr
    assert expect in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "x.fmu").exists()


def test_cli_refuses_a_clamped_wing_naming_its_file(cli, tmp_path):
    """A clamped [beam] (a wing) has no shaft for the freeplay: exit 2, one line naming the
    user's model file (not the FMU's scratch copy), no file written."""
    from conftest import MODELS

    wing = MODELS / "goland_wing.toml"
    r = cli("export-fmu", wing, "-o", tmp_path / "x.fmu")
    assert r.returncode == 2, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert str(wing) in r.stderr and "asecli-fmu-" not in r.stderr and "shaft" in r.stderr
    assert not (tmp_path / "x.fmu").exists()


def test_cli_refuses_a_name_without_fmu_suffix(cli, model1_path, tmp_path):
    r = cli("export-fmu", model1_path, "-o", tmp_path / "x.zip")
    assert r.returncode == 2 and ".fmu" in r.stderr


def test_travel_stop_parameters_reach_the_simulator(ae_fmu, model1):
    """The fin stop set as an FMU parameter under FMPy against ``simulate_model`` with the
    same stop: the same pitch history to 0.1 % of its peak (the FMU's criterion above; the
    FMU reinitialises CVODE every step, and atol 1e-10 rad is ~1e-4 of these angles), on
    the stop."""
    from fmpy import simulate_fmu
    from fmpy.model_description import read_model_description

    from asecli.simulation.simulate import simulate_model

    by = {v.name: v for v in read_model_description(str(ae_fmu)).modelVariables}
    for p in ("fin_stop_deg", "shaft_stop_deg", "stop_stiffness", "stop_restitution"):
        assert by[p].causality == "parameter", p
    assert float(by["fin_stop_deg"].start) == 0.0  # no stop unless set
    stop, t_end = 0.1, 1.0
    r = simulate_fmu(str(ae_fmu), stop_time=t_end, output_interval=STEP, step_size=STEP,
                     input=_pulse(), output=["alpha", "mode"],
                     start_values={"fin_stop_deg": stop, "stop_restitution": 0.7})
    ref = simulate_model(model1, q=Q, freeplay_deg=FP, pulse_moment=1.0, pulse_ms=10,
                         t_end=t_end, fin_stop_deg=stop, stop_restitution=0.7,
                         sensitivity=False)
    a_ref = np.asarray(ref.history["alpha"])
    n = min(len(r["alpha"]), len(a_ref))
    assert n > 2000
    assert np.any((np.asarray(r["mode"], int) // 15) % 5 != 0), "never on the stop"
    assert np.max(np.abs(r["alpha"][:n] - a_ref[:n])) < 1e-3 * np.max(np.abs(a_ref))
