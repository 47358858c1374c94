"""The scheduled controller (docs/scheduling.md): the design-point controllers run in
parallel and their outputs are blended with weights linear in the dynamic pressure q.

Interpolation. With design points q_1 < … < q_N and their controllers K_i (all driven by
the same measurements θ_cmd, α_meas), the control is u = Σ_i w_i(q) u_i with the "hat"
weights of linear interpolation: between q_j and q_{j+1}, w_j = 1 − t, w_{j+1} = t,
t = (q − q_j)/(q_{j+1} − q_j), every other weight 0; outside [q_1, q_N] the end design.
Frozen at q, the controller is the state-space of common order N n

    A = diag(A_1 … A_N),  B = [B_1; …; B_N],  C = [w_1 C_1 … w_N C_N],  D = Σ w_i D_i,

whose transfer function is Σ w_i(q) K_i(s): the interpolation is of the designs'
transfer functions, not of their matrices, so it does not depend on any design's state
coordinates (well posed without choosing a realisation), it equals design i at q_i
exactly, and it is linear in q at every frequency. Only the designs' outputs are
scheduled, so every state keeps its meaning while q moves (no state is reinterpreted,
nothing to carry over), and the Tustin discretisation of the frozen controller is the
same blend of the designs' own Tustin discretisations at every q (Tustin is linear in C
and D for fixed A and B), i.e. the per-sample discretisation is exact and cheap. The price
is N n controller states running at the sample rate, and each design must be stable: an
idle design's states are not in the loop, so an unstable one would grow without bound
(refused, NumericalError).

Why not interpolate matrices of a canonical realisation of common order n. Both
canonical forms tried were unique and reproduced the designs at their points, but not the
designs between them on case 1 (400/1200/2000 Pa on its line; a direct design half-way
has, to 1 %, the average frequency response of its neighbours): the
normalized-coprime-factor balanced form mixes the modes, and its interpolation moved the
slow controller pole (−0.188 1/s in both neighbours) to −0.69 1/s at 800 Pa, the DC gain
from 90.6 to 26.6 A/rad, and the nominal performance norm to 2.06 (0.62 for the direct
design); a normalised real modal form (poles interpolated linearly, residues through B
and C) reached 5.4 at 667 Pa. The blend stays within the designs' range there.

File format (JSON, ``"format": "asecli-schedule"``, version 1): the flight line, the
signals with units, the sample rate of the per-sample Tustin discretisation and, per
design point (increasing q), q [Pa], speed [m/s], Mach, the design's q_dist [Pa], its γ
and its reduced controller's continuous matrices A, B, C, D (SI: inputs theta_cmd,
alpha_meas [rad], output u [A]). Floats are written in Python's shortest round-trip
form, so a file reproduces the matrices bit for bit.
"""
from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np

from .. import _core
from ..errors import InvalidInput, NumericalError
from ..io.checks import is_finite_number, read_json
from ..io.controller import DEFAULT_RATE_HZ, Controller, discretise, make_controller

__all__ = ["FORMAT", "VERSION", "FlightLine", "ScheduledController", "check_blendable",
           "load_schedule"]

FORMAT = "asecli-schedule"
VERSION = 1


@dataclasses.dataclass(frozen=True)
class FlightLine:
    """A constant-altitude flight line (a missile accelerating at altitude ``altitude``
    [m], ISA density ``density`` [kg/m³], speed of sound ``speed_of_sound`` [m/s]): the
    dynamic pressure q [Pa] fixes the airspeed U = √(2q/ρ) and the Mach number U/a."""

    altitude: float
    density: float
    speed_of_sound: float

    @classmethod
    def at(cls, altitude: float) -> "FlightLine":
        a = _core.isa(float(altitude))
        return cls(float(altitude), float(a.density), float(a.speed_of_sound))

    def speed(self, q: float) -> float:
        return math.sqrt(2.0 * float(q) / self.density)

    def mach(self, q: float) -> float:
        return self.speed(q) / self.speed_of_sound

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


def check_blendable(A, q: float) -> None:
    """Refuse (NumericalError) a design controller with a pole at Re >= 0: idle in the
    blend, its state would grow without bound."""
    A = np.atleast_2d(np.asarray(A, dtype=float))
    worst = float(np.max(np.linalg.eigvals(A).real)) if A.size else -math.inf
    if not worst < 0:
        raise NumericalError(f"design point q = {q:.1f} Pa: the controller has a pole with "
                             f"Re = {worst:.4g} 1/s >= 0; idle in the blend its state would "
                             "grow without bound (a smaller --q-dist there may help)")


