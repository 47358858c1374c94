"""The closed-loop searches of the engine (asecli._core.ControlLoop behind
asecli.closedloop.analysis) against an independent route kept here: the loop assembled
from the engine's plant and close_loop at every point, numpy eigenvalues, a plain scan
and bisection. Case 1's reduced controller at its design airspeed."""
import math

import numpy as np
import pytest

from asecli import _core
from asecli.closedloop import analysis as an
from asecli.io.cases import bundled_case, load_case
from asecli.synthesis.design import design_controller

RANGE = (-3000.0, 14000.0)  # [Pa], as tests/python/test_design.py
MEAS = [("alpha_meas", "alpha_meas")]
CTRL = [("u", "current")]


@pytest.fixture(scope="module")
def loop1():
    case = load_case(bundled_case(1))
    return case, design_controller(case).reduced


def _closed(engine, K, U, q):
    Kc = K.continuous
    Ks = _core.StateSpace(np.asarray(Kc.A, float), np.asarray(Kc.B, float),
                          np.asarray(Kc.C, float), np.asarray(Kc.D, float),
                          list(Kc.state_labels), list(Kc.input_labels), list(Kc.output_labels))
    return _core.close_loop(_core.ase_plant(engine, float(U), float(q)), Ks, MEAS, CTRL).close(0.0)


def _abscissa(S):
    return float(np.max(np.linalg.eigvals(np.asarray(S.A)).real))


def _crossings(f, xs, tol, first_only=False):
    """[(x, unstable_before)] of every sign change of f on the grid xs, bisected to tol."""
    out, fa = [], f(xs[0])
    for a, b in zip(xs[:-1], xs[1:]):
        fb = f(b)
        if (fa >= 0) != (fb >= 0):
            lo, hi, s = a, b, fa >= 0
            while abs(hi - lo) > tol:
                mid = 0.5 * (lo + hi)
                if (f(mid) >= 0) == s:
                    lo = mid
                else:
                    hi = mid
            out.append((0.5 * (lo + hi), s))
            if first_only:
                return out
        fa = fb
    return out


def test_limits_match_a_numpy_scan(loop1):
    case, K = loop1
    eng, U, q0 = case.model.engine, case.design.speed, case.design.q
    f = lambda q: _abscissa(_closed(eng, K, U, q))  # noqa: E731
    assert f(q0) < 0
    ref = {}
    for side, end in (("upper", RANGE[1]), ("lower", RANGE[0])):
        # Refined far below the searches' 0.01 Pa, so each is held to its own guarantee.
        hit = _crossings(f, np.linspace(q0, end, an.SCAN_POINTS + 1), 1e-6, first_only=True)
        assert hit, side
        q = hit[0][0]
        ev = np.linalg.eigvals(np.asarray(_closed(eng, K, U, q).A))
        ref[side] = (q, abs(ev[np.argmax(ev.real)].imag) / (2 * math.pi))
    p = an.rebuilt_limits(case.model, K, U, q0, RANGE, adaptive=False)
    pa = an.rebuilt_limits(case.model, K, U, q0, RANGE)
    mu = an.instability_limits(case.model, K, U, q0, RANGE)
    rmu = an.real_mu_limits(case.model, K, U, q0)
    assert not p.unstable_at_design and not mu.unstable_at_design
    for side in ("upper", "lower"):
        q, fz = ref[side]
        # Same grid, Brent to half the 0.01 Pa tolerance: within 0.005 Pa of the root.
        assert abs(getattr(p, side).q - q) <= 0.005
        assert getattr(p, side).frequency_hz == pytest.approx(fz, rel=1e-6)
        # The adaptive scan (the default) brackets the same crossing on its own points.
        assert abs(getattr(pa, side).q - q) <= 0.01
        assert getattr(pa, side).frequency_hz == pytest.approx(fz, rel=1e-6)
        # Brent on the δq LFT and the real-μ sweep: within their tolerances.
        assert abs(getattr(mu, side).q - q) <= 0.02
        assert abs(rmu[side]["q"] - q) <= 0.05
        assert getattr(mu, side).frequency_hz == pytest.approx(fz, rel=1e-4)


def test_envelope_matches_a_numpy_scan(loop1):
    case, K = loop1
    eng = case.model.engine
    alts, q_max, points, tol = [0.0, 10000.0], 14000.0, 30, 1e-3
    ours = an.closed_loop_envelope(case.model, K, alts, q_max, points=points, tolerance=tol)
    n = 0
    for h, line in zip(alts, ours):
        atm = _core.isa(h)
        rho = atm.density
        hi = max(min(math.sqrt(2 * q_max / rho), 0.8 * atm.speed_of_sound), 1.0)
        assert line["speed_range"] == pytest.approx([0.5, hi], rel=1e-12)
        ref = _crossings(lambda v: _abscissa(_closed(eng, K, v, 0.5 * rho * v * v)),
                         np.linspace(0.5, hi, points), tol)
        assert [b["becomes"] for b in line["boundaries"]] == \
            ["stable" if s else "unstable" for _, s in ref]
        for b, (v, _) in zip(line["boundaries"], ref):
            assert b["speed"] == pytest.approx(v, abs=1e-9)
            assert b["q"] == pytest.approx(0.5 * rho * v * v, rel=1e-9)
        n += len(ref)
    assert n > 0  # otherwise the comparison says nothing


def test_lco_crossings_match_a_numpy_scan(loop1):
    case, K = loop1
    U = case.design.speed
    mu = an.instability_limits(case.model, K, U, case.design.q, RANGE)
    q = 0.98 * mu.upper.q  # a softened transmission flutters just below the limit
    k = case.model.data.structure.k_alpha
    ours = an.closed_loop_lco(case.model, K, U, q, [0.05])

    def loop_at(ke):
        return _closed(case.model.engine.with_pitch_stiffness(max(ke, 1e-9 * k)), K, U, q)

    ref = _crossings(lambda ke: _abscissa(loop_at(ke)), np.linspace(0.0, k, 201), 1e-9 * k)
    assert ref, "no LCO crossing at this q: the comparison says nothing"
    assert len(ours["crossings"]) == len(ref)
    for c, (ke, unstable_below) in zip(ours["crossings"], ref):
        S = loop_at(ke)
        ev, vec = np.linalg.eig(np.asarray(S.A))
        i = int(np.argmax(ev.real))
        C = np.asarray(S.C)
        a, t = (C[S.outputs.index(n)] @ vec[:, i] for n in ("alpha", "theta"))
        assert c["k_eq"] == pytest.approx(ke, abs=1e-7 * k)
        assert c["stable"] == unstable_below
        assert c["frequency_hz"] == pytest.approx(abs(ev[i].imag) / (2 * math.pi), rel=1e-6)
        assert c["pitch_per_deflection"] == pytest.approx(abs(a) / abs(a - t), rel=1e-6)
    assert ours["linear_unstable"] == (_abscissa(loop_at(k)) >= 0)
