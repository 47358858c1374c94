"""Grid campaigns, campaigns over several flight points and closed-loop campaigns
(base.case): the order of a grid, the rows of each flight point against single-point
campaigns and `asecli flutter`, the envelope probabilities against counts from the
table, and a closed-loop sample against the direct API calls on its written model."""
import itertools
import json
import math

import numpy as np
import pytest

from conftest import MODELS, run_cli

K_ALPHA, K_H, C_ALPHA = 55.2, 10000.0, 0.093   # model1.toml's nominal values


def _write(tmp_path, text, name="c.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def _head(samples, analyses=("flutter",), extra=""):
    return (f'[campaign]\nname = "t"\nsamples = {samples}\nseed = 3\n'
            f'analyses = {json.dumps(list(analyses))}\nlco_limit_deg = 1.0\n{extra}\n')


MODEL = f'[base]\nmodel = "{MODELS / "model1.toml"}"\n\n'
GRID = ('[grid]\n"structure.k_alpha" = { values = [-0.1, 0.0, 0.1] }\n'
        'freeplay_deg = { from = 0.1, to = 0.3, points = 3, absolute = true }\n'
        '"structure.k_h" = { values = [0.9, 1.1], scale = true }\n\n')


def _grid_campaign(tmp_path, disperse="", flight="[flight]\nq = 500.0\n",
                   analyses=("flutter",)):
    return _write(tmp_path, _head('"grid"', analyses) + MODEL + GRID + disperse + flight)


def _table(folder):
    import pyarrow.parquet as pq

    return pq.read_table(folder / "results.parquet").to_pylist()


# ---------------------------------------------------------------- grids

def test_grid_enumerates_the_product_row_major(tmp_path):
    """Sample k is the k-th element of itertools.product over the axes in file order
    (row-major: the last axis fastest), with the values written out by hand."""
    from asecli.campaign import load_campaign
    from asecli.campaign.sampling import sample_values

    spec = load_campaign(_grid_campaign(tmp_path))
    k_alpha = [K_ALPHA * 0.9, K_ALPHA, K_ALPHA * 1.1]
    freeplay = [0.1, 0.2, 0.3]
    k_h = [0.9 * K_H, 1.1 * K_H]
    product = list(itertools.product(k_alpha, freeplay, k_h))
    assert spec.samples == len(product) == 18
    assert spec.parameters == ["structure.k_alpha", "freeplay_deg", "structure.k_h"]
    for k, expected in enumerate(product):
        got = sample_values(spec, k)
        assert list(got) == spec.parameters
        assert np.allclose(list(got.values()), expected, rtol=1e-15, atol=1e-15), k


def test_grid_with_dispersion_draws_as_a_monte_carlo_sample(tmp_path):
    """A dispersed parameter of a grid campaign takes the draw of (seed, k): the same as
    the k-th sample of a Monte Carlo campaign with the same seed and [disperse]."""
    from asecli.campaign import load_campaign
    from asecli.campaign.sampling import sample_values

    disperse = '[disperse]\n"structure.c_alpha" = { uniform = 0.2 }\n\n'
    grid = load_campaign(_grid_campaign(tmp_path, disperse))
    mc = load_campaign(_write(tmp_path, _head(18) + MODEL + disperse + "[flight]\nq = 500.0\n",
                              "mc.toml"))
    for k in (0, 5, 17):
        assert sample_values(grid, k)["structure.c_alpha"] == \
            sample_values(mc, k)["structure.c_alpha"]


def test_grid_campaign_runs_and_a_grid_point_matches_asecli_flutter(tmp_path):
    """An 18-point grid on one local worker: one row per grid point, in order; the
    sample recomputed alone equals its row; the row's flutter q equals `asecli flutter`
    on the sample's written model; report figures exist for the grid columns."""
    from asecli.campaign import run_campaign

    path = _grid_campaign(tmp_path)
    folder = tmp_path / "out"
    s = run_campaign(path, folder, workers=1)
    table = _table(folder)
    assert [r["sample"] for r in table] == list(range(18)) and s["ok"] == 18
    assert len({r["structure.k_alpha"] for r in table}) == 3
    assert (folder / "scatter_q_flutter.png").is_file()
    assert {e["parameter"] for e in s["sensitivity"]["q_flutter"]} == {
        "structure.k_alpha", "freeplay_deg", "structure.k_h"}
    k = 13
    r = run_cli("campaign", path, "--sample", k, "--json", "--model-out", tmp_path / "s.toml")
    assert r.returncode == 0, r.stderr
    row = json.loads(r.stdout)
    row.pop("warnings"), row.pop("provenance")
    assert row == table[k]
    r = run_cli("flutter", tmp_path / "s.toml", "--speed", repr(row["speed"]), "--density",
                repr(row["density"]), "--json")
    assert r.returncode == 0, r.stderr
    upper = json.loads(r.stdout)["upper"]
    assert upper is not None and row["q_flutter"] is not None
    assert math.isclose(upper["q"], row["q_flutter"], rel_tol=1e-9)


# ---------------------------------------------------------------- flight points

POINTS = ("[flight]\nfreeplay_deg = 0.2\npoints = [{ q = 500.0 }, "
          "{ speed = 20.0, density = 1.5 }, { altitude = 800.0, mach = 0.05 }, "
          "{ q = 3000.0 }]\n")
MC = '[disperse]\n"structure.k_alpha" = { normal = 0.05 }\n"structure.c_alpha" = ' \
     '{ uniform = [0.5, 2.0], scale = true }\n\n'


@pytest.fixture(scope="module")
def points_run(tmp_path_factory):
    """The same 5 samples (flutter + lco) at four flight points, and at q = 500 alone."""
    from asecli.campaign import run_campaign

    tmp = tmp_path_factory.mktemp("points")
    many = _write(tmp, _head(5, ("flutter", "lco")) + MODEL + MC + POINTS, "many.toml")
    one = _write(tmp, _head(5, ("flutter", "lco")) + MODEL + MC
                 + "[flight]\nq = 500.0\nfreeplay_deg = 0.2\n", "one.toml")
    return {name: (path, tmp / name, run_campaign(path, tmp / name, workers=2))
            for name, path in (("many", many), ("one", one))}


def test_rows_per_sample_and_point(points_run):
    """Rows in sample then point order; the q = 500 point's rows equal the rows of the
    single-point campaign; the other points resolve as `Model.condition` and the ISA
    give them independently (½ρU², and the model file's own design point for
    altitude 800 m, Mach 0.05)."""
    import asecli

    _, folder, s = points_run["many"]
    table = _table(folder)
    single = _table(points_run["one"][1])
    assert [(r["sample"], r["point"]) for r in table] == [
        (k, i) for k in range(5) for i in range(4)]
    assert s["samples"] == 5 and s["rows"] == 20 and s["ok"] == 20
    assert [r for r in table if r["point"] == 0] == single
    design = asecli.load_model(MODELS / "model1.toml").flight()   # altitude 800, M 0.05
    for r in table:
        assert math.isclose(r["q"], 0.5 * r["density"] * r["speed"]**2, rel_tol=1e-12)
        if r["point"] == 1:
            assert (r["speed"], r["density"]) == (20.0, 1.5)
        if r["point"] == 2:
            assert math.isclose(r["speed"], design.speed, rel_tol=1e-12)
            assert math.isclose(r["density"], design.density, rel_tol=1e-12)
        if r["point"] == 3:
            assert r["q"] == 3000.0 and r["speed"] == table[0]["speed"]


def test_point_row_matches_asecli_flutter(points_run, tmp_path):
    """Sample 2 at the speed/density point: `asecli flutter` on the written model at
    that speed and density finds the row's flutter q; `--sample 2 --json` prints the
    sample's four rows."""
    path, folder, _ = points_run["many"]
    table = _table(folder)
    r = run_cli("campaign", path, "--sample", 2, "--json", "--model-out", tmp_path / "s.toml")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["sample"] == 2 and out["rows"] == [t for t in table if t["sample"] == 2]
    row = out["rows"][1]
    r = run_cli("flutter", tmp_path / "s.toml", "--speed", "20", "--density", "1.5", "--json")
    assert r.returncode == 0, r.stderr
    upper = json.loads(r.stdout)["upper"]
    assert upper is not None and row["q_flutter"] is not None
    assert math.isclose(upper["q"], row["q_flutter"], rel_tol=1e-9)


def test_probabilities_per_point_and_over_the_envelope(points_run):
    """Counts recomputed from the table: per point, the rows at or beyond flutter and
    above the LCO limit; over the envelope, the samples with such a row at any point.
    The q = 3000 Pa point is beyond Model 1's flutter q, so the envelope event occurs."""
    _, folder, s = points_run["many"]
    table = _table(folder)
    assert any(r["flutter_below_design"] for r in table)
    for pt in s["points"]:
        rows = [r for r in table if r["point"] == pt["point"]]
        p = pt["probabilities"]["q_flutter_below_q_design"]
        assert p["n"] == len(rows) == 5
        assert p["count"] == sum(r["flutter_below_design"] for r in rows)
        lco = pt["probabilities"]["lco_amplitude_above_limit"]
        assert lco["count"] == sum((r["lco_amplitude_deg"] or 0) > 1.0 for r in rows)
    env = s["probabilities"]["flutter_inside_envelope"]
    hits = {r["sample"] for r in table if r["flutter_below_design"]}
    assert env["count"] == len(hits) and env["n"] == 5
    assert 0 <= env["ci95"][0] <= env["estimate"] <= env["ci95"][1] <= 1
    lco = s["probabilities"]["lco_amplitude_above_limit_in_envelope"]
    assert lco["count"] == len({r["sample"] for r in table
                                if (r["lco_amplitude_deg"] or 0) > 1.0})
    assert s["points"][3]["probabilities"]["q_flutter_below_q_design"]["count"] == 5


# ---------------------------------------------------------------- refusals

@pytest.mark.parametrize("body, key", [
    (_head('"grid"') + MODEL + "[flight]\nq = 500.0\n", "[grid]"),
    (_head(4) + MODEL + GRID + "[flight]\nq = 500.0\n", "[grid]"),
    (_head('"grid"') + MODEL + '[grid]\n"structure.k_alpha" = { valuse = [0.1] }\n'
     "[flight]\nq = 500.0\n", "valuse"),
    (_head('"grid"') + MODEL + '[grid]\n"structure.k_alpha" = { from = 0, to = 1 }\n'
     "[flight]\nq = 500.0\n", 'grid."structure.k_alpha"'),
    (_head('"grid"') + MODEL + '[grid]\n"structure.k_alpha" = { from = 0, to = 1, '
     'points = 1 }\n[flight]\nq = 500.0\n', "points"),
    (_head('"grid"') + MODEL + GRID + '[disperse]\n"structure.k_h" = { normal = 0.1 }\n'
     "[flight]\nq = 500.0\n", 'grid."structure.k_h"'),
    (_head(4) + MODEL + "[flight]\npoints = [{ speed = 20.0 }]\n", "flight.points[0]"),
    (_head(4) + MODEL + "[flight]\npoints = [{ q = 1.0 }, { qq = 1.0 }]\n", "qq"),
    (_head(4) + MODEL + "[flight]\npoints = [{ altitude = 90000.0, mach = 0.1 }]\n",
     "flight.points[0]"),
    (_head(4) + MODEL + "[flight]\nq = 5.0\npoints = [{ q = 1.0 }]\n", "flight.points"),
    (_head(4) + MODEL + "[flight]\npoints = []\n", "flight.points"),
    (_head(4) + "[base]\ncase = 99\n", "base.case"),
    (_head(4) + "[base]\ncase = 1\ncontroller = \"missing.json\"\n", "base.controller"),
    (_head(4) + MODEL.replace("[base]\n", "[base]\ncontroller = \"K.json\"\n")
     + "[flight]\nq = 5.0\n", "base.controller"),
    (_head(4) + MODEL.replace("[base]\n", "[base]\ncase = 1\n") + "[flight]\nq = 5.0\n",
     "base.case"),
    (_head(4) + "[base]\ncase = \"nosuch.toml\"\n", "base.case"),
])
def test_bad_file_exits_2_naming_the_key(tmp_path, body, key):
    path = _write(tmp_path, body)
    r = run_cli("campaign", path, "--report", tmp_path / "out", "--json")
    assert r.returncode == 2, r.stderr
    assert r.stdout == ""
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("asecli campaign: error:"), r.stderr
    assert key in lines[0], lines[0]
    assert not (tmp_path / "out").exists()


# ---------------------------------------------------------------- closed loop

@pytest.fixture(scope="module")
def loop_run(case1_design, tmp_path_factory):
    """Case 1 with its reduced design written out: 4 samples (flutter, lco and a 1 s
    simulation) at the design q and at 1.5 × it, on one local worker."""
    from asecli.campaign import run_campaign

    case, design = case1_design
    tmp = tmp_path_factory.mktemp("loop")
    design.reduced.save(tmp / "K.json")
    q0 = case.design.q
    text = (_head(4, ("flutter", "lco", "simulate")) + '[base]\ncase = 1\ncontroller = "K.json"\n\n'
            + '[disperse]\n"structure.k_alpha" = { normal = 0.05 }\n'
            + 'freeplay_deg = { uniform = [0.1, 0.3], absolute = true }\n\n'
            + f"[flight]\npoints = [{{ q = {q0!r} }}, {{ q = {1.5 * q0!r} }}]\n\n"
            + "[simulate]\nt_end = 1.0\n")
    path = _write(tmp, text)
    return path, tmp / "out", run_campaign(path, tmp / "out", workers=1)


@pytest.mark.slow
def test_case_plant_text_is_the_case_model(case1_design, loop_run):
    """The plant a closed-loop campaign carries as text (model file + the case's design
    point) is the case's own model: the same state space at the design point; without
    [flight] the campaign's one point is the case's design point."""
    from asecli import _core
    from asecli.campaign import load_campaign
    from asecli.engine.model import Model

    case, _ = case1_design
    spec = load_campaign(loop_run[0])
    m = Model(_core.parse_model_data(spec.model_text, "plant"))
    a = m.state_space(case.design.speed, case.design.density)
    b = case.model.state_space(case.design.speed, case.design.density)
    for key in "ABCD":
        assert np.array_equal(getattr(a, key), getattr(b, key)), key
    # Without [flight], the one point is the design q at the design airspeed.
    bare = loop_run[0].with_name("bare.toml")
    bare.write_text(loop_run[0].read_text().split("[flight]")[0])
    spec = load_campaign(bare)
    assert spec.q == case.design.q and len(spec.flight_points) == 1
    assert spec.loop["speed"] == case.design.speed


@pytest.mark.slow
def test_closed_loop_sample_equals_the_direct_api_calls(case1_design, loop_run, tmp_path):
    """Sample 2 at point 1: its model written out (`--model-out`), loaded by the model
    loader and analysed by `instability_limits`, `closed_loop_lco` and `simulate_loop`
    with the controller file, at the design airspeed and 1.5 q0, on the range `asecli
    case` searches, gives the row's numbers."""
    import asecli
    from asecli.closedloop.analysis import closed_loop_lco, instability_limits
    from asecli.closedloop.standard import default_q_range, open_loop_flutter
    from asecli.io.controller import load_controller
    from asecli.simulation.simulate import simulate_loop

    case, _ = case1_design
    path, folder, s = loop_run
    table = _table(folder)
    assert len(table) == 8 and s["ok"] == 8 and s["closed_loop"] and s["case"] == 1
    k, point = 2, 1
    row = next(r for r in table if r["sample"] == k and r["point"] == point)
    r = run_cli("campaign", path, "--sample", k, "--model-out", tmp_path / "s.toml")
    assert r.returncode == 0, r.stderr
    model = asecli.load_model(tmp_path / "s.toml")
    assert model.data.structure.k_alpha == row["structure.k_alpha"]
    K = load_controller(folder.parent / "K.json")
    U, q = case.design.speed, 1.5 * case.design.q
    assert row["speed"] == U and math.isclose(row["q"], q, rel_tol=1e-15)
    lo, hi = default_q_range(case, open_loop_flutter(case)["upper"]["q"])
    lim = instability_limits(model, K, U, row["q"], (lo, hi))
    assert lim.upper is not None and row["q_flutter"] == lim.upper.q
    assert row["flutter_below_design"] == lim.unstable_at_design
    assert row["q_flutter_lower"] == (lim.lower.q if lim.lower else None)
    lco = closed_loop_lco(model, K, U, row["q"], [row["freeplay_deg"]])
    stable = [b["amplitude_deg"] for b in lco["lco"][0]["branches"] if b["stable"]]
    assert row["lco_count"] == len(stable)
    assert row["lco_amplitude_deg"] == (max(stable) if stable else None)
    sim = simulate_loop(model, K, U, row["q"], freeplay_deg=row["freeplay_deg"], t_end=1.0,
                        command="none", pulse_moment=1.0, sensitivity=False,
                        bandwidth=False)
    assert row["sim_max_pitch_deg"] == sim.max_pitch_deg


@pytest.mark.slow
def test_closed_loop_summary(loop_run):
    """Probabilities in [0, 1] with n the row count per point and the sample count over
    the envelope, and counts recomputed from the table."""
    _, folder, s = loop_run
    table = _table(folder)
    assert len(s["points"]) == 2
    for pt in s["points"]:
        rows = [r for r in table if r["point"] == pt["point"]]
        for name, p in pt["probabilities"].items():
            assert p["n"] == len(rows) == 4
            assert 0 <= p["ci95"][0] <= p["estimate"] <= p["ci95"][1] <= 1
        p = pt["probabilities"]["q_flutter_below_q_design"]
        assert p["count"] == sum(r["flutter_below_design"] for r in rows)
    for p in s["probabilities"].values():
        assert p["n"] == 4 and 0 <= p["estimate"] <= 1
    assert (folder / "report.html").is_file() and (folder / "hist_q_flutter.png").is_file()


def test_example_grid_campaign_loads():
    from asecli.campaign import load_campaign
    from conftest import ROOT

    spec = load_campaign(ROOT / "examples" / "campaign" / "model1-grid-envelope.toml")
    assert spec.samples == 20 and len(spec.flight_points) == 2
    assert spec.parameters == ["structure.k_alpha", "freeplay_deg"]


@pytest.mark.slow
def test_default_controller_is_the_case_design_and_keys_the_same_checkpoints(case1_design):
    """Without base.controller the campaign carries the case's reduced design (the
    matrices of the session's own synthesis of case 1), and two loads have the same
    digest, so a rerun reuses the checkpoints."""
    from asecli.campaign import load_campaign
    from conftest import ROOT

    _, design = case1_design
    path = ROOT / "examples" / "campaign" / "case1-closed-loop.toml"
    a, b = load_campaign(path), load_campaign(path)
    assert a.controller_path == "" and a.closed_loop
    assert a.controller["continuous"] == design.reduced.to_dict()["continuous"]
    assert a.digest() == b.digest()
