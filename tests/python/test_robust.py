"""Robust flutter margins (docs/user-guide.md: Robust flutter margins): the uncertain plant's closure against the
engine's model rebuilt with perturbed parameters, the robust interval against the
nominal μ-method (no uncertainty) and a brute-force search over the parameter box,
and the destabilising perturbation substituted back into a rebuilt model."""
import json

import numpy as np
import pytest

from asecli import _core, load_model
from asecli.closedloop import analysis as an
from asecli.io.controller import make_controller
from asecli.engine.model import Model
from asecli.mu.robust import perturbed_model, robust_flutter, uncertain_plant

MODEL = "data/models/model1.toml"


@pytest.fixture(scope="module")
def m1():
    from conftest import MODELS

    return load_model(MODELS / "model1.toml")


def _close(up, deltas, dq):
    """A of P̃ with w = Δ z closed (upper LFT), Δ = diag(dq I_n, deltas...)."""
    Delta = np.diag([dq] * up.channels + [deltas[p] for p in up.parameters])
    A, B, C, D = (np.asarray(x) for x in (up.P.A, up.P.B, up.P.C, up.P.D))
    return A + B @ Delta @ np.linalg.solve(np.eye(len(Delta)) - D @ Delta, C)


def _spectrum(A):
    return np.sort_complex(np.linalg.eigvals(A))


DELTAS = {"k_h": -0.5, "k_alpha": 0.8, "c_h": 1.0, "c_alpha": -0.3}


def test_ae_closure_is_the_rebuilt_model(m1):
    U, q0, W = m1.flight().speed, m1.flight().q, 300.0
    up = uncertain_plant(m1, U, q0, W, stiffness=0.1, damping=0.2)
    assert up.parameters == ("k_h", "k_alpha", "c_h", "c_alpha")
    q = q0 + 0.7 * W
    ref = perturbed_model(m1, up, DELTAS).engine.state_space(U, 2 * q / U ** 2).A
    assert np.max(np.abs(_close(up, DELTAS, 0.7) - ref)) <= 1e-12 * np.max(np.abs(ref))
    # perturbed_model is the engine's own rebuild from data: k_h (1 + 0.1 δ) etc.
    s, s0 = perturbed_model(m1, up, DELTAS).data.structure, m1.data.structure
    assert s.k_h == pytest.approx(s0.k_h * 0.95) and s.c_alpha == pytest.approx(s0.c_alpha * 0.94)


def test_closed_loop_closure_is_the_rebuilt_loop(m1):
    import control as ct

    # Any controller will do for the closure identity; a dynamic one exercises the states.
    K = make_controller(ct.ss([[-40.0]], [[1.0, -3.0]], [[5.0]], [[0.3, -1.2]],
                              inputs=["theta_cmd", "alpha_meas"], outputs=["u"]),
                        input_units={"theta_cmd": "rad", "alpha_meas": "rad"},
                        output_units={"u": "A"})
    U, q0, W = m1.flight().speed, m1.flight().q, 200.0
    up = uncertain_plant(m1, U, q0, W, stiffness=0.1, damping=0.2, controller=K)
    ref = an.controller_loop(perturbed_model(m1, up, DELTAS), K, U, q0 - 0.4 * W).closed_a(0.0)
    assert np.max(np.abs(_spectrum(_close(up, DELTAS, -0.4)) - _spectrum(ref))) \
        <= 1e-9 * np.max(np.abs(_spectrum(ref)))


@pytest.mark.slow
def test_no_uncertainty_gives_the_nominal_flutter_point(m1):
    r = robust_flutter(m1, grid_points=60)
    # The W bracket is 1e-4 relative of W ≈ 250 Pa: 0.05 Pa in q.
    assert r.q_lower_bound <= r.nominal_q + 1e-6
    assert r.nominal_q - r.q_lower_bound < 0.05 and abs(r.q_upper_bound - r.nominal_q) < 0.05
    assert r.frequency_hz == pytest.approx(r.nominal_frequency_hz, rel=1e-4)


@pytest.mark.slow
def test_stiffness_interval_contains_the_brute_force_worst_case(m1):
    r = robust_flutter(m1, stiffness=0.1, grid_points=60)
    U, q0 = r.speed, r.q0
    worst = np.inf
    for a in np.linspace(-1, 1, 9):
        for b in np.linspace(-1, 1, 9):
            d = _core.ModelData(m1.data)
            d.structure.k_h *= 1 + 0.1 * a
            d.structure.k_alpha *= 1 + 0.1 * b
            s = _core.mu_search(Model(d).engine.dq_lft(U, q0), 0.0, 5000.0, _core.SearchOptions())
            worst = min(worst, s.upper.q)
    # Brute force is an upper bound on the robust q (a grid point is one admissible
    # system); the μ upper bound's end must lie below it, the lower bound's at or above.
    assert r.q_lower_bound <= worst + 0.01 <= r.q_upper_bound + 0.02
    assert r.q_lower_bound < r.nominal_q
    d = r.destabilising
    assert all(abs(d[p]) <= 0.1 * (1 + 1e-9) for p in ("k_h", "k_alpha"))
    v = r.verification
    assert abs(v["eigenvalue_real"]) < 1e-8 and v["distance_to_jw"] < 1e-6 * v["omega"]


@pytest.mark.slow
def test_cli_contract_and_refusals(cli, tmp_path):
    from conftest import MODELS

    path = MODELS / "model1.toml"
    r = cli("robust-flutter", path, "--stiffness-unc", "0.05", "--json", "--quiet",
            "--grid-points", "30")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert {"nominal_q", "robust_q_lower_bound", "robust_q_upper_bound", "frequency_hz",
            "destabilising"} <= d.keys()
    assert d["robust_q_lower_bound"] <= d["robust_q_upper_bound"] <= d["nominal_q"]
    r = cli("robust-flutter", path, "--stiffness-unc", "-0.1")
    assert r.returncode == 2 and r.stderr.count("\n") == 1


@pytest.mark.slow
def test_frequency_dependent_weight_equal_to_a_constant_gives_the_same_interval(m1):
    import control as ct

    # 0.1 (s + 5)/(s + 5): a dynamic realisation (one state) of the constant 0.1.
    W = ct.tf([0.1, 0.5], [1.0, 5.0])
    r_dyn = robust_flutter(m1, stiffness=W, grid_points=40)
    r_const = robust_flutter(m1, stiffness=0.1, grid_points=40)
    # The μ upper bound is accurate to ~1e-3 (docs/mu.md) and dμ/dW ≈ 0.007/Pa here:
    # about 0.3 Pa in q0 + 2W.
    assert r_dyn.q_lower_bound == pytest.approx(r_const.q_lower_bound, abs=0.5)
    assert r_dyn.q_upper_bound == pytest.approx(r_const.q_upper_bound, abs=0.05)
    assert r_dyn.verification["distance_to_jw"] < 1e-6 * r_dyn.verification["omega"]
    assert abs(r_dyn.destabilising["delta_k_h"]) <= 1 + 1e-9
    with pytest.raises(ValueError, match="stable"):
        uncertain_plant(m1, 16.86, 161.0, 100.0, stiffness=ct.tf([1.0], [1.0, -1.0]))
