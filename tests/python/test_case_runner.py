"""Case runner (asecli case / reproduce): stage cache, determinism across --jobs,
reference comparison, bad input refused before computation."""
import json
import os
import shutil

import pytest

from asecli.runner.cache import StageCache, code_fingerprint
from asecli.runner.case_study import QUICK, run_case
from asecli.errors import AsecliWarning, InvalidInput
from asecli.io.reference import compare, load_reference

from conftest import ROOT

CASES = ROOT / "data" / "cases"


def _numbers(summary):
    """The summary without run bookkeeping (timings, cache flags)."""
    drop = {"time_s", "stages", "wall_seconds", "stats", "reference"}

    def clean(x):
        if isinstance(x, dict):
            return {k: clean(v) for k, v in x.items() if k not in drop}
        if isinstance(x, list):
            return [clean(v) for v in x]
        return x

    return clean(summary)


@pytest.fixture(scope="module")
def case1(tmp_path_factory):
    """Case 1 on the quick grid with a fresh cache, run once for the module."""
    root = tmp_path_factory.mktemp("case1")
    cache = StageCache(root / "cache")
    # Model 1's incompressible envelope reaches M 0.358 at 20 km: the analysis stage warns
    # in its worker, the runner issues the warning again here.
    with pytest.warns(AsecliWarning, match="incompressible aerodynamics") as caught:
        s = run_case(1, root / "report", grid=QUICK, cache=cache)
    assert sum(w.category is AsecliWarning for w in caught) == 1
    return root, cache, s


def test_case_report_contents(case1):
    root, _, s = case1
    out = root / "report"
    for f in ("report.html", "report.md", "case_summary.json", "K.json", "K.reduced.json",
              "root_locus.png", "steps.png", "envelope.png"):
        assert (out / f).is_file(), f
    saved = json.loads((out / "case_summary.json").read_text())
    assert saved["case"] == 1
    assert [w["code"] for w in saved["warnings"]] == ["incompressible-mach"]
    assert "## Warnings" in (out / "report.md").read_text()
    assert all(not v["cached"] for v in s["stages"].values())
    # the aerodynamic-model error stage: its route check and its table in the report
    ae = s["aero_error"]
    assert [f["order"] for f in ae["fits"]] == list(QUICK.aero_fit_orders)
    assert ae["route_check"]["agree"] and ae["exact"]["q_upper"] is not None
    assert "## Aerodynamic-model errors" in (out / "report.md").read_text()
    d, a = s["design"], s["analysis"]
    assert d["reduced_states"] == 14 and d["reduced_closed_loop_stable"]
    # the three independent routes to the limits, as collected by the runner
    for side in ("upper", "lower"):
        q = a[f"q_{side}"]
        assert q is not None
        assert a["p_method"][f"q_{side}"] == pytest.approx(q, abs=0.5)
        assert a["real_mu"][f"q_{side}"] == pytest.approx(q, abs=0.5)
    # the step runs lie inside the stable range, at q = 0 and 4000 Pa, each sensor variant
    runs = s["simulations"]["steps"]
    assert {(r["q"], r["sensor"], r["freeplay_deg"]) for r in runs} == {
        (q, sensor, fp) for q in (0.0, 4000.0)
        for sensor, fp in (("ideal", 0.0), ("quantised", 0.0), ("quantised", 0.2))}
    assert all(r["completed"] for r in runs)


def test_cached_rerun_is_identical_and_redraws(case1):
    root, cache, s = case1
    env = dict(os.environ)
    with pytest.warns(AsecliWarning, match="incompressible"):
        again = run_case(1, root / "redrawn", grid=QUICK, cache=cache, jobs=2)
    assert dict(os.environ) == env      # the workers' thread settings stay in the workers
    assert all(v["cached"] for v in again["stages"].values())
    assert _numbers(again) == _numbers(s)
    assert (root / "redrawn" / "report.html").is_file()
    with pytest.warns(AsecliWarning, match="incompressible"):
        forced = run_case(1, None, grid=QUICK, cache=StageCache(cache.root, force=True))
    assert not any(v["cached"] for v in forced["stages"].values())
    assert _numbers(forced) == _numbers(s)


def test_changed_case_file_is_recomputed(case1, tmp_path):
    """The cache key covers the case file: another reduced order is a new design."""
    _, cache, s = case1
    (tmp_path / "cases").mkdir()
    shutil.copytree(ROOT / "data" / "models", tmp_path / "models")
    text = (CASES / "case01.toml").read_text()
    assert "reduced_order = 14" in text
    path = tmp_path / "cases" / "case01.toml"
    path.write_text(text.replace("reduced_order = 14", "reduced_order = 15"))
    with pytest.warns(AsecliWarning, match="incompressible"):
        other = run_case(path, None, grid=QUICK, cache=cache)
    assert not other["stages"]["design"]["cached"]
    assert other["design"]["reduced_states"] == 15
    # the full-order design is the same synthesis, so γ is unchanged
    assert other["design"]["gamma"] == s["design"]["gamma"]


