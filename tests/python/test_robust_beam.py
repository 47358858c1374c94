"""Robust flutter on beam and mode-file models (docs/beam.md: Robust flutter): the uncertain
plant's modal channels closed with δ against the model rebuilt from a mode file written
with the perturbed frequencies and damping (and the shaft spring changed by the engine),
open loop on a pivoted fin and a clamped wing and closed loop with a controller; the
robust interval of a small pivoted fin against the nominal μ-method, the vertices of the
parameter box and its destabilising perturbation in a rebuilt model; the CLI."""
import json
import re

import numpy as np
import pytest

from asecli import _core, load_model
from asecli.closedloop import analysis as an
from asecli.io.controller import make_controller
from asecli.io.modal_file import write_modal_file
from asecli.mu.robust import W_RTOL, model_parameters, perturbed_model, robust_flutter, \
    uncertain_plant
from test_robust import _close, _spectrum


def _models():
    from conftest import MODELS

    return MODELS


def _with(text, **keys):
    """``text`` with each ``key = value`` line of its [beam] table set (each must be there)."""
    for key, value in keys.items():
        text, count = re.subn(rf"(?m)^{key} = \S+", f"{key} = {value}", text)
        assert count == 1, key
    return text


def _fin_text(modes=4, strips=10):
    return _with((_models() / "fin_beam.toml").read_text(), modes=modes, strips=strips)


def _wing_text():
    """Goland's wing, 3 modes on 8 strips, with 2 % modal damping (so c_eta<i> exist)."""
    return _with((_models() / "goland_wing.toml").read_text(), modes=3, strips=8, elements=8,
                 damping_ratio=0.02)


def _load(tmp_path, name, text):
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    return load_model(path)


@pytest.fixture(scope="module")
def fin(tmp_path_factory):
    return _load(tmp_path_factory.mktemp("fin"), "fin", _fin_text())


@pytest.fixture(scope="module")
def wing(tmp_path_factory):
    return _load(tmp_path_factory.mktemp("wing"), "wing", _wing_text())


def _rebuilt_from_mode_file(model, text, tmp_path, deltas, stiffness, damping):
    """The model rebuilt independently of P̃ and of perturbed_model: a [modal] model reading
    a mode file written with ω_i² (1 + W_k δ_k) and 2 ζ_i ω_i (1 + W_c δ_c), its shaft
    spring k_shaft (1 + W_k δ_s) by the engine's with_pitch_stiffness."""
    f = _core.modal_file_of(model.engine)
    omega, zeta = np.asarray(f.frequency), np.asarray(f.damping_ratio)
    n = omega.size
    def relative(prefix):
        return np.array([deltas.get(f"{prefix}{i + 1}", 0.0) for i in range(n)])

    k = omega ** 2 * (1 + stiffness * relative("k_eta"))
    c = 2 * zeta * omega * (1 + damping * relative("c_eta"))
    strips = np.asarray(f.strips)
    pivot = f.root == "pivot"
    write_modal_file(tmp_path / "modes.npz", omega=np.sqrt(k), damping_ratio=c / (2 * np.sqrt(k)),
                     plunge=f.plunge, pitch=f.pitch, strip_y=strips[:, 0],
                     strip_width=strips[:, 1], strip_chord=strips[:, 2],
                     strip_elastic_axis=strips[:, 3], root=f.root,
                     root_pitch=f.root_pitch if pivot else None,
                     k_shaft=f.k_shaft if pivot else None)
    # The same file with its [beam] table replaced by the mode file.
    modal_text = re.sub(r"(?ms)^\[beam\].*?(?=^\[)", '[modal]\nfile = "modes.npz"\n\n', text)
    m = _load(tmp_path, "rebuilt", modal_text)
    assert m.data.modal is not None and m.engine.n_dof == n
    if "k_shaft" in deltas:
        m.engine = m.engine.with_pitch_stiffness(f.k_shaft * (1 + stiffness * deltas["k_shaft"]))
    return m


def _deltas(names):
    """A fixed spread of values in [-1, 1], one per parameter."""
    return {p: float(np.cos(2.3 * i + 0.4)) for i, p in enumerate(names)}


