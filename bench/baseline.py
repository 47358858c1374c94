#!/usr/bin/env python3
"""Textbook numpy/scipy flutter baseline for a 2-DOF typical section.

Independent reference implementation (benchmark baseline / cross-check):
  * ISA troposphere (geopotential altitude)
  * structure  M_s xdd + C_s xd + K_s x = [-L, M],  x = [h (down +), alpha (nose up +)]
  * incompressible Theodorsen aerodynamics with the R.T. Jones approximation
    of C(k), realised with two aerodynamic lag states x1, x2
  * state vector [h, alpha, hd, alphad, x1, x2];  A is 6x6
  * flutter by bisection on "max Re(eig(A)) >= 0"

The model is deliberately rebuilt from the parameter dict at every evaluation,
as a straightforward textbook script would do.

Compressible subsonic section (Model 2, match points; docs/user-guide.md):
  * Mazelsky-Drischler indicial functions read from data/aero/mazelsky_drischler.toml,
    converted term by term to the elastic axis; one lag state per exponential term
  * state vector [h, alpha, hd, alphad, lags...]
  * ISA 1976 layers to 47 km (troposphere law continued below sea level), density
    inverted in closed form
  * match point by the fixed-Mach iteration h -> rho(q_flutter at U = M a(h)) -> h,
    q_flutter at fixed U by the same bisection as flutter_search

Usage:  python bench/baseline.py [model.toml]
"""
import json
import math
import sys
import time
import tomllib

import numpy as np

# ----------------------------------------------------------------------------
# Model data
# ----------------------------------------------------------------------------
MODEL1_STRUCTURE = {
    "a": -0.6, "b": 0.15, "span": 0.6, "mass": 9.83, "plunge_mass": 28.7,
    "I_alpha": 0.098, "k_h": 10000.0, "k_alpha": 55.2, "c_h": 53.6,
    "c_alpha": 0.093, "x_cg": 0.075,
}
MODEL1_FLIGHT = {"altitude": 800.0, "mach": 0.05}

# R.T. Jones approximation coefficients (state-space form)
C1, C2, C3, C4 = 0.10805, 0.006825, 0.3455, 0.01365

# ISA constants
G0, R_AIR, LAPSE, T0, P0, GAMMA = 9.80665, 287.05287, 0.0065, 288.15, 101325.0, 1.4


def load_model(path=None):
    """Return (structure_params, flight) dicts; Model 1 defaults if path is None."""
    params, flight = dict(MODEL1_STRUCTURE), dict(MODEL1_FLIGHT)
    if path is not None:
        with open(path, "rb") as f:
            data = tomllib.load(f)
        params.update({k: float(v) for k, v in data.get("structure", {}).items()})
        flight.update({k: float(v) for k, v in data.get("flight", {}).items()})
    return params, flight


def isa(h):
    """ISA troposphere at geopotential altitude h [m] -> (T, p, rho, a_sound)."""
    T = T0 - LAPSE * h
    p = P0 * (T / T0) ** (G0 / (R_AIR * LAPSE))
    rho = p / (R_AIR * T)
    return T, p, rho, math.sqrt(GAMMA * R_AIR * T)


def flight_point(flight):
    """Return (U, rho, q) at the flight point."""
    _, _, rho, a_s = isa(flight["altitude"])
    U = flight["mach"] * a_s
    return U, rho, 0.5 * rho * U * U


def jones_C(p):
    """Jones approximation of Theodorsen's C as a function of p = s b / U.
    (Transfer function Cw/w of the lag-state realisation used in build_A.)"""
    p = np.asarray(p, dtype=complex)
    return 0.5 + (C1 * p + C2) / (p * p + C3 * p + C4)


def jones_C_classic(p):
    """Same approximation in R.T. Jones' original form, for cross-checking."""
    p = np.asarray(p, dtype=complex)
    return 1.0 - 0.165 * p / (p + 0.0455) - 0.335 * p / (p + 0.3)


