"""Absorbed weights (asecli.synthesis.absorb, docs/mixed.md "Absorbed weights"): the
plant with its invertible control and measurement weights moved into the controller is
an exact change of the synthesis plant — every closed-loop transfer of (P, K) equals
that of (P̃, K̃) — and the mixed design on it is certified on the plant P itself.

A seeded 4-state plant is given a lead weight on its control (pole 1e3, zero 10, as
W_act) and one on its measurement noise (pole 1e4, zero 1, as W_s2); each design here
takes a second or two. Case 4's plant checks the weights found on a bundled plant.
"""
from __future__ import annotations

import numpy as np
import pytest

from asecli.errors import NumericalError
from asecli.lti.freqresp import freqresp
from asecli.lti.norms import h2_norm, hinf_norm
from asecli.synthesis import absorb
from asecli.synthesis.absorb import absorbable_weights, shifted_plant
from asecli.synthesis.mixed import mixed_synthesis
from asecli.synthesis.riccati import closed_loop, hinf_synthesis

W = ["d1", "d2", "n"]
Z = ["z1", "z2", "e_u"]
HINF = (["d1", "n"], ["z1", "e_u"])
H2 = (["d2", "n"], ["z2", "e_u"])
# (pole, zero, low-frequency gain) of the control weight W_u and the noise weight W_n
W_U, W_N = (-1e3, -10.0, 0.5), (-1e4, -1.0, 0.2)


def _lead(pole, zero, gain):
    """(a, b, c, d) of gain (s/|zero| + 1)/(s/|pole| + 1): a = pole, d = gain·pole/zero,
    and a − b c / d = zero (b = 1)."""
    d = gain * pole / zero
    return pole, 1.0, (pole - zero) * d, d


def _plant(seed=3, n=4):
    """A generic (unstable) 4-state plant with disturbances d1, d2, z1, z2 as in
    test_mixed.py, the control weighted by W_u (e_u = W_u u, its state driven by u
    alone) and the measurement's noise shaped by W_n (y = C2 x + 0.3 d2 + W_n n: a
    direct term besides the weight's, as d_n in the case plants' alpha_meas)."""
    import control as ct

    rng = np.random.default_rng(seed)
    A = np.zeros((n + 2, n + 2))
    A[:n, :n] = rng.normal(size=(n, n)) - 0.5 * np.eye(n)
    au, bu, cu, du = _lead(*W_U)
    an, bn, cn, dn = _lead(*W_N)
    A[n, n], A[n + 1, n + 1] = au, an
    B = np.zeros((n + 2, 4))                       # d1, d2, n, u
    B[:n, :2] = rng.normal(size=(n, 2))
    B[:n, 3] = rng.normal(size=n)
    B[n, 3], B[n + 1, 2] = bu, bn
    C = np.zeros((4, n + 2))                       # z1, z2, e_u, y
    C[:2, :n] = rng.normal(size=(2, n))
    C[3, :n] = rng.normal(size=n)
    C[2, n], C[3, n + 1] = cu, cn
    D = np.zeros((4, 4))
    D[2, 3], D[3, 2] = du, dn
    D[3, 1] = 0.3
    return ct.ss(A, B, C, D, inputs=W + ["u"], outputs=Z + ["y"],
                 states=[f"x{i}" for i in range(n)] + ["W_u_x0", "W_n_x0"])


@pytest.fixture(scope="module")
def plant():
    return _plant()


def test_weights_found_by_structure(plant):
    """Exactly the two lead weights are found, each with its own pole and zero."""
    found = {w.state: w for w in absorbable_weights(plant, 1, 1)}
    assert set(found) == {"W_u_x0", "W_n_x0"}
    u, n = found["W_u_x0"], found["W_n_x0"]
    assert (u.side, u.signal, u.output) == ("control", "u", "e_u")
    assert (n.side, n.signal, n.output) == ("measurement", "n", "y")
    assert (u.pole, n.pole) == (W_U[0], W_N[0])
    assert u.zero == pytest.approx(W_U[1], rel=1e-12)
    assert n.zero == pytest.approx(W_N[1], rel=1e-12)


def test_shifted_plant_replaces_poles_by_zeros(plant):
    """P̃ has the plant's poles with each weight's pole replaced by its zero."""
    sp = shifted_plant(plant, 1, 1)
    before = np.sort_complex(np.linalg.eigvals(plant.A))
    after = np.sort_complex(np.linalg.eigvals(sp.P.A))
    expected = np.sort_complex(np.concatenate([
        before[~np.isin(before.real, [W_U[0], W_N[0]])], [W_U[1], W_N[1]]]))
    assert len(after) == len(expected) == plant.nstates
    np.testing.assert_allclose(after, expected, rtol=1e-9)


def test_absorption_is_exact(plant):
    """For a controller K̃ of P̃ (SB10AD's), K = W_u⁻¹ K̃ W_n⁻¹ gives (P, K) the closed
    loop of (P̃, K̃): the same frequency response on every w → z pair, and the same
    poles plus the two weights' own (cancelled) poles. SB10AD's optimal γ is the same
    on both plants (the achievable closed loops are the same)."""
    sp = shifted_plant(plant, 1, 1)
    ric = hinf_synthesis(sp.P, 1, 1)
    assert ric.converged
    K = sp.controller(ric.controller)
    assert K.nstates == ric.controller.nstates + 2
    cl, cls = closed_loop(plant, K, 1, 1), closed_loop(sp.P, ric.controller, 1, 1)
    omega = np.geomspace(1e-3, 1e6, 120)
    G, Gs = freqresp(cl, omega), freqresp(cls, omega)
    assert np.abs(G).max() > 0
    np.testing.assert_allclose(G, Gs, rtol=1e-8, atol=1e-10 * np.abs(G).max())
    poles = np.sort_complex(np.linalg.eigvals(cl.A))
    expected = np.sort_complex(np.concatenate([np.linalg.eigvals(cls.A), [W_U[0], W_N[0]]]))
    np.testing.assert_allclose(poles, expected, rtol=1e-6)
    assert hinf_synthesis(plant, 1, 1).gamma == pytest.approx(ric.gamma, rel=2e-3)


