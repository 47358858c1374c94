"""Describing-function LCO checked against independent computations."""
import math

import numpy as np
import pytest

import asecli
from asecli import _core


def first_harmonic_stiffness(A, delta, k, n=20000):
    """Fourier integral of the dead-zone spring force over one period."""
    t = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    x = A * np.sin(t)
    f = k * np.where(x > delta, x - delta, np.where(x < -delta, x + delta, 0.0))
    return 2.0 * np.mean(f * np.sin(t)) / A


@pytest.mark.parametrize("ratio", [1.01, 1.5, 3.0, 10.0, 100.0])
def test_keq_equals_fourier_integral(ratio):
    delta, k = 0.003, 55.2
    assert _core.freeplay_keq(ratio * delta, delta, k) == pytest.approx(
        first_harmonic_stiffness(ratio * delta, delta, k), rel=1e-6)


def test_lco_points_are_neutrally_stable(model1, model1_path):
    """At each LCO the linear model with k_alpha = k_eq has a critical eigenvalue on
    the imaginary axis at the reported frequency (model rebuilt independently)."""
    r = asecli.lco(model1, 500.0, 0.2)
    assert r.lco
    cond = model1.flight()
    k_full = model1.data.structure.k_alpha
    for b in r.lco:
        data = asecli.load_model(model1_path).data
        data.structure.k_alpha = b.k_eq
        eng = _core.AeroelasticModel(data)
        A = eng.state_space(cond.speed, 2 * 500.0 / cond.speed**2).A
        ev = np.linalg.eigvals(A)
        crit = ev[np.argmax(ev.real)]
        assert abs(crit.real) < 1e-6
        assert abs(crit.imag) / (2 * math.pi) == pytest.approx(b.frequency_hz, abs=1e-6)
        assert _core.freeplay_keq(math.radians(b.amplitude_deg), math.radians(0.2),
                                  k_full) == pytest.approx(b.k_eq, rel=1e-8)


def test_lco_amplitude_scales_with_freeplay(model1):
    curves = asecli.lco_vs_q(model1, [400.0, 550.0], [0.1, 0.2, 0.4])
    for i in range(2):
        a1, a2, a4 = (np.array(c.amplitude_deg[i]) for c in curves)
        assert a1.size > 0, f"no LCO at q = {curves[0].q[i]} Pa: nothing to compare"
        assert a1.shape == a2.shape == a4.shape
        assert np.allclose(a2, 2 * a1) and np.allclose(a4, 4 * a1)


def test_no_lco_without_instability_at_low_q(model1):
    """At q well below where any k_eq in [0, k] is unstable, there is no LCO."""
    scan = asecli.keq_scan(model1, 50.0)
    assert np.all(scan["max_real_part"] < 0)
    assert asecli.lco(model1, 50.0, 0.1).lco == []
