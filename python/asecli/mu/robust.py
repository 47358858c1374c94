"""Robust flutter margins under structured real uncertainty (docs/user-guide.md: Robust flutter margins).

The uncertain plant P̃ pulls out, besides the δq channels of the engine's LFT (scaled:
q̄ = q0 + W_q δ̃q; two for the typical section, one per kept mode for a ``[beam]`` or
``[modal]`` model), one real scalar per uncertain parameter:

* stiffness, multiplicative: k_h(1 + W_k δ_kh), and k_α(1 + W_k δ_kα) on the pitch spring
  (AE model: to the ground, on α; ASE loop: k_αθ on the deflection α − θ, acting on fin
  and rotor); a modal model's generalised stiffness ω_i² of each mode (unit generalised
  mass), k_eta<i>, and a pivoted fin's shaft spring k_shaft as the typical section's k_α;
* damping, additive: c_h + W_c c_h δ_ch, c_α + W_c c_α δ_cα (on ḣ and the absolute α̇); a
  modal model's 2 ζ_i ω_i of each mode, c_eta<i> (on η̇_i).

Each channel is z = W k x (or W c ẋ) out, and −w into the generalised force, so closing
w = δ z reproduces the model rebuilt with the perturbed parameter — which the tests
check against the engine. A mode's generalised force is its δq input w_q_eta<i>: the
engine's δq LFT feeds w_q and the modal forces f through the same columns (both are
generalised forces), and the shaft plants, which replace f by the shaft's F_ext, M_ext
and theta, keep w_q. Everything is wired by signal names from the engine's plants; no
physics is derived here.
"""
from __future__ import annotations

import dataclasses
import math
import numbers
from typing import Optional

import numpy as np

from .. import _core
from ..defaults import MAX_SCAN_POINTS
from ..errors import InvalidInput, NumericalError
from ..engine.model import Model
from ..lti.convert import to_control
from ..lti.freqresp import freqresp

__all__ = ["PARAMETERS", "Parameter", "model_parameters", "UncertainPlant", "uncertain_plant",
           "RobustFlutter", "robust_flutter", "perturbed_model"]

# Uncertain parameters of the typical section: name -> (kind, structural attribute, plant
# output it acts on, generalised-force input it drives).
PARAMETERS = {
    "k_h": ("stiffness", "k_h", "h", "F_ext"),
    "k_alpha": ("stiffness", "k_alpha", "alpha", "M_ext"),
    "c_h": ("damping", "c_h", "h_dot", "F_ext"),
    "c_alpha": ("damping", "c_alpha", "alpha_dot", "M_ext"),
}


@dataclasses.dataclass(frozen=True)
class Parameter:
    """One uncertain parameter of a model: ``kind`` "stiffness" or "damping", its
    ``nominal`` value (SI; modal units for a mode), the plant output ``signal`` it acts on,
    the generalised-force input ``force`` it drives, and whether it is the shaft spring
    k_αθ (``shaft``: with a controller it acts on α − θ, on fin and rotor)."""

    name: str
    kind: str
    nominal: float
    signal: str
    force: str
    shaft: bool = False


def model_parameters(model: Model) -> list:
    """Every parameter :func:`uncertain_plant` can make uncertain, stiffnesses first: the
    typical section's k_h, k_alpha, c_h, c_alpha; a modal model's k_eta<i> (ω_i², unit
    generalised mass), a pivoted fin's k_shaft, then c_eta<i> (2 ζ_i ω_i)."""
    if not model.is_beam:
        s = model.data.structure
        return [Parameter(p, kind, getattr(s, attr), signal, force, p == "k_alpha")
                for p, (kind, attr, signal, force) in PARAMETERS.items()]
    dof = list(model.engine.dof_names())
    K, C = np.diag(model.engine.stiffness()), np.diag(model.engine.damping())
    out = [Parameter(f"k_{d}", "stiffness", float(K[i]), d, f"wq_{d}") for i, d in enumerate(dof)]
    if model.engine.has_shaft:
        out.append(Parameter("k_shaft", "stiffness", model.shaft_stiffness("robust flutter"),
                             "alpha", "M_ext", True))
    return out + [Parameter(f"c_{d}", "damping", float(C[i]), f"{d}_dot", f"wq_{d}")
                  for i, d in enumerate(dof)]