def test_modal_parameters_and_the_force_channel(fin, wing):
    names = [p.name for p in model_parameters(fin)]
    assert names == ["k_eta1", "k_eta2", "k_eta3", "k_eta4", "k_shaft",
                     "c_eta1", "c_eta2", "c_eta3", "c_eta4"]
    omega = np.asarray(fin.engine.natural_frequencies())
    nominal = {p.name: p.nominal for p in model_parameters(fin)}
    assert [nominal[f"k_eta{i + 1}"] for i in range(4)] == pytest.approx(omega ** 2, rel=1e-14)
    assert [nominal[f"c_eta{i + 1}"] for i in range(4)] == pytest.approx(2 * 0.0375 * omega,
                                                                         rel=1e-14)
    assert nominal["k_shaft"] == 55.2
    assert "k_shaft" not in [p.name for p in model_parameters(wing)]
    # Why a mode's generalised force may enter through its δq input: the engine's δq LFT
    # feeds w_q_eta<i> and f_eta<i> through identical columns.
    lft = fin.engine.dq_lft(fin.flight().speed, 300.0).P
    B, D = np.asarray(lft.B), np.asarray(lft.D)
    assert lft.inputs[:8] == ([f"w_q_eta{i}" for i in range(1, 5)]
                              + [f"f_eta{i}" for i in range(1, 5)])
    assert np.array_equal(B[:, :4], B[:, 4:]) and np.array_equal(D[:, :4], D[:, 4:])
    assert np.abs(B[:, :4]).max() > 0
    # The undamped Goland wing has no damping parameters; zero weights none at all.
    g = load_model(_models() / "goland_wing.toml")
    up = uncertain_plant(g, 150.0, 5000.0, 100.0, stiffness=0.1, damping=0.2)
    assert up.parameters == tuple(f"k_eta{i}" for i in range(1, 7)) and up.channels == 6
    assert uncertain_plant(fin, 16.0, 100.0, 50.0).parameters == ()


@pytest.mark.parametrize("which", ["fin", "wing"])
def test_ae_closure_is_the_model_rebuilt_from_a_mode_file(which, fin, wing, tmp_path):
    model, text = (fin, _fin_text()) if which == "fin" else (wing, _wing_text())
    U = model.flight().speed if which == "fin" else 150.0
    q0, W = (model.flight().q, 300.0) if which == "fin" else (8000.0, 2000.0)
    up = uncertain_plant(model, U, q0, W, stiffness=0.1, damping=0.2)
    n = model.engine.n_dof
    assert up.parameters[:n] == tuple(f"k_eta{i}" for i in range(1, n + 1))
    assert ("k_shaft" in up.parameters) == (which == "fin") and len(up.parameters) == 2 * n + (
        which == "fin")
    deltas = _deltas(up.parameters)
    q = q0 + 0.7 * W
    ref = _rebuilt_from_mode_file(model, text, tmp_path, deltas, 0.1, 0.2)
    A_ref = np.asarray(ref.engine.state_space(U, 2 * q / U ** 2).A)
    A = _close(up, deltas, 0.7)
    assert A.shape == A_ref.shape
    assert np.max(np.abs(A - A_ref)) <= 1e-12 * np.max(np.abs(A_ref))
    # perturbed_model (the check of a destabilising perturbation) is the same model.
    A_pm = np.asarray(perturbed_model(model, up, deltas).engine.state_space(U, 2 * q / U ** 2).A)
    assert np.max(np.abs(A_pm - A_ref)) <= 1e-12 * np.max(np.abs(A_ref))
    # The perturbation is felt: the nominal model differs by far more than the tolerance.
    A_nom = np.asarray(model.engine.state_space(U, 2 * q / U ** 2).A)
    assert np.max(np.abs(A_nom - A_ref)) > 1e-3 * np.max(np.abs(A_ref))


