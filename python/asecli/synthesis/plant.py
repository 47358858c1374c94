"""Weighted generalised plant of the robust synthesis (docs/user-guide.md: Weights, generalised plant and cases).

The physical ASE plant comes from the C++ engine (``asecli._core.ase_plant``); this
module only adds the weights of docs/user-guide.md (Weights, generalised plant and cases) and interconnects everything by signal
name with :func:`control.interconnect`. No physics is derived here.

Signals of the generalised plant (``GeneralisedPlant.P``), in this order::

    inputs   [method channel(s)] w_s d_F d_M d_n d_cmd u
    outputs  [method channel(s)] z_s e_per e_act theta_cmd alpha_meas

with the method channels ``w_q1, w_q2 → z_q1, z_q2`` (q-method: the normalised δq
channel, spec's w̃_q/z̃_q; a pivoted beam has one per kept mode, ``w_q1 … w_qn``),
``w_c → z_c`` (g-, gq-methods: pitch damping) or
``w_c, w_k → z_c, z_k`` (gk-method: damping and torsional stiffness). The measured
outputs ``y = [theta_cmd, alpha_meas]`` come last and the control ``u`` (motor current
[A]) is the last input, as the SLICOT synthesis routines expect.
"""
from __future__ import annotations

import dataclasses
import math
from typing import Mapping

import numpy as np

from .. import _core
from ..errors import InvalidInput, NumericalError
from ..engine.model import Model
from ..lti.convert import to_control

__all__ = ["METHODS", "WIRING", "CHANNEL_NAMES", "Channel", "GeneralisedPlant", "generalised_plant",
           "required_weights", "q_weight_wiring", "ZqPeak", "max_z_q", "z_q_peaks",
           "Z_Q_MARGIN"]

METHODS = ("q", "g", "gq", "gk")

# W_q1 = 1/(Z_Q_MARGIN max|z_q|), W_q2 = q_dist Z_Q_MARGIN max|z_q| (docs/user-guide.md: Weights, generalised plant and cases).
Z_Q_MARGIN = 1.5
# Most samples of _step_peaks' exact step response (streamed, so time rather than memory
# is the limit: about 3 s per 10^7 samples of 30 states, measured): a loop with a fast pole beside
# a slow, lightly damped mode would otherwise run for hours (a D-K controller: 6e5 1/s
# beside 0.21 1/s is 1.4e8 samples).
MAX_STEP_SAMPLES = 20_000_000

# Weight name -> (input signal, output signal) inside the generalised plant; a weight's
# own names are replaced by these. The engine's signals (z_q_h, alpha, ...) keep their
# names; W_q2 drives w_q_h/w_q_alpha because the δq channel's inputs are generalised
# forces (the same input matrix as F_ext/M_ext).
WIRING = {
    "W_cmd": ("d_cmd", "theta_cmd"),
    "W_model": ("theta_cmd", "theta_ref"),
    "W_F": ("d_F", "F_ext"),
    "W_M": ("d_M", "M_dist"),
    "W_n": ("d_n", "noise"),
    "W_s1": ("alpha", "z_s"),
    "W_s2": ("w_s", "sensor_error"),
    "W_per": ("tracking_error", "e_per"),
    "W_act": ("actuator_torque", "e_act"),
    "W_q1_h": ("z_q_h", "z_q1"),
    "W_q1_alpha": ("z_q_alpha", "z_q2"),
    "W_q2_h": ("w_q1", "w_q_h"),
    "W_q2_alpha": ("w_q2", "w_q_alpha"),
    "W_c1": ("alpha_dot", "z_c"),
    "W_c2": ("w_c", "M_damping"),
    "W_k1": ("spring_deflection", "z_k"),
    "W_k2": ("w_k", "stiffness_torque"),
}
_COMMON = ("W_cmd", "W_model", "W_F", "W_M", "W_n", "W_s1", "W_s2", "W_per", "W_act")
_METHOD_WEIGHTS = {
    "q": ("W_q1_h", "W_q1_alpha", "W_q2_h", "W_q2_alpha"),
    "g": ("W_c1", "W_c2"),
    "gq": ("W_c1", "W_c2"),
    "gk": ("W_c1", "W_c2", "W_k1", "W_k2"),
}
_PERFORMANCE = (("d_F", "d_M", "d_n", "d_cmd"), ("e_per", "e_act"))
# Names of the channels (GeneralisedPlant.channels) of each method's plant, in order:
# what a mixed design's hinf_channels / h2_channels name (docs/mixed.md).
CHANNEL_NAMES = {"q": ("dq", "sensor", "performance"),
                 "g": ("damping", "sensor", "performance"),
                 "gq": ("damping", "sensor", "performance"),
                 "gk": ("damping", "stiffness", "sensor", "performance")}


