"""Regression tests of the defects the fuzzing found (docs/reliability.md, Fuzzing): each is
the minimal input that failed, now refused with exit 2 and one line naming the file and the
key. Also replays the coverage-guided fuzzer's seed corpus and every crash it found
(tests/fuzz/corpus/model, tests/fuzz/crashes/model) through the engine's model parser."""
import json
import math
from pathlib import Path

import pytest

from asecli import _core
from asecli.errors import InvalidInput
from conftest import MODELS, ROOT
from fuzzing import check_contract, cli

CASES = ROOT / "data" / "cases"
FUZZ = ROOT / "tests" / "fuzz"
HUGE = "1" + "0" * 400          # a TOML/JSON integer no float holds


@pytest.fixture
def controller_data(tmp_path):
    """A valid controller file's JSON: a one-state controller with the loop's signals."""
    import control as ct

    from asecli.io.controller import make_controller

    K = make_controller(ct.ss([[-50.0]], [[1.0, -1.0]], [[0.1]], [[0.0, 0.0]], name="K",
                              inputs=["theta_cmd", "alpha_meas"], outputs=["u"]))
    return json.loads(K.save(tmp_path / "K.json").read_text())


def _simulate_case(case, controller):
    return ["simulate", "--case", case, "--controller", controller, "--t-end", "0.02",
            "--no-sensitivity", "--json", "--quiet"]


def _refused(argv, *needles):
    """Run ``argv``: exit 2, one line, naming every needle."""
    r = check_contract(cli(*argv), argv)
    assert r.code == 2, (argv, r.code, r.err)
    for n in needles:
        assert n in r.err, (n, r.err)
    return r.err


# ------------------------------------------------------------- controller files
# Each was an internal error (TypeError, ValueError) or a "numerical failure" (exit 3)
# before the loader checked the type of every key.

@pytest.mark.parametrize("edit, needle", [
    (lambda d: d.update(name=0), "name = 0"),
    (lambda d: d["discrete"].update(sample_rate_hz=0), "discrete.sample_rate_hz = 0"),
    (lambda d: d["discrete"].update(sample_rate_hz="x"), "discrete.sample_rate_hz = 'x'"),
    (lambda d: d.update(inputs=3), "inputs must be a list"),
    (lambda d: d.update(provenance=[1]), "provenance must be a JSON object"),
    (lambda d: d["inputs"][0].update(unit=7), "inputs[].unit"),
    (lambda d: d.update(states=[1]), "states must be a list of state names"),
])
def test_controller_file_with_a_wrong_type_is_refused(tmp_path, controller_data, edit, needle):
    edit(controller_data)
    path = tmp_path / "K-bad.json"
    path.write_text(json.dumps(controller_data))
    _refused(_simulate_case("1", path), str(path), needle)


def test_controller_matrix_with_an_integer_beyond_float_range_is_refused(tmp_path,
                                                                         controller_data):
    # was "numerical failure: int too large to convert to float" (exit 3)
    path = tmp_path / "K-huge.json"
    path.write_text(json.dumps(controller_data).replace('"A": [[-50.0]]', f'"A": [[{HUGE}]]'))
    _refused(_simulate_case("1", path), "continuous.A must be a finite 1x1 matrix")


# ------------------------------------------------------------- case files

def _case_text():
    return (CASES / "case01.toml").read_text().replace(
        'file = "../models/model1.toml"', f'file = "{MODELS / "model1.toml"}"')


def test_case_file_with_an_integer_beyond_float_range_is_refused(tmp_path):
    # was "numerical failure: int too large to convert to float" (exit 3)
    case = tmp_path / "case.toml"
    case.write_text(_case_text().replace("zeta = 0.707", f"zeta = {HUGE}"))
    with pytest.raises(InvalidInput, match=r"reference\.zeta = 1000.*must be a finite number"):
        from asecli.io.cases import load_case

        load_case(case)


def test_case_file_that_is_not_utf8_is_refused(tmp_path):
    # was an internal error (UnicodeDecodeError)
    case = tmp_path / "case.toml"
    case.write_bytes(_case_text().encode().replace(b"hinf", b"h\xffinf"))
    (tmp_path / "K.json").write_text("{}")
    _refused(_simulate_case(case, tmp_path / "K.json"), str(case), "malformed TOML")


# ------------------------------------------------------------- reference files

def test_reference_file_that_is_not_utf8_is_refused(tmp_path):
    # was an uncaught UnicodeDecodeError (an internal error of case/reproduce --reference)
    from asecli.io.reference import load_reference

    path = tmp_path / "reference.toml"
    path.write_bytes(b"tolerance = 0.02\n\xff")
    with pytest.raises(InvalidInput, match="not valid TOML"):
        load_reference(path)


def test_reference_tolerance_beyond_float_range_is_refused(tmp_path):
    # was an uncaught OverflowError
    from asecli.io.reference import load_reference

    path = tmp_path / "reference.toml"
    path.write_text(f'tolerance = {HUGE}\n[cases.1]\n"analysis.q_upper" = 1.0\n')
    with pytest.raises(InvalidInput, match=r"tolerance = 1000.*must be a finite number >= 0"):
        load_reference(path)


# ------------------------------------------------------------- campaign files

def test_campaign_number_beyond_float_range_is_refused(tmp_path):
    # was an uncaught OverflowError (exit 3, "numerical failure")
    text = (ROOT / "examples" / "campaign" / "model1-dispersion.toml").read_text().replace(
        "../../data/models/model1.toml", str(MODELS / "model1.toml"))
    assert "q = 500.0" in text
    path = tmp_path / "campaign.toml"
    path.write_text(text.replace("q = 500.0", f"q = {HUGE}"))
    _refused(["campaign", path, "--report", tmp_path / "report"], str(path),
             "flight.q = 1000")
    assert not (tmp_path / "report").exists()