# ----------------------------------------------------------------------------
# State matrix
# ----------------------------------------------------------------------------
def build_A(params, U, rho):
    """6x6 state matrix for state [h, alpha, hd, alphad, x1, x2]."""
    a, b, l = params["a"], params["b"], params["span"]
    m, m_p, I_a = params["mass"], params["plunge_mass"], params["I_alpha"]
    S = m * params["x_cg"]

    M_s = np.array([[m_p, S], [S, I_a]])
    C_s = np.diag([params["c_h"], params["c_alpha"]])
    K_s = np.diag([params["k_h"], params["k_alpha"]])

    pr = math.pi * rho * b * b * l          # pi rho b^2 l
    Ub = U / b

    # Apparent mass (moved to the LHS):  F = [-L, M] = -M_a xdd + F_rest(state)
    M_a = pr * np.array([[1.0, -b * a],
                         [-b * a, b * b * (0.125 + a * a)]])

    # Row vectors over the 6-state [h, alpha, hd, alphad, x1, x2]
    w = np.array([0.0, U, 1.0, b * (0.5 - a), 0.0, 0.0])           # downwash at 3/4 chord
    Cw = 0.5 * w + np.array([0, 0, 0, 0, C2 * Ub * Ub, C1 * Ub])     # circulatory term

    L_rest = pr * np.array([0, 0, 0, U, 0, 0]) + 2 * math.pi * rho * U * b * l * Cw
    M_rest = (pr * np.array([0, 0, 0, -U * b * (0.5 - a), 0, 0])
              + 2 * math.pi * rho * U * b * b * l * (a + 0.5) * Cw)
    F_rest = np.vstack([-L_rest, M_rest])                            # (2, 6)

    # (M_s + M_a) xdd = -K_s x - C_s xd + F_rest @ state
    rhs = F_rest.copy()
    rhs[:, 0:2] -= K_s
    rhs[:, 2:4] -= C_s
    acc = np.linalg.solve(M_s + M_a, rhs)                            # (2, 6)

    A = np.zeros((6, 6))
    A[0, 2] = 1.0
    A[1, 3] = 1.0
    A[2:4, :] = acc
    A[4, 5] = 1.0                                                    # x1d = x2
    A[5, :] = w                                                      # x2d = ... + w
    A[5, 4] -= C4 * Ub * Ub
    A[5, 5] -= C3 * Ub
    return A


def _rho_from_q(U, q):
    return 2.0 * q / (U * U)


def max_real_part(params, U, q):
    """Largest real part of eig(A) at speed U and dynamic pressure q (rho = 2q/U^2)."""
    return float(np.max(np.linalg.eigvals(build_A(params, U, _rho_from_q(U, q))).real))


def _critical_eig(params, U, rho):
    ev = np.linalg.eigvals(build_A(params, U, rho))
    return ev[np.argmax(ev.real)]


# ----------------------------------------------------------------------------
# Flutter searches
# ----------------------------------------------------------------------------
def _bisect(unstable, lo, hi, tol, max_doublings=30, hi_limit=None):
    """Bisection on the predicate unstable(x); lo must be stable.
    If hi is not unstable, the interval is doubled (hi = lo + 2 (hi - lo), lo kept)
    up to max_doublings times (or past hi_limit); returns None if never unstable."""
    if unstable(lo):
        raise ValueError(f"lower bound {lo} is already unstable")
    n = 0
    while not unstable(hi):
        if n >= max_doublings or (hi_limit is not None and hi >= hi_limit):
            return None
        hi = lo + 2.0 * (hi - lo)
        if hi_limit is not None:
            hi = min(hi, hi_limit)
        n += 1
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        if unstable(mid):
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)


def flutter_search(params, U, q_lo=None, q_hi=None, tol=0.01, q0=None):
    """Flutter dynamic pressure at fixed U (rho = 2q/U^2) by bisection.
    Defaults: q_lo = q0 (flight-point q, computed from Model-1 flight point if not given),
    q_hi = q0 + 2000.  Returns (q_flutter, freq_hz) or None."""
    if q0 is None:
        q0 = flight_point(MODEL1_FLIGHT)[2]
    if q_lo is None:
        q_lo = q0
    if q_hi is None:
        q_hi = q0 + 2000.0
    qf = _bisect(lambda q: max_real_part(params, U, q) >= 0.0, q_lo, q_hi, tol)
    if qf is None:
        return None
    lam = _critical_eig(params, U, _rho_from_q(U, qf))
    return qf, abs(lam.imag) / (2.0 * math.pi)


