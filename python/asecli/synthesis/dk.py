"""μ-synthesis by D-K iteration (docs/user-guide.md: Controller design).

The uncertainty structure comes from the generalised plant's channels
(:attr:`asecli.synthesis.plant.GeneralisedPlant.channels`, in the plant's signal order):

=================  =====================  ========================  =================
channel kind       synthesis (D-K)        true structure            ab13md check
=================  =====================  ========================  =================
``real-repeated``  n complex scalars      ``real δI_n``             n complex 1×1
``real``           complex scalar         real scalar               complex 1×1
``complex``        full complex block     full complex block        complex (square)
``performance``    full complex (d → e)   full complex              complex, padded
=================  =====================  ========================  =================

The repeated δq scalar is treated, for synthesis, as **two independent complex
scalars**: their D-scale is diagonal, ``diag(d_1(s), d_2(s))``, two SISO fits, and
the structure is one that SLICOT AB13MD accepts. (The exact repeated-complex
D-scale is a full Hermitian 2×2 ``D(jω)``; fitting it needs a 2×2 spectral factor.
The cost of the diagonal choice, and of treating δq and the damping as complex at
all, is measured on the final loop: see :class:`MuCheck` and docs/dk.md.)

Each iteration: μ upper bound of the closed loop on a frequency grid
(:func:`asecli.mu.mu_sweep`, structure of the "synthesis" column, G = 0 since
there are no real blocks) → its D-scales normalised to the performance block
(``d = 1`` there) → each scalar ``|d_i(jω)|`` fitted by a stable, minimum-phase,
biproper transfer function of the chosen order (:func:`fit_dscale`) → scaled plant
``diag(D, I_y) P diag(D⁻¹, I_u)`` (:func:`scaled_plant`) → H∞ synthesis
(:func:`asecli.synthesis.riccati.hinf_synthesis`, in its worker process with a timeout) →
the new controller's loop with the *unscaled* plant → μ again.
"""
from __future__ import annotations

import dataclasses
import math
import time
from typing import Optional, Sequence

import numpy as np

from .. import mu as _mu
from ..lti.abscissa import spectral_abscissa
from ..lti.freqresp import freqresp
from ..errors import InvalidInput, NumericalError
from ..synthesis.riccati import HinfResult, closed_loop, hinf_synthesis

__all__ = ["DScaleFit", "DKStep", "MuCheck", "ReducedCheck", "DKResult", "structures",
           "fit_dscale", "scaled_plant", "dscale_data", "dk_synthesis", "mu_check",
           "reduce_and_check", "check_reduced",
           "ab13md_upper", "default_grid"]

_MAX_FIT_ORDER = 8
ZETA_MIN = 0.1      # least damping of a D-scale fit's poles and zeros


def default_grid(points: int = 80, f_lo: float = 0.01, f_hi: float = 1000.0) -> np.ndarray:
    """``points`` log-spaced frequencies from ``f_lo`` to ``f_hi`` Hz, in rad/s."""
    if not (isinstance(points, (int, np.integer)) and points >= 8 and 0 < f_lo < f_hi):
        raise InvalidInput(f"frequency grid: need an integer points >= 8 and 0 < f_lo < f_hi "
                           f"(got points={points!r}, f_lo={f_lo!r}, f_hi={f_hi!r})")
    return 2 * np.pi * np.logspace(np.log10(f_lo), np.log10(f_hi), int(points))


# ------------------------------------------------------------------ structures

def structures(channels) -> dict:
    """Block structures of a generalised plant's channels, by use.

    Returns a dict with ``"synthesis"`` (all complex, δq split into independent
    scalars), ``"true"`` (δq a repeated real scalar, the damping/stiffness real),
    ``"repeated_complex"`` (δq a repeated complex scalar, damping complex) and the
    list ``"scaled"`` of (channel name, input index, output index) for each scalar
    D-scale of the synthesis structure, in block order (the performance block is
    the normalisation, d = 1).
    """
    syn, true, rep, scaled = [], [], [], []
    w = z = 0
    for c in channels:
        ni, no = len(c.inputs), len(c.outputs)
        if c.kind == "real-repeated":
            if ni != no:
                raise InvalidInput(f"channel {c.name}: a repeated scalar needs as many inputs "
                                   f"as outputs (got {ni}, {no})")
            syn += [("complex", 1)] * ni
            true.append(("real", ni))
            rep.append(("complex", ni))
            scaled += [(f"{c.name}[{k}]", w + k, z + k) for k in range(ni)]
        elif c.kind == "real":
            if ni != 1 or no != 1:
                raise InvalidInput(f"channel {c.name}: a real scalar channel needs one input "
                                   f"and one output (got {ni}, {no})")
            syn.append(("complex", 1))
            true.append(("real", 1))
            rep.append(("complex", 1))
            scaled.append((c.name, w, z))
        elif c.kind in ("complex", "performance"):
            blk = ("full", (ni, no))
            syn.append(blk)
            true.append(blk)
            rep.append(blk)
            if c.kind == "complex":
                scaled.append((c.name, w, z))
        else:
            raise InvalidInput(f"channel {c.name}: unknown kind {c.kind!r}")
        w, z = w + ni, z + no
    kinds = [c.kind for c in channels]
    if kinds.count("performance") != 1 or kinds[-1] != "performance":
        raise InvalidInput("D-K iteration needs exactly one performance channel, the last one "
                           f"(channels: {[c.name for c in channels]})")
    bad = [c.name for c in channels if c.kind == "complex" and (len(c.inputs) != 1
                                                                 or len(c.outputs) != 1)]
    if bad:
        raise InvalidInput(f"D-K iteration: complex channels {bad} must be 1×1 (scalar D-scales)")
    return {"synthesis": _mu.BlockStructure(syn), "true": _mu.BlockStructure(true),
            "repeated_complex": _mu.BlockStructure(rep), "scaled": scaled}