# ------------------------------------------------------------- the model parser corpus

def _fuzz_inputs():
    seeds = sorted((FUZZ / "corpus" / "model").iterdir())
    crashes = sorted((FUZZ / "crashes" / "model").glob("*"))
    return seeds + crashes


def test_the_fuzz_seed_corpus_is_there_and_has_accepted_and_refused_files():
    seeds = sorted((FUZZ / "corpus" / "model").iterdir())
    assert len(seeds) >= 10
    accepted = 0
    for p in seeds:
        try:
            _core.parse_model_data(p.read_bytes(), p.name)
            accepted += 1
        except InvalidInput:
            pass
    assert 0 < accepted < len(seeds)


@pytest.mark.parametrize("path", _fuzz_inputs(), ids=lambda p: p.name)
def test_fuzz_inputs_parse_or_are_refused_and_accepted_models_are_finite(path):
    """What tests/fuzz/fuzz_model_parser.cpp checks, through the bindings: the parser
    refuses with InvalidInput or gives a model whose state space is finite."""
    from asecli.engine.model import Model

    try:  # bytes, as the fuzzer passes them (pybind11 takes bytes for a std::string)
        data = _core.parse_model_data(path.read_bytes(), path.name)
        model = Model(data)
    except InvalidInput:
        return
    f = model.flight()
    ss = model.engine.state_space(f.speed, f.density)
    assert all(math.isfinite(x) for m in (ss.A, ss.B, ss.C, ss.D) for x in m.flat)


# ------------------------------------------------------------- numeric options

@pytest.mark.parametrize("option, value", [("--max-steps", "9999999999999999999999"),
                                           ("--max-steps", "0")])
def test_simulate_integer_option_beyond_the_engine_range_is_refused(option, value):
    # --max-steps 1e22 was an internal error (pybind11's TypeError for a C long)
    argv = ["simulate", str(MODELS / "model1.toml"), "--q", "300", "--t-end", "0.02", option,
            value, "--no-sensitivity", "--json", "--quiet"]
    _refused(argv, f"max_steps = {value}: must be an integer in [1, {2**63 - 1}]")


def test_simulate_seed_beyond_64_bits_is_refused(tmp_path, controller_data):
    # was an internal error (pybind11's TypeError for a std::uint64_t)
    path = tmp_path / "K.json"
    path.write_text(json.dumps(controller_data))
    argv = _simulate_case("1", path) + ["--seed", str(2**64)]
    _refused(argv, f"seed = {2**64}: must be an integer in [0, {2**64 - 1}]")


@pytest.mark.parametrize("options", [["--t-end", "1e-300"],
                                     ["--t-end", "5e-324", "--output-rate", "1e300"]])
def test_simulate_end_time_below_the_output_grid_ends(options):
    # looped forever: the engine snaps a target onto its output grid, so an end within
    # 1e-12 s of t = 0 became 0 and the run loop never reached t_end (cpp/sim simulate)
    import os
    import subprocess

    argv = ["simulate", str(MODELS / "model1.toml"), "--q", "300", *options,
            "--no-sensitivity", "--json", "--quiet"]
    r = subprocess.run(["asecli", *argv], capture_output=True, text=True, timeout=120,
                       env=dict(os.environ, PYTHONWARNINGS="ignore"))
    assert r.returncode in (0, 2, 3), (r.returncode, r.stderr)
    if r.returncode == 0:
        json.loads(r.stdout)
    else:
        assert len(r.stderr.strip().splitlines()) == 1, r.stderr


# ------------------------------------------------------------- numeric options (2026-12-23)
# Found when the option fuzzing was made to draw valid and odd values by design; each
# gave exit 3 ("numerical failure") on what is bad input, or on a valid one.

M1 = str(MODELS / "model1.toml")


@pytest.mark.parametrize("options, needle", [
    # 0.5 ρ V² beyond the float range: Python's float power raised OverflowError
    (["--speed", "1e300", "--density", "1e300"], "no finite dynamic pressure"),
    (["--altitude", "1e-300", "--mach", "1e300"], "no finite dynamic pressure"),
])
def test_flight_point_without_a_finite_dynamic_pressure_is_refused(options, needle):
    _refused(["flutter", M1, *options, "--json"], needle)


def test_simulate_record_beyond_the_float_range_is_refused():
    # math.floor(inf) in the memory estimate: "cannot convert float infinity to integer"
    _refused(["simulate", M1, "--q", "300", "--t-end", "1e300", "--output-rate", "1e300",
              "--no-sensitivity", "--json", "--quiet"], "inf samples", "--t-end")


def test_simulate_rtol_below_what_cvode_can_meet_is_refused():
    # CVODE stopped at its first step with CV_TOO_MUCH_ACC
    _refused(["simulate", M1, "--q", "300", "--t-end", "0.05", "--rtol", "4e-139",
              "--no-sensitivity", "--json", "--quiet"], "cvode.rtol = 4e-139", "[1e-14, 1)")


def test_flutter_tolerance_below_the_float_spacing_converges():
    # Brent's step floor lacked zbrent's 2 eps |b| term: a tolerance below the spacing of
    # doubles at the root cycled to "root refinement did not converge in 200 iterations".
    # Now the root is refined to machine precision: the same crossing as the default
    # tolerance (0.01 Pa) within that tolerance.
    fine, coarse = (json.loads(check_contract(cli(*argv), argv).out)["upper"]
                    for argv in (["flutter", M1, "--tolerance", "1e-300", "--json"],
                                 ["flutter", M1, "--json"]))
    assert fine is not None and coarse is not None
    assert abs(fine["q"] - coarse["q"]) <= 0.01, (fine, coarse)