def test_stage_cache_roundtrip(tmp_path):
    c = StageCache(tmp_path)
    k1, k2 = c.key("x", {"a": 1}), c.key("x", {"a": 2})
    assert k1 != k2 and k1 == c.key("x", {"a": 1}) and k1 != c.key("y", {"a": 1})
    assert c.load("x", k1) is None
    c.store("x", k1, {"v": [1.5]}, [("K.json", "{}")])
    assert c.load("x", k1) == {"v": [1.5]}
    assert c.path("x", k1, "K.json").read_text() == "{}"
    assert StageCache(tmp_path, force=True).load("x", k1) is None
    assert not [p for p in (tmp_path / "x").iterdir() if p.name.startswith(".tmp")]
    assert len(code_fingerprint()) == 64


def _write_ref(tmp_path, text, name="ref.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_reference_comparison_flags(tmp_path):
    summary = {"case": 1, "analysis": {"q_upper": 1000.0, "lower": None, "stable": True,
                                       "rows": [{"f": 2.0}]},
               "design": {"reduced_states": 14}}
    ref = load_reference(_write_ref(tmp_path, """
tolerance = 0.05
[cases.1]
"analysis.q_upper" = 1040.0
"analysis.rows.0.f" = { value = 2.5, absolute = 0.4 }
"analysis.stable" = true
"design.reduced_states" = { value = 13, absolute = 0 }
"analysis.lower" = 5.0
"analysis.missing" = 1.0
[cases.2]
"analysis.q_upper" = 1.0
"""))
    r = compare(summary, ref)
    status = {row["key"]: row["status"] for row in r["rows"]}
    assert status == {"analysis.q_upper": "ok", "analysis.rows.0.f": "DISAGREES",
                      "analysis.stable": "ok", "design.reduced_states": "DISAGREES",
                      "analysis.lower": "missing", "analysis.missing": "missing"}
    assert r["checked"] == 6 and r["disagreements"] == 4
    q = next(row for row in r["rows"] if row["key"] == "analysis.q_upper")
    assert q["difference"] == pytest.approx(-40.0)
    # 1040 is 3.8 % away: outside a 3 % tolerance
    tight = load_reference(_write_ref(tmp_path, 'tolerance = 0.03\n[cases.1]\n'
                                      '"analysis.q_upper" = 1040.0\n'))
    assert compare(summary, tight)["disagreements"] == 1
    as_json = load_reference(_write_ref(tmp_path, json.dumps(
        {"cases": {"1": {"analysis.q_upper": {"value": 1000.0, "tolerance": 0.0}}}}), "r.json"))
    assert compare(summary, as_json)["disagreements"] == 0


@pytest.mark.parametrize("text, message", [
    ("[cases.1]\n\"foo.bar\" = 1.0\n", "dotted path"),
    ("tolerance = -1\n[cases.1]\n\"analysis.q\" = 1.0\n", "tolerance"),
    ("colour = 1\n[cases.1]\n\"analysis.q\" = 1.0\n", "unknown top-level"),
    ("[cases.1]\n\"analysis.q\" = { value = 1.0, tolerance = 0.1, absolute = 1 }\n", "either"),
    ("[cases.1]\n\"analysis.q\" = { tolerance = 0.1 }\n", "value"),
    ("[cases.1]\n\"analysis.q\" = nan\n", "finite"),
    ("x = [\n", "not valid TOML"),
    ("tolerance = 0.1\n", "no [cases.N]"),
])
def test_reference_file_refused(tmp_path, text, message):
    with pytest.raises(InvalidInput, match=message.replace("[", r"\[")):
        load_reference(_write_ref(tmp_path, text))


def test_cli_bad_input_before_computation(cli, tmp_path):
    cache = tmp_path / "cache"
    bad = _write_ref(tmp_path, "[cases.1]\n\"nowhere.q\" = 1.0\n")
    for args in (["case", "1", "--reference", bad], ["case", "14"], ["case", "1", "--jobs", "0"],
                 ["case", tmp_path / "none.toml"], ["reproduce", "--cases", "0"],
                 ["reproduce", "--reference", tmp_path / "none.toml"]):
        r = cli(*args, "--cache", cache)
        assert r.returncode == 2, (args, r.stderr)
        assert len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert not cache.exists()


@pytest.mark.slow
def test_reproduce_quick_all_cases_independent_of_jobs(tmp_path):
    """The main job on the quick grid: all thirteen cases in two worker processes, every
    case's limits agreeing across the three routes; case 1 again serially with a fresh
    cache gives identical tables (worker counts in general: test_determinism.py)."""
    from asecli.runner.reproduce import reproduce

    par = reproduce(tmp_path / "par", grid=QUICK, jobs=2, cache=StageCache(tmp_path / "c2"))
    assert [r["case"] for r in par["cases"]] == list(range(1, 14)) and not par["failed"]
    assert all(r["routes_agree"] for r in par["cases"]), [
        (r["case"], r["routes_max_dq"]) for r in par["cases"] if not r["routes_agree"]]
    ser = reproduce(None, cases=(1,), grid=QUICK, jobs=1, cache=StageCache(tmp_path / "c1"))
    assert _numbers(ser["cases"]) == _numbers([r for r in par["cases"] if r["case"] == 1])
    text = (tmp_path / "par" / "report.md").read_text()
    assert "## Linear stability" in text and "## Nonlinear behaviour" in text
    assert "## Aerodynamic-model errors" in text and "### Case 13" in text
    assert "DISAGREE" not in text   # neither the three routes nor the frequency route
    assert (tmp_path / "par" / "case13" / "report.html").is_file()
    assert len(list((tmp_path / "par").glob("envelopes_*.png"))) == 3