def dscale_data(sweep: "_mu.MuSweep", S: "_mu.BlockStructure", scaled) -> np.ndarray:
    """``|d_i(jω)|`` on the sweep's grid, ``(len(omega), len(scaled))``: the square
    root of the D-scale of each scalar block relative to the performance block's
    (``σ̄(D^½ M D^-½) ≤ β`` with ``D`` the sweep's ``D_z``/``D_w``)."""
    zp = S.zslices[-1].start
    out = np.empty((len(sweep.scalings), len(scaled)))
    for k, sc in enumerate(sweep.scalings):
        Dz = np.real(np.diag(sc.D_z))
        out[k] = np.sqrt(np.maximum(Dz[[zi for _, _, zi in scaled]], 1e-300) / Dz[zp])
    return out


# ------------------------------------------------------------------ D-scale fits

@dataclasses.dataclass
class DScaleFit:
    """A stable, minimum-phase, biproper fit ``d(s)`` of D-scale magnitudes.

    ``system`` is the SISO :class:`control.StateSpace`; ``rms_db`` / ``max_db`` the
    weighted RMS and the largest (unweighted) error ``20 log10 |d(jω)|/data`` over
    the data; ``peak_db`` the error at the heaviest-weighted point (the μ peak);
    ``method`` ``"constant"``, ``"sb10yd"`` (SLICOT's fit, kept as it is) or
    ``"logmag"`` (own log-magnitude least squares, started from SB10YD's poles and
    zeros and from flat starts)."""

    name: str
    order: int
    system: object
    rms_db: float
    max_db: float
    peak_db: float
    method: str

    def to_dict(self) -> dict:
        return {"name": self.name, "order": self.order, "rms_db": self.rms_db,
                "max_db": self.max_db, "peak_db": self.peak_db, "method": self.method}


def _min_phase(omega, mag):
    """Minimum-phase phase of |G| (Bode's gain-phase integral on log ω, magnitude held
    flat outside the data)."""
    u = np.log(omega)
    L = np.log(mag)
    slope = np.diff(L) / np.diff(u)
    # ∫ ln coth(|v|/2) dv over each data interval, v = u - u0, by a fine midpoint rule
    sub = 64
    t = (np.arange(sub) + 0.5) / sub
    phase = np.empty(omega.size)
    for k, u0 in enumerate(u):
        v = (u[:-1, None] + np.diff(u)[:, None] * t[None, :]) - u0
        kern = np.log(1 / np.tanh(np.maximum(np.abs(v), 1e-12) / 2))
        phase[k] = np.sum(slope * kern.mean(axis=1) * np.diff(u)) / np.pi
    return phase


def _sections(n):
    return n // 2, n % 2


def _tf_eval(x, n, s):
    """d(s) = k Π (s² + 2ζ_z ω_z s + ω_z²)/(s² + 2ζ_p ω_p s + ω_p²) [(s + c)/(s + e)]
    with x = [log k, (log ζ_z, log ω_z, log ζ_p, log ω_p)…, log c, log e]: positive
    coefficients (stable, minimum phase); bounds on ζ keep the sections damped."""
    n2, n1 = _sections(n)
    val = np.full(s.shape, np.exp(x[0]), complex)
    for i in range(n2):
        zz, wz, zp, wp = np.exp(x[1 + 4 * i: 5 + 4 * i])
        val *= (s * s + 2 * zz * wz * s + wz * wz) / (s * s + 2 * zp * wp * s + wp * wp)
    if n1:
        c, e = np.exp(x[-2:])
        val *= (s + c) / (s + e)
    return val


def _tf_coeffs(x, n):
    n2, n1 = _sections(n)
    num, den = np.array([np.exp(x[0])]), np.array([1.0])
    for i in range(n2):
        zz, wz, zp, wp = np.exp(x[1 + 4 * i: 5 + 4 * i])
        num = np.polymul(num, [1, 2 * zz * wz, wz * wz])
        den = np.polymul(den, [1, 2 * zp * wp, wp * wp])
    if n1:
        c, e = np.exp(x[-2:])
        num, den = np.polymul(num, [1, c]), np.polymul(den, [1, e])
    return num, den


def _bounds(n, lw_lo, lw_hi):
    """Parameter bounds: corners within a decade of the data's frequency range (outside
    it they are unidentifiable and drift, which makes the scaled plant stiff), damping
    ζ in [ZETA_MIN, 10] (a lightly damped zero of d is a lightly damped pole of 1/d)."""
    n2, n1 = _sections(n)
    lo, hi = [-50.0], [50.0]
    wlo, whi = lw_lo - math.log(10.0), lw_hi + math.log(10.0)
    for _ in range(n2):
        lo += [math.log(ZETA_MIN), wlo, math.log(ZETA_MIN), wlo]
        hi += [math.log(10.0), whi, math.log(10.0), whi]
    if n1:
        lo += [wlo, wlo]
        hi += [whi, whi]
    return np.array(lo), np.array(hi)


