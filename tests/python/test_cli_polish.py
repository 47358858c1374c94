"""Command-line polish through the installed entry point: one-line parser errors,
--version, help text and defaults on every option, provenance in JSON and reports,
report-folder markers (--force), default outputs under out/, readable reprs."""
import argparse
import hashlib
import json
import shutil
import subprocess
from pathlib import Path

import pytest

from conftest import MODELS, ROOT


def _bundled(number):
    """The bundled case file a case number names, and the model file it names, as the
    installed package holds them (its own copy of data/ in a regular install)."""
    from asecli.io.cases import bundled_case

    case = bundled_case(number).resolve()
    return case, (case.parent.parent / "models" / "model1.toml").resolve()

REPORT_MARKER = ".asecli-report.json"
PROVENANCE_KEYS = {"asecli_version", "git_commit", "command", "inputs"}


def sha256(path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


# --- parser -----------------------------------------------------------------------------

def test_bare_asecli_is_one_line_without_a_doubled_prefix(cli):
    r = cli()
    assert r.returncode == 2
    assert r.stderr == "asecli: error: the following arguments are required: command\n"
    r = cli("flutter")
    assert r.returncode == 2
    assert r.stderr.startswith("asecli flutter: error: ") and r.stderr.count("\n") == 1


def test_version_prints_the_package_version_and_the_checked_out_commit(cli):
    import asecli
    from asecli.report.provenance import git_commit

    r = cli("--version")
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith(f"asecli {asecli.__version__}")
    git = shutil.which("git")
    in_tree = Path(asecli.__file__).resolve().parent == (ROOT / "python" / "asecli").resolve()
    if not in_tree:
        # A regular (non-editable) install is not a checkout: no commit to report.
        assert git_commit() is None and r.stdout.strip() == f"asecli {asecli.__version__}"
        return
    if not (ROOT / ".git").exists() or git is None:
        assert git_commit() is None or git_commit() in r.stdout
        return
    # Independent: git itself, against the reader that does not run git.
    head = subprocess.run([git, "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True,
                          text=True)
    assert head.returncode == 0, head.stderr
    assert git_commit() == head.stdout.strip()
    assert r.stdout.strip() == f"asecli {asecli.__version__} (git {head.stdout.strip()})"


def _subcommands():
    from asecli.cli.app import build_parser

    p = build_parser()
    sub = next(a for a in p._actions if isinstance(a, argparse._SubParsersAction))
    assert len(sub.choices) >= 12  # the walk found the commands
    return sub.choices


def test_every_option_of_every_command_has_help_and_shows_its_default():
    undocumented, hidden_default = [], []
    for name, parser in _subcommands().items():
        help_text = " ".join(parser.format_help().split())
        for action in parser._actions:
            if isinstance(action, argparse._HelpAction):
                continue
            label = f"{name} {'/'.join(action.option_strings) or action.dest}"
            if not (action.help or "").strip():
                undocumented.append(label)
            d = action.default
            if not action.option_strings or d is None or d is False:
                continue  # positionals, optional values without a default, unset flags
            shown = (" ".join(f"{x:g}" if isinstance(x, float) else str(x) for x in d)
                     if isinstance(d, (list, tuple))
                     else f"{d:g}" if isinstance(d, float) else str(d))
            entry = " ".join(parser._get_formatter()._format_action(action).split())
            if "default" not in entry or shown not in entry or entry not in help_text:
                hidden_default.append(f"{label} ({shown!r})")
    assert not undocumented, undocumented
    assert not hidden_default, hidden_default


# --- provenance -------------------------------------------------------------------------

def test_json_result_carries_provenance_of_its_inputs(cli):
    import asecli

    model = MODELS / "model1.toml"
    r = cli("flutter", model, "--json")
    assert r.returncode == 0, r.stderr
    p = json.loads(r.stdout)["provenance"]
    assert p.keys() == PROVENANCE_KEYS
    assert p["asecli_version"] == asecli.__version__
    assert p["command"] == ["asecli", "flutter", str(model), "--json"]
    assert p["inputs"] == {str(model.resolve()): sha256(model)}


def test_a_case_number_names_the_bundled_case_file_and_its_model():
    from asecli.cli.common import input_files

    a = argparse.Namespace(case="1", controller=None)
    files = {Path(f).resolve() for f in input_files(a)}
    assert files == set(_bundled(1))
    assert input_files(argparse.Namespace(case="14")) == []  # left to the command to refuse
    a = argparse.Namespace(command="reproduce", cases=[4, 10], reference=None)
    assert {Path(f).name for f in input_files(a)} == {"case04.toml", "case10.toml",
                                                     "model1.toml", "model2.toml"}


def test_provenance_stays_outside_the_cache_fingerprint():
    from asecli.runner.cache import computing_modules

    modules = computing_modules()
    assert Path("runner/cache.py") in modules  # the listing is not empty
    assert Path("report/provenance.py") not in modules


def test_study_defaults_under_out_with_provenance_and_marker(cli, tmp_path):
    model = MODELS / "model1.toml"
    r = cli("study", model, "--quiet", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    out = tmp_path / "out" / "model1"
    assert (out / "report.html").is_file()
    p = json.loads((out / "summary.json").read_text())["provenance"]
    assert p["inputs"] == {str(model.resolve()): sha256(model)}
    md = (out / "report.md").read_text()
    assert "## Provenance" in md and sha256(model) in md
    marker = json.loads((out / REPORT_MARKER).read_text())
    assert marker["command"] == "study" and marker["input"] == str(model.resolve())


# --- report folders ---------------------------------------------------------------------

def test_a_refused_input_leaves_no_report_folder(cli, tmp_path):
    r = cli("study", tmp_path / "none.toml", "--quiet", cwd=tmp_path)
    assert r.returncode == 2 and "none.toml" in r.stderr
    assert not (tmp_path / "out").exists()


def _marked(folder, command, input_path):
    folder.mkdir(parents=True)
    (folder / "report.md").write_text("# someone else's report\n")
    (folder / REPORT_MARKER).write_text(json.dumps({"command": command,
                                                    "input": str(Path(input_path).resolve())}))
    return folder


def test_report_folder_of_another_command_is_refused_before_computing(cli, tmp_path):
    case01 = ROOT / "data/cases/case01.toml"
    folder = _marked(tmp_path / "case01", "case", case01)
    r = cli("analyze", "1", "--controller", tmp_path / "none.json", "--report", folder)
    assert r.returncode == 2 and r.stderr.count("\n") == 1
    assert str(folder) in r.stderr and "--force" in r.stderr and "asecli case" in r.stderr
    # A different input is another report too, for the same command.
    r = cli("case", "2", "--report", folder, "--jobs", "0")
    assert r.returncode == 2 and str(folder) in r.stderr and "--force" in r.stderr
    # A folder holding a report without a marker is refused.
    bare = tmp_path / "bare"
    bare.mkdir()
    (bare / "report.md").write_text("# old\n")
    r = cli("study", MODELS / "model1.toml", "--out", bare, "--quiet")
    assert r.returncode == 2 and str(bare) in r.stderr and "--force" in r.stderr


def test_same_command_and_input_reuses_its_folder_and_force_takes_another(cli, tmp_path):
    case01, _ = _bundled(1)
    folder = _marked(tmp_path / "r", "analyze", case01)
    # Same command and case: past the folder check, to the missing controller.
    r = cli("analyze", "1", "--controller", tmp_path / "none.json", "--report", folder)
    assert r.returncode == 2 and "none.json" in r.stderr and "--force" not in r.stderr
    # case's --force (recompute every stage) also allows the overwrite: past the folder
    # check to the refused --jobs, and the folder is now case's.
    r = cli("case", "1", "--report", folder, "--jobs", "0")
    assert r.returncode == 2 and "--force" in r.stderr
    r = cli("case", "1", "--report", folder, "--jobs", "0", "--force")
    assert r.returncode == 2 and "--jobs" in r.stderr and str(folder) not in r.stderr
    assert json.loads((folder / REPORT_MARKER).read_text())["command"] == "case"
    # analyze's own --force.
    r = cli("analyze", "1", "--controller", tmp_path / "none.json", "--report", folder,
            "--force")
    assert r.returncode == 2 and "none.json" in r.stderr
    assert json.loads((folder / REPORT_MARKER).read_text())["command"] == "analyze"


def test_force_help_says_what_it_allows(cli):
    for command in ("case", "reproduce"):
        text = " ".join(cli(command, "--help").stdout.split())
        assert "recompute every stage" in text and "another command's report" in text
    for command in ("analyze", "study", "qstudy"):
        assert "another command's report" in " ".join(cli(command, "--help").stdout.split())


@pytest.mark.slow
def test_synth_without_out_writes_under_out(cli, tmp_path):
    r = cli("synth", "1", "--quiet", "--json", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    assert s["files"] == ["out/case01/K.json", "out/case01/K.reduced.json"]
    assert sorted(p.name for p in (tmp_path / "out" / "case01").iterdir()) == [
        "K.json", "K.reduced.json"]
    assert [p.name for p in tmp_path.iterdir()] == ["out"]
    case01, model1 = _bundled(1)
    assert s["provenance"]["inputs"] == {str(case01): sha256(case01),
                                         str(model1): sha256(model1)}


# --- readable objects -------------------------------------------------------------------

def test_model_case_and_controller_print_as_summaries():
    import control as ct

    import asecli
    from asecli.io.cases import as_case
    from asecli.io.controller import make_controller

    m = asecli.load_model(MODELS / "model1.toml")
    text = str(m)
    assert text == repr(m) and " at 0x" not in text
    s, c = m.data.structure, m.flight()
    for part in ("model1", "incompressible", f"{s.k_alpha:g} N m/rad", f"{s.k_h:g} N/m",
                 f"{s.I_alpha:g} kg m²", f"{s.b:g} m", f"q = {c.q:.4g} Pa",
                 f"U = {c.speed:.4g} m/s", "20 % chord",
                 f"{m.state_space().nstates} states", m.aero.description):
        assert part in text, part
    case = as_case(1)
    text = str(case)
    assert " at 0x" not in text and "Case 1:" in text and "q-method" in text
    assert f"q = {case.design.q:.4g} Pa" in text and str(case.model_path) in text
    K = make_controller(ct.ss([[-1.0]], [[1.0, 0.0]], [[2.0]], [[0.0, 0.0]], name="K",
                              inputs=["e", "alpha"], outputs=["i_cmd"]),
                        input_units={"e": "rad", "alpha": "rad"}, output_units={"i_cmd": "A"})
    text = str(K)
    assert " at 0x" not in text and ": 1 state\n" in text and "alpha [rad]" in text
    assert "i_cmd [A]" in text and "Hz" in text


@pytest.mark.slow
def test_case_report_has_provenance_and_the_cache_has_none(cli, tmp_path):
    import asecli

    report, cache = tmp_path / "report", tmp_path / "cache"
    args = ("case", "1", "--quick", "--quiet", "--report", report, "--cache", cache)
    r = cli(*args, "--json")
    assert r.returncode == 0, r.stderr
    case01, model1 = _bundled(1)
    digests = {str(case01): sha256(case01), str(model1): sha256(model1)}
    assert json.loads(r.stdout)["provenance"]["inputs"] == digests
    assert json.loads((report / "case_summary.json").read_text())["provenance"]["inputs"] == \
        digests
    assert "## Provenance" in (report / "report.md").read_text()
    # The cache stays content-keyed: no stored stage result mentions the run.
    stored = list(cache.rglob("*.json"))
    assert len(stored) >= 3
    assert not [p for p in stored
                if "asecli_version" in p.read_text() or str(report) in p.read_text()]
    # The same command again reuses its folder (every stage from the cache); another
    # command is refused there.
    r = cli(*args)
    assert r.returncode == 0, r.stderr
    r = cli("analyze", "1", "--controller", report / "K.reduced.json", "--report", report)
    assert r.returncode == 2 and str(report) in r.stderr and "--force" in r.stderr
    assert asecli.__version__ in (report / REPORT_MARKER).read_text()