@dataclasses.dataclass
class UncertainPlant:
    """P̃ with inputs [w_q_h, w_q_alpha, w_<p>...] and outputs [z_q_h, z_q_alpha,
    z_<p>...] (a modal model's w_q_eta<k>, z_q_eta<k> per mode) for the uncertain
    parameters ``parameters`` (those with a non-zero weight and nominal value); the δq
    block is the repeated real scalar on the first ``channels`` channels."""

    P: object
    speed: float
    q0: float
    W_q: float
    stiffness: object       # fraction or SISO weight, as given
    damping: object
    parameters: tuple
    closed_loop: bool
    channels: int = 2

    def block_sizes(self) -> list:
        """[(kind, size)]: the repeated real δq, then one real scalar per parameter."""
        return [("real", self.channels)] + [("real", 1)] * len(self.parameters)

    def frequency_response(self, omega: float) -> np.ndarray:
        """P̃(jω) at one ``omega`` [rad/s] (:func:`asecli.lti.freqresp.freqresp`)."""
        return freqresp(self.P, omega)[0]


def _gain(k, inp, out, name):
    import control as ct

    return ct.ss(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[k]], inputs=[inp],
                 outputs=[out], name=name)


def is_constant(weight) -> bool:
    return isinstance(weight, numbers.Real)


def _check_weight(name, w):
    """A relative weight: a number >= 0, or a stable SISO LTI system (frequency-dependent
    W_k(s) or W_c(s), e.g. from :mod:`asecli.synthesis.weights`)."""
    import control as ct

    if is_constant(w):
        if not (math.isfinite(w) and w >= 0):
            raise InvalidInput(f"{name} = {w}: must be a finite number >= 0")
        return
    if not isinstance(w, ct.LTI) or w.ninputs != 1 or w.noutputs != 1 or not w.isctime():
        raise InvalidInput(f"{name}: a frequency-dependent weight must be a continuous-time "
                           f"SISO control system, got {type(w).__name__}")
    if np.any(np.real(w.poles()) >= 0):
        raise InvalidInput(f"{name}: the weight must be stable (poles {w.poles()})")


def _weight_block(weight, scale, inp, out, name):
    """z = scale · W x: a gain for a constant weight, the weight's states otherwise."""
    import control as ct

    if is_constant(weight):
        return _gain(weight * scale, inp, out, name)
    w = ct.ss(weight)
    return ct.ss(w.A, w.B, np.asarray(w.C) * scale, np.asarray(w.D) * scale, inputs=[inp],
                 outputs=[out], states=[f"{name}_x{i}" for i in range(w.nstates)], name=name)