def _roots_to_x(k, zeros, poles, n):
    """Parameters of :func:`_tf_eval` from gain and LHP roots, or None."""
    def quads(roots):
        roots = list(roots)
        if any(r.real >= 0 for r in roots):
            return None
        cplx = sorted([r for r in roots if r.imag > 1e-9 * abs(r)], key=abs)
        real = sorted([r.real for r in roots if abs(r.imag) <= 1e-9 * abs(r)], key=abs)
        qs = [(-r.real / abs(r), abs(r)) for r in cplx]          # (ζ, ω)
        while len(real) >= 2:
            r1, r2 = real.pop(0), real.pop(0)
            w = math.sqrt(r1 * r2)
            qs.append((-(r1 + r2) / (2 * w), w))
        return qs, real

    zq, pq = quads(zeros), quads(poles)
    if zq is None or pq is None:
        return None
    (zq, zr), (pq, pr) = zq, pq
    n2, n1 = _sections(n)
    if len(zq) != n2 or len(pq) != n2 or len(zr) != n1 or len(pr) != n1 or k <= 0:
        return None
    x = [math.log(k)]
    for (zz, wz), (zp, wp) in zip(sorted(zq, key=lambda q: q[1]), sorted(pq, key=lambda q: q[1])):
        x += [math.log(zz), math.log(wz), math.log(zp), math.log(wp)]
    if n1:
        x += [math.log(-zr[0]), math.log(-pr[0])]
    return np.array(x)


def _sb10yd(omega, mag, n):
    """SLICOT SB10YD fit (flag = 1: stable, minimum phase) of the data with its
    minimum phase; (A, B, C, D) or None if SLICOT fails or returns another order."""
    from ..errors import NumericalError
    from ..lti.bounded import slicot

    G = mag * np.exp(1j * _min_phase(omega, mag))
    try:
        nr, A, B, C, D = slicot("sb10yd", 0, 1, omega.size, G.real.copy(), G.imag.copy(),
                                omega.copy(), n, 0.0, what=f"D-scale fit of order {n}")
    except NumericalError:
        raise   # out of time or a dead worker: not a fit to fall back from
    except Exception:   # noqa: BLE001 (SlycotArithmeticError, ValueError): fall back
        return None
    if nr != n:
        return None
    return (np.atleast_2d(A), np.atleast_2d(B).reshape(n, 1), np.atleast_2d(C).reshape(1, n),
            np.atleast_2d(D).reshape(1, 1))


def fit_dscale(omega, mag, order: int, *, weights=None, name: str = "d") -> DScaleFit:
    """Fit ``|d(jω)| ≈ mag`` by a stable, minimum-phase, biproper transfer function of
    ``order`` states (0: a constant).

    The fit minimises the weighted least-squares error of ``log|d(jω)|``; ``weights``
    (default 1) should emphasise the frequencies near the μ peak. Candidates: SLICOT
    SB10YD on the data with its minimum phase (Bode gain-phase relation), a
    log-magnitude least-squares refinement started from SB10YD's poles and zeros, and
    refinements from flat starts; the best weighted error wins.

    Raises
    ------
    InvalidInput
        ``order`` not an integer in 0…8 or not below the number of data points;
        data not positive and finite, or frequencies not increasing and positive.
    """
    import control as ct
    from scipy.optimize import least_squares

    if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or not (
            0 <= order <= _MAX_FIT_ORDER):
        raise InvalidInput(f"D-scale fit order must be an integer in 0..{_MAX_FIT_ORDER}, "
                           f"got {order!r}")
    om = np.asarray(omega, float).ravel()
    mag = np.asarray(mag, float).ravel()
    if om.size != mag.size or om.size < 2:
        raise InvalidInput(f"D-scale data: {om.size} frequencies and {mag.size} magnitudes "
                           "(need the same number, at least 2)")
    if order >= om.size:
        raise InvalidInput(f"D-scale fit order {order} needs more than {order} data points "
                           f"(got {om.size})")
    if not (np.all(np.isfinite(om)) and np.all(om > 0) and np.all(np.diff(om) > 0)):
        raise InvalidInput("D-scale data: frequencies must be positive and increasing")
    if not (np.all(np.isfinite(mag)) and np.all(mag > 0)):
        raise InvalidInput("D-scale data: magnitudes must be positive and finite")
    wts = np.ones(om.size) if weights is None else np.asarray(weights, float).ravel()
    if wts.size != om.size or not np.all(np.isfinite(wts)) or np.any(wts < 0) or not wts.any():
        raise InvalidInput("D-scale fit weights must be finite, >= 0, not all 0, one per frequency")
    L = np.log(mag)
    sw = np.sqrt(wts / wts.sum())
    s = 1j * om

    def resid(x):
        return sw * (np.log(np.abs(_tf_eval(x, order, s))) - L)

    candidates = []
    lw = np.log(om)
    if order == 0:
        x = np.array([np.sum(sw ** 2 * L)])
        candidates.append(("constant", x, None))
    else:
        lo, hi = _bounds(order, lw[0], lw[-1])
        ss = _sb10yd(om, mag, order)
        starts = []
        if ss is not None:
            A, B, C, D = ss
            if spectral_abscissa(A) < 0 and abs(D[0, 0]) > 0:
                zeros = np.linalg.eigvals(A - B @ C / D[0, 0])
                x0 = _roots_to_x(abs(D[0, 0]), zeros, np.linalg.eigvals(A), order)
                if x0 is not None:
                    if np.all((x0 >= lo) & (x0 <= hi)):
                        candidates.append(("sb10yd", x0, None))
                    starts.append(x0)
        k0 = np.sum(sw ** 2 * L)
        n2, n1 = _sections(order)
        for shift in (0.0, 0.5, -0.5):
            centres = np.exp(np.linspace(lw[0], lw[-1], order + 2)[1:-1])
            x = [k0]
            for i in range(n2):
                wz, wp = centres[2 * i] * math.exp(shift), centres[2 * i + 1] * math.exp(-shift)
                x += [math.log(0.7), math.log(wz), math.log(0.7), math.log(wp)]
            if n1:
                x += [math.log(centres[-1]) + shift, math.log(centres[-1]) - shift]
            starts.append(np.array(x))
        for x0 in starts:
            x0 = np.clip(x0, lo + 1e-9, hi - 1e-9)
            try:
                r = least_squares(resid, x0, bounds=(lo, hi), method="trf", max_nfev=400)
            except (ValueError, FloatingPointError):
                continue
            if np.all(np.isfinite(r.x)):
                candidates.append(("logmag", r.x, None))
    best = None
    for method, x, ss in candidates:
        if ss is not None:
            A, B, C, D = ss
            val = freqresp((A, B, C, D), om)[:, 0, 0]
            err = np.log(np.abs(val)) - L
        else:
            err = np.log(np.abs(_tf_eval(x, order, s))) - L
        cost = float(np.sum(sw ** 2 * err ** 2))
        if np.all(np.isfinite(err)) and (best is None or cost < best[0]):
            best = (cost, method, x, ss, err)
    if best is None:
        raise NumericalError(f"D-scale fit {name} (order {order}): no candidate fit succeeded")
    cost, method, x, ss, err = best
    if ss is not None:
        A, B, C, D = ss
        sys = ct.ss(A, B, C, D)
    elif order == 0:
        sys = ct.ss([], [], [], [[math.exp(x[0])]])
    else:
        num, den = _tf_coeffs(x, order)
        sys = ct.ss(ct.tf(num, den))
    sys = _balanced_siso(sys)
    if order:
        p = np.linalg.eigvals(sys.A)
        z = np.linalg.eigvals(sys.A - sys.B @ sys.C / sys.D[0, 0])
        if not (np.all(p.real < 0) and np.all(z.real < 0)):
            raise NumericalError(f"D-scale fit {name} (order {order}) is not stable and "
                                 f"minimum phase (poles {p}, zeros {z})")
    db = 20 / math.log(10)
    return DScaleFit(name, order, sys, float(db * math.sqrt(cost)), float(db * np.max(np.abs(err))),
                     float(db * err[int(np.argmax(wts))]), method)


