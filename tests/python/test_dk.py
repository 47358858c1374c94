"""μ-synthesis by D-K iteration (asecli.synthesis.dk, docs/user-guide.md (Controller design)).

The expensive end-to-end run (``asecli synth 3 --json --quiet --out K.json``) is
started in a subprocess when the module starts and collected by the last tests, so
that it overlaps the in-process tests. Expected values are derived in the tests
themselves (independent μ sweeps of the controllers, frequency responses built
here), never copied from a previous run.
"""
import json
import math
import os
import subprocess

import numpy as np
import pytest

from asecli.synthesis import dk

from asecli import mu
from asecli.lti.freqresp import freqresp
from asecli.io.cases import bundled_case, load_case
from asecli.errors import InvalidInput, NumericalError
from asecli.synthesis.riccati import closed_loop, hinf_synthesis

DB = 20 / math.log(10)


# ------------------------------------------------------------------ the CLI run (background)

class _Background:
    def __init__(self, tmp):
        self.out = tmp / "K3.json"
        # one BLAS thread: the run overlaps the in-process tests on few cores
        env = dict(os.environ, PYTHONWARNINGS="ignore", OPENBLAS_NUM_THREADS="1",
                   OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")
        self.proc = subprocess.Popen(["asecli", "synth", "3", "--json", "--quiet", "--out",
                                      str(self.out)], stdout=subprocess.PIPE,
                                     stderr=subprocess.PIPE, text=True, env=env)
        self._done = None

    def result(self):
        if self._done is None:
            out, err = self.proc.communicate(timeout=400)
            self._done = (self.proc.returncode, out, err)
        return self._done


@pytest.fixture(scope="module", autouse=True)
def synth3(tmp_path_factory):
    bg = _Background(tmp_path_factory.mktemp("dk"))
    yield bg
    if bg.proc.poll() is None:
        bg.proc.kill()
        bg.proc.wait()


@pytest.fixture(scope="module")
def plant9():
    return load_case(bundled_case(9)).plant()


@pytest.fixture(scope="module")
def plant3():
    return load_case(bundled_case(3)).plant()


# ------------------------------------------------------------------ structures, ab13md

def test_structures_follow_the_plant_channels(plant3, plant9):
    s3 = dk.structures(plant3.channels)
    assert [(b.kind, b.size) for b in s3["synthesis"]] == [
        ("complex", 1), ("complex", 1), ("full", (1, 1)), ("full", (4, 2))]
    assert [(b.kind, b.size) for b in s3["true"]] == [
        ("real", 2), ("full", (1, 1)), ("full", (4, 2))]
    assert [(b.kind, b.size) for b in s3["repeated_complex"]][0] == ("complex", 2)
    assert [name for name, _, _ in s3["scaled"]] == ["dq[0]", "dq[1]", "sensor"]
    # the scaled indices are the plant's own signal positions
    for name, wi, zi in s3["scaled"]:
        w, z = plant3.P.input_labels[wi], plant3.P.output_labels[zi]
        assert (w, z) in {("w_q1", "z_q1"), ("w_q2", "z_q2"), ("w_s", "z_s")}
    s9 = dk.structures(plant9.channels)
    assert [(b.kind, b.size) for b in s9["true"]][0] == ("real", 1)
    assert s9["synthesis"].m_shape == (4, 6)


def test_ab13md_cross_check_of_the_upper_bound():
    rng = np.random.default_rng(3)
    S = mu.BlockStructure([("complex", 1), ("complex", 1), ("full", (1, 1)), ("full", (4, 2))])
    for _ in range(3):
        M = rng.standard_normal(S.m_shape) + 1j * rng.standard_normal(S.m_shape)
        ours = mu.mu_upper(M, S).bound
        assert dk.ab13md_upper(M, S) == pytest.approx(ours, rel=2e-4)
    with pytest.raises(InvalidInput, match="repeated"):
        dk.ab13md_upper(np.zeros((2, 2)), mu.BlockStructure([("complex", 2)]))


# ------------------------------------------------------------------ D-scale fits

def _known(s):
    return 3.0 * (s * s + 2 * 0.3 * 5 * s + 25) / (s * s + 2 * 0.5 * 40 * s + 1600)


def test_fit_recovers_a_known_stable_minimum_phase_function():
    om = np.logspace(-1, 3, 60)
    mag = np.abs(_known(1j * om))
    fit = dk.fit_dscale(om, mag, 2, name="known")
    sys = fit.system
    resp = np.array([complex(sys(1j * w)) for w in om])
    err = DB * np.abs(np.log(np.abs(resp) / mag))
    assert err.max() < 0.05 and fit.max_db == pytest.approx(err.max(), abs=1e-9)
    assert np.all(np.linalg.eigvals(sys.A).real < 0)
    assert np.all(np.linalg.eigvals(sys.A - sys.B @ sys.C / sys.D[0, 0]).real < 0)
    # cross-check with SLICOT SB10YD, fed the data with its minimum phase (Bode's
    # gain-phase integral, checked against the known function's phase)
    assert np.abs(dk._min_phase(om, mag) - np.angle(_known(1j * om))).max() < 0.03
    A, B, C, D = dk._sb10yd(om, mag, 2)
    sb = (C @ np.linalg.solve(1j * om[:, None, None] * np.eye(2) - A, B))[:, 0, 0] + D[0, 0]
    assert DB * np.abs(np.log(np.abs(sb) / mag)).max() < 0.2
    # the least-squares refinement (started from SB10YD's poles and zeros) is no worse
    assert fit.rms_db <= DB * math.sqrt(np.mean(np.log(np.abs(sb) / mag) ** 2)) + 1e-9
    # higher orders fit at least as well; a constant fits constant data exactly
    assert dk.fit_dscale(om, mag, 4).rms_db <= fit.rms_db + 1e-6
    c = dk.fit_dscale(om, np.full(om.size, 2.5), 0)
    assert c.system.nstates == 0 and float(c.system.D[0, 0]) == pytest.approx(2.5, rel=1e-12)


def test_fit_of_the_case9_dscales_tracks_the_data_near_the_peak(plant9):
    S = dk.structures(plant9.channels)
    h = hinf_synthesis(plant9.P, plant9.n_meas, plant9.n_ctrl, timeout=60)
    om = dk.default_grid(40)
    sw = mu.mu_sweep(h.closed_loop, S["synthesis"], om, polish=1)
    data = dk.dscale_data(sw, S["synthesis"], S["scaled"])
    # the data are the sweep's certificates: scaling M by them gives the upper bound
    Ms = freqresp(h.closed_loop, om)[:, :4, :6]
    L, R = np.ones((om.size, 4)), np.ones((om.size, 6))
    for k, (_, wi, zi) in enumerate(S["scaled"]):
        L[:, zi], R[:, wi] = data[:, k], 1 / data[:, k]
    sig = np.linalg.svd(L[:, :, None] * Ms * R[:, None, :], compute_uv=False)[:, 0]
    assert np.allclose(sig, sw.upper, rtol=1e-5)
    wts = np.maximum((sw.upper / sw.upper.max()) ** 4, 1e-3)
    near = sw.upper > 0.9 * sw.upper.max()
    Lf, Rf = np.ones((om.size, 4)), np.ones((om.size, 6))
    for k, (name, wi, zi) in enumerate(S["scaled"]):
        fit = dk.fit_dscale(om, data[:, k], 2, weights=wts, name=name)
        resp = np.abs([complex(fit.system(1j * w)) for w in om])
        err = DB * np.log(resp / data[:, k])
        # the reported errors are those of the returned system
        assert fit.max_db == pytest.approx(np.abs(err).max(), rel=1e-6)
        assert fit.rms_db == pytest.approx(math.sqrt(np.sum(wts * err**2) / wts.sum()), rel=1e-6)
        Lf[:, zi], Rf[:, wi] = resp, 1 / resp
    # Where μ is within 10 % of its peak the fitted scalings keep the scaled σ̄ within 2 %
    # of the optimal bound. (Each D by itself can be ill-determined there — the bound is
    # flat in it — and its data then change by dB with the BLAS's rounding, so the fit
    # is judged by the bound it gives.)
    fitted = np.linalg.svd(Lf[:, :, None] * Ms * Rf[:, None, :], compute_uv=False)[:, 0]
    assert np.all(fitted[near] <= 1.02 * sw.upper[near])


def test_bad_fit_inputs_raise():
    om = np.logspace(0, 2, 10)
    mag = np.ones(10)
    for order in (-1, 1.5, True, 9, "2"):
        with pytest.raises(InvalidInput, match="order"):
            dk.fit_dscale(om, mag, order)
    with pytest.raises(InvalidInput, match="data points"):
        dk.fit_dscale(om[:3], mag[:3], 3)
    with pytest.raises(InvalidInput, match="positive"):
        dk.fit_dscale(om, -mag, 1)
    with pytest.raises(InvalidInput, match="increasing"):
        dk.fit_dscale(om[::-1], mag, 1)
    with pytest.raises(InvalidInput, match="weights"):
        dk.fit_dscale(om, mag, 1, weights=np.zeros(10))


# ------------------------------------------------------------------ scaled plant

def test_scaled_plant_equals_D_P_Dinv(plant3):
    P = plant3.P
    S = dk.structures(plant3.channels)
    before = [np.array(M, copy=True) for M in (P.A, P.B, P.C, P.D)]
    om = np.logspace(-1, 3, 40)
    fits = [dk.fit_dscale(om, np.abs(_known(1j * om)), 2),
            dk.fit_dscale(om, np.abs((1j * om + 3) / (1j * om + 30)), 1),
            dk.fit_dscale(om, np.full(om.size, 0.2), 0)]
    Ps = dk.scaled_plant(P, fits, S["scaled"], plant3.n_meas, plant3.n_ctrl)
    assert Ps.nstates == P.nstates + 2 * 3
    assert list(Ps.input_labels) == list(P.input_labels)
    assert list(Ps.output_labels) == list(P.output_labels)
    for M, B in zip((P.A, P.B, P.C, P.D), before):      # the plant is not modified
        assert np.array_equal(np.asarray(M), B)
    for w in (0.05, 2.0, 17.0, 300.0):
        G = np.asarray(P(1j * w))
        L, R = np.ones(G.shape[0], complex), np.ones(G.shape[1], complex)
        for f, (_, wi, zi) in zip(fits, S["scaled"]):
            d = complex(f.system(1j * w))
            L[zi], R[wi] = d, 1 / d
        ref = L[:, None] * G * R[None, :]
        got = np.asarray(Ps(1j * w))
        scale = np.abs(L)[:, None] * np.abs(G).max() * np.abs(R)[None, :]
        assert np.all(np.abs(got - ref) <= 1e-8 * scale + 1e-12)
    with pytest.raises(InvalidInput, match="fits"):
        dk.scaled_plant(P, fits[:2], S["scaled"], 2, 1)


# ------------------------------------------------------------------ the iteration

def test_dk_iteration_bad_settings_raise(plant9):
    for kw, match in ((dict(fit_order=-1), "order"), (dict(fit_order=(2,)), "scaled channels"),
                      (dict(max_iter=0), "max_iter"), (dict(rtol=1.5), "rtol"),
                      (dict(points=4), "grid"), (dict(time_limit=0), "time_limit"),
                      (dict(mu_target=-1), "mu_target")):
        with pytest.raises(InvalidInput, match=match):
            dk.dk_synthesis(plant9, **kw)


@pytest.mark.slow
def test_dk_case9_history_is_sane(plant9):
    S = dk.structures(plant9.channels)["synthesis"]
    r = dk.dk_synthesis(plant9, fit_order=(2, 1), max_iter=1, points=30, mu_target=None,
                        check=False, timeout=60)
    h = r.history
    assert [s.iteration for s in h] == list(range(len(h))) and len(h) >= 2
    assert r.stop_reason in ("no_improvement", "max_iter", "diverging")
    assert len(h) == 2 or r.stop_reason != "max_iter"
    assert h[0].fit_orders == [] and h[0].controller_order == plant9.n_states
    for s in h[1:]:
        assert s.fit_orders == [2, 1] and [f["order"] for f in s.fits] == [2, 1]
        assert s.controller_order == plant9.n_states + 2 * 3
    for s in h:
        assert s.stable and 0 < s.mu_lower <= s.mu_upper * (1 + 1e-9)
        # μ ≤ σ̄(D T D⁻¹) ≤ γ for the fitted D of the scaled synthesis (and D = I at 0)
        assert s.mu_upper <= s.gamma * (1 + 1e-4)
    assert r.mu_peak == min(s.mu_upper for s in h) == h[r.best].mu_upper
    assert r.controller.nstates == h[r.best].controller_order
    # the returned loop is the controller with the unscaled plant; μ recomputed
    cl = closed_loop(plant9.P, r.controller, 2, 1)
    sw = mu.mu_sweep(cl, S, dk.default_grid(30))
    assert sw.peak.upper == pytest.approx(r.mu_peak, rel=1e-3)
    assert r.mu_peak < h[0].mu_upper                  # D-K improved on the H∞ design
    json.dumps(r.to_dict(), allow_nan=False)
    assert "D-K" in r.summary()


def test_a_failing_synthesis_returns_the_best_so_far(plant9, monkeypatch):
    real = dk.hinf_synthesis
    calls = []

    def flaky(*a, **kw):
        calls.append(1)
        if len(calls) > 1:
            raise NumericalError("H∞ synthesis timed out after 1 s (test)")
        return real(*a, **kw)

    monkeypatch.setattr(dk, "hinf_synthesis", flaky)
    r = dk.dk_synthesis(plant9, fit_order=1, points=30, check=False, timeout=60)
    assert r.stop_reason == "synthesis_failed" and r.best == 0 and len(r.history) == 2
    assert "timed out" in r.history[1].note and r.notes
    assert math.isnan(r.history[1].mu_upper)


@pytest.mark.slow
def test_a_diverging_iteration_stops_with_the_best_so_far(plant9, monkeypatch):
    """μ made to increase after iteration 0 (the sweep's result inflated): one retry
    with the fit orders raised, then the stop, returning iteration 0."""
    import dataclasses

    real = mu.mu_sweep
    calls = []

    def inflated(*a, **kw):
        sw = real(*a, **kw)
        calls.append(1)
        if len(calls) == 1:
            return sw
        f = 1.5 * len(calls)
        return dataclasses.replace(sw, upper=sw.upper * f, peak=dataclasses.replace(
            sw.peak, upper=sw.peak.upper * f, lower=sw.peak.lower * f))

    monkeypatch.setattr(dk._mu, "mu_sweep", inflated)
    r = dk.dk_synthesis(plant9, fit_order=1, points=30, check=False, timeout=60)
    assert r.stop_reason == "diverging" and r.best == 0 and len(r.history) == 3
    assert [s.fit_orders for s in r.history] == [[], [1, 1], [2, 2]]
    assert r.history[1].note == "μ increased" and len(r.notes) == 2
    assert "twice" in r.notes[-1] and r.mu_peak == r.history[0].mu_upper
    assert r.controller.nstates == plant9.n_states


# ------------------------------------------------------------------ end to end (CLI)

@pytest.mark.slow
def test_cli_synth3_prints_the_mu_fields(synth3):
    rc, out, err = synth3.result()
    assert rc == 0, err
    s = json.loads(out)
    for key in ("case", "method", "type", "plant_states", "controller_states", "reduced_states",
                "weighted_norm_reduced", "weighted_hinf_norm_reduced", "mu_peak", "iterations"):
        assert key in s, key
    assert s["case"] == 3 and s["type"] == "mu" and s["method"] == "q"
    assert s["reduced_states"] == 20 and s["plant_states"] == 18
    it = s["iterations"]
    assert it[0]["iteration"] == 0 and it[0]["fit_orders"] == []
    assert s["mu_peak"] == min(x["mu_upper"] for x in it if x["mu_upper"] is not None)
    assert s["controller_states"] == it[s["best_iteration"]]["controller_order"]
    assert s["reduced_closed_loop_stable"] and s["weighted_norm_reduced"] > 0
    assert s["weighted_norm_reduced"] == s["mu_check_reduced"]["mu"]["bounds"]["synthesis"]["upper"]
    chk = s["mu_check"]["bounds"]
    for name in ("synthesis", "repeated_complex", "true"):
        assert chk[name]["lower"] <= chk[name]["upper"] * (1 + 1e-9)
    for p in s["mu_check"]["ab13md"]:
        assert p["ab13md"] == pytest.approx(p["ours"], rel=2e-4)


@pytest.mark.slow
def test_cli_synth3_mu_improves_on_the_hinf_design(synth3, plant3):
    """Both peaks computed here, independently: the H∞ design's loop and the saved
    D-K controller's loop, by mu_sweep on a grid of our own."""
    from asecli.io.controller import load_controller

    rc, out, err = synth3.result()
    assert rc == 0, err
    s = json.loads(out)
    S = dk.structures(plant3.channels)["synthesis"]
    om = 2 * np.pi * np.logspace(-2, 3, 50)
    K = load_controller(synth3.out).continuous
    assert K.nstates == s["controller_states"]
    cl = closed_loop(plant3.P, K, 2, 1)
    mu_dk = mu.mu_sweep(cl, S, om).peak
    # structure inclusions at equal frequencies: real δq I ⊂ complex δq I ⊂ two
    # independent complex scalars, so each μ bounds the previous one
    st = dk.structures(plant3.channels)
    for M in freqresp(cl, [1.0, mu_dk.omega_upper, 100.0])[:, :5, :7]:
        assert (mu.mu_lower(M, st["true"]).bound
                <= mu.mu_upper(M, st["repeated_complex"]).bound * (1 + 1e-6))
        assert (mu.mu_lower(M, st["repeated_complex"]).bound
                <= mu.mu_upper(M, S).bound * (1 + 1e-6))
    h = hinf_synthesis(plant3.P, 2, 1, timeout=60)
    mu_h = mu.mu_sweep(h.closed_loop, S, om).peak
    assert mu_dk.upper <= mu_h.lower                  # strictly better, beyond the bounds' gap
    assert mu_dk.upper == pytest.approx(s["mu_peak"], rel=1e-3)
    assert mu_h.upper == pytest.approx(s["iterations"][0]["mu_upper"], rel=1e-3)
