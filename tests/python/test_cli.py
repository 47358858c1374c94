"""The command-line contract of docs/user-guide.md (Command line), run through the installed entry point."""
import json
import subprocess
import sys

import pytest

FLUTTER_KEYS = {"model", "regime", "method", "vary", "speed", "density", "q0", "upper", "lower"}
CROSSING_KEYS = {"q", "delta_q", "speed", "frequency_hz"}


def test_flutter_json_contract(cli, model1_path):
    r = cli("flutter", model1_path, "--json")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert FLUTTER_KEYS <= d.keys()
    assert CROSSING_KEYS <= d["upper"].keys()
    assert d["vary"] == "q" and d["method"] == "mu"
    assert d["upper"]["q"] == pytest.approx(d["q0"] + d["upper"]["delta_q"])
    assert d["range"][0] <= d["q0"] <= d["range"][1]


@pytest.mark.parametrize("method", ["mu", "p", "pk", "k"])
@pytest.mark.parametrize("vary", ["q", "speed"])
def test_flutter_every_method(cli, model1_path, method, vary):
    r = cli("flutter", model1_path, "--method", method, "--vary", vary, "--json")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["upper"] is not None and d["upper"]["frequency_hz"] > 0
    if vary == "speed":  # the density of the model's flight point is kept
        assert d["upper"]["q"] == pytest.approx(0.5 * d["density"] * d["upper"]["speed"] ** 2)


def test_flutter_no_instability_is_null(cli, model1_path):
    r = cli("flutter", model1_path, "--range", "100", "300", "--json")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["upper"] is None


def test_flutter_speed_density_override(cli, model1_path):
    r = cli("flutter", model1_path, "--speed", "20", "--density", "1.225", "--vary", "speed",
            "--method", "p", "--json")
    d = json.loads(r.stdout)
    assert d["speed"] == 20 and d["density"] == 1.225


def test_sweep_plot_csv_json(cli, model1_path, tmp_path):
    png, csv = tmp_path / "s.png", tmp_path / "s.csv"
    r = cli("sweep", model1_path, "--vary", "q", "--start", "0", "--stop", "1000", "--points",
            "201", "--plot", png, "--csv", csv, "--json")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert len(d["values"]) == 201 and d["flutter"] is not None
    assert png.stat().st_size > 10000
    lines = csv.read_text().splitlines()
    assert len(lines) == 202 and lines[0].startswith("q_Pa")


def test_envelope_json_and_plot(cli, model1_path, tmp_path):
    png = tmp_path / "e.png"
    r = cli("envelope", model1_path, "--alt-min", "-10000", "--alt-max", "10000",
            "--alt-step", "5000", "--plot", png, "--json")
    assert r.returncode == 0, r.stderr
    pts = json.loads(r.stdout)["points"]
    assert [p["altitude"] for p in pts] == [-10000, -5000, 0, 5000, 10000]
    assert png.stat().st_size > 10000


def test_lco_json_contract(cli, model1_path):
    r = cli("lco", model1_path, "--q", "500", "--freeplay-deg", "0.2", "--json")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["q"] == 500 and d["freeplay_deg"] == 0.2
    assert d["lco"], "Model 1 has LCOs at 500 Pa"
    for b in d["lco"]:
        assert {"k_eq", "frequency_hz", "amplitude_deg", "pitch_amplitude_deg", "stable"} <= b.keys()
        assert b["amplitude_deg"] > 0.2  # above the freeplay half-width


def test_lco_q_sweep(cli, model1_path, tmp_path):
    png = tmp_path / "a.png"
    r = cli("lco", model1_path, "--q-sweep", "300", "600", "4", "--freeplay-deg", "0.1", "0.2",
            "--plot", png, "--json")
    assert r.returncode == 0, r.stderr
    curves = json.loads(r.stdout)["curves"]
    assert [c["freeplay_deg"] for c in curves] == [0.1, 0.2]
    assert png.exists()


def test_study_writes_report(cli, model1_path, tmp_path):
    out = tmp_path / "study"
    r = cli("study", model1_path, "--out", out, "--quiet")
    assert r.returncode == 0, r.stderr
    for name in ("report.html", "report.md", "summary.json", "sweep_q.png", "sweep_speed.png",
                 "envelope.png", "lco_keq_scan.png", "lco_vs_q.png"):
        assert (out / name).stat().st_size > 0, name
    s = json.loads((out / "summary.json").read_text())
    assert len(s["flutter"]) == 8


def test_help_has_examples(cli):
    assert "examples" in cli("flutter", "--help").stdout
    assert cli("--help").returncode == 0