def _balanced_siso(sys):
    import control as ct
    from scipy.linalg import matrix_balance

    if not sys.nstates:
        return sys
    A, (scale, _) = matrix_balance(np.asarray(sys.A, float), permute=False, separate=True)
    return ct.ss(A, np.asarray(sys.B) / scale[:, None], np.asarray(sys.C) * scale[None, :],
                 np.asarray(sys.D))


def _inverse(sys):
    """Inverse of a biproper SISO system."""
    import control as ct

    A, B, C, D = (np.atleast_2d(np.asarray(M, float)) for M in (sys.A, sys.B, sys.C, sys.D))
    Di = 1.0 / D[0, 0]
    if not sys.nstates:
        return ct.ss([], [], [], [[Di]])
    return ct.ss(A - B @ C * Di, B * Di, -Di * C, [[Di]])


# ------------------------------------------------------------------ scaled plant

def scaled_plant(P, fits: Sequence[DScaleFit], scaled, n_meas: int, n_ctrl: int):
    """``diag(D, I) P diag(D⁻¹, I)`` with the named signals of ``P``: output ``z_i``
    is multiplied by ``d_i(s)`` and input ``w_i`` by ``1/d_i(s)`` for each scaled
    channel ``(name, w index, z index)``; all other signals (the performance block,
    measurements and controls) are unscaled. States: those of ``P`` first, then
    the output scalings', then the input scalings'."""
    import control as ct

    if len(fits) != len(scaled):
        raise InvalidInput(f"scaled_plant: {len(fits)} fits for {len(scaled)} scaled channels")
    ny, nu = P.noutputs, P.ninputs
    A, B, C, D = (np.array(M, dtype=float) for M in (P.A, P.B, P.C, P.D))   # copies
    # left: each scaled output row i goes through d_i
    for f, (name, wi, zi) in zip(fits, scaled):
        if not (0 <= zi < ny - n_meas and 0 <= wi < nu - n_ctrl):
            raise InvalidInput(f"scaled_plant: channel {name} indices out of range")
        Ad, Bd, Cd, Dd = (np.atleast_2d(np.asarray(M, float)) for M in
                          (f.system.A, f.system.B, f.system.C, f.system.D))
        nd = f.system.nstates
        n = A.shape[0]
        # x_d' = Ad x_d + Bd (C_i x + D_i u);  z_i = Cd x_d + Dd (C_i x + D_i u)
        A = np.block([[A, np.zeros((n, nd))], [Bd.reshape(nd, 1) @ C[zi:zi + 1], Ad]]) if nd else A
        B = np.vstack([B, Bd.reshape(nd, 1) @ D[zi:zi + 1]]) if nd else B
        C = np.hstack([C, np.zeros((ny, nd))]) if nd else C
        row_c = Dd[0, 0] * C[zi:zi + 1].copy()
        if nd:
            row_c[0, n:] = Cd.reshape(nd)
        C[zi:zi + 1] = row_c
        D[zi:zi + 1] = Dd[0, 0] * D[zi:zi + 1]
    for f, (name, wi, zi) in zip(fits, scaled):
        inv = _inverse(f.system)
        Ad, Bd, Cd, Dd = (np.atleast_2d(np.asarray(M, float)) for M in (inv.A, inv.B, inv.C, inv.D))
        nd = inv.nstates
        n = A.shape[0]
        # input w_i = v through 1/d_i: x_d' = Ad x_d + Bd v; w_i = Cd x_d + Dd v
        bi = B[:, wi:wi + 1].copy()
        di = D[:, wi:wi + 1].copy()
        if nd:
            A = np.block([[A, bi @ Cd.reshape(1, nd)], [np.zeros((nd, n)), Ad]])
            B = np.vstack([B, np.zeros((nd, nu))])
            B[n:, wi:wi + 1] = Bd.reshape(nd, 1)
            C = np.hstack([C, di @ Cd.reshape(1, nd)])
        B[:n, wi:wi + 1] = Dd[0, 0] * bi
        D[:, wi:wi + 1] = Dd[0, 0] * di
    states = list(P.state_labels)
    states += [f"Dz.{name}[{k}]" for f, (name, _, _) in zip(fits, scaled) for k in range(f.order)]
    states += [f"Dw.{name}[{k}]" for f, (name, _, _) in zip(fits, scaled) for k in range(f.order)]
    return ct.ss(A, B, C, D, inputs=list(P.input_labels), outputs=list(P.output_labels),
                 states=states, name=f"{P.name}_scaled")


