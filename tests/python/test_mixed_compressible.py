"""Mixed H2/H∞ designs on nearly non-minimal plants (docs/mixed.md, "Absorbed weights"):
the LMIs' plant without the states its Hankel singular values mark as not needed
(``minimal_part``), the fallback to the unregularised plant, and case 13's compressible
plant (aerodynamic lag states with Hankel singular values down to 1e-22 of the
largest), each controller checked here on the full plant.

The seeded plants take about a second per design; case 13 about 15 s (the plant 1–2 s,
one Clarabel problem 10–13 s); case 12, which needs the unregularised fallback, about
45 s and is marked slow.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from asecli.errors import NumericalError
from asecli.lti.freqresp import freqresp
from asecli.lti.norms import h2_norm, hinf_norm
from asecli.synthesis import mixed
from asecli.synthesis.mixed import SOLVED, minimal_part, mixed_synthesis
from asecli.synthesis.riccati import closed_loop, hinf_synthesis
from test_absorb import H2 as W_H2, HINF as W_HINF, _channel, _plant as weighted_plant
from test_mixed import H2, HINF, _plant, _sub

# states appended to the seeded plant: driven by u and the plant's states through
# gains of PAD_GAIN, seen in z1 through PAD_GAIN too, so reached and reaching (the
# structural part keeps them) with Hankel singular values ~ PAD_GAIN² of the largest
PAD_POLES, PAD_GAIN = (-2.0, -5.0, -9.0), 1e-7


def _padded(P):
    """``P`` with len(PAD_POLES) nearly uncontrollable and unobservable stable states."""
    import control as ct

    n, k = P.nstates, len(PAD_POLES)
    rng = np.random.default_rng(7)
    A = np.zeros((n + k, n + k))
    A[:n, :n] = P.A
    A[n:, n:] = np.diag(PAD_POLES)
    A[n:, :n] = PAD_GAIN * rng.normal(size=(k, n))
    B = np.vstack([P.B, np.zeros((k, P.ninputs))])
    B[n:, -1] = PAD_GAIN                                   # driven by u
    C = np.hstack([P.C, np.zeros((P.noutputs, k))])
    C[0, n:] = PAD_GAIN                                    # seen in z1
    return ct.ss(A, B, C, P.D, inputs=list(P.input_labels), outputs=list(P.output_labels),
                 states=[f"x{i}" for i in range(n + k)])


@pytest.fixture(scope="module")
def padded():
    return _padded(_plant())


def test_minimal_part_drops_only_the_negligible_states(padded):
    """The padded states leave (Hankel singular values ~ 1e-14 of the largest, below
    MINIMAL_RTOL), the plant's own stay; D is unchanged and every input/output pair's
    frequency response equals the padded plant's to far below the certificate's
    tolerance. The seeded plant itself, minimal, comes back unchanged."""
    Pm, rec = minimal_part(padded, 1, 1)
    assert rec["dropped"] == len(PAD_POLES) and Pm.nstates == padded.nstates - len(PAD_POLES)
    assert 0 < rec["error_bound_rel"] < mixed.MINIMAL_RTOL
    np.testing.assert_array_equal(Pm.D, padded.D)
    assert list(Pm.input_labels) == list(padded.input_labels)
    omega = np.geomspace(1e-3, 1e3, 60)
    G, Gm = freqresp(padded, omega), freqresp(Pm, omega)
    assert np.all(np.isfinite(G)) and np.abs(G).max() > 0
    np.testing.assert_allclose(Gm, G, rtol=0, atol=1e-9 * np.abs(G).max())
    P = _plant()
    same, rec = minimal_part(P, 1, 1)
    assert same is P and rec["dropped"] == 0


def test_mixed_design_on_the_padded_plant_is_certified_on_it(padded):
    """The LMIs solve on the 4 states kept; the controller (4 states) is checked here on
    the padded 7-state plant: the loop stable, γ∞ (AB13DD) and the H2 norm (Gramian)
    recomputed within the LMI bounds."""
    g0 = hinf_synthesis(_channel(padded, HINF), 1, 1).gamma
    r = mixed_synthesis(padded, 1, 1, hinf_channel=HINF, h2_channel=H2, hinf_bound=1.5 * g0)
    assert r.solver["minimal"]["dropped"] == len(PAD_POLES)
    assert r.solver["lmi_states"] == padded.nstates - len(PAD_POLES) == r.controller.nstates
    _recheck(padded, r, 1, 1)
    assert r.gamma_bound <= 1.5 * g0 * (1 + 1e-6)


def test_unregularised_fallback(monkeypatch):
    """Where the regularised LMIs give no controller, the plant as it is is tried: with
    every problem on the regularised plant made to fail (as Clarabel's first step does
    on the compressible q-method cases), the design comes from the unregularised one,
    reports ε = 0 and lists the failed attempt; the loop is checked on the plant."""
    P = weighted_plant()
    real, seen = mixed._bisect, []

    def failing_when_regularised(s, hinf, h2, *args, **kw):
        seen.append(len(hinf[0]) + len(h2[0]))
        if len(seen) == 1:
            raise NumericalError("mixed synthesis: no feasible point (test)")
        return real(s, hinf, h2, *args, **kw)

    monkeypatch.setattr(mixed, "_bisect", failing_when_regularised)
    g0 = hinf_synthesis(_channel(P, W_HINF), 1, 1).gamma
    r = mixed_synthesis(P, 1, 1, hinf_channel=W_HINF, h2_channel=W_H2, hinf_bound=1.5 * g0)
    assert len(seen) == 2 and seen[0] > seen[1]        # regularised first: more inputs
    assert r.regularisation == 0.0
    assert [t["regularisation"] for t in r.solver["dilations"]] == [mixed.REG_EPS, 0.0]
    assert "error" in r.solver["dilations"][0] and "error" not in r.solver["dilations"][1]
    _recheck(P, r, 1, 1)


def test_no_fallback_where_the_regularisation_adds_nothing(monkeypatch):
    """On the regular seeded plant the regularised plant is the plant: a failure there
    is final (one attempt, the error raised), not repeated without the regularisation."""
    P = _plant()
    calls = []

    def failing(*args, **kw):
        calls.append(1)
        raise NumericalError("mixed synthesis: no feasible point (test)")

    monkeypatch.setattr(mixed, "_bisect", failing)
    with pytest.raises(NumericalError, match="no feasible point"):
        mixed_synthesis(P, 1, 1, hinf_channel=HINF, h2_channel=H2, hinf_bound=10.0)
    assert len(calls) == 1


def _case_design(number):
    """The mixed design of ``docs/mixed/case<number>-mixed.toml`` as ``asecli synth``
    makes it (its channels and bound, the CLI's 300 s limit)."""
    from asecli.io.cases import load_case
    from asecli.synthesis.design import mixed_channels

    case = load_case(Path(__file__).parents[2] / "docs" / "mixed" / f"case{number}-mixed.toml")
    p = case.plant()
    r = mixed_synthesis(p.P, p.n_meas, p.n_ctrl, **mixed_channels(p, case.mixed),
                        hinf_bound=case.mixed["hinf_bound"], timeout=300.0)
    return p, r, case.mixed["hinf_bound"]


def _check_case(p, r, bound):
    """The design's controller on the case's full plant: stable loop, the channels'
    norms recomputed here within the bounds, the H∞ bound the case's."""
    assert r.solver["minimal"]["dropped"] > 0          # the aerodynamic lag states
    assert r.solver["status"] in SOLVED
    assert r.gamma_bound <= bound * (1 + 1e-6)
    _recheck(p.P, r, p.n_meas, p.n_ctrl)


def test_case13_mixed_certified():
    """Case 13 (Model 3, g-method, 27 states): certified with the damping and sensor
    channels in H∞ ≤ 0.96 (measured: 9 states dropped, γ∞ 0.6672, ‖T_perf‖₂ 8.203
    against the bound 9.79, one problem)."""
    p, r, bound = _case_design(13)
    _check_case(p, r, bound)
    assert r.regularisation > 0


@pytest.mark.slow
def test_case12_mixed_certified_unregularised():
    """Case 12 (Model 3, q-method, 28 states, δq and sensor channels in H∞ ≤ 3.19): every
    regularised problem ends in a numerical error at Clarabel's first step, the
    unregularised one solves (measured: γ∞ 1.362, ‖T_perf‖₂ 2.611, bound 6.52)."""
    p, r, bound = _case_design(12)
    _check_case(p, r, bound)
    assert r.regularisation == 0.0


def _recheck(P, r, nmeas, ncon):
    """The loop rebuilt here on ``P`` and the channels' norms recomputed (AB13DD, the
    Gramian of the strictly proper part) within the LMI bounds."""
    cl = closed_loop(P, r.controller, nmeas, ncon)
    assert cl.nstates == P.nstates + r.controller.nstates
    assert np.max(np.linalg.eigvals(cl.A).real) < 0
    g = hinf_norm(_sub(cl, *r.hinf_channel))
    assert g == pytest.approx(r.gamma_inf, rel=1e-6) and g <= r.gamma_bound * (1 + r.cert_rtol)
    h = h2_norm(_sub(cl, *r.h2_channel), feedthrough=_sub(P, *r.h2_channel).D)
    assert np.isfinite(h) and h == pytest.approx(r.h2_norm, rel=1e-9)
    assert h <= r.h2_bound * (1 + r.cert_rtol)
