"""The finite-span switch of strip theory, ``[aero] finite_span = "helmbold"`` (docs/beam.md:
Finite-span correction): every strip's circulatory lift and moment scaled by Helmbold's
lift-curve slope over 2π at the wing's aspect ratio, off by default.

Independent routes: Helmbold's formula written here from its source (J. D. Anderson,
Aircraft Performance and Design, 1999, Eq. 2.18a) and its limits; the numpy strip-theory
reference (tests/python/strip_reference.py) with its circulatory terms scaled by the same
factor, for the exact forces, the Jones state-space operator, the divergence's closed form
and the p-k flutter point; off against the engine without the key, bit for bit.
"""
import contextlib
import functools
import json
import math
import warnings

import numpy as np
import pytest

import asecli
import strip_reference as sr
from asecli import _core
from asecli.engine.flutter import divergence, flutter
from asecli.errors import AsecliWarning, InvalidInput
from conftest import MODELS, run_cli

GOLAND = MODELS / "goland_wing.toml"


def helmbold(aspect_ratio):
    """a / a0 of Helmbold's equation a = a0 / (sqrt(1 + (a0/(π A))²) + a0/(π A)), a0 = 2π."""
    x = 2.0 * math.pi / (math.pi * aspect_ratio)
    return 1.0 / (math.sqrt(1.0 + x * x) + x)


@functools.lru_cache(maxsize=None)
def goland(aero=""):
    """Goland's wing (data/models/goland_wing.toml) with the lines ``aero`` as its [aero]."""
    text = GOLAND.read_text() + ("\n[aero]\n" + aero + "\n" if aero else "")
    return asecli.Model(_core.parse_model_data(text, str(GOLAND)))


def _factor(model):
    factors = {s["lift_slope_factor"] for s in model.engine.strips()}
    assert len(factors) == 1, factors
    return factors.pop()


def _wing(factor=1.0):
    wing, flight = sr.load_wing(GOLAND)
    return wing.with_(lift_slope_factor=factor), flight


HELMBOLD = 'finite_span = "helmbold"'
POINTS = [(100.0, 0.0), (137.0, 70.0), (60.0, 300.0), (200.0, 5.0)]  # (U [m/s], ω [rad/s])


def test_off_is_the_engine_without_the_switch_bit_for_bit():
    """``finite_span = "none"`` (the default) changes nothing: exact forces and the state
    space equal those of the file without [aero], bit for bit, and every strip's factor is 1."""
    plain, off = goland(), goland('finite_span = "none"')
    assert _factor(off) == 1.0
    for U, w in POINTS:
        assert np.array_equal(plain.engine.exact_force(U, w), off.engine.exact_force(U, w))
    a, b = plain.engine.state_space(137.0, 1.225), off.engine.state_space(137.0, 1.225)
    for m in "ABCD":
        assert np.array_equal(getattr(a, m), getattr(b, m))


def test_exact_force_is_the_sum_over_strips():
    """The engine projects the strips by families of equal sections (one section force per
    family); the plain sum Σ Φ_sᵀ F_s Φ_s over the strips, with each strip's Theodorsen force
    from the engine's 2-D operator, gives the same matrix to rounding."""
    model = goland()
    strips = model.engine.strips()
    assert len(strips) == 20
    for U, w in POINTS:
        direct = sum(np.asarray(s["phi"]).T @ np.asarray(_core.theodorsen_force(
            _section(s), U, w)) @ np.asarray(s["phi"]) for s in strips)
        ours = np.asarray(model.engine.exact_force(U, w))
        assert np.abs(ours - direct).max() <= 1e-13 * np.abs(direct).max()


def _section(strip):
    s = _core.Structure()
    s.a, s.b, s.span = strip["a"], strip["b"], strip["width"]
    return s


def test_helmbold_factor_closed_form_and_limits():
    """The engine's factor is Helmbold's at A = 2 span² / area (the root a reflection plane:
    2 × 6.096 / 1.8288 for Goland's rectangular wing); a given aspect ratio is used as is;
    A → ∞ gives 1 (2-D strips) as Prandtl's lifting line 1 / (1 + 2/A) does, to O(1/A²);
    A → 0 gives slender-wing theory's π A / 2, a factor A / 4."""
    wing, _ = _wing()
    assert _factor(goland(HELMBOLD)) == pytest.approx(helmbold(2 * wing.span / wing.chord),
                                                      rel=1e-14)
    for A in (0.5, 3.0, 40.0):
        assert _factor(goland(f"{HELMBOLD}\naspect_ratio = {A}")) == \
            pytest.approx(helmbold(A), rel=1e-14)
    large = _factor(goland(f"{HELMBOLD}\naspect_ratio = 1e6"))
    assert abs(large - 1.0 / (1.0 + 2.0 / 1e6)) <= 1e-11 and 0 < 1.0 - large <= 2.1e-6
    small = _factor(goland(f"{HELMBOLD}\naspect_ratio = 1e-6"))
    assert small == pytest.approx(1e-6 / 4, rel=1e-5)