# ------------------------------------------------------------------ results

@dataclasses.dataclass
class DKStep:
    """One D-K iteration: the controller of ``gamma`` (H∞ on the plant scaled by
    the fits of the previous step; iteration 0 is the unscaled H∞ design) and the μ
    bounds of its loop with the unscaled plant (synthesis structure)."""

    iteration: int
    mu_upper: float
    mu_lower: float
    omega_peak: float          # rad/s, of the upper bound
    gamma: float
    controller_order: int
    fit_orders: list
    fits: list                 # DScaleFit.to_dict() of the scalings that built the plant
    stable: bool
    time_s: float
    note: str = ""
    synthesis_s: float = math.nan
    sweep_s: float = math.nan

    def to_dict(self) -> dict:
        return {"iteration": self.iteration, "mu_upper": _f(self.mu_upper),
                "mu_lower": _f(self.mu_lower), "omega_peak_hz": _f(self.omega_peak / (2 * np.pi)),
                "gamma": _f(self.gamma), "controller_order": self.controller_order,
                "fit_orders": list(self.fit_orders), "fits": list(self.fits),
                "stable": self.stable, "time_s": self.time_s, "synthesis_s": _f(self.synthesis_s),
                "sweep_s": _f(self.sweep_s), "note": self.note}


@dataclasses.dataclass
class MuCheck:
    """μ of a loop recomputed independently: bounds per structure (name →
    ``(lower, upper, omega_upper)`` of a dense :func:`mu_sweep`) and AB13MD's upper
    bound at a few frequencies for the synthesis structure (``(omega, ours,
    ab13md)``)."""

    points: int
    bounds: dict
    ab13md: list
    time_s: float

    def to_dict(self) -> dict:
        return {"points": self.points,
                "bounds": {k: {"lower": _f(v[0]), "upper": _f(v[1]),
                               "omega_upper_hz": _f(v[2] / (2 * np.pi))}
                           for k, v in self.bounds.items()},
                "ab13md": [{"omega_hz": w / (2 * np.pi), "ours": _f(a), "ab13md": _f(b)}
                           for w, a, b in self.ab13md],
                "time_s": self.time_s}


@dataclasses.dataclass
class ReducedCheck:
    """The reduced controller and its loop: stability and μ (a :class:`MuCheck`,
    ``None`` if the loop is unstable)."""

    controller: object
    order: int
    method: str
    stable: bool
    check: Optional[MuCheck]

    @property
    def mu_upper(self) -> float:
        return self.check.bounds["synthesis"][1] if self.check else math.inf

    def to_dict(self) -> dict:
        return {"order": self.order, "method": self.method, "stable": self.stable,
                "mu": self.check.to_dict() if self.check else None}


@dataclasses.dataclass
class DKResult:
    """A μ design by D-K iteration.

    ``controller`` / ``closed_loop`` (with the unscaled plant) are those of the best
    iteration ``best``; ``mu_peak`` its μ upper bound (synthesis structure, iteration
    grid) and ``gamma`` the H∞ γ of its scaled synthesis; ``history`` one
    :class:`DKStep` per iteration; ``fits`` the D-scale fits that built its plant
    (empty for iteration 0); ``stop_reason`` one of ``"no_improvement"``,
    ``"diverging"``, ``"mu_target"``, ``"max_iter"``, ``"time_limit"``,
    ``"synthesis_failed"``; ``notes`` human-readable remarks. ``check`` (dense-grid
    μ of the final loop for every structure, AB13MD cross-check) and ``reduced``
    (the reduced controller and its μ) are filled when asked for.
    """

    controller: object
    closed_loop: object
    mu_peak: float
    mu_lower: float
    gamma: float
    best: int
    history: list
    fits: list
    scaled_plant: object
    hinf: HinfResult
    structures: dict
    stop_reason: str
    notes: list
    check: Optional[MuCheck]
    reduced: Optional[ReducedCheck]
    time_s: float

    @property
    def iterations(self) -> list:
        return [s.to_dict() for s in self.history]

    def summary(self) -> str:
        lines = [f"D-K: μ = {self.mu_peak:.5g} (iteration {self.best} of "
                 f"{len(self.history) - 1}, {self.stop_reason}); γ = {self.gamma:.5g}; "
                 f"controller {self.controller.nstates} states; {self.time_s:.1f} s"]
        lines += [f"  it {s.iteration}: μ ∈ [{s.mu_lower:.5g}, {s.mu_upper:.5g}] at "
                  f"{s.omega_peak / (2 * np.pi):.4g} Hz, γ = {s.gamma:.5g}, order "
                  f"{s.controller_order}, fits {s.fit_orders}, {s.time_s:.1f} s (H∞ "
                  f"{s.synthesis_s:.1f} s, μ {s.sweep_s:.1f} s)"
                  + (f" ({s.note})" if s.note else "") for s in self.history]
        return "\n".join(lines + [f"  note: {n}" for n in self.notes])

    def to_dict(self) -> dict:
        return {"mu_peak": _f(self.mu_peak), "mu_lower": _f(self.mu_lower),
                "gamma": _f(self.gamma), "best_iteration": self.best,
                "stop_reason": self.stop_reason, "notes": list(self.notes),
                "iterations": self.iterations, "fits": [f.to_dict() for f in self.fits],
                "controller_order": self.controller.nstates,
                "check": self.check.to_dict() if self.check else None,
                "reduced": self.reduced.to_dict() if self.reduced else None,
                "time_s": self.time_s}


