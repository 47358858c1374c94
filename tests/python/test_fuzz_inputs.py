"""Property-based tests of every input format asecli reads and of the command line's
numeric options (issue 15): model, case, controller, reference and campaign files mutated
from valid ones (odd values, missing and extra keys, unicode, truncated text) and odd
option values, each run through the command line in this process (a few as real
processes), must give exit 0, 2 or 3, one stderr line on 2/3, NaN-free JSON on 0 and end
in bounded time (helpers and the contract: tests/python/fuzzing.py). A reader that cannot
be reached cheaply through a command (reference, campaign) is also driven directly: it
returns or raises InvalidInput, nothing else."""
import collections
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


def _templates():
    """The cheap commands with numeric options, as ``(command, template)``: ``template(x,
    pick)`` gives the argv, ``x(lo, hi)`` drawing a number and ``pick(good, odd)`` a
    choice. In the valid mode ``x`` draws inside [lo, hi], where the command must succeed,
    and ``pick`` from ``good``; in the odd mode ``x`` draws :data:`NUMBER_TEXT` and
    ``pick`` from both lists."""
    return [
        ("flutter", lambda x, pick: ["flutter", M1, "--range", x(1, 150), x(8000, 20000)]),
        ("flutter", lambda x, pick: ["flutter", M1, "--tolerance", x(1e-6, 1e-2)]),
        ("flutter", lambda x, pick: ["flutter", M1, "--speed", x(5, 100),
                                     "--density", x(0.1, 1.5)]),
        ("flutter", lambda x, pick: ["flutter", M1, "--altitude", x(0, 15000),
                                     "--mach", x(0.01, 0.3)]),
        ("flutter", lambda x, pick: ["flutter", M1, "--vary", "speed", "--range", x(1, 16),
                                     x(30, 100)]),
        ("sweep", lambda x, pick: ["sweep", M1, "--vary", "q", "--start", x(100, 4000),
                                   "--stop", x(8000, 20000), "--points",
                                   pick(["2", "3"], ["0", "1", "-3"]), "--quiet"]),
        ("sweep", lambda x, pick: ["sweep", M1, "--vary", "speed", "--start", x(1, 16),
                                   "--stop", x(30, 100), "--points", "3", "--clearance",
                                   "--margin-speed", x(1, 1.5), "--g-required", x(0, 0.05),
                                   "--quiet"]),
        ("lco", lambda x, pick: ["lco", M1, "--q", x(100, 10000), "--freeplay-deg",
                                 x(0.05, 1), "--quiet"]),
        ("lco", lambda x, pick: ["lco", M1, "--q-sweep", x(100, 4000), x(5000, 10000),
                                 pick(["2"], ["0", "2.5"]), "--freeplay-deg", "0.2",
                                 "--quiet"]),
        ("simulate", lambda x, pick: ["simulate", M1, "--q", x(100, 8000), "--freeplay-deg",
                                      "0.2", "--t-end", "0.05", "--no-sensitivity",
                                      "--quiet"]),
        ("simulate", lambda x, pick: ["simulate", M1, "--q", "300", "--t-end", x(1e-3, 0.05),
                                      "--output-rate", x(100, 5000), "--no-sensitivity",
                                      "--quiet"]),
        ("simulate", lambda x, pick: ["simulate", M1, "--q", "300", "--t-end", "0.05",
                                      "--rtol", x(1e-8, 1e-4), "--atol", x(1e-12, 1e-6),
                                      "--restitution", x(0.01, 1), "--pulse-ms", x(1, 20),
                                      "--no-sensitivity", "--quiet"]),
        ("simulate", lambda x, pick: ["simulate", M1, "--q", "300", "--t-end", "0.05",
                                      "--max-steps",
                                      pick(["100000"], ["0", "-1", "1",
                                                        "9999999999999999999999"]),
                                      "--no-sensitivity", "--quiet"]),
        ("simulate", lambda x, pick: ["simulate", "--case", "1", "--controller",
                                      "{controller}", "--t-end", "0.02", "--seed",
                                      pick(["0", "7"], ["-1", "18446744073709551616"]),
                                      "--noise-lsb", x(0, 1), "--command-deg", x(0.01, 2),
                                      "--command-hz", x(0.5, 20), "--no-sensitivity",
                                      "--quiet"]),
        # Model 1 is incompressible, so --mach is refused here in either mode (the valid
        # paths of matchpoint and envelope are tested on Models 2 and 3 elsewhere).
        ("matchpoint", lambda x, pick: ["matchpoint", M1, "--mach", x(0.05, 0.8)]),
        ("envelope", lambda x, pick: ["envelope", M1, "--alt-min", x(0, 5000), "--alt-max",
                                      x(6000, 15000), "--alt-step",
                                      pick(["5000"], ["nan", "0", "-1", "1e300"]),
                                      "--mach", "0.05"]),
    ]


@st.composite
def option_line(draw, template, valid: bool):
    """One argv of ``template`` (see :func:`_templates`) in the valid or the odd mode."""
    def x(lo, hi):
        return draw(st.floats(min_value=lo, max_value=hi).map(repr) if valid else NUMBER_TEXT)

    def pick(good, odd):
        return draw(st.sampled_from(good if valid else odd + good))

    return template(x, pick) + ["--json"]


def test_numeric_options_keep_the_contract(controller):
    """Every template is run in both modes (so each command's successful and refused
    paths are reached by design, whatever sequence the generator takes): valid options
    must succeed (except where the model refuses --mach), odd ones keep the contract."""
    seen = collections.Counter()
    for command, template in _templates():
        for valid, examples in ((True, 3), (False, 6)):
            def body(argv):
                argv = [a.replace("{controller}", str(controller)) for a in argv]
                code = check_contract(cli(*argv), argv).code
                assert code == 0 or not valid or command in ("matchpoint", "envelope"), argv
                return command, code
            seen.update(explore(option_line(template, valid), examples, body))
    for command in ("flutter", "sweep", "lco", "matchpoint", "envelope", "simulate"):
        assert seen[command, 2], (command, seen)
    for command in ("flutter", "sweep", "lco", "simulate"):
        assert seen[command, 0], (command, seen)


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