def flutter_search_U(params, rho, U_lo=5.0, U_hi=200.0, tol=1e-4):
    """Flutter speed at fixed density by bisection in U. Returns (U_f, q_f, freq_hz) or None."""
    unstable = lambda U: float(np.max(np.linalg.eigvals(build_A(params, U, rho)).real)) >= 0.0
    Uf = _bisect(unstable, U_lo, U_hi, tol, max_doublings=0)
    if Uf is None:
        return None
    lam = _critical_eig(params, Uf, rho)
    return Uf, 0.5 * rho * Uf * Uf, abs(lam.imag) / (2.0 * math.pi)


def p_sweep(params, U, q_values):
    """Eigenvalues at each q (fixed U): complex array (npts, 6), each row sorted by
    imaginary part descending (no mode tracking). A is rebuilt at every point."""
    q_values = np.asarray(q_values, dtype=float)
    As = np.stack([build_A(params, U, _rho_from_q(U, q)) for q in q_values])
    ev = np.linalg.eigvals(As)                               # batched LAPACK geev
    order = np.argsort(-ev.imag, axis=1, kind="stable")
    return np.take_along_axis(ev, order, axis=1)


# ----------------------------------------------------------------------------
# Compressible subsonic section: indicial (Duhamel) aerodynamics
# ----------------------------------------------------------------------------
INDICIAL_FUNCTIONS = ("phi_c", "phi_cM", "phi_cq", "phi_cMq")


def load_indicial_table(path, mach):
    """Mazelsky-Drischler set at this Mach from the TOML table: dict name -> (b0, b, beta)
    in their primed notation (pitch about 3/4 chord, moment about 1/4 chord)."""
    with open(path, "rb") as f:
        sets = tomllib.load(f)["set"]
    for st in sets:
        if math.isclose(float(st["mach"]), mach, rel_tol=0.0, abs_tol=1e-9):
            return {k: (float(st[k]["b0"]), np.array(st[k]["b"], dtype=float),
                        np.array(st[k]["beta"], dtype=float)) for k in INDICIAL_FUNCTIONS}
    raise ValueError(f"{path}: no indicial set at M {mach}")


def _lin(*scaled):
    """Sum of c * phi over (c, phi) pairs, phi = (b0, b, beta): the constants add, the
    exponential terms are just concatenated (equal beta stay separate terms)."""
    b0 = sum(c * f[0] for c, f in scaled)
    b = np.concatenate([c * f[1] for c, f in scaled])
    beta = np.concatenate([f[2] for _, f in scaled])
    return b0, b, beta


def to_elastic_axis(primed, a):
    """Mazelsky notation -> elastic-axis notation (docs/user-guide.md: Regimes and their validity), X = a/2 - 1/4 and
    Y = a/2 + 1/4 in chords."""
    X, Y = 0.5 * a - 0.25, 0.5 * a + 0.25
    c, cM, cq, cMq = (primed[k] for k in INDICIAL_FUNCTIONS)
    return {
        "phi_c": _lin((1.0, c)),
        "phi_cM": _lin((1.0, cM), (Y, c)),
        "phi_cq": _lin((1.0, cq), (-X, c)),
        "phi_cMq": _lin((1.0, cMq), (Y, cq), (-X, cM), (-X * Y, c)),
    }


def load_compressible_model(model_path, table_path, mach):
    """(params, phi) for a compressible model file at this Mach: the structure dict
    and the elastic-axis indicial functions."""
    params, _ = load_model(model_path)
    phi = to_elastic_axis(load_indicial_table(table_path, mach), params["a"])
    return params, phi