def _f(x):
    return float(x) if x is not None and math.isfinite(x) else None


# ------------------------------------------------------------------ checks

def ab13md_upper(M, S: "_mu.BlockStructure") -> float:
    """SLICOT AB13MD's upper bound of μ(M) for a structure of complex scalars, square
    full blocks and real 1×1 scalars; non-square full blocks are padded square with
    zero rows/columns of ``M`` (which leaves μ unchanged)."""
    from ..lti.bounded import slicot

    rows, cols = [], []          # index lists into the padded matrix
    nblock, itype = [], []
    for b, ws, zs in zip(S.blocks, S.wslices, S.zslices):
        if b.kind != "full" and b.size != 1:
            raise InvalidInput(f"ab13md_upper: repeated scalar block ({b}) not supported")
        n = max(b.rows, b.cols)
        nblock.append(n)
        itype.append(1 if b.kind == "real" else 2)
        rows.append((zs, n))
        cols.append((ws, n))
    N = sum(nblock)
    Z = np.zeros((N, N), complex)
    r0 = 0
    for (zs, n) in rows:
        c0 = 0
        for (ws, m) in cols:
            blk = M[zs, ws]
            Z[r0:r0 + blk.shape[0], c0:c0 + blk.shape[1]] = blk
            c0 += m
        r0 += n
    bound, *_ = slicot("ab13md", Z, np.array(nblock), np.array(itype),
                       what=f"μ upper bound, {N}×{N}")
    return float(bound)


def mu_check(cl, structs: dict, *, points: int = 150, f_lo: float = 0.01, f_hi: float = 1000.0,
             ab13md_points: int = 5, names: Sequence[str] = ("synthesis", "repeated_complex",
                                                              "true")) -> MuCheck:
    """μ of ``cl`` on a dense grid for each named structure (both bounds), and AB13MD
    at the ``ab13md_points`` grid frequencies with the largest upper bounds
    (synthesis structure)."""
    t0 = time.perf_counter()
    om = default_grid(points, f_lo, f_hi)
    bounds, syn = {}, None
    for name in names:
        sw = _mu.mu_sweep(cl, structs[name], om)
        bounds[name] = (float(sw.peak.lower), float(sw.peak.upper), float(sw.peak.omega_upper))
        if name == "synthesis":
            syn = sw
    ab = []
    if syn is not None and ab13md_points:
        Ms = freqresp(cl, om)
        S = structs["synthesis"]
        nz, nw = S.m_shape
        for j in sorted(np.argsort(-syn.upper)[:ab13md_points]):
            ab.append((float(om[j]), float(syn.upper[j]), ab13md_upper(Ms[j, :nz, :nw], S)))
    return MuCheck(points, bounds, ab, time.perf_counter() - t0)


# ------------------------------------------------------------------ D-K iteration

def _stable(cl) -> bool:
    return spectral_abscissa(cl.A) < 0


def _fit_weights(upper):
    peak = float(np.max(upper))
    return np.maximum((np.asarray(upper) / peak) ** 4, 1e-3) if peak > 0 else np.ones(len(upper))