def test_case4_weights_absorbed_exactly():
    """On case 4's plant (17 states) the weights found are W_s2 and W_act, the pole span
    falls from 6.4 to 3.4 decades, and the loop of SB10HD's controller of P̃ lifted to P
    has (P̃, K̃)'s frequency response (measured 3e-8 of the largest; with SB10AD's
    controller, whose A has condition 2e11, 4e-5: presumably rounding, not established;
    the formulas are exact to 2e-10 on the seeded plant, which has the same terms)."""
    from asecli.io.cases import bundled_case, load_case
    from asecli.synthesis.riccati import h2_synthesis

    P = load_case(bundled_case(4)).plant().P
    sp = shifted_plant(P, 2, 1)
    assert [(w.state, w.side) for w in sp.weights] == [("W_s2_x0", "measurement"),
                                                       ("W_act_x0", "control")]

    def decades(A):
        m = np.abs(np.linalg.eigvals(A))
        return np.log10(m.max() / m.min())

    assert decades(P.A) > 6.3 and decades(sp.P.A) < 3.5
    Kt = h2_synthesis(sp.P, 2, 1, ignore_d11=True).controller
    omega = np.geomspace(1e-3, 1e6, 120)
    G = freqresp(closed_loop(P, sp.controller(Kt), 2, 1), omega)
    Gs = freqresp(closed_loop(sp.P, Kt, 2, 1), omega)
    assert np.abs(Gs).max() > 0
    np.testing.assert_allclose(G, Gs, rtol=0, atol=1e-6 * np.abs(Gs).max())


def _sub(sys, inputs, outputs):
    import control as ct

    cols = [list(sys.input_labels).index(s) for s in inputs]
    rows = [list(sys.output_labels).index(s) for s in outputs]
    return ct.ss(sys.A, sys.B[:, cols], sys.C[rows], sys.D[np.ix_(rows, cols)])


def test_mixed_design_certified_on_the_plant(plant):
    """The mixed design absorbs both weights (the default with both objectives) and its
    controller, of the plant's order + 2, is re-checked here on P itself: the loop
    stable, γ∞ of the H∞ channel (AB13DD) and the H2 norm (Gramian) within the bounds.
    (Without absorption, ``absorb=False``, the bound is 20.03 against 16.71: measured,
    not asserted.)"""
    g0 = hinf_synthesis(_channel(plant, HINF), 1, 1).gamma
    r = mixed_synthesis(plant, 1, 1, hinf_channel=HINF, h2_channel=H2, hinf_bound=1.5 * g0)
    assert [w["state"] for w in r.solver["absorbed"]] == ["W_u_x0", "W_n_x0"]
    assert r.controller.nstates == plant.nstates + 2
    cl = closed_loop(plant, r.controller, 1, 1)
    assert list(cl.state_labels[:plant.nstates]) == list(plant.state_labels)
    assert np.max(np.linalg.eigvals(cl.A).real) < 0
    g = hinf_norm(_sub(cl, *HINF))
    h = h2_norm(_sub(cl, *H2))
    assert g == pytest.approx(r.gamma_inf, rel=1e-6) and g <= r.gamma_bound * (1 + r.cert_rtol)
    assert r.gamma_bound <= 1.5 * g0 * (1 + 1e-6)
    assert np.isfinite(h) and h == pytest.approx(r.h2_norm, rel=1e-9)
    assert h <= r.h2_bound * (1 + r.cert_rtol)


def _channel(P, channel):
    import control as ct

    ins, outs = list(channel[0]) + ["u"], list(channel[1]) + ["y"]
    cols = [list(P.input_labels).index(s) for s in ins]
    rows = [list(P.output_labels).index(s) for s in outs]
    return ct.ss(P.A, P.B[:, cols], P.C[rows], P.D[np.ix_(rows, cols)], inputs=ins,
                 outputs=outs)


def _with_weights(sp, weights):
    """``sp`` lifting its controllers through ``weights`` only."""
    import dataclasses

    return dataclasses.replace(sp, weights=tuple(weights))


def test_nothing_certified_when_the_plant_check_fails(plant, monkeypatch):
    """The certificate is the plant's, not the LMIs' plant's: with the lift back to P
    made wrong (the control weight's inverse left out of K, so K = K̃ W_n⁻¹ only), the
    LMI point is as good as before but the loop on P is not the certified one, and no
    controller is returned (NumericalError, exit 3)."""
    real = absorb.ShiftedPlant.controller

    def wrong(self, Kt):
        return real(_with_weights(self, [w for w in self.weights
                                         if w.side == "measurement"]), Kt)

    g0 = hinf_synthesis(_channel(plant, HINF), 1, 1).gamma
    kw = dict(hinf_channel=HINF, h2_channel=H2, hinf_bound=1.5 * g0)
    mixed_synthesis(plant, 1, 1, **kw)            # certified with the right lift
    monkeypatch.setattr(absorb.ShiftedPlant, "controller", wrong)
    with pytest.raises(NumericalError, match="fails the LMI certificate|does not stabilise"):
        mixed_synthesis(plant, 1, 1, **kw)