def test_startup_defers_heavy_imports():
    code = ("import sys, asecli.cli; "
            "print(any(m in sys.modules for m in ('control', 'matplotlib', 'scipy')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.stdout.strip() == "False", out.stderr


BAD = [
    # (description, replacements, expected words in the message)
    ("unknown key", [("x_cg = 0.075", "x_cg = 0.075\nfoo = 1")], ["foo"]),
    ("missing key", [("k_h = 10000.0", "")], ["k_h"]),
    ("wrong type", [("mass = 9.83", 'mass = "heavy"')], ["mass"]),
    ("malformed", [("[structure]", "[structure")], ["malformed"]),
    ("negative mass", [("mass = 9.83 ", "mass = -9.83 ")], ["mass"]),
    ("|a| >= 1", [("a = -0.6 ", "a = -1.2 ")], ["structure.a"]),
    ("mass matrix", [("x_cg = 0.075", "x_cg = 0.2")], ["positive definite"]),
    ("altitude", [("altitude = 800.0", "altitude = 90000.0")], ["altitude"]),
    ("unknown regime", [('regime = "incompressible"', 'regime = "hypersonic"')], ["regime"]),
]


@pytest.mark.parametrize("desc,repl,words", BAD, ids=[b[0] for b in BAD])
def test_bad_model_file(cli, write_model, desc, repl, words):
    r = cli("flutter", write_model(*repl), "--json")
    assert r.returncode == 2
    assert r.stdout == ""
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    for w in words:
        assert w in lines[0]


@pytest.mark.parametrize("args,word", [
    (["--speed", "-5", "--density", "1.2"], "speed"),
    (["--speed", "20", "--density", "-1"], "density"),
    (["--altitude", "60000", "--mach", "0.1"], "altitude"),
    (["--range", "500", "100"], "range"),
    (["--range", "300", "300"], "range"),
    (["--range", "0", "100"], "range"),   # does not contain q0
    (["--altitude", "100"], "--mach"),
])
def test_bad_cli_values(cli, model1_path, args, word):
    r = cli("flutter", model1_path, *args)
    assert r.returncode == 2, r.stdout + r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and word in r.stderr


def test_missing_file(cli, tmp_path):
    r = cli("flutter", tmp_path / "nope.toml")
    assert r.returncode == 2 and "nope.toml" in r.stderr


def test_bad_sweep_and_lco_inputs(cli, model1_path):
    assert cli("sweep", model1_path, "--vary", "q", "--start", "10", "--stop", "5").returncode == 2
    assert cli("sweep", model1_path, "--vary", "speed", "--start", "-1", "--stop", "5").returncode == 2
    assert cli("lco", model1_path, "--q", "500", "--freeplay-deg", "-0.1").returncode == 2
    assert cli("lco", model1_path, "--q", "-5", "--freeplay-deg", "0.1").returncode == 2
    assert cli("flutter", model1_path, "--method", "nope").returncode == 2


def test_compressible_model_without_mach_refused_clearly(cli, tmp_path):
    from conftest import MODELS

    text = (MODELS / "model2.toml").read_text()
    p = tmp_path / "m.toml"
    p.write_text(text.replace("altitude = 800.0", "speed = 170.0").replace(
        "mach = 0.5", "density = 1.1"))
    r = cli("flutter", p)
    assert r.returncode == 2 and "Mach" in r.stderr


def test_numerical_failure_exit_code(monkeypatch, model1_path, capsys):
    import importlib

    from asecli import NumericalError

    from asecli.cli import app as cli

    flutter_module = importlib.import_module("asecli.engine.flutter")

    def boom(*a, **k):
        raise NumericalError("eigenvalue computation did not converge")

    monkeypatch.setattr(flutter_module, "flutter", boom)
    assert cli.main(["flutter", str(model1_path)]) == 3
    err = capsys.readouterr().err
    assert "numerical failure" in err and len(err.strip().splitlines()) == 1


# --- the CLI reports what the library computes ------------------------------------------
def test_flutter_cli_equals_the_api_and_its_text(cli, model1_path, model1):
    import re

    import asecli

    d = json.loads(cli("flutter", model1_path, "--json").stdout)
    api = asecli.flutter(model1, vary="q", method="mu").to_dict()
    assert api["upper"] is not None
    for k in ("q", "delta_q", "speed", "frequency_hz"):
        assert d["upper"][k] == api["upper"][k]
    text = cli("flutter", model1_path).stdout
    m = re.search(r"upper: q = ([\d.]+) Pa .* f = ([\d.]+) Hz", text)
    assert m, text
    assert float(m.group(1)) == pytest.approx(d["upper"]["q"], abs=0.005)
    assert float(m.group(2)) == pytest.approx(d["upper"]["frequency_hz"], abs=5e-5)


def test_sweep_csv_holds_the_json_values(cli, model1_path, tmp_path):
    csv = tmp_path / "s.csv"
    d = json.loads(cli("sweep", model1_path, "--vary", "q", "--start", "0", "--stop", "1000",
                       "--points", "11", "--csv", csv, "--json").stdout)
    rows = [line.split(",") for line in csv.read_text().splitlines()[1:]]
    assert len(rows) == len(d["values"]) == 11
    assert [float(r[0]) for r in rows] == pytest.approx(d["values"], rel=1e-12)


def test_lco_cli_equals_the_api(cli, model1_path, model1):
    import asecli

    d = json.loads(cli("lco", model1_path, "--q", "500", "--freeplay-deg", "0.2",
                       "--json").stdout)
    api = asecli.lco(model1, 500.0, 0.2).to_dict()
    assert api["lco"] and len(d["lco"]) == len(api["lco"])
    for a, b in zip(d["lco"], api["lco"]):
        assert a["amplitude_deg"] == pytest.approx(b["amplitude_deg"], rel=1e-12)
        assert a["frequency_hz"] == pytest.approx(b["frequency_hz"], rel=1e-12)


def test_error_line_keeps_option_dashes(cli, tmp_path):
    r = cli("case", "1", "--jobs", "0", "--cache", tmp_path / "c")
    assert r.returncode == 2 and r.stderr.count("\n") == 1
    assert "--jobs 0" in r.stderr, r.stderr