def dk_synthesis(plant, *, fit_order=4, max_iter: int = 4, points: int = 60,
                 f_lo: float = 0.01, f_hi: float = 1000.0, rtol: float = 0.01,
                 mu_target: Optional[float] = 1.0, time_limit: float = 900.0,
                 timeout: float = 300.0, gamma_backoff: float = 0.0, check: bool = True,
                 check_points: int = 150, ab13md_points: int = 5,
                 reduced_order: Optional[int] = None, reduction: str = "balanced",
                 progress=None) -> DKResult:
    """μ-synthesis of a :class:`~asecli.synthesis.plant.GeneralisedPlant` by D-K iteration.

    Parameters
    ----------
    plant : GeneralisedPlant
    fit_order : int or sequence of int
        Order of each D-scale fit (one per scaled channel, see :func:`structures`;
        an int applies to all). 0 gives constant scalings.
    max_iter : int
        D-K steps after the initial H∞ design (>= 1).
    points, f_lo, f_hi
        The iteration's μ grid: ``points`` log-spaced frequencies in [f_lo, f_hi] Hz.
    rtol : float
        An iteration continues while μ decreases by more than ``rtol`` (relative).
    mu_target : float or None
        Stop once a D-K step has improved μ to below mu_target (robust performance
        reached); None never stops on it.
    time_limit : float
        Wall time [s] after which no new step starts; each synthesis gets at most
        ``min(timeout, remaining)`` s in its worker.
    timeout : float
        Wall-time limit [s] of each H∞ synthesis.
    gamma_backoff : float
        Passed to :func:`~asecli.synthesis.riccati.hinf_synthesis`.
    check : bool
        Recompute μ of the final loop on a ``check_points`` grid for every structure
        and cross-check with AB13MD (:func:`mu_check`).
    reduced_order, reduction
        If given, reduce the final controller (:func:`asecli.lti.reduction.reduce`) and
        re-check the reduced loop's stability and μ.
    progress : callable(str) or None

    Stop rules: μ improved by less than ``rtol`` (``no_improvement``); μ increased —
    the step is retried once with every fit order raised by one (up to 8), a second
    increase stops (``diverging``); ``mu_target``; ``max_iter``; ``time_limit``; a
    failed synthesis or a loop that the unscaled plant makes unstable
    (``synthesis_failed``). The best iteration is always returned, with a note.

    Raises
    ------
    InvalidInput
        Bad fit orders, iteration counts, tolerances or grids; a channel layout the
        iteration does not handle.
    NumericalError
        The initial H∞ synthesis fails (then there is nothing to iterate on).
    """
    say = progress or (lambda msg: None)
    t0 = time.perf_counter()
    structs = structures(plant.channels)
    scaled = structs["scaled"]
    S = structs["synthesis"]
    orders = _orders(fit_order, len(scaled))
    if isinstance(max_iter, bool) or not isinstance(max_iter, (int, np.integer)) or max_iter < 1:
        raise InvalidInput(f"dk_synthesis: max_iter must be an integer >= 1, got {max_iter!r}")
    if not (0 <= rtol < 1):
        raise InvalidInput(f"dk_synthesis: rtol must be in [0, 1), got {rtol!r}")
    if not (time_limit > 0 and timeout > 0):
        raise InvalidInput(f"dk_synthesis: time_limit and timeout must be > 0 "
                           f"(got {time_limit!r}, {timeout!r})")
    if mu_target is not None and not mu_target > 0:
        raise InvalidInput(f"dk_synthesis: mu_target must be > 0 or None, got {mu_target!r}")
    om = default_grid(points, f_lo, f_hi)
    if max(orders) >= om.size:
        raise InvalidInput(f"dk_synthesis: fit orders {orders} need more than {max(orders)} "
                           f"grid points (got {om.size})")
    P, nm, nc = plant.P, plant.n_meas, plant.n_ctrl

    def analyse(cl):
        t = time.perf_counter()
        sw = _mu.mu_sweep(cl, S, om, polish=1)
        return sw, time.perf_counter() - t

    def synthesise(Pl, limit, gamma_max):
        t = time.perf_counter()
        try:
            h = hinf_synthesis(Pl, nm, nc, timeout=limit, backoff=gamma_backoff,
                               gamma_max=gamma_max)
        except NumericalError as e:
            if gamma_max >= 1e6 or "gamma_max" not in str(e):
                raise
            h = hinf_synthesis(Pl, nm, nc, timeout=max(1.0, limit - (time.perf_counter() - t)),
                               backoff=gamma_backoff)
        return h, time.perf_counter() - t

    ts = time.perf_counter()
    say(f"D-K iteration 0: H∞ on the unscaled plant ({P.nstates} states)")
    hinf, t_syn = synthesise(P, min(timeout, time_limit), 1e6)
    cl = hinf.closed_loop
    sw, t_sw = analyse(cl)
    step = DKStep(0, float(sw.peak.upper), float(sw.peak.lower), float(sw.peak.omega_upper),
                  float(hinf.gamma), hinf.controller.nstates, [], [], True,
                  time.perf_counter() - ts, synthesis_s=t_syn, sweep_s=t_sw)
    history = [step]
    say(_step_line(step))
    best = dict(i=0, K=hinf.controller, cl=cl, mu=step.mu_upper, lower=step.mu_lower,
                gamma=hinf.gamma, fits=[], Ps=P, hinf=hinf)
    increases, notes, stop = 0, [], "max_iter"
    cur_sweep, cur_orders = sw, list(orders)
    it = 0
    while it < max_iter:
        remaining = time_limit - (time.perf_counter() - t0)
        if remaining <= 0:
            stop = "time_limit"
            notes.append(f"time limit {time_limit:g} s reached after {it} D-K steps")
            break
        if mu_target is not None and it >= 1 and best["i"] == it and best["mu"] < mu_target:
            stop = "mu_target"
            break
        it += 1
        ts = time.perf_counter()
        data = dscale_data(cur_sweep, S, scaled)
        wts = _fit_weights(cur_sweep.upper)
        fits = [fit_dscale(om, data[:, k], o, weights=wts, name=name)
                for k, ((name, _, _), o) in enumerate(zip(scaled, cur_orders))]
        Ps = scaled_plant(P, fits, scaled, nm, nc)
        say(f"D-K iteration {it}: fits " + ", ".join(
            f"{f.name} order {f.order} ({f.method}, rms {f.rms_db:.2f} dB)" for f in fits)
            + f"; H∞ on the {Ps.nstates}-state scaled plant")
        try:
            # the previous design's γ bounds the new one's well: bisect below 4× it
            # (SB10AD calls saved; retried up to 1e6 if nothing is feasible there)
            h, t_syn = synthesise(Ps, max(1.0, min(timeout, remaining)),
                                  4 * max(best["gamma"], best["mu"]))
        except (NumericalError, InvalidInput) as e:
            history.append(DKStep(it, math.nan, math.nan, math.nan, math.nan, 0, list(cur_orders),
                                  [f.to_dict() for f in fits], False, time.perf_counter() - ts,
                                  f"synthesis failed: {e}"))
            notes.append(f"iteration {it}: H∞ synthesis on the scaled plant failed ({e}); "
                         f"kept iteration {best['i']}")
            stop = "synthesis_failed"
            break
        K = h.controller
        cl = closed_loop(P, K, nm, nc)
        if not _stable(cl):
            history.append(DKStep(it, math.inf, math.nan, math.nan, h.gamma, K.nstates,
                                  list(cur_orders), [f.to_dict() for f in fits], False,
                                  time.perf_counter() - ts, "unstable with the unscaled plant"))
            notes.append(f"iteration {it}: the controller does not stabilise the unscaled plant")
            stop = "synthesis_failed"
            break
        sw, t_sw = analyse(cl)
        step = DKStep(it, float(sw.peak.upper), float(sw.peak.lower), float(sw.peak.omega_upper),
                      float(h.gamma), K.nstates, list(cur_orders), [f.to_dict() for f in fits],
                      True, time.perf_counter() - ts, synthesis_s=t_syn, sweep_s=t_sw)
        history.append(step)
        say(_step_line(step))
        mu_new = step.mu_upper
        if mu_new < best["mu"]:
            improved = mu_new < best["mu"] * (1 - rtol)
            best = dict(i=it, K=K, cl=cl, mu=mu_new, lower=step.mu_lower, gamma=h.gamma,
                        fits=fits, Ps=Ps, hinf=h)
            cur_sweep = sw
            if not improved:
                stop = "no_improvement"
                break
        elif mu_new > best["mu"] * (1 + 1e-6):
            increases += 1
            if increases >= 2:
                stop = "diverging"
                notes.append(f"μ increased twice (last at iteration {it}: {mu_new:.5g}); "
                             f"returning iteration {best['i']} (μ = {best['mu']:.5g})")
                break
            raised = [min(o + 1, _MAX_FIT_ORDER, om.size - 1) for o in cur_orders]
            step.note = "μ increased"
            if raised == cur_orders:
                stop = "diverging"
                notes.append(f"μ increased at iteration {it} and the fit orders cannot be raised")
                break
            notes.append(f"μ increased at iteration {it} ({best['mu']:.5g} → {mu_new:.5g}); "
                         f"retrying from iteration {best['i']} with fit orders {raised}")
            cur_orders = raised
            # refit from the best loop's scalings (cur_sweep is still the best's)
        else:
            stop = "no_improvement"
            break
    else:
        stop = "max_iter"
    say(f"D-K: best iteration {best['i']}, μ = {best['mu']:.5g} ({stop})")
    res = DKResult(best["K"], best["cl"], best["mu"], best["lower"], float(best["gamma"]),
                   best["i"], history, best["fits"], best["Ps"], best["hinf"], structs, stop,
                   notes, None, None, 0.0)
    if check:
        say(f"μ of the final loop on {check_points} frequencies (synthesis, repeated complex "
            "and real structures) and AB13MD")
        res.check = mu_check(best["cl"], structs, points=check_points, f_lo=f_lo, f_hi=f_hi,
                             ab13md_points=ab13md_points)
    if reduced_order is not None:
        res.reduced = reduce_and_check(plant, best["K"], reduced_order, reduction, structs,
                                       points=check_points if check else points, f_lo=f_lo,
                                       f_hi=f_hi, ab13md_points=ab13md_points if check else 0)
        say(f"reduced to {res.reduced.order} states ({reduction}): "
            + (f"μ = {res.reduced.mu_upper:.5g}" if res.reduced.stable else "unstable loop"))
    res.time_s = time.perf_counter() - t0
    return res