@dataclasses.dataclass(frozen=True)
class Channel:
    """One block of the synthesis structure: ``inputs`` are driven by Δ(``outputs``).

    ``kind`` is ``"real-repeated"`` (one real scalar on all channels: δq),
    ``"real"`` (a real scalar), ``"complex"`` (full complex block) or
    ``"performance"`` (the full complex performance block from d to e).
    """

    name: str
    inputs: tuple
    outputs: tuple
    kind: str


@dataclasses.dataclass
class GeneralisedPlant:
    """Weighted generalised plant with named signals.

    Attributes
    ----------
    P : control.StateSpace
        The plant; signal order in the module docstring.
    method : str
        ``"q"``, ``"g"``, ``"gq"`` or ``"gk"``.
    speed, q0 : float
        Design airspeed [m/s] and dynamic pressure q_cont [Pa] of the physical plant.
    channels : tuple of Channel
        Uncertainty blocks (method, sensor) then the performance block.
    weights : dict
        The weight systems as wired, by name (``W_q1_h``, ``W_q1_alpha``, ... for the
        diagonal weights).
    """

    P: object
    method: str
    speed: float
    q0: float
    channels: tuple
    weights: dict
    n_meas: int = 2
    n_ctrl: int = 1

    @property
    def n_states(self) -> int:
        return self.P.nstates


TYPICAL_SECTION_DOFS = ("h", "alpha")


def q_weight_wiring(dofs=TYPICAL_SECTION_DOFS) -> dict:
    """The diagonal W_q1/W_q2 weights of a model with structural degrees of freedom
    ``dofs`` (its δq channels; a pivoted beam's ``eta1 … etan``, docs/beam.md): name ->
    (input, output) as :data:`WIRING`, W_q1 on every channel, then W_q2. The typical
    section's are WIRING's own ``W_q1_h`` … ``W_q2_alpha``."""
    w = {f"W_q1_{d}": (f"z_q_{d}", f"z_q{i + 1}") for i, d in enumerate(dofs)}
    w.update({f"W_q2_{d}": (f"w_q{i + 1}", f"w_q_{d}") for i, d in enumerate(dofs)})
    return w


def required_weights(method: str, dofs=TYPICAL_SECTION_DOFS) -> tuple:
    """Names of the weights :func:`generalised_plant` needs for ``method`` on a model with
    structural degrees of freedom ``dofs`` (the q-method has one W_q1/W_q2 per δq channel)."""
    if method not in METHODS:
        raise InvalidInput(f"method = {method!r}: must be one of {', '.join(METHODS)}")
    if method == "q":
        return _COMMON + tuple(q_weight_wiring(dofs))
    return _COMMON + _METHOD_WEIGHTS[method]


def _siso(system, name):
    """The weight as a StateSpace (TransferFunction accepted), checked to be SISO."""
    import control  # deferred: heavy import

    if not isinstance(system, (control.StateSpace, control.TransferFunction)):
        raise InvalidInput(f"weight {name}: expected a control.StateSpace or "
                           f"TransferFunction, got {type(system).__name__}")
    if system.ninputs != 1 or system.noutputs != 1:
        raise InvalidInput(f"weight {name}: must be SISO, has {system.ninputs} inputs "
                           f"and {system.noutputs} outputs")
    if not control.isctime(system):
        raise InvalidInput(f"weight {name}: must be continuous-time")
    return control.ss(system)


def _wired(system, name, inputs, outputs):
    import control  # deferred: heavy import

    s = _siso(system, name)
    return control.ss(s.A, s.B, s.C, s.D, inputs=inputs, outputs=outputs, name=name,
                      states=[f"x{i}" for i in range(s.nstates)])


def _gain(k, inputs, outputs, name):
    import control  # deferred: heavy import

    return control.ss(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[k]],
                      inputs=inputs, outputs=outputs, name=name)


def _sum(name, output, *terms):
    import control  # deferred: heavy import

    return control.summing_junction(inputs=list(terms), output=output, name=name)


def _physical_plant(model: Model, speed: float, q0: float):
    P = _core.ase_plant(model.engine, float(speed), float(q0)).P
    # The generalised plant's own alpha_meas adds noise and sensor error to the
    # encoder reading; the engine's noise-free reading is renamed to keep names unique.
    return to_control(P, name="ase",
                      outputs=["alpha_enc" if o == "alpha_meas" else o for o in P.outputs])