def build_A_indicial(params, phi, U, rho):
    """State matrix for [h, alpha, hd, alphad, x_1..x_n], one lag per exponential term.

    Duhamel form (docs/user-guide.md: Regimes and their validity), generalised force [-L, M_ea]:
      L    = q S      [2 pi I(phi_c, w1)  + 4 pi (b/U) I(phi_cq, w2)]
      M_ea = q S (2b) [2 pi I(phi_cM, w1) + 4 pi (b/U) I(phi_cMq, w2)]
      I(phi, w) = phi(0) w - sum b_i beta_i (U/b) x_i,   x_i' = -beta_i (U/b) x_i + w
      w1 = alpha + hd/U,  w2 = alphad.
    """
    b, l = params["b"], params["span"]
    m, m_p, I_a = params["mass"], params["plunge_mass"], params["I_alpha"]
    S_a = m * params["x_cg"]
    q = 0.5 * rho * U * U
    S = 2.0 * b * l
    r = U / b
    # (function, force row: 0 = -L / 1 = M_ea, input: 0 = w1 / 1 = w2, force per unit I)
    drives = (("phi_c", 0, 0, -q * S * 2 * math.pi),
              ("phi_cM", 1, 0, q * S * 2 * b * 2 * math.pi),
              ("phi_cq", 0, 1, -q * S * 4 * math.pi * b / U),
              ("phi_cMq", 1, 1, q * S * 2 * b * 4 * math.pi * b / U))
    n = 4 + sum(phi[name][1].size for name, *_ in drives)
    A = np.zeros((n, n))
    F = np.zeros((2, n))                  # M_s x'' = F @ state (structure + aero)
    F[0, 0], F[1, 1] = -params["k_h"], -params["k_alpha"]
    F[0, 2], F[1, 3] = -params["c_h"], -params["c_alpha"]
    k = 4
    for name, row, inp, g in drives:
        b0, bi, beta = phi[name]
        nk = bi.size
        lag = slice(k, k + nk)
        f0 = g * (b0 + bi.sum())          # phi(0) w
        if inp == 0:                      # w1 = alpha + hd/U
            F[row, 1] += f0
            F[row, 2] += f0 / U
            A[lag, 1] = 1.0
            A[lag, 2] = 1.0 / U
        else:                             # w2 = alphad
            F[row, 3] += f0
            A[lag, 3] = 1.0
        F[row, lag] = -g * r * bi * beta
        A[lag, lag].flat[::nk + 1] = -r * beta
        k += nk
    A[0, 2] = 1.0
    A[1, 3] = 1.0
    A[2:4, :] = np.linalg.solve(np.array([[m_p, S_a], [S_a, I_a]]), F)
    return A


def max_real_part_indicial(params, phi, U, q):
    A = build_A_indicial(params, phi, U, _rho_from_q(U, q))
    return float(np.max(np.linalg.eigvals(A).real))


# ----------------------------------------------------------------------------
# ISA 1976 with its layers to 47 km (match points range over -35 .. 40 km)
# ----------------------------------------------------------------------------
ISA_LAYERS = ((0.0, -0.0065), (11000.0, 0.0), (20000.0, 0.001), (32000.0, 0.0028))
ISA_MIN, ISA_MAX = -50000.0, 47000.0


def _isa_bases():
    """[(h_base, lapse, T_base, p_base)] by integrating the layers from sea level."""
    out, T, p = [], T0, P0
    for i, (hb, lapse) in enumerate(ISA_LAYERS):
        out.append((hb, lapse, T, p))
        if i + 1 < len(ISA_LAYERS):
            dh = ISA_LAYERS[i + 1][0] - hb
            T_next = T + lapse * dh
            p = (p * math.exp(-G0 * dh / (R_AIR * T)) if lapse == 0.0
                 else p * (T_next / T) ** (-G0 / (R_AIR * lapse)))
            T = T_next
    return tuple(out)


ISA_BASES = _isa_bases()


def isa_full(h):
    """ISA at geopotential altitude h [m] -> (T, p, rho, a_sound); the troposphere
    law also below sea level."""
    if not ISA_MIN <= h <= ISA_MAX:
        raise ValueError(f"altitude {h} m outside the ISA table")
    # The first layer's law holds below its base too (negative altitudes).
    hb, lapse, Tb, pb = next((L for L in reversed(ISA_BASES) if h >= L[0]), ISA_BASES[0])
    T = Tb + lapse * (h - hb)
    p = (pb * math.exp(-G0 * (h - hb) / (R_AIR * Tb)) if lapse == 0.0
         else pb * (T / Tb) ** (-G0 / (R_AIR * lapse)))
    return T, p, p / (R_AIR * T), math.sqrt(GAMMA * R_AIR * T)


