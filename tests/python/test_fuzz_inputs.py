"""Property-based tests of every input format asecli reads and of the command line's
numeric options (issue 15): model, case, controller, reference and campaign files mutated
from valid ones (odd values, missing and extra keys, unicode, truncated text) and odd
option values, each run through the command line in this process (a few as real
processes), must give exit 0, 2 or 3, one stderr line on 2/3, NaN-free JSON on 0 and end
in bounded time (helpers and the contract: tests/python/fuzzing.py). A reader that cannot
be reached cheaply through a command (reference, campaign) is also driven directly: it
returns or raises InvalidInput, nothing else."""
import json
import tomllib

import pytest
from hypothesis import strategies as st

from asecli.errors import InvalidInput
from conftest import MODELS, ROOT, run_cli
from fuzzing import check_contract, cli, explore, mangled_text, mutated, toml_text

CASES = ROOT / "data" / "cases"
MODEL1 = tomllib.loads((MODELS / "model1.toml").read_text())
MODEL3 = tomllib.loads((MODELS / "model3.toml").read_text())


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    return tmp_path_factory.mktemp("fuzz")


def _write(folder, name, text):
    p = folder / name
    p.write_text(text, encoding="utf-8", errors="surrogatepass")
    return p


# ------------------------------------------------------------------ model files

def _flutter(folder, *options):
    def run(data):
        path = _write(folder, "model.toml", data if isinstance(data, str) else toml_text(data))
        return check_contract(cli("flutter", path, *options, "--json"), ["flutter", path]).code
    return run


def test_mutated_model_files_keep_the_contract(folder):
    seen = explore(mutated(MODEL1), 60, _flutter(folder))
    assert seen[0] and seen[2], seen


def test_mutated_compressible_model_files_keep_the_contract(folder):
    """Model 3 (compressible, Mach 1.2): the mutations reach the aero selection."""
    seen = explore(mutated(MODEL3), 15, _flutter(folder, "--method", "p"))
    assert seen[0] and seen[2], seen


def test_mangled_model_text_keeps_the_contract(folder):
    seen = explore(mangled_text((MODELS / "model1.toml").read_text()), 30,
                   _flutter(folder, "--method", "p"))
    assert seen[0] and seen[2], seen


# ------------------------------------------------------------------ case files

def _case_data():
    data = tomllib.loads((CASES / "case01.toml").read_text())
    data["model"]["file"] = str(MODELS / "model1.toml")  # the copy lives elsewhere
    return data


CASE1 = _case_data()


def test_mutated_case_files_load_or_are_refused(folder):
    from asecli.io.cases import load_case

    def body(data):
        path = _write(folder, "case.toml", toml_text(data))
        try:
            case = load_case(path)
        except InvalidInput:
            return "refused"
        assert case.design.q > 0 and case.weights
        return "loaded"

    seen = explore(mutated(CASE1, protect={("model", "file")}), 25, body)
    assert seen["loaded"] and seen["refused"], seen


@pytest.fixture(scope="module")
def controller(folder):
    """A one-state controller file with the ASE loop's signals (a stable, small gain)."""
    import control as ct

    from asecli.io.controller import make_controller

    K = make_controller(ct.ss([[-50.0]], [[1.0, -1.0]], [[0.1]], [[0.0, 0.0]], name="K",
                              inputs=["theta_cmd", "alpha_meas"], outputs=["u"]),
                        input_units={"theta_cmd": "rad", "alpha_meas": "rad"},
                        output_units={"u": "A"})
    return K.save(folder / "K.json")


def _simulate_case(case, controller):
    return ["simulate", "--case", case, "--controller", controller, "--t-end", "0.02",
            "--no-sensitivity", "--json", "--quiet"]


def test_mutated_case_files_keep_the_contract(folder, controller):
    def body(data):
        argv = _simulate_case(_write(folder, "case.toml", toml_text(data)), controller)
        return check_contract(cli(*argv), argv).code

    seen = explore(mutated(CASE1, protect={("model", "file")}), 25, body)
    assert seen[0] and seen[2], seen