def uncertain_plant(model: Model, speed: float, q0: float, W_q: float, *,
                    stiffness=0.0, damping=0.0, controller=None) -> UncertainPlant:
    """P̃ at airspeed ``speed`` [m/s] around ``q0`` [Pa] with δq weight ``W_q`` [Pa] and
    relative parameter ranges ``stiffness`` (W_k) and ``damping`` (W_c, relative to the
    nominal damping), each a fraction or a stable SISO transfer function (frequency-
    dependent weight). With ``controller`` (a :class:`Controller`) the ASE plant closed
    with it, otherwise the AE model (pitch spring grounded). A parameter whose nominal
    value is 0 (an undamped mode) is not uncertain."""
    import control as ct

    if not (math.isfinite(W_q) and W_q > 0):
        raise InvalidInput(f"W_q = {W_q}: must be > 0 (the δq block scales the dynamic pressure)")
    _check_weight("stiffness", stiffness)
    _check_weight("damping", damping)
    params = [p for p in model_parameters(model) if _uncertain(p, stiffness, damping)]
    shaft_param = any(p.shaft for p in params)
    closed = controller is not None
    blocks = []
    if closed:
        from ..closedloop.analysis import check_signals

        check_signals(controller)
        G = _core.ase_plant(model.engine, float(speed), float(q0)).P
        Kc = controller.continuous
        blocks.append(ct.ss(Kc.A, Kc.B, Kc.C, Kc.D, inputs=list(Kc.input_labels),
                            outputs=["u"], name="K"))
        current = ["u"]
    elif model.is_beam and shaft_param:
        # The fin's shaft signals (alpha, M_ext) with the shaft held: theta stays 0.
        G = _core.shaft_lft(model.engine, float(speed), float(q0)).P
    else:
        G = model.engine.dq_lft(float(speed), float(q0)).P
    dof = list(model.engine.dof_names())
    n = len(dof)
    G = to_control(G, name="plant", inputs=[f"wq_{d}" for d in dof] + list(G.inputs[n:]))
    blocks.append(G)
    blocks += [_gain(W_q, f"w_q_{d}", f"dq_{d}", f"Wq_{d}") for d in dof]
    # Generalised forces: the scaled δq on each channel, less each parameter's w.
    sums = {f"wq_{d}": [f"dq_{d}"] for d in dof}
    for p in params:
        weight = _weight_of(p, stiffness, damping)
        if closed and p.shaft:
            # k_αθ acts on the spring deflection α − θ: −τ on the fin, +τ/N on the rotor,
            # which the plant only takes as motor current τ/(N k_T).
            act = model.data.actuator
            blocks += [ct.summing_junction(["alpha", "-theta"], "deflection", name="defl"),
                       _weight_block(weight, p.nominal, "deflection", f"z_{p.name}",
                                     f"W_{p.name}"),
                       _gain(1.0 / (act.N * act.k_T), f"w_{p.name}", "rotor_current", "gear")]
            current.append("rotor_current")
        else:
            blocks.append(_weight_block(weight, p.nominal, p.signal, f"z_{p.name}",
                                        f"W_{p.name}"))
        sums.setdefault(p.force, []).append(f"-w_{p.name}")
    blocks += [ct.summing_junction(terms, force, name=f"{force}_sum")
               for force, terms in sums.items()]
    if closed:
        blocks.append(ct.summing_junction(current, "current", name="current_sum"))
    inputs = [f"w_q_{d}" for d in dof] + [f"w_{p.name}" for p in params]
    outputs = [f"z_q_{d}" for d in dof] + [f"z_{p.name}" for p in params]
    # The plant's other inputs (exogenous forces, a held shaft, the command) are zero;
    # they are not inputs of P̃.
    ignore = [i for i in G.input_labels if i not in sums and i != "current"]
    ignore += ["theta_cmd"] if closed else []
    used = {f"z_q_{d}" for d in dof} | {p.signal for p in params}
    if closed:
        used |= {"alpha_meas"} | ({"alpha", "theta"} if shaft_param else set())
    P = ct.interconnect(blocks, inplist=inputs, outlist=outputs, inputs=inputs,
                        outputs=outputs, ignore_inputs=ignore,
                        ignore_outputs=[o for o in G.output_labels if o not in used])
    return UncertainPlant(P, float(speed), float(q0), float(W_q), stiffness, damping,
                          tuple(p.name for p in params), closed, n)


def _weight_of(p: Parameter, stiffness, damping):
    return stiffness if p.kind == "stiffness" else damping


def _uncertain(p: Parameter, stiffness, damping) -> bool:
    """A non-zero weight on a non-zero nominal value (as the typical section skips c = 0)."""
    w = _weight_of(p, stiffness, damping)
    return p.nominal != 0 and not (is_constant(w) and w == 0)


MAX_ITERATIONS = 40
W_RTOL = 1e-4
# Grid of the μ sweeps, in multiples of the nominal flutter frequency [rad/s]: the
# parametric ranges move the critical frequency by tens of percent, not decades.
GRID_SPAN = (0.2, 5.0)
GRID_POINTS = 120