def altitude_from_density(rho):
    """Inverse of isa_full(h)[2], in closed form within the layer that holds rho."""
    # Density falls monotonically with altitude: the layer is the highest one whose
    # base is at least as dense (the first layer's law continues below sea level).
    hb, lapse, Tb, pb = next((L for L in reversed(ISA_BASES) if rho <= L[3] / (R_AIR * L[2])),
                             ISA_BASES[0])
    rho_b = pb / (R_AIR * Tb)
    if lapse == 0.0:
        return hb - R_AIR * Tb / G0 * math.log(rho / rho_b)
    # rho / rho_b = (T / T_b)^(-g/(R lapse) - 1)
    T = Tb * (rho / rho_b) ** (1.0 / (-G0 / (R_AIR * lapse) - 1.0))
    return hb + (T - Tb) / lapse


# ----------------------------------------------------------------------------
# Match point at fixed Mach (docs/user-guide.md: Match points): the source's iteration
# ----------------------------------------------------------------------------
def flutter_q_indicial(params, phi, U, q_lo, q_hi, tol=0.01, span=2000.0):
    """First instability above q_lo at fixed U, bisection after a doubling scan from
    q_lo + span (capped at q_hi). (q_f, critical eigenvalue), 'unstable' if q_lo is
    already unstable, or None if stable up to q_hi."""
    unstable = lambda q: max_real_part_indicial(params, phi, U, q) >= 0.0
    if unstable(q_lo):
        return "unstable"
    qf = _bisect(unstable, q_lo, min(q_lo + span, q_hi), tol, max_doublings=60,
                 hi_limit=q_hi)
    if qf is None:
        return None
    ev = np.linalg.eigvals(build_A_indicial(params, phi, U, _rho_from_q(U, qf)))
    return qf, ev[np.argmax(ev.real)]


def q_top(mach, h_lo=-35000.0):
    """Atmospheric q at this Mach at the lowest altitude searched: the inner search's
    upper end (no match point needs a denser atmosphere)."""
    return 0.5 * GAMMA * isa_full(h_lo)[1] * mach * mach


def match_step(params, phi, mach, h, q_hi, q_tol=0.01):
    """One step of the iteration from altitude h: 'unstable' if (M a(h), q(h)) is past
    flutter, None if stable up to q_hi, else (h_next, U, q_f, critical eigenvalue)."""
    _, _, rho, a_s = isa_full(h)
    U = mach * a_s
    q = 0.5 * rho * U * U
    res = flutter_q_indicial(params, phi, U, q, max(q, q_hi), tol=q_tol)
    if not isinstance(res, tuple):
        return res
    qf, lam = res
    rho_next = 2.0 * qf / (U * U)
    if rho_next > isa_full(ISA_MIN)[2]:
        return None
    return altitude_from_density(rho_next), U, qf, lam


def match_point(params, phi, mach, h_start, h_lo=-35000.0, h_hi=40000.0, tol_h=1.0,
                rel_tol=1e-6, relaxation=0.8, max_iterations=100, q_tol=0.01):
    """Iterate h_j -> U_j = M a(h_j), q_j -> first flutter q_f above q_j at U_j ->
    rho_{j+1} = 2 q_f / U_j^2 -> h_{j+1}; stop when both U and h have settled.
    An iterate already past flutter is pulled back towards the last stable one.
    Returns a dict (altitude, speed, density, q, frequency_hz, iterations, history)
    for the point at h_{j+1}, or None without flutter in the searched atmosphere."""
    rho_max = isa_full(h_lo)[2]
    q_hi = q_top(mach, h_lo)
    history, h_prev, h = [], None, h_start
    for it in range(1, max_iterations + 1):
        history.append(h)
        step = match_step(params, phi, mach, h, q_hi, q_tol)
        if step == "unstable":
            h = (h_prev + relaxation * (h - h_prev) if h_prev is not None
                 else h + (1.0 - relaxation) * (h_hi - h))
            continue
        if step is None:
            return None
        h_next, U, qf, lam = step
        if 2.0 * qf / (U * U) > rho_max:
            return None
        _, _, rho_n, a_n = isa_full(h_next)
        U_next = mach * a_n
        if (abs(U_next - U) <= rel_tol * U
                and abs(h_next - h) <= max(tol_h, rel_tol * abs(h))):
            return {"altitude": h_next, "speed": U_next, "density": rho_n,
                    "q": 0.5 * rho_n * U_next * U_next,
                    "frequency_hz": abs(lam.imag) / (2.0 * math.pi),
                    "iterations": it, "history": history + [h_next]}
        h_prev = h
        h = min(max(h_next, h_lo), h_hi)
    raise RuntimeError(f"match-point iteration at M {mach} did not converge in "
                       f"{max_iterations} iterations (last altitude {h} m)")