def test_closed_loop_closure_on_the_fin_is_the_rebuilt_loop(fin, tmp_path):
    import control as ct

    # Any controller will do for the closure identity; a dynamic one exercises the states.
    K = make_controller(ct.ss([[-40.0]], [[1.0, -3.0]], [[5.0]], [[0.3, -1.2]],
                              inputs=["theta_cmd", "alpha_meas"], outputs=["u"]),
                        input_units={"theta_cmd": "rad", "alpha_meas": "rad"},
                        output_units={"u": "A"})
    U, q0, W = fin.flight().speed, fin.flight().q, 200.0
    up = uncertain_plant(fin, U, q0, W, stiffness=0.1, damping=0.2, controller=K)
    assert "k_shaft" in up.parameters and up.closed_loop
    deltas = _deltas(up.parameters)
    ref = _rebuilt_from_mode_file(fin, _fin_text(), tmp_path, deltas, 0.1, 0.2)
    A_ref = an.controller_loop(ref, K, U, q0 - 0.4 * W).closed_a(0.0)
    s_ref = _spectrum(A_ref)
    closed = _spectrum(_close(up, deltas, -0.4))
    assert np.max(np.abs(closed - s_ref)) <= 1e-9 * np.max(np.abs(s_ref))
    # The shaft spring's change alone (on α − θ, fin and rotor) is what moves the loop here.
    only = {p: (deltas[p] if p == "k_shaft" else 0.0) for p in up.parameters}
    ref = _rebuilt_from_mode_file(fin, _fin_text(), tmp_path, only, 0.1, 0.2)
    s_ref = _spectrum(an.controller_loop(ref, K, U, q0).closed_a(0.0))
    s_nom = _spectrum(an.controller_loop(fin, K, U, q0).closed_a(0.0))
    assert np.max(np.abs(_spectrum(_close(up, only, 0.0)) - s_ref)) <= 1e-9 * np.max(np.abs(s_ref))
    assert np.max(np.abs(s_nom - s_ref)) > 1e-4 * np.max(np.abs(s_ref))


@pytest.fixture(scope="module")
def fin2(tmp_path_factory):
    """The fin with two modes (first bending, shaft pitch: its flutter pair) on 4 strips."""
    return _load(tmp_path_factory.mktemp("fin2"), "fin2", _fin_text(modes=2, strips=4))


GRID = 10      # the least the command takes: the nominal flutter frequency is a grid point too


@pytest.mark.slow
def test_no_uncertainty_gives_the_nominal_mu_flutter_point(fin2):
    U, q0 = fin2.flight().speed, fin2.flight().q
    r = robust_flutter(fin2, grid_points=GRID)
    s = _core.mu_search(fin2.engine.dq_lft(U, q0), 0.0, q0 + 20 * 1000.0, _core.SearchOptions())
    assert s.upper is not None and r.nominal_q == s.upper.q and r.parameters == ()
    # The W bracket is W_RTOL relative of W ≤ W_hi = 0.5005 (q_nom − q0), and q = q0 + 2W.
    tol = 2 * W_RTOL * 0.5005 * (r.nominal_q - q0) + 1e-6
    assert r.q_lower_bound <= r.nominal_q + 1e-6
    assert r.nominal_q - r.q_lower_bound <= tol
    assert abs(r.q_upper_bound - r.nominal_q) <= tol
    assert r.frequency_hz == pytest.approx(r.nominal_frequency_hz, rel=1e-4)


@pytest.fixture(scope="module")
def fin2_cli(fin2):
    """One run of the command on the two-mode fin, ±5 % on every stiffness."""
    from conftest import run_cli

    r = run_cli("robust-flutter", fin2.data.source, "--stiffness-unc", "0.05",
                "--grid-points", str(GRID), "--json", "--quiet")
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


@pytest.mark.slow
def test_cli_on_a_pivoted_fin_names_the_modal_parameters(cli, fin2, fin2_cli):
    d = fin2_cli
    assert d["parameters"] == ["k_eta1", "k_eta2", "k_shaft"]
    assert d["destabilising"] is not None and set(d["destabilising"]) == {"q", *d["parameters"]}
    assert d["robust_q_lower_bound"] <= d["robust_q_upper_bound"] <= d["nominal_q"]
    assert d["stiffness_unc"] == 0.05 and d["damping_unc"] == 0.0 and not d["closed_loop"]
    r = cli("robust-flutter", fin2.data.source, "--damping-unc", "-0.2")
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "damping" in r.stderr
    # A wing has no shaft for a controller to drive (nor, here, an actuator).
    r = cli("robust-flutter", _models() / "goland_wing.toml", "--controller",
            _models().parent / "controllers" / "case01-K.reduced.json")
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "actuator" in r.stderr