@dataclasses.dataclass
class RobustFlutter:
    """Robust flutter pressure as an interval [q_lower_bound, q_upper_bound] (absolute
    Pa at the airspeed ``speed``): stability is guaranteed up to the lower end (μ upper
    bound = 1), and ``destabilising`` (relative parameter changes, δq as absolute q) is
    a verified unstable point at the upper end (μ lower bound = 1)."""

    speed: float
    q0: float
    nominal_q: float
    nominal_frequency_hz: float
    q_lower_bound: float
    q_upper_bound: Optional[float]
    frequency_hz: Optional[float]
    destabilising: Optional[dict]
    verification: Optional[dict]
    history: list
    stiffness: object           # fraction, or a SISO weight W_k(s)
    damping: object
    closed_loop: bool
    notes: list
    parameters: tuple = ()      # the uncertain parameters' names (k_h, ..., k_eta1, ...)

    def to_dict(self) -> dict:
        return {"nominal_q": self.nominal_q, "nominal_frequency_hz": self.nominal_frequency_hz,
                "robust_q_lower_bound": self.q_lower_bound,
                "robust_q_upper_bound": self.q_upper_bound, "frequency_hz": self.frequency_hz,
                "destabilising": self.destabilising, "verification": self.verification,
                "speed": self.speed, "q0": self.q0,
                "stiffness_unc": _weight_json(self.stiffness),
                "damping_unc": _weight_json(self.damping), "closed_loop": self.closed_loop,
                "parameters": list(self.parameters), "history": self.history,
                "notes": self.notes}


def _weight_json(w):
    if is_constant(w):
        return float(w)
    import control as ct

    num, den = ct.tf(w).num[0][0], ct.tf(w).den[0][0]
    return {"num": [float(x) for x in num], "den": [float(x) for x in den]}


def _structure(up: UncertainPlant):
    from . import BlockStructure

    return BlockStructure(up.block_sizes())


def _sweep(up: UncertainPlant, omegas):
    from . import mu_sweep

    return mu_sweep((up.P.A, up.P.B, up.P.C, up.P.D), _structure(up), omegas)


def perturbed_model(model: Model, up: UncertainPlant, deltas: dict) -> Model:
    """The model with each parameter p moved by its weight × deltas[p] (the check of a
    destabilising perturbation: rebuilt by the engine, not through P̃).

    A modal model is rebuilt from its own modes (the same strips and shapes as a
    ``[modal]`` model) with ω_i² and 2 ζ_i ω_i moved; a pivoted fin's k_shaft by the
    engine's ``with_pitch_stiffness`` (K + Δk ψψᵀ, exact within the kept modes), which the
    returned model's ``engine`` carries (its ``data`` keep the modes' k_shaft)."""
    params = {p.name: p for p in model_parameters(model)}

    def moved(name):
        p = params[name]
        if name not in up.parameters:
            return p.nominal
        return p.nominal * (1.0 + _weight_of(p, up.stiffness, up.damping) * deltas.get(name, 0.0))

    data = _core.ModelData(model.data)
    if not model.is_beam:
        for name in up.parameters:
            setattr(data.structure, PARAMETERS[name][1], moved(name))
        return Model(data)
    dof = list(model.engine.dof_names())
    k = np.array([moved(f"k_{d}") for d in dof])
    c = np.array([moved(f"c_{d}") for d in dof])
    if np.any(k <= 0):
        raise InvalidInput(f"perturbed modal stiffness {k.min():.6g} <= 0: the stiffness "
                           "range must stay below 100 %")
    modes = _core.modal_file_of(model.engine)
    modes.frequency = np.sqrt(k)
    modes.damping_ratio = c / (2.0 * np.sqrt(k))
    data.beam = None
    data.modal = modes
    m = Model(data)
    if "k_shaft" in up.parameters:
        m.engine = m.engine.with_pitch_stiffness(moved("k_shaft"))
    return m