@dataclasses.dataclass
class ScheduledController:
    """Design-point controllers blended linearly in q (module docstring).

    ``q`` [Pa] increasing; ``designs`` one continuous (A, B, C, D) per point (SI, inputs
    ``inputs``, output ``outputs``); ``points`` the file's record per point (speed,
    Mach, q_dist, γ, …).
    """

    line: FlightLine
    q: np.ndarray
    designs: list
    inputs: list
    outputs: list
    input_units: dict
    output_units: dict
    points: list
    sample_rate_hz: float = DEFAULT_RATE_HZ
    provenance: dict = dataclasses.field(default_factory=dict)

    def __post_init__(self):
        self.q = np.asarray(self.q, dtype=float)
        self.designs = [tuple(np.atleast_2d(np.asarray(M, dtype=float)) for M in d)
                        for d in self.designs]
        for q, d in zip(self.q, self.designs):
            check_blendable(d[0], q)
        import control as ct

        # Each design's Tustin discretisation, as its controller file holds it.
        self._tustin = [tuple(np.atleast_2d(np.asarray(getattr(Kd, k), dtype=float))
                              for k in "ABCD")
                        for Kd in (discretise(ct.ss(*d), self.sample_rate_hz)
                                   for d in self.designs)]
        self._Ad = _block_diag([d[0] for d in self._tustin])
        self._Bd = np.vstack([d[1] for d in self._tustin])

    @property
    def order(self) -> int:
        """States of the whole bank (every design runs)."""
        return int(sum(d[0].shape[0] for d in self.designs))

    def weights(self, q: float) -> np.ndarray:
        """The hat weights w_i(q) (sum 1; the end design outside [q_1, q_N])."""
        q = float(q)
        if not math.isfinite(q):
            raise InvalidInput(f"scheduled controller: q = {q} Pa must be finite")
        w = np.zeros(len(self.q))
        if q <= self.q[0]:
            w[0] = 1.0
        elif q >= self.q[-1]:
            w[-1] = 1.0
        else:
            j = int(np.searchsorted(self.q, q, side="right")) - 1
            t = (q - self.q[j]) / (self.q[j + 1] - self.q[j])
            w[j], w[j + 1] = 1.0 - t, t
        return w

    def matrices(self, q: float):
        """Continuous (A, B, C, D) of the frozen controller at ``q`` [Pa] with the
        designs of nonzero weight only (the idle ones are stable and unobservable from u,
        so they add nothing to the loop's response and only their own stable poles). At a
        design point this is that design's matrices, exactly."""
        w = self.weights(q)
        on = [i for i in range(len(w)) if w[i] != 0.0]
        if len(on) == 1:
            return self.designs[on[0]]
        A = _block_diag([self.designs[i][0] for i in on])
        B = np.vstack([self.designs[i][1] for i in on])
        C = np.hstack([w[i] * self.designs[i][2] for i in on])
        D = sum(w[i] * self.designs[i][3] for i in on)
        return A, B, C, D

    def discrete(self, q: float):
        """Tustin (A_d, B_d, C_d, D_d) of the whole bank at ``q``: A_d, B_d fixed, C_d and
        D_d the weighted designs' own Tustin output matrices (equal to the Tustin
        discretisation of the frozen continuous bank, Tustin being linear in C, D)."""
        w = self.weights(q)
        Cd = np.hstack([wi * d[2] for wi, d in zip(w, self._tustin)])
        Dd = sum(wi * d[3] for wi, d in zip(w, self._tustin))
        return self._Ad, self._Bd, Cd, Dd

    def state_space(self, q: float, name="K_scheduled"):
        import control as ct

        A, B, C, D = self.matrices(q)
        return ct.ss(A, B, C, D, inputs=list(self.inputs), outputs=list(self.outputs),
                     states=[f"xK[{i}]" for i in range(A.shape[0])], name=name)

    def controller(self, q: float, provenance=None) -> Controller:
        """The frozen controller at ``q`` as a controller file's contents."""
        return make_controller(self.state_space(q, name=f"K_scheduled_q{q:.0f}"),
                               sample_rate_hz=self.sample_rate_hz,
                               input_units=self.input_units, output_units=self.output_units,
                               provenance={"scheduled_controller": {
                                   "q": float(q), "weights": self.weights(q).tolist()},
                                   **(provenance or {})})

    def to_dict(self) -> dict:
        return {"format": FORMAT, "version": VERSION, "variable": "q", "unit": "Pa",
                "interpolation": "output blending u = sum_i w_i(q) u_i, w_i the hat "
                                 "functions of linear interpolation in q, end designs held "
                                 "outside [q_1, q_N]; every design runs",
                "flight_line": self.line.to_dict(),
                "inputs": [{"name": s, "unit": self.input_units[s]} for s in self.inputs],
                "outputs": [{"name": s, "unit": self.output_units[s]} for s in self.outputs],
                "sample_rate_hz": self.sample_rate_hz,
                "points": [{**p, "q": float(q), "A": d[0].tolist(), "B": d[1].tolist(),
                            "C": d[2].tolist(), "D": d[3].tolist()}
                           for p, q, d in zip(self.points, self.q, self.designs)],
                "provenance": self.provenance}

    def save(self, path) -> Path:
        path = Path(path)
        path.write_text(json.dumps(self.to_dict(), indent=1, allow_nan=False) + "\n")
        return path


