"""Flutter clearance (asecli.engine.clearance) and V-g presentation on Model 1, checked
against numpy eigenvalues of the model rebuilt at each swept q, and the mode labels
against kinetic-energy fractions computed here from numpy eigenvectors."""
import json

import numpy as np
import pytest

from conftest import MODELS, run_cli


@pytest.fixture(scope="module")
def model():
    import asecli

    return asecli.load_model(MODELS / "model1.toml")


@pytest.fixture(scope="module")
def swept(model):
    from asecli.engine.flutter import sweep

    return sweep(model, vary="q", start=0.0, stop=1000.0, points=101)


def _numpy_g(model, U, q):
    """g = 2ζ of the oscillatory eigenvalues of the AE model at (U, q), numpy eig."""
    ss = model.state_space(speed=U, density=2 * q / U**2) if q > 0 else \
        model.state_space(speed=U, density=1e-12)
    lam = np.linalg.eigvals(np.asarray(ss.A))
    lam = lam[lam.imag > 1e-6 * np.abs(lam)]
    return -2 * lam.real / np.abs(lam)


def test_min_g_below_limit_matches_numpy(model, swept):
    from asecli.engine.clearance import clearance

    U, q0 = model.flight().speed, model.flight().q
    c = clearance(swept, q0)
    expected = min(_numpy_g(model, U, q).min() for q in swept.values if q <= q0)
    assert c["min_g_below_limit"] == pytest.approx(expected, rel=1e-6)
    assert c["criterion"] == {"margin_speed": 1.15, "margin_q": 1.32, "g_required": 0.03,
                              "applies_to": "q", "source": "MIL-A-8870C 3.1.1"}
    assert c["limit_q"] == q0 and c["required_flutter_q"] == pytest.approx(1.32 * q0)
    # the flutter q of the sweep is a true damping sign change (numpy on either side)
    qf = c["flutter_q"]
    assert qf is not None
    assert _numpy_g(model, U, qf * 0.99).min() > 0 > _numpy_g(model, U, qf * 1.01).min()
    # its pass/fail follows from those numbers
    assert c["pass"] == (qf >= 1.32 * q0 and expected >= 0.03)
    assert c["pass"] == (not c["reasons"])


def test_clearance_fails_when_the_margin_is_short(model, swept):
    from asecli.engine.clearance import Criterion, clearance

    qf = swept.flutter.q
    c = clearance(swept, 0.9 * qf)  # 1.32 × 0.9 qf > qf
    assert not c["pass"] and any("below 1.32" in r for r in c["reasons"])
    # a criterion without damping requirement and a margin the flutter point meets
    ok = clearance(swept, 0.5 * qf, Criterion(g_required=0.0))
    assert ok["pass"] and ok["reasons"] == []
    short = clearance(swept.__class__(**{**swept.__dict__, "flutter": None}), 800.0,
                      Criterion(g_required=0.0))
    assert not short["pass"] and "extend --stop" in short["reasons"][0]


def test_structural_damping_is_twice_the_damping_ratio(swept):
    from asecli.engine.clearance import structural_damping

    m = swept.modes[0]
    assert np.allclose(structural_damping(m.eigenvalues), 2 * m.damping_ratio)


def test_bad_criterion_is_refused(swept):
    from asecli.engine.clearance import Criterion, clearance
    from asecli.errors import InvalidInput

    with pytest.raises(InvalidInput, match="margin-q"):
        clearance(swept, 100.0, Criterion(margin_q=0.5))
    with pytest.raises(InvalidInput, match="swept range"):
        clearance(swept, 5000.0)


def test_cli_sweep_clearance(tmp_path, model):
    png = tmp_path / "vg.png"
    r = run_cli("sweep", MODELS / "model1.toml", "--vary", "q", "--start", 0, "--stop", 1000,
                "--points", 101, "--json", "--quiet", "--vg-plot", png)
    assert r.returncode == 0, r.stderr
    c = json.loads(r.stdout)["clearance"]
    assert c["limit_q"] == pytest.approx(model.flight().q)
    assert isinstance(c["pass"], bool) and png.stat().st_size > 0
    args = ("sweep", MODELS / "model1.toml", "--vary", "speed", "--start", 5, "--stop", 45,
            "--points", 81, "--quiet", "--clearance", "--limit-speed", 30)
    j = json.loads(run_cli(*args, "--json").stdout)["clearance"]
    assert j["flutter_speed"] is not None and j["required_flutter_speed"] == pytest.approx(34.5)
    verdict = j["flutter_speed"] >= 34.5 and j["min_g_below_limit"] >= 0.03
    assert j["pass"] == verdict
    t = run_cli(*args)
    assert t.returncode == 0, t.stderr
    assert f"clearance {'PASS' if verdict else 'FAIL'}" in t.stdout and "m/s" in t.stdout
    bad = run_cli("sweep", MODELS / "model1.toml", "--vary", "q", "--start", 0, "--stop", 1000,
                  "--points", 11, "--clearance", "--limit-speed", 20, "--quiet")
    assert bad.returncode == 2 and "--limit-q" in bad.stderr


def _ke_label(model, U, q, lam_target):
    """'plunge' or 'pitch': the larger kinetic-energy fraction Re(conj(v_i) (M v)_i) over
    the velocity part of the numpy eigenvector nearest ``lam_target``."""
    ss = model.state_space(speed=U, density=2 * q / U**2)
    lam, V = np.linalg.eig(np.asarray(ss.A))
    k = int(np.argmin(np.abs(lam - lam_target)))
    names = list(ss.state_labels)
    v = V[[names.index("h_dot"), names.index("alpha_dot")], k]
    M = np.asarray(model.engine.mass())
    e = np.real(np.conj(v) * (M @ v))
    return ("plunge", "pitch")[int(np.argmax(e))], e / e.sum()


def test_flutter_mode_label_is_the_dominant_kinetic_energy(model):
    import asecli

    r = asecli.flutter(model)
    fl = r.upper
    assert fl is not None
    label, share = _ke_label(model, fl.speed, fl.q, 2j * np.pi * fl.frequency_hz)
    assert fl.mode == label
    assert share.max() > 0.5


def test_sweep_labels_are_the_dominant_kinetic_energy(model, swept):
    """Tracked modes keep the label of the first sweep point (here q = 0, taken as a
    near-vacuum density for the numpy model)."""
    U = model.flight().speed
    checked = 0
    for m in swept.modes:
        lam = m.eigenvalues[0]
        if abs(lam.imag) < 1e-6 * abs(lam):
            continue
        assert m.label == _ke_label(model, U, max(swept.values[0], 1e-9), lam)[0], m.label
        checked += 1
    assert checked == 2  # the plunge and the pitch mode