# ----------------------------------------------------------------------------
# Closed-loop instability limits (cl_limits): the Python implementation of
# asecli.analysis before the searches moved into the engine (issue 12), kept here as
# it was: the loop built by signal names at every evaluation from Python, numpy
# eigenvalues, scan + bisection; the mu-method and real-mu routes call the engine's
# searches directly, as that implementation did.
# ----------------------------------------------------------------------------
CL_SCAN_POINTS = 400
CL_REAL_MU_OMEGAS = np.concatenate([[0.0], np.logspace(-2, 4, 6000)])
CL_REAL_MU_MAX_DQ = 1e9
CL_MEASUREMENTS = [("alpha_meas", "alpha_meas")]
CL_CONTROLS = [("u", "current")]


def cl_core_ss(core, K):
    """The controller (a python-control StateSpace with labels) as an engine StateSpace."""
    return core.StateSpace(np.asarray(K.A, float), np.asarray(K.B, float),
                           np.asarray(K.C, float), np.asarray(K.D, float),
                           list(K.state_labels), list(K.input_labels), list(K.output_labels))


def cl_loop(core, engine, Kc, speed, q):
    plant = core.ase_plant(engine, float(speed), float(q))
    return core.close_loop(plant, cl_core_ss(core, Kc), CL_MEASUREMENTS, CL_CONTROLS)


def cl_sign_changes(f, xs, tolerance, first_only=False):
    out = []
    prev_x, prev = xs[0], f(xs[0])
    for x in xs[1:]:
        cur = f(x)
        if (cur >= 0) != (prev >= 0):
            a, b = prev_x, x
            while abs(b - a) > tolerance:
                m = 0.5 * (a + b)
                if (f(m) >= 0) == (prev >= 0):
                    a = m
                else:
                    b = m
            out.append((0.5 * (a + b), prev))
            if first_only:
                break
        prev_x, prev = x, cur
    return out


def cl_mu_limits(core, engine, Kc, speed, q0, lo, hi, tolerance=0.01):
    """mu-method on the loop's dq LFT, 400 scan points per side: (upper, lower) as
    (q, f_hz) or None, and whether q0 is unstable."""
    opts = core.SearchOptions()
    opts.tolerance = tolerance
    opts.scan_points = CL_SCAN_POINTS
    r = core.mu_search(cl_loop(core, engine, Kc, speed, q0), lo, hi, opts)
    lim = lambda c: None if c is None else (c.q, c.frequency_hz)  # noqa: E731
    return lim(r.upper), lim(r.lower), r.unstable_at_start


def cl_rebuilt_limits(core, engine, Kc, speed, q0, lo, hi, tolerance=0.01):
    """p-method: the loop rebuilt at every q, numpy eigenvalues, 400-step scan per side
    and bisection to tolerance [Pa]."""
    def abscissa(q):
        A = np.asarray(cl_loop(core, engine, Kc, speed, q).closed_a(0.0))
        return float(np.max(np.linalg.eigvals(A).real))

    def first_crossing(end):
        hit = cl_sign_changes(abscissa, np.linspace(q0, end, CL_SCAN_POINTS + 1), tolerance,
                              first_only=True)
        if not hit:
            return None
        qc = float(hit[0][0])
        eig = np.linalg.eigvals(np.asarray(cl_loop(core, engine, Kc, speed, qc).closed_a(0.0)))
        return qc, abs(eig[np.argmax(eig.real)].imag) / (2 * math.pi)

    unstable = abscissa(q0) >= 0
    upper = first_crossing(hi) if hi > q0 else None
    lower = first_crossing(lo) if lo < q0 else None
    return upper, lower, unstable