def test_exact_force_with_the_correction_against_the_reference():
    """On: the engine's exact strip forces equal the reference's Theodorsen strips with their
    circulatory terms scaled by Helmbold's factor, projected on the engine's own mode shapes;
    at ω = 0 (circulation only) the force is exactly the factor times the uncorrected one."""
    on, off = goland(HELMBOLD), goland()
    kappa = _factor(on)
    assert kappa < 0.8
    wing, _ = _wing(kappa)
    rho = 1.0  # the engine's force is per unit q: compare at q = ½ ρ U²
    for U, w in POINTS:
        ref = sum(np.asarray(s["phi"]).T @ sr.strip_force(
            s["b"], s["a"], w, U, rho, "exact", kappa) @ np.asarray(s["phi"]) * s["width"]
            for s in on.engine.strips())
        ours = np.asarray(on.engine.exact_force(U, w)) * 0.5 * rho * U**2
        assert np.abs(ours - ref).max() <= 1e-12 * np.abs(ref).max()
    steady_on, steady_off = on.engine.exact_force(100.0, 0.0), off.engine.exact_force(100.0, 0.0)
    assert np.abs(steady_on - kappa * steady_off).max() <= 1e-14 * np.abs(steady_off).max()


def test_state_space_operator_with_the_correction_against_the_reference():
    """The state-space aerodynamics (Jones' C on every strip, the μ- and p-methods' model)
    carry the same correction: with the reference's non-circulatory strip forces (its
    strips with the circulatory terms scaled by 0) taken off, the corrected transfer at
    s = jω is κ times the uncorrected one, to rounding; and it is the reference's Jones
    strips scaled by κ to the engine's rounded Jones coefficient c1 (docs/validation.md:
    it moves a flutter q by 1.2e-4)."""
    on, off = goland(HELMBOLD), goland()
    kappa = _factor(on)

    def reference(w, U, factor, aero="jones"):
        return sum(np.asarray(s["phi"]).T @ sr.strip_force(
            s["b"], s["a"], w, U, 1.0, aero, factor) @ np.asarray(s["phi"]) * s["width"]
            for s in on.engine.strips())

    for U, w in POINTS[1:]:
        ours_on = np.asarray(on.engine.aero_transfer(U, 1j * w)) * 0.5 * U**2
        ours_off = np.asarray(off.engine.aero_transfer(U, 1j * w)) * 0.5 * U**2
        apparent = reference(w, U, 0.0)
        scale = np.abs(ours_off).max()
        assert np.abs((ours_on - apparent) - kappa * (ours_off - apparent)).max() <= 1e-12 * scale
        ref = reference(w, U, kappa)
        assert np.abs(ours_on - ref).max() <= 5e-4 * np.abs(ref).max()


def test_divergence_rises_by_one_over_the_factor():
    """Divergence involves the steady circulatory lift only, so the corrected q_D is the
    uncorrected one over the factor, exactly (to the search), and the strip-theory closed form
    GJ (π/2L)² / (2π κ c e) within the 20-element discretisation (2e-3, as uncorrected)."""
    on, off = goland(HELMBOLD), goland()
    kappa = _factor(on)
    q_on, q_off = divergence(on), divergence(off)
    assert q_on is not None and q_off is not None
    assert q_on * kappa == pytest.approx(q_off, rel=1e-9)
    assert q_on == pytest.approx(sr.divergence_q_closed_form(_wing(kappa)[0]), rel=2e-3)