def _block_diag(blocks):
    from scipy.linalg import block_diag

    return block_diag(*blocks)


def load_schedule(path) -> ScheduledController:
    """Read a scheduled-controller file; InvalidInput names the file and the key of the
    first problem (format, shapes, non-finite numbers, q not increasing)."""
    path = Path(path)
    data = read_json(path, "scheduled-controller")

    def get(obj, key, where=""):
        if not isinstance(obj, dict) or key not in obj:
            raise InvalidInput(f"{path}: missing key {where}{key}")
        return obj[key]

    def number(obj, key, where="", positive=True):
        v = get(obj, key, where)
        if not is_finite_number(v) or (positive and v <= 0):
            raise InvalidInput(f"{path}: {where}{key} = {v!r}: must be a finite number"
                               + (" > 0" if positive else ""))
        return float(v)

    if get(data, "format") != FORMAT or get(data, "version") != VERSION:
        raise InvalidInput(f"{path}: not an {FORMAT} file of version {VERSION}")
    fl = get(data, "flight_line")
    line = FlightLine(number(fl, "altitude", "flight_line.", positive=False),
                      number(fl, "density", "flight_line."),
                      number(fl, "speed_of_sound", "flight_line."))
    sig = {}
    for key in ("inputs", "outputs"):
        block = get(data, key)
        if not isinstance(block, list) or not all(isinstance(s, dict) and isinstance(
                s.get("name"), str) and isinstance(s.get("unit"), str) for s in block):
            raise InvalidInput(f"{path}: {key} must be a list of {{name, unit}} signals")
        sig[key] = ([s["name"] for s in block], {s["name"]: s["unit"] for s in block})
    m, p = len(sig["inputs"][0]), len(sig["outputs"][0])
    pts = get(data, "points")
    if not isinstance(pts, list) or not pts:
        raise InvalidInput(f"{path}: points must be a non-empty list")
    qs, designs, records = [], [], []
    for i, pt in enumerate(pts):
        where = f"points[{i}]."
        qs.append(number(pt, "q", where))
        try:
            n = len(get(pt, "A", where))
        except TypeError:
            n = -1
        mats = []
        for key, shape in zip("ABCD", [(n, n), (n, m), (p, n), (p, m)]):
            try:
                M = np.asarray(get(pt, key, where), dtype=float)
            except (TypeError, ValueError, OverflowError):
                M = None
            if M is None or n < 1 or M.shape != shape or not np.all(np.isfinite(M)):
                raise InvalidInput(f"{path}: {where}{key} must be a finite "
                                   f"{max(shape[0], 0)}x{max(shape[1], 0)} matrix")
            mats.append(M)
        designs.append(tuple(mats))
        records.append({k: v for k, v in pt.items() if k not in ("q", "A", "B", "C", "D")})
    q = np.asarray(qs)
    if np.any(np.diff(q) <= 0):
        raise InvalidInput(f"{path}: points[].q = {qs}: must be strictly increasing")
    prov = data.get("provenance", {})
    return ScheduledController(line, q, designs, sig["inputs"][0], sig["outputs"][0],
                               sig["inputs"][1], sig["outputs"][1], records,
                               number(data, "sample_rate_hz"),
                               prov if isinstance(prov, dict) else {})
