"""Python API (docs/user-guide.md: JSON) and independent checks of the engine's assembly."""
import numpy as np
import pytest

import asecli
from asecli import _core


def test_state_space_is_named_control_system(model1):
    import control

    sys = model1.state_space()
    assert isinstance(sys, control.StateSpace)
    assert sys.state_labels == ["h", "alpha", "h_dot", "alpha_dot", "x_aero1", "x_aero2"]
    assert sys.input_labels == ["F_ext", "M_ext"]
    lft = model1.dq_lft()
    assert lft.input_labels[:2] == ["w_q_h", "w_q_alpha"]
    assert lft.output_labels[:2] == ["z_q_h", "z_q_alpha"]


@pytest.mark.parametrize("dq", [-100.0, 150.0, 800.0])
def test_lft_closure_by_python_control_equals_rebuild(model1, dq):
    """Close w_q = δq z_q with python-control's feedback algebra (an independent
    route from the engine's closed form) and compare with the model rebuilt at
    q0 + δq."""
    import control

    cond = model1.flight()
    P = model1.dq_lft()
    K = np.zeros((4, 6))
    K[:2, :2] = dq * np.eye(2)  # w_q = δq z_q, nothing else fed back
    full = control.feedback(control.ss(P.A, P.B, P.C, P.D), K, sign=+1)
    closed = control.ss(full.A, full.B[:, 2:], full.C[2:, :], full.D[2:, 2:])
    rebuilt = model1.engine.state_space(cond.speed, 2 * (cond.q + dq) / cond.speed**2)
    assert np.allclose(closed.A, rebuilt.A, rtol=1e-9, atol=1e-9)
    for w in (1.0, 20.0, 60.0):
        G1 = closed(1j * w)
        G2 = rebuilt.C @ np.linalg.solve(1j * w * np.eye(6) - rebuilt.A, rebuilt.B) + rebuilt.D
        assert np.allclose(G1, G2, rtol=1e-8, atol=1e-12)


def test_condition_overrides(model1):
    c = model1.condition(q=500.0)
    assert c.speed == pytest.approx(model1.flight().speed)
    assert c.q == pytest.approx(500.0)
    atm = _core.isa(3000.0)
    c = model1.condition(altitude=3000.0, mach=0.1)
    assert c.speed == pytest.approx(0.1 * atm.speed_of_sound) and c.density == atm.density
    with pytest.raises(asecli.InvalidInput):
        model1.condition(altitude=3000.0)


def test_flutter_result_dataclass_matches_json_fields(model1):
    r = asecli.flutter(model1)
    d = r.to_dict()
    assert d["upper"]["q"] == r.upper.q
    assert d["method"] == "mu" and d["vary"] == "q"


def test_bad_api_arguments(model1):
    with pytest.raises(asecli.InvalidInput):
        asecli.flutter(model1, method="x")
    with pytest.raises(asecli.InvalidInput):
        asecli.flutter(model1, vary="altitude")
    with pytest.raises(asecli.InvalidInput):
        asecli.sweep(model1, vary="q", start=0, stop=10, points=1)
    with pytest.raises(ValueError):  # engine errors are ValueErrors too
        model1.engine.state_space(-1.0, 1.0)


def test_atmosphere_inverse_from_q_and_mach():
    h = 4321.0
    atm = _core.isa(h)
    q = 0.5 * atm.density * (0.4 * atm.speed_of_sound) ** 2
    assert _core.altitude_from_q_mach(q, 0.4) == pytest.approx(h, abs=1e-6)
    with pytest.raises(asecli.InvalidInput):
        _core.isa(-60000.0)