# ------------------------------------------------------------------ controller files

def test_mutated_controller_files_keep_the_contract(folder, controller):
    base = json.loads(controller.read_text())

    def body(text):
        argv = _simulate_case("1", _write(folder, "K-mutated.json", text))
        return check_contract(cli(*argv), argv).code

    seen = explore(st.one_of(mutated(base).map(lambda d: json.dumps(d, allow_nan=True)),
                             mangled_text(controller.read_text())), 50, body)
    assert seen[0] and seen[2], seen


# ------------------------------------------------------------------ reference files

REFERENCE = {"tolerance": 0.02, "source": "fuzz",
             "cases": {"1": {"analysis.q_upper": 9500.0,
                             "analysis.f_upper_hz": {"value": 6.3, "tolerance": 0.05},
                             "design.reduced_states": {"value": 14, "absolute": 0},
                             "settings.quick": True}}}
SUMMARY = {"case": 1, "analysis": {"q_upper": 9400.0, "f_upper_hz": float("nan")},
           "design": {"reduced_states": 14}, "settings": {"quick": "yes"}}


def test_mutated_reference_files_load_or_are_refused_and_compare(folder):
    from asecli.io.reference import compare, load_reference

    def body(kind_text):
        kind, text = kind_text
        path = _write(folder, f"reference.{kind}", text)
        try:
            ref = load_reference(path)
        except InvalidInput:
            return "refused"
        rows = compare(SUMMARY, ref)["rows"]
        assert all(r["status"] in ("ok", "DISAGREES", "missing") for r in rows)
        return "loaded"

    seen = explore(st.one_of(mutated(REFERENCE).map(lambda d: ("toml", toml_text(d))),
                             mutated(REFERENCE).map(lambda d: ("json", json.dumps(d))),
                             mangled_text(toml_text(REFERENCE)).map(lambda t: ("toml", t))),
                   80, body)
    assert seen["loaded"] and seen["refused"], seen


# ------------------------------------------------------------------ campaign files

def _campaign_data(name):
    data = tomllib.loads((ROOT / "examples" / "campaign" / name).read_text())
    data["base"]["model"] = str(MODELS / "model1.toml")
    return data


CAMPAIGNS = [_campaign_data("model1-dispersion.toml"),
             _campaign_data("model1-grid-envelope.toml")]


def test_mutated_campaign_files_load_or_are_refused(folder):
    from asecli.campaign.spec import load_campaign

    def body(data):
        path = _write(folder, "campaign.toml", toml_text(data))
        try:
            c = load_campaign(path)
        except InvalidInput:
            return "refused"
        assert c.samples >= 1 and c.analyses
        return "loaded"

    seen = explore(st.one_of(*(mutated(c, protect={("base", "model")}) for c in CAMPAIGNS)),
                   80, body)
    assert seen["loaded"] and seen["refused"], seen


# ------------------------------------------------------------------ numeric options

NUMBER_TEXT = st.one_of(
    st.sampled_from(["nan", "inf", "-inf", "0", "-0", "1e-300", "1e300", "-1", "1e-9",
                     "5e-324", "1e308"]),
    st.floats(min_value=-1e4, max_value=1e4).map(repr))
M1 = str(MODELS / "model1.toml")