def reduce_and_check(plant, K, order, method, structs, *, points=150, f_lo=0.01, f_hi=1000.0,
                     ab13md_points=5, names=("synthesis", "true")) -> ReducedCheck:
    """Reduce ``K`` (balanced realisation first, as :mod:`asecli.synthesis.design` does) and
    re-check the loop's stability and μ (:func:`check_reduced`)."""
    from ..lti.reduction import diagonally_balanced, reduce

    Kb = diagonally_balanced(K)
    if isinstance(order, bool) or not (isinstance(order, (int, np.integer))
                                       and 1 <= order <= Kb.nstates):
        raise InvalidInput(f"reduced order {order!r}: the controller has {Kb.nstates} states")
    Kr = diagonally_balanced(reduce(Kb, int(order), method))
    return check_reduced(plant, Kr, method, structs, points=points, f_lo=f_lo, f_hi=f_hi,
                         ab13md_points=ab13md_points, names=names)


def check_reduced(plant, Kr, method, structs, *, points=150, f_lo=0.01, f_hi=1000.0,
                  ab13md_points=5, names=("synthesis", "true")) -> ReducedCheck:
    """Stability and μ (:func:`mu_check`) of the loop of ``plant`` with the reduced
    controller ``Kr``."""
    cl = closed_loop(plant.P, Kr, plant.n_meas, plant.n_ctrl)
    if not _stable(cl):
        return ReducedCheck(Kr, Kr.nstates, method, False, None)
    chk = mu_check(cl, structs, points=points, f_lo=f_lo, f_hi=f_hi,
                   ab13md_points=ab13md_points, names=names)
    return ReducedCheck(Kr, Kr.nstates, method, True, chk)


def _orders(fit_order, n):
    if np.ndim(fit_order) == 0:
        orders = [fit_order] * n
    else:
        orders = list(fit_order)
        if len(orders) != n:
            raise InvalidInput(f"fit_order: {len(orders)} orders for {n} scaled channels")
    for o in orders:
        if isinstance(o, bool) or not isinstance(o, (int, np.integer)) or not (
                0 <= o <= _MAX_FIT_ORDER):
            raise InvalidInput(f"D-scale fit order must be an integer in 0..{_MAX_FIT_ORDER}, "
                               f"got {o!r}")
    return [int(o) for o in orders]


def _step_line(s: DKStep) -> str:
    return (f"D-K iteration {s.iteration}: μ ∈ [{s.mu_lower:.5g}, {s.mu_upper:.5g}] at "
            f"{s.omega_peak / (2 * np.pi):.4g} Hz, γ = {s.gamma:.5g}, controller "
            f"{s.controller_order} states ({s.time_s:.1f} s)")