def _nominal(model, speed, q0, controller, q_hi):
    if controller is None:
        lft = model.engine.dq_lft(speed, q0)
    else:
        from ..closedloop.analysis import controller_loop

        lft = controller_loop(model, controller, speed, q0)
    r = _core.mu_search(lft, min(0.0, q0), q_hi, _core.SearchOptions())
    if r.unstable_at_start:
        raise InvalidInput(f"the nominal system is unstable at q0 = {q0:.2f} Pa")
    if r.upper is None:
        raise InvalidInput(f"no nominal instability up to {q_hi:.6g} Pa: nothing to make robust")
    return r.upper.q, r.upper.frequency_hz


def _solve_w(mu_of, W_hi, bound, history, progress, known=()):
    """W where μ(W) crosses 1 on the one-sided ball q ∈ [q0, q0 + 2W] (centre q0 + W).

    The balls are nested, so μ is non-decreasing in W; W = 0 (μ < 1, checked by the
    caller) and ``W_hi`` (μ ≥ 1) bracket the crossing, and the Illinois false-position
    method narrows the bracket to W_RTOL relative (0.01 % of the ball: the computed
    bounds are not exactly monotone near a switch of the peak frequency, so the test
    is on the bracket, not on |μ − 1|). Returns (W_below, W_above, sweep at W_above):
    the largest W seen with μ < 1 and the smallest with μ ≥ 1 — the guaranteed end
    and the destabilising one (its Δ has ‖Δ‖ = 1/μ ≤ 1). None when μ(W_hi) < 1.
    ``known``: (W, μ, sweep) of this bound already computed (each sweep gives both
    bounds: the lower-bound search starts from the upper one's sweeps), from which the
    tightest bracket is taken.

    Not :func:`scipy.optimize.brentq`: that returns one abscissa, while both bracket
    ends and the sweep at the upper one are results here, and f(0) (needed to start
    it) is never evaluated: μ at W = 0 is no sweep."""
    def f(W):
        mu, sweep = mu_of(W)
        history.append({"bound": bound, "W_q": W, "mu": mu})
        if progress:
            progress(f"{bound} bound: W_q = {W:.3f} Pa, μ = {mu:.5f}")
        return mu - 1.0, sweep

    above = sorted((W, mu - 1.0, sw) for W, mu, sw in known if mu >= 1 and W <= W_hi)
    if above:
        hi, f_hi, sw_hi = above[0]
    else:
        hi = W_hi
        f_hi, sw_hi = f(W_hi)
        if f_hi < 0:
            return None
    below = [(W, mu - 1.0) for W, mu, _ in known if mu < 1 and W < hi]
    lo, f_lo = max(below) if below else (0.0, None)
    side = 0
    for _ in range(MAX_ITERATIONS):
        if hi - lo <= W_RTOL * hi:
            return lo, hi, sw_hi
        # Until a point below μ = 1 is known, bisect towards W = 0.
        W = 0.5 * (lo + hi) if f_lo is None else hi - f_hi * (hi - lo) / (f_hi - f_lo)
        W = min(max(W, lo + 0.01 * W_RTOL * hi), hi - 0.01 * W_RTOL * hi)
        fw, sw = f(W)
        if fw >= 0:
            hi, f_hi, sw_hi = W, fw, sw
            if side == 1 and f_lo is not None:
                f_lo *= 0.5
            side = 1
        else:
            lo, f_lo = W, fw
            if side == -1:
                f_hi *= 0.5
            side = -1
    raise NumericalError(f"robust flutter: the {bound}-bound W_q search did not converge in "
                         f"{MAX_ITERATIONS} steps (bracket {lo:.4g} … {hi:.4g} Pa)")


