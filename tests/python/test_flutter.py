"""Flutter results checked by independent routes (docs/user-guide.md (Flutter methods); DEVELOPERS 'Validation')."""
import math

import numpy as np
import pytest

import asecli
from asecli import _core
from asecli.errors import AsecliWarning


def test_mu_method_equals_independent_numpy_model(model1, baseline):
    """bench/baseline.py assembles the Jones model independently in numpy."""
    cond = model1.flight()
    params, _ = baseline.load_model(None)
    q_np, f_np = baseline.flutter_search(params, cond.speed, q_lo=cond.q, q_hi=cond.q + 2000,
                                         tol=0.01)
    r = asecli.flutter(model1)
    assert r.upper.q == pytest.approx(q_np, abs=0.02)
    assert r.upper.frequency_hz == pytest.approx(f_np, abs=1e-3)
    A_np = baseline.build_A(params, cond.speed, cond.density)
    A = model1.engine.state_space(cond.speed, cond.density).A
    assert np.allclose(np.sort_complex(np.linalg.eigvals(A)),
                       np.sort_complex(np.linalg.eigvals(A_np)), rtol=1e-10)


def test_lft_mu_search_equals_rebuilt_p_method(model1):
    mu = asecli.flutter(model1, method="mu")
    p = asecli.flutter(model1, method="p")
    assert mu.upper.q == pytest.approx(p.upper.q, abs=0.02)  # both to 0.01 Pa
    assert mu.upper.frequency_hz == pytest.approx(p.upper.frequency_hz, abs=1e-4)


def test_bisection_and_brent_agree(model1):
    a = asecli.flutter(model1, algorithm="bisection")
    b = asecli.flutter(model1, algorithm="brent")
    assert a.upper.q == pytest.approx(b.upper.q, abs=0.02)


def test_real_mu_frequency_sweep_equals_eigenvalue_search(model1):
    """Genuine frequency sweep of real μ for δq I2: 1/μ at the real-axis crossing."""
    cond = model1.flight()
    lft = model1.engine.dq_lft(cond.speed, cond.q)
    peak = _core.real_mu_sweep(lft, 1, np.linspace(0.0, 100.0, 4001).tolist())
    r = asecli.flutter(model1)
    assert cond.q + peak.delta_q == pytest.approx(r.upper.q, abs=0.02)
    assert peak.omega / (2 * math.pi) == pytest.approx(r.upper.frequency_hz, abs=1e-3)


def test_exact_theodorsen_pk_and_k_agree_and_bound_jones(model1):
    pk = asecli.flutter(model1, method="pk")
    k = asecli.flutter(model1, method="k")
    jones = asecli.flutter(model1, method="mu")
    assert pk.upper.q == pytest.approx(k.upper.q, abs=0.02)
    assert pk.upper.frequency_hz == pytest.approx(k.upper.frequency_hz, abs=1e-3)
    # Jones' C(p̄) is within ~0.015 of the exact C(k) near k = 0.2: a ~1-2 % shift.
    assert abs(jones.upper.q / pk.upper.q - 1) < 0.03


def test_speed_methods_agree(model1):
    p = asecli.flutter(model1, vary="speed", method="p")
    mu = asecli.flutter(model1, vary="speed", method="mu")  # source iteration, 1 % stop rule
    pk = asecli.flutter(model1, vary="speed", method="pk")
    k = asecli.flutter(model1, vary="speed", method="k")
    assert mu.upper.speed == pytest.approx(p.upper.speed, rel=0.01)
    assert pk.upper.speed == pytest.approx(k.upper.speed, abs=0.02)
    # fixed density, so the flutter q of the speed search is consistent with the q search
    # at the flutter speed (same physical point reached by two routes)
    cond = asecli.FlightCondition(p.upper.speed, p.density)
    q_at = asecli.flutter(model1, condition=cond, method="mu")
    assert q_at.upper.q == pytest.approx(p.upper.q, abs=0.05)


def test_sweep_refines_the_first_crossing(model1):
    s = asecli.sweep(model1, vary="q", start=0.0, stop=1000.0, points=101)
    flut = asecli.flutter(model1)
    assert s.flutter.q == pytest.approx(flut.upper.q, abs=0.02)
    # the tracked mode that goes unstable changes damping sign around the crossing
    i = np.searchsorted(s.values, s.flutter.q)
    signs = [np.sign(m.damping_ratio[i - 1]) != np.sign(m.damping_ratio[i]) for m in s.modes]
    assert sum(signs) == 1


def test_sweep_tracking_is_continuous(model1):
    s = asecli.sweep(model1, vary="q", start=0.0, stop=1500.0, points=301)
    for m in s.modes:
        steps = np.abs(np.diff(m.eigenvalues))
        assert steps.max() < 10 * np.median(steps) + 1e-9, m.label


def test_envelope_sea_level_equals_speed_search(model1):
    env = asecli.envelope(model1, [0.0, 5000.0])
    sl = _core.isa(0.0)
    p = asecli.flutter(model1, vary="speed", method="p",
                       condition=asecli.FlightCondition(20.0, sl.density))
    assert env.points[0]["speed"] == pytest.approx(p.upper.speed, abs=0.02)
    # thinner air: higher flutter speed
    assert env.points[1]["speed"] > env.points[0]["speed"]


def test_model1_has_no_divergence(model1):
    assert asecli.divergence(model1) is None  # EA at 20 % chord, ahead of the AC


def test_pk_margin_jump_is_not_reported_as_a_boundary():
    """Goland's wing at 100 m/s, q varied: the μ-method's first boundary is the divergence
    (a real root, ω = 0) at the closed form's q_D = 39 kPa, unstable above it. p-k follows
    the modes' oscillatory roots and reaches the divergent real root only near 115 kPa,
    where its margin changes sign by a jump: that sign change is flagged
    (`pk-margin-jump`: just beyond it the margin is not positive, or halving the step
    does not halve it), not reported as a boundary."""
    from conftest import MODELS

    model = asecli.load_model(MODELS / "goland_wing.toml")
    U = model.flight().speed
    K, Q0 = model.engine.stiffness(), np.real(model.engine.exact_force(U, 1e-9))
    mu = np.linalg.eigvals(np.linalg.solve(K, Q0))
    q_div = min(1 / m.real for m in mu if abs(m.imag) < 1e-12 * abs(m) and m.real > 0)
    with pytest.warns(AsecliWarning) as rec:
        ref = asecli.flutter(model, vary="q", method="mu")
        pk = asecli.flutter(model, vary="q", method="pk")
    assert ref.upper is not None and ref.upper.frequency_hz == 0.0
    assert ref.upper.q == pytest.approx(q_div, rel=1e-6)
    codes = [w.message.code for w in rec]
    assert "pk-margin-jump" in codes
    assert pk.upper is None
    # The jump is real: the p-k margin stays negative up to just below it and is
    # positive beyond, though the state space is unstable all along from q_D.
    flagged = next(w.message for w in rec if w.message.code == "pk-margin-jump")
    q_jump = float(str(flagged).split("q = ")[1].split(" Pa")[0])
    assert q_jump > 2 * q_div
    margin = lambda q: max(r.p.real for r in _core.pk_roots(model.engine, U, 2 * q / U**2))  # noqa: E731
    assert margin(0.98 * q_jump) < 0 < margin(1.02 * q_jump)
    A = model.engine.state_space(U, 2 * 0.98 * q_jump / U**2).A
    assert np.linalg.eigvals(A).real.max() > 0