@contextlib.contextmanager
def _quiet():
    """Goland's flutter is past the incompressible theory's validity Mach: those warnings
    are not under test here."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", AsecliWarning)
        yield


def _pk(model):
    with _quiet():
        return flutter(model, vary="speed", method="pk", range=(100.0, 200.0))


def test_pk_flutter_with_the_correction_against_the_reference():
    """p-k with exact Theodorsen on the corrected strips finds the reference's corrected
    flutter point (speed to twice the search tolerance, frequency to 1e-3, as uncorrected),
    and less lift moves it up, beyond the uncorrected speed. (Its size is the reference's:
    flutter couples the unscaled apparent-mass forces with the scaled circulatory ones, so
    it is no simple power of κ.)"""
    on, off = goland(HELMBOLD), goland()
    kappa = _factor(on)
    r_on, r_off = _pk(on), _pk(off)
    assert r_on.upper is not None and r_off.upper is not None
    wing, flight = _wing(kappa)
    ref = sr.flutter(wing, flight["density"], 100.0, 200.0, points=21)
    assert ref is not None
    assert abs(r_on.upper.speed - ref.speed) <= 0.02
    assert r_on.upper.frequency_hz == pytest.approx(ref.frequency_hz, rel=1e-3)
    assert r_on.upper.speed > r_off.upper.speed + 1.0


def test_state_space_and_exact_flutter_agree_with_the_correction():
    """With the correction on, the state-space model (p-method, Jones) and p-k (exact
    Theodorsen) stay within the 2 % they agree to without it."""
    on = goland(HELMBOLD)
    with _quiet():
        p = flutter(on, vary="speed", method="p", range=(100.0, 200.0))
    pk = _pk(on)
    assert p.upper is not None and pk.upper is not None
    assert p.upper.speed == pytest.approx(pk.upper.speed, rel=0.02)
    assert p.upper.frequency_hz == pytest.approx(pk.upper.frequency_hz, rel=0.02)


@pytest.mark.parametrize("aero, regime, message", [
    ('finite_span = "prandtl"', None, "aero.finite_span"),
    ('finite_span = "helmbold"\naspect_ratio = -1', None, "aspect_ratio"),
    ('finite_span = "helmbold"\naspect_ratio = 0', None, "aspect_ratio"),
    ('aspect_ratio = 4', None, "aero.aspect_ratio"),
    ('finite_span = "helmbold"', "piston", "incompressible regime"),
])
def test_refusals_on_a_beam(aero, regime, message):
    with pytest.raises(InvalidInput, match=message):
        text = GOLAND.read_text()
        if regime:
            text = text.replace('regime = "incompressible"', f'regime = "{regime}"').replace(
                "speed = 100.0", "altitude = 0.0").replace("density = 1.225", "mach = 2.0")
        _core.parse_model_data(text + "\n[aero]\n" + aero + "\n", "goland")


def test_refused_on_a_typical_section_and_the_cli_says_so(tmp_path):
    text = (MODELS / "model1.toml").read_text() + "\n[aero]\n" + HELMBOLD + "\n"
    with pytest.raises(InvalidInput, match=r"needs a \[beam\]"):
        _core.parse_model_data(text, "model1")
    bad = tmp_path / "bad.toml"
    bad.write_text(GOLAND.read_text() + '\n[aero]\nfinite_span = "yes"\n')
    out = run_cli("flutter", str(bad), "--json")
    assert out.returncode == 2
    assert out.stdout == "" and len(out.stderr.strip().splitlines()) == 1
    assert "aero.finite_span" in out.stderr


def test_flutter_json_reports_the_correction(tmp_path):
    """`asecli flutter --json` names the correction, the aspect ratio it used and κ (the
    factor on every strip, as the strips list it; Helmbold's at that A); null when off."""
    wing, _ = _wing()
    path = tmp_path / "goland_helmbold.toml"
    path.write_text(GOLAND.read_text() + "\n[aero]\n" + HELMBOLD + "\n")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", AsecliWarning)
        out = run_cli("flutter", str(path), "--vary", "speed", "--method", "pk",
                      "--range", "100", "250", "--json")
        off = run_cli("flutter", str(GOLAND), "--vary", "speed", "--method", "pk",
                      "--range", "100", "250", "--json")
    assert out.returncode == 0, out.stderr
    fs = json.loads(out.stdout)["finite_span"]
    assert fs is not None and fs["correction"] == "helmbold"
    assert fs["aspect_ratio"] == pytest.approx(2 * wing.span / wing.chord, rel=1e-14)
    assert fs["lift_slope_factor"] == pytest.approx(helmbold(fs["aspect_ratio"]), rel=1e-14)
    assert fs["lift_slope_factor"] == _factor(goland(HELMBOLD))
    assert off.returncode == 0, off.stderr
    assert json.loads(off.stdout)["finite_span"] is None