def robust_flutter(model: Model, *, stiffness=0.0, damping=0.0,
                   controller=None, speed: Optional[float] = None, q0: Optional[float] = None,
                   q_hi: Optional[float] = None, grid_points: int = GRID_POINTS,
                   progress=None) -> RobustFlutter:
    """Robust flutter pressure of the AE model (or of the ASE loop with ``controller``)
    for multiplicative stiffness (±``stiffness``) and additive damping (±``damping`` of
    nominal) uncertainty on plunge and pitch, or on each mode of a ``[beam]`` or ``[modal]``
    model and a pivoted fin's shaft (:func:`model_parameters`; docs/user-guide.md: Robust
    flutter margins, docs/beam.md: Robust flutter); each weight a fraction or a stable SISO
    transfer function (frequency-dependent).

    The δq ball is one-sided, q ∈ [q0, q0 + 2W] (centre q0 + W), so the reported point
    is always its upper edge: the source's guard (re-centre at 1.1 W when the ball
    reaches q < 0) fails when the new centre is not robustly stable (Model 1 with ±10 %
    stiffness: μ stays at 1.5 as W → 0). W is solved for μ = 1 once with the upper bound
    (guaranteed end, q0 + 2W) and once with the lower bound, whose perturbation is
    substituted back into the engine's rebuilt model and its imaginary-axis eigenvalue
    shown. q0 must be robustly stable (checked)."""
    cond = model.flight()
    U = float(speed if speed is not None else cond.speed)
    q0 = float(q0 if q0 is not None else 0.5 * cond.density * U * U)
    q_hi = float(q_hi if q_hi is not None else q0 + 20 * max(q0, 1000.0))
    parameters = uncertain_plant(model, U, q0, 1.0, stiffness=stiffness, damping=damping,
                                 controller=controller).parameters  # validates first
    q_nom, f_nom = _nominal(model, U, q0, controller, q_hi)
    w_nom = 2 * np.pi * f_nom
    if not (isinstance(grid_points, int) and 10 <= grid_points <= MAX_SCAN_POINTS):
        raise InvalidInput(f"grid_points = {grid_points!r}: need an integer in "
                           f"[10, {MAX_SCAN_POINTS}]")
    if w_nom > 0:
        # With the nominal flutter frequency itself: purely real μ is non-zero only where
        # det(I − M(jω)Δ) can vanish — for δq alone exactly there, for small parameter
        # ranges in a narrow band around it, which a grid alone can step over.
        omegas = np.union1d(np.linspace(GRID_SPAN[0] * w_nom, GRID_SPAN[1] * w_nom,
                                        grid_points), [w_nom])
    else:
        # A divergence (0 Hz, e.g. a wing in q at low speed) has no frequency of its own:
        # the grid starts at 0 and spans the same multiples of the lowest in-vacuo mode.
        w_ref = float(np.min(model.engine.natural_frequencies()))
        omegas = np.linspace(0.0, GRID_SPAN[1] * w_ref, grid_points)
    notes = []

    def plant(W):
        return uncertain_plant(model, U, q0 + W, W, stiffness=stiffness, damping=damping,
                               controller=controller)

    sweeps = {}     # W -> its sweep, shared by both bounds' searches

    def sweep_at(W):
        if W not in sweeps:
            sweeps[W] = _sweep(plant(W), omegas)
        return sweeps[W]

    def mu_of(bound):
        def f(W):
            sw = sweep_at(W)
            return (sw.peak.upper if bound == "upper" else sw.peak.lower), sw
        return f

    history = []
    # Robust stability at q0 itself: the parametric blocks alone (a δq ball of ~0 width).
    mu0 = sweep_at(1e-9 * (q_nom - q0)).peak.upper
    if mu0 >= 1:
        raise NumericalError(f"not robustly stable at q0 = {q0:.1f} Pa: μ = {mu0:.4f} with the "
                             "parameter ranges alone (lower q0 or the ranges)")
    # The nominal flutter point lies just inside the first ball, so μ ≥ 1 there.
    W_hi = 0.5 * (q_nom - q0) * 1.001

    def solve_upper():
        res = _solve_w(mu_of("upper"), W_hi, "upper", history, progress)
        if res is None:
            raise NumericalError("robust flutter: μ upper bound below 1 on the nominal ball")
        return res[0]

    W_u = solve_upper()
    res_l = _solve_w(mu_of("lower"), W_hi, "lower", history, progress,
                     [(W, sw.peak.lower, sw) for W, sw in sweeps.items()])
    q_upper = freq = destab = verification = None
    if res_l is None:
        notes.append("the lower bound found no destabilising perturbation up to the nominal "
                     "flutter pressure")
    else:
        _, W_l, sw_l = res_l
        D = np.diag(sw_l.peak.Delta)
        up_l = plant(W_l)
        deltas = {p: float(np.real(D[up_l.channels + i])) for i, p in enumerate(up_l.parameters)}
        q_upper = q0 + W_l + float(np.real(D[0])) * W_l
        freq = sw_l.peak.omega_lower / (2 * np.pi)
        if q_upper < q0 + 2 * W_u:
            # A destabilising point below the guaranteed end: the upper bound's grid stepped
            # over a narrow peak (a lightly damped loop mode). Solve again with the
            # destabilising frequency on the grid; refuse a guarantee that still fails.
            bad = q0 + 2 * W_u
            omegas = np.union1d(omegas, [sw_l.peak.omega_lower])
            sweeps.clear()
            W_u = solve_upper()
            notes.append(f"the μ upper bound on the grid missed the peak at {freq:.4g} Hz "
                         f"(guaranteed end {bad:.2f} Pa above the destabilising point): "
                         "solved again with that frequency on the grid")
            if q_upper < q0 + 2 * W_u:
                raise NumericalError(
                    f"robust flutter: the μ upper bound's end {q0 + 2 * W_u:.2f} Pa lies above "
                    f"a verified destabilising point at {q_upper:.2f} Pa ({freq:.4g} Hz): the "
                    f"grid of {omegas.size} frequencies misses the peak (raise --grid-points)")
        if is_constant(stiffness) and is_constant(damping):
            kinds = {p.name: p for p in model_parameters(model)}
            destab = {"q": q_upper, **{p: deltas[p] * _weight_of(kinds[p], stiffness, damping)
                                       for p in deltas}}
            verification = _verify(model, up_l, deltas, controller, U, q_upper,
                                   sw_l.peak.omega_lower)
        else:
            # A dynamic weight makes W(s)δ a dynamic perturbation, not a parameter value:
            # the normalised δ are reported and checked by closing P̃ with them.
            destab = {"q": q_upper, **{f"delta_{p}": deltas[p] for p in deltas}}
            verification = _verify_lft(up_l, sw_l.peak.Delta, sw_l.peak.omega_lower)
            notes.append("frequency-dependent weights: destabilising values are normalised "
                         "δ of W(s)δ, verified on the uncertain plant")
    return RobustFlutter(U, q0, q_nom, f_nom, q0 + 2 * W_u, q_upper, freq, destab,
                         verification, history, stiffness, damping, controller is not None,
                         notes, parameters)


def _verify_lft(up, Delta, omega):
    from . import verify_destabilising

    v = verify_destabilising(up.P.A, up.P.B, up.P.C, up.P.D, _structure(up), Delta, omega=omega)
    ev = v.eigenvalue
    return {"eigenvalue_real": float(ev.real), "eigenvalue_imag": float(ev.imag),
            "distance_to_jw": float(v.distance), "omega": float(omega)}


def _verify(model, up, deltas, controller, U, q, omega):
    m = perturbed_model(model, up, deltas)
    if controller is None:
        A = m.engine.state_space(U, 2 * q / U ** 2).A
    else:
        from ..closedloop.analysis import controller_loop

        A = controller_loop(m, controller, U, q).closed_a(0.0)
    ev = np.linalg.eigvals(np.asarray(A))
    j = int(np.argmin(np.abs(ev - 1j * omega)))
    return {"eigenvalue_real": float(ev[j].real), "eigenvalue_imag": float(ev[j].imag),
            "distance_to_jw": float(abs(ev[j] - 1j * omega)), "omega": float(omega)}