def generalised_plant(model: Model, speed: float, q0: float, method: str,
                      weights: Mapping[str, object]) -> GeneralisedPlant:
    """Assemble the weighted generalised plant of docs/user-guide.md (Weights, generalised plant and cases) by named signals.

    Parameters
    ----------
    model : Model
        The fin model (its engine builds the physical ASE plant).
    speed : float
        Airspeed [m/s] of the design point.
    q0 : float
        Dynamic pressure [Pa] of the design point (q_cont).
    method : {"q", "g", "gq", "gk"}
        Flutter-suppression method. ``gq`` has the g-method's structure (its W_F/W_M
        differ only in their values). ``gk`` adds a real stiffness uncertainty on the
        pitch spring k_αθ (α − θ), which acts on both of its ends: on the fin and,
        through the gear, on the rotor.
    weights : mapping of str to control.StateSpace or TransferFunction
        SISO weights by name, :func:`required_weights` ``(method)``; their own signal
        names are replaced by the plant's wiring. Extra names are refused.

    Returns
    -------
    GeneralisedPlant

    Raises
    ------
    InvalidInput
        Unknown method, missing/extra/non-SISO weights, bad speed or q0.
    """
    import control  # deferred: heavy import

    dofs = tuple(model.engine.dof_names())
    need = required_weights(method, dofs)
    missing = [w for w in need if w not in weights]
    extra = [w for w in weights if w not in need]
    if missing or extra:
        raise InvalidInput(f"{method}-method plant: missing weights {missing}, "
                           f"unexpected weights {extra}; it needs {list(need)}")
    wiring = {**WIRING, **q_weight_wiring(dofs)}
    wired = {n: _wired(weights[n], n, *wiring[n]) for n in need}
    ase = _physical_plant(model, speed, q0)

    m_ext = ["M_dist"]
    current = ["u"]
    actuator_torque = ["motor_torque"]
    blocks = [ase, *wired.values()]
    # A pivoted beam's modal outputs are the plant's too; the loop uses its shaft signals.
    ignore_in = []
    ignore_out = ["h", "h_dot", "theta"] + ([] if model.engine.typical_section else
                                            [*dofs, *(f"{d}_dot" for d in dofs)])
    n = len(dofs)
    if method == "q":
        channels = (Channel("dq", tuple(f"w_q{i + 1}" for i in range(n)),
                            tuple(f"z_q{i + 1}" for i in range(n)), "real-repeated"),)
        ignore_out.append("alpha_dot")
    else:
        # No δq channel: the design point is held at q0.
        ignore_in += [f"w_q_{d}" for d in dofs]
        ignore_out += [f"z_q_{d}" for d in dofs]
        m_ext.append("M_damping")
        channels = (Channel("damping", ("w_c",), ("z_c",), "real"),)
    if method == "gk":
        # A spring torque τ = Δk (α − θ) pulls the fin back (−τ on M_ext) and drives the
        # rotor through the gear (+τ/N), which the plant only accepts as motor current
        # (τ/(N k_T)); the actuator weight must still see the controller's own torque
        # k_T u, so τ/N is taken out of motor_torque again.
        act = model.data.actuator
        m_ext.append("-stiffness_torque")
        current.append("stiffness_current")
        actuator_torque.append("-stiffness_rotor_torque")
        blocks += [
            _sum("deflection", "spring_deflection", "alpha", "-theta"),
            _gain(1.0 / (act.N * act.k_T), "stiffness_torque", "stiffness_current",
                  "gear_current"),
            _gain(1.0 / act.N, "stiffness_torque", "stiffness_rotor_torque", "gear_torque"),
        ]
        ignore_out.remove("theta")
        channels += (Channel("stiffness", ("w_k",), ("z_k",), "real"),)
    channels += (Channel("sensor", ("w_s",), ("z_s",), "complex"),
                 Channel("performance", *_PERFORMANCE, "performance"))
    blocks += [
        _sum("moments", "M_ext", *m_ext),
        _sum("current_in", "current", *current),
        _sum("actuator_in", "actuator_torque", *actuator_torque),
        _sum("tracking", "tracking_error", "theta_ref", "-alpha"),
        _sum("encoder", "alpha_meas", "alpha_enc", "sensor_error", "noise"),
    ]
    inputs = [s for c in channels for s in c.inputs] + ["u"]
    outputs = [s for c in channels for s in c.outputs] + ["theta_cmd", "alpha_meas"]
    P = control.interconnect(blocks, inplist=inputs, outlist=outputs, inputs=inputs,
                             outputs=outputs, ignore_inputs=ignore_in,
                             ignore_outputs=ignore_out, name=f"{method}_plant")
    P = control.ss(P.A, P.B, P.C, P.D, states=P.state_labels, inputs=inputs,
                   outputs=outputs, name=f"{method}_plant")
    return GeneralisedPlant(P=P, method=method, speed=float(speed), q0=float(q0),
                            channels=channels, weights=wired)