@st.composite
def option_lines(draw):
    """A cheap command with one to three of its numeric options set to odd values."""
    x = lambda: draw(NUMBER_TEXT)  # noqa: E731
    command = draw(st.sampled_from([
        lambda: ["flutter", M1, "--range", x(), x()],
        lambda: ["flutter", M1, "--tolerance", x()],
        lambda: ["flutter", M1, "--speed", x(), "--density", x()],
        lambda: ["flutter", M1, "--altitude", x(), "--mach", x()],
        lambda: ["flutter", M1, "--vary", "speed", "--range", x(), x()],
        lambda: ["sweep", M1, "--vary", "q", "--start", x(), "--stop", x(), "--points",
                 draw(st.sampled_from(["0", "1", "2", "-3", "3"])), "--quiet"],
        lambda: ["sweep", M1, "--vary", "speed", "--start", x(), "--stop", x(), "--points",
                 "3", "--clearance", "--margin-speed", x(), "--g-required", x(), "--quiet"],
        lambda: ["lco", M1, "--q", x(), "--freeplay-deg", x(), "--quiet"],
        lambda: ["lco", M1, "--q-sweep", x(), x(), draw(st.sampled_from(["0", "2", "2.5"])),
                 "--freeplay-deg", "0.2", "--quiet"],
        lambda: ["matchpoint", M1, "--mach", x()],
        lambda: ["envelope", M1, "--alt-min", x(), "--alt-max", x(), "--alt-step",
                 draw(st.sampled_from(["nan", "0", "-1", "5000", "1e300"])), "--mach", "0.05"],
        lambda: ["simulate", M1, "--q", x(), "--freeplay-deg", "0.2", "--t-end", "0.05",
                 "--no-sensitivity", "--quiet"],
        lambda: ["simulate", M1, "--q", "300", "--t-end", x(), "--output-rate", x(),
                 "--no-sensitivity", "--quiet"],
        lambda: ["simulate", M1, "--q", "300", "--t-end", "0.05", "--rtol", x(), "--atol", x(),
                 "--restitution", x(), "--pulse-ms", x(), "--no-sensitivity", "--quiet"],
        lambda: ["simulate", M1, "--q", "300", "--t-end", "0.05", "--max-steps",
                 draw(st.sampled_from(["0", "-1", "1", "9999999999999999999999"])),
                 "--no-sensitivity", "--quiet"],
        lambda: ["simulate", "--case", "1", "--controller", "{controller}", "--t-end", "0.02",
                 "--seed", draw(st.sampled_from(["-1", "0", "18446744073709551616"])),
                 "--noise-lsb", x(), "--command-deg", x(), "--command-hz", x(),
                 "--no-sensitivity", "--quiet"],
    ]))
    return command() + ["--json"]


def test_numeric_options_keep_the_contract(controller):
    def body(argv):
        argv = [a.replace("{controller}", str(controller)) for a in argv]
        return argv[0], check_contract(cli(*argv), argv).code

    seen = explore(option_lines(), 120, body)
    for command in ("flutter", "sweep", "lco", "matchpoint", "envelope", "simulate"):
        assert seen[command, 2], (command, seen)
    assert sum(n for (_, code), n in seen.items() if code == 0) >= 10, seen


# ------------------------------------------------------------------ real processes

@pytest.mark.parametrize("args", [
    ["flutter", "{model}", "--json"],
    ["flutter", M1, "--speed", "nan", "--density", "1.2", "--json"],
    ["simulate", "--case", "{case}", "--controller", "{controller}", "--t-end", "0.02"],
    ["sweep", M1, "--vary", "q", "--start", "0", "--stop", "inf", "--points", "3"],
])
def test_real_process_gives_one_line_and_exit_2(folder, controller, args):
    """The in-process contract holds for the installed entry point too: a bad model
    file (binary junk), a NaN option, a case file with invalid UTF-8, an infinite range."""
    model = folder / "junk-model.toml"
    model.write_bytes(b"\x00\xff[structure]\nk_h = \xc3\x28\n")
    case = folder / "junk-case.toml"
    case.write_bytes((CASES / "case01.toml").read_bytes().replace(b"hinf", b"h\xffinf"))
    argv = [a.format(model=model, case=case, controller=controller) for a in args]
    r = run_cli(*argv)
    assert r.returncode == 2, (argv, r.returncode, r.stderr)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    assert lines[0].startswith(f"asecli {argv[0]}: error: "), lines[0]
