"""Compressible models from the CLI and the API: Mach selection, match points,
Mach envelopes, warnings and the refusals of docs/model-format.md."""
import json

import pytest

from conftest import MODELS

MODEL2 = MODELS / "model2.toml"
MODEL3 = MODELS / "model3.toml"
MATCH_KEYS = {"mach", "altitude", "speed", "density", "q", "frequency_hz"}


def test_matchpoint_json_contract_and_both_routes(cli):
    r = cli("matchpoint", MODEL2, "--mach", "0.6", "--json")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert MATCH_KEYS <= d.keys()
    assert d["mach"] == 0.6
    assert abs(d["iteration"]["altitude"] - d["root"]["altitude"]) == pytest.approx(
        d["agreement_m"])
    assert d["agreement_m"] < 50.0
    # The match point is a point of the standard atmosphere at this Mach.
    import asecli

    atm = asecli._core.isa(d["altitude"])
    assert d["speed"] == pytest.approx(0.6 * atm.speed_of_sound, rel=1e-9)
    assert d["q"] == pytest.approx(0.5 * atm.density * d["speed"] ** 2, rel=1e-9)


def test_flutter_at_the_model_flight_point_warns_about_the_m4_row(cli):
    r = cli("flutter", MODEL2, "--json")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert "phi'_cMq" in r.stderr and "warning" in r.stderr
    assert d["mach"] == 0.5 and "Mazelsky" in d["aero"]
    assert any("phi'_cMq" in n for n in d["notes"])


@pytest.mark.parametrize("mach,source", [(0.3, "generic"), (0.6, "Mazelsky"),
                                         (1.2, "supersonic")])
def test_mach_override_selects_the_aero_data(cli, mach, source):
    r = cli("flutter", MODEL3, "--altitude", "0", "--mach", str(mach), "--json")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert source in d["aero"] and d["mach"] == mach


@pytest.mark.parametrize("mach", ["0.9", "1.0", "1.1"])
def test_transonic_mach_is_refused(cli, mach):
    r = cli("flutter", MODEL3, "--altitude", "0", "--mach", mach)
    assert r.returncode == 2
    assert "transonic" in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_altitude_outside_the_atmosphere_is_refused(cli):
    r = cli("flutter", MODEL3, "--altitude", "60000", "--mach", "1.5")
    assert r.returncode == 2
    assert "altitude" in r.stderr


def test_tabulated_data_at_an_untabulated_mach_is_refused(cli, tmp_path):
    text = MODEL2.read_text() + '\n[aero]\nindicial = "mazelsky-drischler"\n'
    p = tmp_path / "m.toml"
    p.write_text(text.replace("mach = 0.5", "mach = 0.55"))
    r = cli("flutter", p)
    assert r.returncode == 2
    assert "0.5" in r.stderr and "0.7" in r.stderr


def test_bad_aero_option_is_refused_before_computation(cli, tmp_path):
    p = tmp_path / "m.toml"
    p.write_text(MODEL2.read_text() + '\n[aero]\nfit = "approximate"\n')
    r = cli("flutter", p)
    assert r.returncode == 2 and "aero.fit" in r.stderr


def test_matchpoint_needs_a_compressible_model(cli, model1_path):
    r = cli("matchpoint", model1_path, "--mach", "0.5")
    assert r.returncode == 2 and "compressible" in r.stderr


def test_pk_method_works_for_compressible_models(cli):
    r = cli("flutter", MODEL2, "--altitude", "3000", "--mach", "0.6", "--method", "pk", "--json")
    assert r.returncode == 0, r.stderr
    pk = json.loads(r.stdout)["upper"]
    r = cli("flutter", MODEL2, "--altitude", "3000", "--mach", "0.6", "--json")
    mu = json.loads(r.stdout)["upper"]
    # 3 km: stable start (800 m is past flutter at M 0.6). The exponential sums are
    # exact in both routes, so only the p-k iteration and root tolerances separate them.
    assert pk["q"] == pytest.approx(mu["q"], rel=1e-6)


def test_envelope_one_line_per_mach_with_match_points(cli, tmp_path):
    png = tmp_path / "env.png"
    r = cli("envelope", MODEL2, "--mach", "0.5", "0.7", "--alt-min", "-10000",
            "--alt-max", "10000", "--alt-step", "5000", "--plot", png, "--json", "--quiet")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert [ln["mach"] for ln in d["lines"]] == [0.5, 0.7]
    for ln in d["lines"]:
        assert ln["points"] and MATCH_KEYS <= ln["match"].keys()
    assert png.stat().st_size > 10000


def test_api_at_flight_reselects_aerodynamics():
    import asecli

    m = asecli.load_model(MODEL3)
    assert m.aero.source == "supersonic-linear" and m.mach == 1.2
    assert m.at_flight(0.0, 0.3).aero.source == "generic-subsonic"
    assert m.at_flight(0.0, 0.7).aero.source == "mazelsky-drischler"


def test_reduced_realisation_has_fewer_lags_and_reports_residuals():
    import asecli

    m = asecli.load_model(MODEL2)
    data = asecli._core.ModelData(m.data)
    data.aero.fit = "reduced"
    data.aero.fit_terms = 3
    r = asecli.Model(data)
    assert r.aero.realisation == "reduced"
    assert set(dict(r.aero.residuals)) == {"phi_cM", "phi_cq", "phi_cMq"}
    n_exact = len(m.engine.dq_lft(m.flight().speed, 0.0).P.states)
    n_reduced = len(r.engine.dq_lft(r.flight().speed, 0.0).P.states)
    # 3 terms for each of the four functions, as in the source's 28-state Model 2 plant.
    assert n_reduced == 4 + 12 < n_exact