@dataclasses.dataclass
class ZqPeak:
    """Peak |z_q(t)| after a unit d_cmd step (docs/user-guide.md (Weights, generalised plant and cases) definition of max|z_q|).

    ``plunge`` [N/Pa] and ``pitch`` [N m/Pa] with the times [s] they occur at, for the
    airspeed ``speed`` [m/s] and dynamic pressure ``q0`` [Pa] of the computation.
    """

    plunge: float
    pitch: float
    t_plunge: float
    t_pitch: float
    speed: float
    q0: float

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


def max_z_q(model: Model, speed: float, W_cmd, q0: float = 0.0) -> ZqPeak:
    """Peak over time of |z_q(t)| per channel after a unit step of d_cmd, with the
    shaft angle θ = W_cmd d_cmd imposed (engine ``shaft_lft``), at ``q0`` (default 0:
    the spec's definition; z_q decreases with q̄ over the stable range).

    The step response is sampled exactly (zero-order hold is exact for a step) finely
    enough for the fastest pole, until the slowest transient has decayed by e^-12, and
    each sampled peak is refined on the continuous response.

    Raises
    ------
    NumericalError
        The system at q0 is not asymptotically stable, so the peak is unbounded.
    """
    import control  # deferred: heavy import

    (p_h, t_h), (p_a, t_a) = z_q_peaks(model, speed, W_cmd, q0)
    return ZqPeak(plunge=p_h, pitch=p_a, t_plunge=t_h, t_pitch=t_a, speed=float(speed),
                  q0=float(q0))


def z_q_peaks(model: Model, speed: float, W_cmd, q0: float = 0.0) -> list:
    """[(max_t |z_q_d(t)|, argmax [s])] per δq channel d of ``model`` (the typical
    section's h, alpha; a pivoted beam's modes, in modal units per Pa) after a unit d_cmd
    step, as :func:`max_z_q` defines it (which reads the typical section's pair)."""
    import control  # deferred: heavy import

    dofs = list(model.engine.dof_names())
    z_q = [f"z_q_{d}" for d in dofs]
    shaft = to_control(_core.shaft_lft(model.engine, float(speed), float(q0)).P, name="shaft")
    cmd = _wired(W_cmd, "W_cmd", "d_cmd", "theta")
    modal = [] if model.engine.typical_section else [*dofs, *(f"{d}_dot" for d in dofs)]
    sys = control.interconnect(
        [cmd, shaft], inplist=["d_cmd"], outlist=z_q,
        inputs=["d_cmd"], outputs=z_q,
        ignore_inputs=[f"w_q_{d}" for d in dofs] + ["F_ext", "M_ext"],
        ignore_outputs=["h", "alpha", "h_dot", "alpha_dot", "spring_torque", *modal])
    return _step_peaks(sys.A, sys.B[:, 0], sys.C, sys.D[:, 0])


def _zoh_step_blocks(E, n, steps, x0, block=256):
    """(k, X) for k = 0, block, 2 block, ... ≤ steps: X holds the states x_k ... x_(k+block)
    under a unit step from x0, E = expm([[A, b], [0, 0]] dt).

    Blocks of ``block`` samples are formed at once from precomputed powers of the
    transition matrix, since a Python loop over 10^5 samples (fast compressible aero
    lags at slow structural decay) would dominate the run time; yielded one at a time so
    that a long response is never held whole.
    """
    Ad, bd = E[:n, :n], E[:n, n]
    powers = np.empty((block + 1, n, n))
    forced = np.empty((block + 1, n))
    powers[0], forced[0] = np.eye(n), 0.0
    for j in range(block):
        powers[j + 1] = Ad @ powers[j]
        forced[j + 1] = Ad @ forced[j] + bd
    for k in range(0, steps + 1, block):
        X = powers @ x0 + forced
        yield k, X
        x0 = X[block]