@pytest.mark.slow
def test_stiffness_interval_and_its_destabilising_perturbation(fin2, fin2_cli, tmp_path):
    d = fin2_cli
    U, q0, lower, upper = d["speed"], d["q0"], d["robust_q_lower_bound"], d["robust_q_upper_bound"]
    names, destab = d["parameters"], d["destabilising"]
    assert all(abs(destab[p]) <= 0.05 * (1 + 1e-9) for p in names)
    # Every vertex of the box is an admissible system: its flutter q is at or above the
    # guaranteed end; the worst is below the nominal one.
    text = _fin_text(modes=2, strips=4)
    worst = np.inf
    for i, signs in enumerate(np.array(np.meshgrid(*[[-1.0, 1.0]] * 3)).T.reshape(-1, 3)):
        vertex = tmp_path / f"v{i}"
        vertex.mkdir()
        m = _rebuilt_from_mode_file(fin2, text, vertex, dict(zip(names, signs)), 0.05, 0.0)
        s = _core.mu_search(m.engine.dq_lft(U, q0), 0.0, q0 + 20 * 1000.0, _core.SearchOptions())
        assert s.upper is not None and s.upper.q >= lower - 0.01
        worst = min(worst, s.upper.q)
    assert worst < d["nominal_q"]
    # The destabilising perturbation in a model rebuilt from a mode file: an eigenvalue on
    # the imaginary axis at q_upper and the reported frequency, so its own flutter q (first
    # crossing from q0) is at most q_upper — and, an admissible system, at least q_lower.
    m = _rebuilt_from_mode_file(fin2, text, tmp_path, {p: destab[p] / 0.05 for p in names},
                                0.05, 0.0)
    ev = np.linalg.eigvals(np.asarray(m.engine.state_space(U, 2 * upper / U ** 2).A))
    w = 2 * np.pi * d["frequency_hz"]
    j = int(np.argmin(np.abs(ev - 1j * w)))
    assert abs(ev[j].real) < 1e-6 * w and abs(ev[j].imag - w) < 1e-6 * w
    s = _core.mu_search(m.engine.dq_lft(U, q0), 0.0, q0 + 20 * 1000.0, _core.SearchOptions())
    assert lower - 0.01 <= s.upper.q <= upper + 0.01
    v = d["verification"]
    assert abs(v["eigenvalue_real"]) < 1e-6 * v["omega"] and v["distance_to_jw"] < 1e-6 * v["omega"]


def test_the_lower_bound_search_starts_from_the_upper_ones_sweeps():
    """_solve_w with the other bound's evaluations: the same kind of bracket around the
    crossing, from fewer new evaluations (each is a μ sweep in robust_flutter)."""
    from asecli.mu.robust import _solve_w

    def bound(crossing, calls):
        def mu_of(W):
            calls.append(W)
            return W / crossing, f"sweep at {W}"
        return mu_of

    upper_calls, history = [], []
    lo, hi, _ = _solve_w(bound(299.0, upper_calls), 400.0, "upper", history, None)
    assert lo < 299.0 <= hi and hi - lo <= W_RTOL * hi
    known = [(W, W / 300.0, f"sweep at {W}") for W in upper_calls]
    fresh, reused = [], []
    res_fresh = _solve_w(bound(300.0, fresh), 400.0, "lower", [], None)
    res_reused = _solve_w(bound(300.0, reused), 400.0, "lower", [], None, known)
    for lo, hi, sweep in (res_fresh, res_reused):
        assert lo < 300.0 <= hi and hi - lo <= W_RTOL * hi and sweep == f"sweep at {hi}"
    assert len(reused) < len(fresh)
    # μ below 1 on the whole range: no crossing, from the known points alone too.
    assert _solve_w(bound(500.0, []), 400.0, "lower", [], None,
                    [(W, W / 500.0, None) for W in upper_calls]) is None
