"""Controllers into flight software (docs/controller-export.md): ``asecli export-controller``
writes C99 that compiles warning-free under -std=c99 -pedantic (and clean under ASan/UBSan),
and, driven by the input record of a closed-loop ``simulate`` run, reproduces the current
the library's discrete controller commanded in that run: to 1e-12 in double, within the
derived bound of :func:`asecli.codegen.float32_error_bound` in single. The bound itself is
checked against float32 runs of synthetic controllers; the C++ controller-file reader
returns bit for bit what the Python reader gives the simulator."""
from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
FIXTURE = ROOT / "data" / "controllers" / "case01-K.reduced.json"
CC = shutil.which("cc") or shutil.which("gcc")
STRICT = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic"]
SANITIZE = ["-g", "-fsanitize=address,undefined", "-fno-sanitize-recover=all"]

DRIVER = r"""
#include <stdio.h>
#include "{name}.h"
/* argv[1]: K x N_INPUTS doubles; argv[2]: K x N_OUTPUTS doubles, one step per row. */
int main(int argc, char **argv)
{{
    {name}_state s;
    double u[{P}_N_INPUTS], y[{P}_N_OUTPUTS];
    FILE *in, *out;
    if (argc != 3 || !(in = fopen(argv[1], "rb")) || !(out = fopen(argv[2], "wb"))) return 2;
    {name}_init(&s);
    while (fread(u, sizeof u, 1, in) == 1) {{
        {name}_step(&s, u, y);
        if (fwrite(y, sizeof y, 1, out) != 1) return 3;
    }}
    fclose(in);
    return fclose(out) == 0 ? 0 : 3;
}}
"""