def cl_real_mu_limits(core, engine, Kc, speed, q0):
    """Real-mu frequency sweep on the loop's dq channel, each sign: (q, f_hz) or None."""
    lft = cl_loop(core, engine, Kc, speed, q0)
    out = []
    for sign in (1, -1):
        peak = core.real_mu_sweep(lft, sign, CL_REAL_MU_OMEGAS.tolist())
        out.append(None if peak is None or abs(peak.delta_q) > CL_REAL_MU_MAX_DQ
                   else (q0 + peak.delta_q, peak.omega / (2 * math.pi)))
    return tuple(out)


def cl_limits(core, engine, Kc, speed, q0, lo, hi):
    """The three routes of the closed-loop limits, as loop_report ran them."""
    return {"mu": cl_mu_limits(core, engine, Kc, speed, q0, lo, hi),
            "p": cl_rebuilt_limits(core, engine, Kc, speed, q0, lo, hi),
            "real_mu": cl_real_mu_limits(core, engine, Kc, speed, q0)}


# ----------------------------------------------------------------------------
# Sanity checks
# ----------------------------------------------------------------------------
def sanity_checks(params, U):
    """Return a dict of checks: q->0 limit vs in-vacuo structure + lag poles, C(0)=1."""
    S = params["mass"] * params["x_cg"]
    M_s = np.array([[params["plunge_mass"], S], [S, params["I_alpha"]]])
    C_s = np.diag([params["c_h"], params["c_alpha"]])
    K_s = np.diag([params["k_h"], params["k_alpha"]])
    Minv = np.linalg.inv(M_s)
    A_s = np.block([[np.zeros((2, 2)), np.eye(2)], [-Minv @ K_s, -Minv @ C_s]])
    ev_s = np.linalg.eigvals(A_s)
    undamped_hz = np.sort(np.sqrt(np.linalg.eigvals(Minv @ K_s).real)) / (2 * math.pi)
    # roots of p^2 + c3 p + c4 are p = -0.0455, -0.3 (already negative), so the
    # aero lag poles are s = (U/b) * roots = -(U/b) * {0.0455, 0.3}
    lag = (U / params["b"]) * np.roots([1.0, C3, C4])
    expected = np.concatenate([ev_s, lag])
    ev0 = np.linalg.eigvals(build_A(params, U, 0.0))
    # match each expected eigenvalue to the nearest computed one
    err = max(np.min(np.abs(ev0 - e)) for e in expected)
    p_test = np.array([0.0, 0.05, 0.2j, 1.0 + 0.5j])
    return {
        "in_vacuo_undamped_hz": undamped_hz.tolist(),
        "in_vacuo_damped_hz": sorted({round(abs(e.imag) / (2 * math.pi), 6) for e in ev_s}),
        "lag_poles_expected": sorted(lag.real.tolist()),
        "max_abs_err_q0_vs_structure_plus_lag": float(err),
        "jones_C_at_p0": complex(jones_C(0.0)).real,
        "jones_forms_max_diff": float(np.max(np.abs(jones_C(p_test) - jones_C_classic(p_test)))),
    }


# ----------------------------------------------------------------------------
def main(argv):
    path = argv[1] if len(argv) > 1 else None
    params, flight = load_model(path)
    U, rho, q0 = flight_point(flight)

    t = time.perf_counter()
    res = flutter_search(params, U, q_lo=q0, q_hi=q0 + 2000.0, tol=0.01, q0=q0)
    t_fs = time.perf_counter() - t

    q_values = np.linspace(q0 - 1000.0, q0 + 1000.0, 1001)
    t = time.perf_counter()
    p_sweep(params, U, q_values)
    t_ps = time.perf_counter() - t

    resU = flutter_search_U(params, rho, 5.0, 200.0)

    out = {
        "U": U, "rho": rho, "q0": q0,
        "q_flutter": None if res is None else res[0],
        "freq_hz": None if res is None else res[1],
        "seconds_flutter_search": t_fs,
        "seconds_p_sweep_1001": t_ps,
        "U_flutter_fixed_rho": None if resU is None else resU[0],
        "q_flutter_fixed_rho": None if resU is None else resU[1],
        "freq_hz_fixed_rho": None if resU is None else resU[2],
        "sanity": sanity_checks(params, U),
    }
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main(sys.argv)