def _zoh_step_states(E, n, steps, x0, block=256):
    """States x_0 = x0 ... x_steps under a unit step (:func:`_zoh_step_blocks`)."""
    X = np.empty((steps + 1 + block, n))
    for k, Xb in _zoh_step_blocks(E, n, steps, x0, block):
        X[k:k + block + 1] = Xb
    return X[:steps + 1]


def _sampled_peaks(E, n, steps, C, d, block=256):
    """Per output row of C: (the first sample index of max |C x_k + d| over k ≤ steps,
    the state one sample before it, x_max(k−1, 0)), streamed block by block."""
    best = [(-1.0, 0, None) for _ in range(C.shape[0])]
    before = None                       # x_(k−1) of the block starting at k
    for k, X in _zoh_step_blocks(E, n, steps, np.zeros(n), block):
        rows = min(block, steps + 1 - k)
        Y = np.abs(X[:rows] @ C.T + d)
        for i in range(C.shape[0]):
            j = int(np.argmax(Y[:, i]))
            if Y[j, i] > best[i][0]:
                x = X[j - 1] if j > 0 else (X[0] if before is None else before)
                best[i] = (float(Y[j, i]), k + j, x.copy())
        before = X[block - 1]
    return [(idx, x) for _, idx, x in best]


def _significant_modes(A, b, C, fraction):
    """Eigenvalues of A whose share of the step response of (A, b, C) is, in some
    output, at least ``fraction`` of that output's largest share (all of them when the
    eigenvectors are too ill-conditioned to tell)."""
    lam, V = np.linalg.eig(A)
    if np.linalg.cond(V) > 1e12:
        return lam
    share = np.abs(C @ V) * (np.abs(np.linalg.solve(V, b)) / np.abs(lam))  # outputs × modes
    keep = np.any(share >= fraction * share.max(axis=1, keepdims=True), axis=0)
    return lam[keep]


def _step_peaks(A, b, C, d, refine=64, significance=None):
    """(max_t |y_i(t)|, argmax) of the unit-step response of (A, b, C, d), per output.

    Each sampled peak is resampled ``refine`` times finer over its two neighbouring
    intervals, so the peak of the continuous response is missed by O((ω dt/refine)²).
    ``significance``: modes whose share of the step response (|c_i v| |w b| / |λ|) is
    below this fraction of the largest in every output set neither the time step nor the horizon (a
    loop with a very fast controller pole and a slow, nearly uncontrollable structural
    mode would otherwise take 10^7 samples); the samples stay exact, and such a mode
    moves the response after the horizon by at most twice its share.

    Kept rather than :func:`control.step_info` (0.10): that samples the response on its
    own grid without refining the peak, and this peak sets W_q2's gain, so the grid
    error would move every q-method design; :func:`control.step_response` on a grid
    this fine steps through 10^5 samples one Python iteration at a time.
    """
    from scipy.linalg import expm

    lam = np.linalg.eigvals(A)
    decay = -lam.real.max()
    if not decay > 0.0:
        raise NumericalError("max|z_q|: the system is not asymptotically stable "
                             f"(largest real part {-decay:.3g} 1/s), the peak is unbounded")
    fast = np.abs(lam).max()
    if significance is not None:
        lam_s = _significant_modes(A, b, C, significance)
        fast, decay = np.abs(lam_s).max(), -lam_s.real.max()
    dt = 0.25 / fast
    steps = int(math.ceil(12.0 / decay / dt))
    n = A.shape[0]
    if steps > MAX_STEP_SAMPLES:
        raise NumericalError(
            f"max|z_q|: the step response needs {steps:.3g} samples (fastest pole "
            f"{fast:.3g} 1/s, slowest decay {decay:.3g} 1/s), more than "
            f"{MAX_STEP_SAMPLES:.3g}; modes below a share of the response can be left out "
            "of the sampling (significance)")
    # expm of [[A, b], [0, 0]] gives the exact state transition under a unit step.
    aug = np.zeros((n + 1, n + 1))
    aug[:n, :n], aug[:n, n] = A, b
    E_fine = expm(aug * (dt / refine))
    peaks = []
    for i, (idx, x) in enumerate(_sampled_peaks(expm(aug * dt), n, steps, C, d)):
        k = max(idx - 1, 0)
        y = np.abs(_zoh_step_states(E_fine, n, 2 * refine, x) @ C[i] + d[i])
        j = int(np.argmax(y))
        peaks.append((float(y[j]), float((k + j / refine) * dt)))
    return peaks