def compile_and_run(export, inputs, tmp_path, flags=()):
    """Build the exported controller with a driver and step it through ``inputs``."""
    assert CC is not None, "no C compiler (cc) on PATH"
    drv = tmp_path / f"drive_{export.name}.c"
    drv.write_text(DRIVER.format(name=export.name, P=export.name.upper()))
    exe = tmp_path / f"drive_{export.name}"
    r = subprocess.run([CC, *STRICT, *flags, "-I", str(export.header.parent), str(export.source),
                        str(drv), "-o", str(exe)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert r.stderr == "", r.stderr  # no warning at all (the flags make them errors anyway)
    u_file, y_file = tmp_path / "u.bin", tmp_path / "y.bin"
    np.ascontiguousarray(inputs, dtype="<f8").tofile(u_file)
    r = subprocess.run([str(exe), str(u_file), str(y_file)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return np.fromfile(y_file, dtype="<f8").reshape(len(inputs), len(export.outputs))


@pytest.fixture(scope="module")
def recorded():
    """A closed-loop run of case 1 with the fixture controller: 10 s at 2500 Hz, 2 Hz sine
    command, freeplay, the quantised encoder with ±1 LSB noise, no torque saturation (so
    the recorded current is the controller's output itself). Returns (inputs in the
    file's order, the current the library's controller commanded)."""
    from asecli.io.controller import load_controller
    from asecli.simulation.simulate import simulate_case

    K = load_controller(FIXTURE)
    r = simulate_case(1, K, freeplay_deg=0.05, t_end=10.0, command="sine", command_hz=2.0,
                      command_deg=1.0, saturate=False, integrator="exact", bandwidth=False,
                      sensitivity=False)
    assert r.completed
    h = r.history
    # Each row holds the left limits at its instant: row k+1 carries the command and the
    # sensor sample taken at t_k and the current computed from them (docs/simulation.md).
    signals = {"theta_cmd": h["command"], "alpha_meas": h["sensor"]}
    assert K.inputs == ["theta_cmd", "alpha_meas"]
    u = np.column_stack([np.asarray(signals[s])[1:] for s in K.inputs])
    y = np.asarray(h["current"])[1:, None]
    assert len(u) == 25000
    assert len(np.unique(u[:, 1])) > 50       # the encoder really moved through many LSBs
    assert np.abs(y).max() > 0.1              # a controller that really acts [A]
    return u, y


def test_double_precision_equals_the_library_controller(recorded, tmp_path):
    from asecli.codegen import export_controller_c

    u, y_lib = recorded
    e = export_controller_c(FIXTURE, tmp_path / "out")
    y = compile_and_run(e, u, tmp_path, SANITIZE)
    err = np.abs(y - y_lib).max() / np.abs(y_lib).max()
    assert err <= 1e-12, err


def test_single_precision_within_its_derived_bound(recorded, tmp_path):
    from asecli.codegen import export_controller_c, float32_error_bound

    u, y_lib = recorded
    e = export_controller_c(FIXTURE, tmp_path / "out", name="K32", precision="single")
    assert "static const float K32_A[14][14]" in e.source.read_text()
    y = compile_and_run(e, u, tmp_path)
    err = np.abs(y - y_lib).max(axis=0)
    bound = float32_error_bound(FIXTURE, u)
    assert err[0] > 1e-9 * np.abs(y_lib).max()   # float really ran (not a double build)
    assert np.all(err <= bound), (err, bound)
    # A bound of use to an engineer: below 1 % of the largest commanded current.
    assert bound[0] < 1e-2 * np.abs(y_lib).max(), bound


def _float32_run(A, B, C, D, U):
    """The single-precision controller in NumPy float32 (any order of summation satisfies
    the rounding model of the bound)."""
    A, B, C, D = (M.astype(np.float32) for M in (A, B, C, D))
    x = np.zeros(A.shape[0], np.float32)
    Y = np.empty((len(U), C.shape[0]))
    for k, uk in enumerate(U.astype(np.float32)):
        Y[k] = C @ x + D @ uk
        x = A @ x + B @ uk
    return Y


def _double_run(A, B, C, D, U):
    x = np.zeros(A.shape[0])
    Y = np.empty((len(U), C.shape[0]))
    for k, uk in enumerate(U):
        Y[k] = C @ x + D @ uk
        x = A @ x + B @ uk
    return Y


@pytest.mark.parametrize("pole", [0.5, 0.99, 0.9995])
def test_float32_bound_holds_for_synthetic_controllers(pole):
    """Random well-scaled controllers with a slowest pole at ``pole`` (the accumulation
    grows as 1/(1 − pole)), random inputs: the float32 error stays within the bound."""
    import control as ct

    from asecli.codegen import float32_error_bound
    from asecli.io.controller import make_controller

    rng = np.random.default_rng(7)
    n = 6
    Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    Ad = Q @ np.diag(np.linspace(0.2, pole, n)) @ Q.T
    # The continuous controller whose Tustin discretisation is Ad at 2500 Hz.
    dt = 1 / 2500
    Ac = 2 / dt * (Ad - np.eye(n)) @ np.linalg.inv(Ad + np.eye(n))
    Kc = ct.ss(Ac, rng.standard_normal((n, 2)), 30 * rng.standard_normal((1, n)),
               rng.standard_normal((1, 2)), inputs=["theta_cmd", "alpha_meas"], outputs=["u"],
               name="K")
    K = make_controller(Kc)
    A, B, C, D = (np.asarray(getattr(K.discrete, k)) for k in "ABCD")
    U = 0.02 * rng.uniform(-1, 1, (4000, 2))
    err = np.abs(_float32_run(A, B, C, D, U) - _double_run(A, B, C, D, U)).max(axis=0)
    bound = float32_error_bound(K, U)
    assert err[0] > 0
    assert np.all(err <= bound), (err, bound)


def test_header_documents_the_interface_and_compiles_as_cpp(tmp_path):
    from asecli.codegen import export_controller_c

    e = export_controller_c(FIXTURE, tmp_path, name="pitch_ctrl")
    h = e.header.read_text()
    assert e.header.name == "pitch_ctrl.h" and e.source.name == "pitch_ctrl.c"
    assert e.sample_time == 1 / 2500
    for text in ("#define PITCH_CTRL_SAMPLE_TIME 0.0004  /* [s] */",
                 "#define PITCH_CTRL_N_STATES 14", "#define PITCH_CTRL_N_INPUTS 2",
                 "#define PITCH_CTRL_IN_THETA_CMD 0", "#define PITCH_CTRL_IN_ALPHA_MEAS 1",
                 "#define PITCH_CTRL_OUT_U 0", "u[0]  theta_cmd   [rad]",
                 "u[1]  alpha_meas  [rad]", "y[0]  u  [A]",
                 "void pitch_ctrl_init(pitch_ctrl_state *s);",
                 "void pitch_ctrl_step(pitch_ctrl_state *s, const double u[], double y[]);"):
        assert text in h, text
    src = e.source.read_text()
    # No globals but const coefficients, nothing allocated, no library called.
    assert src.count("static const double") == 4
    for word in ("malloc", "free(", "#include <"):
        assert word not in src
    cxx = shutil.which("g++") or shutil.which("c++")
    tu = tmp_path / "use.cpp"
    tu.write_text('#include "pitch_ctrl.h"\nint main() { pitch_ctrl_state s; pitch_ctrl_init(&s); '
                  "return 0; }\n")
    obj = subprocess.run([CC, *STRICT, "-c", str(e.source), "-o", str(tmp_path / "k.o")],
                         capture_output=True, text=True)
    assert obj.returncode == 0, obj.stderr
    r = subprocess.run([cxx, "-std=c++17", "-Wall", "-Wextra", "-Werror", "-I", str(tmp_path),
                        str(tu), str(tmp_path / "k.o"), "-o", str(tmp_path / "use")],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr  # extern "C": links from C++


def test_stateless_controller(tmp_path):
    """A static gain (no states): valid C99 without zero-length arrays, y = D u."""
    import control as ct

    from asecli.codegen import export_controller_c
    from asecli.io.controller import make_controller

    K = make_controller(ct.ss([], [], [], [[2.0, -3.0]], 0, inputs=["theta_cmd", "alpha_meas"],
                              outputs=["u"], name="P"))
    e = export_controller_c(K, tmp_path / "out")
    assert e.name == "P" and e.states == 0
    u = np.array([[0.1, 0.2], [-1.0, 0.5], [0.0, 0.0]])
    y = compile_and_run(e, u, tmp_path, SANITIZE)
    np.testing.assert_array_equal(y[:, 0], 2.0 * u[:, 0] - 3.0 * u[:, 1])


def test_cli(cli, tmp_path):
    out = tmp_path / "fsw"
    r = cli("export-controller", FIXTURE, "--lang", "c", "--out", out, "--precision", "single",
            "--json")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["name"] == "case01_K_reduced" and d["precision"] == "single"
    assert d["sample_rate_hz"] == 2500.0 and d["states"] == 14
    assert [s["name"] for s in d["inputs"]] == ["theta_cmd", "alpha_meas"]
    assert (out / "case01_K_reduced.h").is_file() and (out / "case01_K_reduced.c").is_file()
    assert str(FIXTURE.resolve()) in d["provenance"]["inputs"]


def _exit_code(argv):
    """The command line run in this process (the installed entry point is test_cli's)."""
    from asecli.cli.app import main

    try:
        return main([str(a) for a in argv])
    except SystemExit as e:  # argparse's own refusals
        return e.code


@pytest.mark.parametrize("args, message", [
    (["--name", "int"], "name 'int': must be a C identifier"),
    (["--name", "_K"], "must be a C identifier"),
    (["--name", "a-b"], "must be a C identifier"),
    (["--lang", "rust"], "invalid choice: 'rust'"),
])
def test_cli_refuses_bad_options(capsys, tmp_path, args, message):
    lang = [] if "--lang" in args else ["--lang", "c"]
    assert _exit_code(["export-controller", FIXTURE, *lang, *args, "--out", tmp_path]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1, err


def test_cli_refuses_a_bad_controller_file(capsys, tmp_path):
    bad = tmp_path / "K.json"
    d = json.loads(FIXTURE.read_text())
    d["discrete"]["A"][0][0] += 1e-3  # one half edited by hand
    bad.write_text(json.dumps(d))
    assert _exit_code(["export-controller", bad, "--lang", "c", "--out", tmp_path / "out"]) == 2
    assert "discrete.A is not the Tustin discretisation" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_cpp_reader_matches_the_python_reader():
    """ase::sim::load_controller (C++, nlohmann-json) against asecli.io.controller and
    engine_controller (Python, python-control): the same matrices bit for bit, the same
    engine signal names and sample time, both halves."""
    from asecli import _core
    from asecli.io.controller import load_controller
    from asecli.simulation.simulate import engine_controller

    K = load_controller(FIXTURE)
    for form, discrete in ((_core.ControllerForm.discrete, True),
                           (_core.ControllerForm.continuous, False)):
        cpp = _core.load_controller(str(FIXTURE), form)
        py = engine_controller(K, discrete=discrete)
        for key in "ABCD":
            a, b = np.asarray(getattr(cpp, key)), np.asarray(getattr(py, key))
            assert a.shape == b.shape and a.size > 0
            np.testing.assert_array_equal(a, b)
        assert cpp.sample_time == py.sample_time == (1 / 2500 if discrete else 0.0)
        assert cpp.inputs == py.inputs == ["command", "alpha_meas"]
        assert cpp.outputs == py.outputs == ["current"]
    with pytest.raises(_core.InvalidInput, match="no such controller file"):
        _core.load_controller(str(FIXTURE.parent / "missing.json"))
