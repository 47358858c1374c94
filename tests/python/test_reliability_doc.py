"""docs/reliability.md is kept current by the tests: every figure it shows equals the one in
docs/reliability-figures.json, every figure of the JSON is shown, and the crash-safety and
determinism figures equal the constants their tests run with. The sanitizer ("sanitize")
and fuzzing ("fuzz") figures are checked against the JSON too, and may be missing only
from both the page and the JSON at once."""
import json
import re

import pytest

from conftest import ROOT

DOC = ROOT / "docs" / "reliability.md"
FIGURES = ROOT / "docs" / "reliability-figures.json"
FIG = re.compile(r"<!--fig ([a-z_]+(?:\.[a-z0-9_]+)+)-->(.*?)<!--/fig-->", re.S)
OTHERS = ("sanitize", "fuzz")   # figures of the sanitizer and fuzzing work


def _shown():
    """{key: [texts]} of the figures on the page (a key may be shown more than once)."""
    out = {}
    for key, text in FIG.findall(DOC.read_text()):
        out.setdefault(key, []).append(text.strip())
    return out


def _leaves(tree, prefix=""):
    """{dotted key: value} of the JSON's scalar and list figures."""
    out = {}
    for k, v in tree.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_leaves(v, key + "."))
        else:
            out[key] = v
    return out


def _text(value) -> str:
    """How a figure is written on the page: numbers as JSON writes them, lists joined
    with ", ", strings as they are."""
    if isinstance(value, list):
        return ", ".join(_text(v) for v in value)
    if isinstance(value, str):
        return value
    return json.dumps(value)


def test_every_figure_on_the_page_equals_the_json_and_every_json_figure_is_shown():
    shown, figures = _shown(), _leaves(json.loads(FIGURES.read_text()))
    assert shown and figures
    for key, texts in shown.items():
        assert key in figures, f"{key} is shown on the page but not in the JSON"
        for t in texts:
            assert t == _text(figures[key]), f"{key}: page says {t!r}, JSON {figures[key]!r}"
    missing = sorted(set(figures) - set(shown))
    assert not missing, f"figures in the JSON that the page does not show: {missing}"


@pytest.mark.parametrize("group", OTHERS)
def test_other_groups_are_absent_from_both_or_present_in_both(group):
    shown = {k for k in _shown() if k.split(".")[0] == group}
    in_json = group in json.loads(FIGURES.read_text())
    assert bool(shown) == in_json, (
        f"{group!r}: figures shown on the page {sorted(shown)}, in the JSON: {in_json}")


def test_crash_safety_figures_are_the_constants_of_the_kill_test():
    import test_kill_rerun as kill

    f = json.loads(FIGURES.read_text())["crash"]
    assert f["kill_repeats"] == kill.KILL_REPEATS >= 20
    assert f["kill_seed"] == kill.SEED
    assert f["kill_commands"] == [" ".join(c) for c in kill.KILLED_COMMANDS]
    assert f["concurrent_runs"] == kill.CONCURRENT_RUNS >= 2
    import test_durable_cache as dc

    assert f["damage_kinds"] == len(dc.DAMAGES)


def test_bounded_numerics_figures_are_the_constants_of_its_test():
    import test_bounded_numerics as bn

    f = json.loads(FIGURES.read_text())["bounded"]
    assert f["slicot_routines"] == sorted(bn.ROUTINES)
    assert f["nonfinite_model_keys"] == len(bn.NONFINITE_KEYS)
    assert f["extreme_keys"] == list(bn.SCALED)
    assert f["extreme_factors"] == list(bn.FACTORS)
    from asecli import defaults
    from asecli.campaign.run import TABLE_VALUE_BYTES

    assert f["slicot_timeout_s"] == defaults.SLICOT_TIMEOUT_S
    assert f["sim_max_record_gib"] * 1024**3 == defaults.SIM_MAX_RECORD_BYTES
    assert f["campaign_max_table_gib"] * 1024**3 == defaults.CAMPAIGN_MAX_TABLE_BYTES
    assert f["table_value_bytes"] == TABLE_VALUE_BYTES


def test_determinism_figures_are_the_constants_of_the_determinism_test():
    import test_determinism as det

    f = json.loads(FIGURES.read_text())["determinism"]
    assert f["commands"] == sorted({c[0] for c in det.COMMANDS})
    assert f["commands_checked"] == len(f["commands"]) == len({c[0] for c in det.COMMANDS})
    assert f["blas_threads"] == list(det.BLAS_THREADS)
    assert f["worker_counts"] == list(det.WORKER_COUNTS)
