"""Mixed H2/H∞ output-feedback synthesis by LMIs (docs/mixed.md).

The formulation is that of C. Scherer, P. Gahinet and M. Chilali, "Multiobjective
output-feedback control via LMI optimization", IEEE Trans. Automatic Control 42(7),
896-911, 1997 (SGC97): with the plant partitioned as in :mod:`asecli.synthesis.riccati`
(positive feedback ``u = K y``) and a full-order controller (Ak, Bk, Ck, Dk), the
closed loop's Lyapunov matrix is parametrised by X, Y and the controller by the
linearising change of variables (SGC97 eq. 3.8)::

    Â = N Ak Mᵀ + N Bk C2 X + Y B2 Ck Mᵀ + Y (A + B2 Dk C2) X
    B̂ = N Bk + Y B2 Dk,   Ĉ = Ck Mᵀ + Dk C2 X,   D̂ = Dk,     M Nᵀ = I − X Y,

in which every closed-loop condition is an LMI in (X, Y, Â, B̂, Ĉ, D̂). One Lyapunov
matrix is shared by the H∞ and the H2 objectives (SGC97's conservatism: the mixed
optimum is an upper bound; with one objective alone the LMI is exact and its optimum
is the Riccati one). The H∞ channel's norm is below γ if (SGC97 eq. 4.11)

    [[He(𝒜), ℬ∞, 𝒞∞ᵀ], [ℬ∞ᵀ, −γI, 𝒟∞ᵀ], [𝒞∞, 𝒟∞, −γI]] ≺ 0,   𝒳 = [[X, I], [I, Y]] ≻ 0,

and the H2 channel's is below ν = √trace(Q) if (SGC97 eq. 4.12) 𝒟₂ = 0,

    [[He(𝒜), ℬ₂], [ℬ₂ᵀ, −I]] ≺ 0,   [[𝒳, 𝒞₂ᵀ], [𝒞₂, Q]] ≻ 0,

with 𝒜 = [[A X + B2 Ĉ, A + B2 D̂ C2], [Â, Y A + B̂ C2]], ℬ = [[B1 + B2 D̂ D21], [Y B1 +
B̂ D21]], 𝒞 = [C1 X + D12 Ĉ, C1 + D12 D̂ C2], 𝒟 = D11 + D12 D̂ D21 restricted to each
channel's rows (z) and columns (w). The trade-off: H2 minimised subject to γ ≤
``hinf_bound`` (the primary form), or γ + w·ν² minimised (``h2_weight``).

Numerical care (docs/mixed.md, "Numerical care"): the plant is solved in scaled
coordinates — time scaled by the geometric mean of its pole magnitudes (ASE plants span
six decades), states diagonally balanced, then balanced so that the LMI's X and Y are
of one size, controls and measurements normalised (none of which changes a closed-loop
norm once undone; the H2 norm scales by √ω₀ with time, which is undone too). Singular
plants (the bundled cases: exactly known weight states, states a channel never sees) are
first restricted to their structural part (and to the states their Hankel singular
values do not mark as negligible, ``minimal_part``) and regularised by calibrated extra inputs
and outputs whose effect on the norms is bounded (docs/mixed.md, "Singular plants").
The strict inequalities are imposed with a margin ``eps`` (≼ −εI, 𝒳 ≽ εI).
With both objectives the plant's invertible control and measurement weights (W_act,
W_s2) are first moved into the controller exactly (:mod:`asecli.synthesis.absorb`),
which removes their fast poles from the LMIs, and the objective is minimised in one
problem (docs/mixed.md, "Absorbed weights"). Otherwise, and as the fallback, the
optimum is found by bisection on the objective with feasibility problems from a
proven lower bound (the H∞ channel's frequency floor, the H2 channel's LQG optimum):
asked to minimise the objective itself, Clarabel stops with status optimal far above
the optimum on the case plants, while a feasibility problem at a bound a little above
the optimum is solved to an interior point, whose factors M, N are usable
(docs/mixed.md, "Solving"). The reconstructed controller's closed loop is rebuilt by
:func:`~asecli.synthesis.riccati.closed_loop` and its norms recomputed by the independent
routes (AB13DD and a σ̄ sweep for H∞, the Gramian for H2), which must lie below the
LMI's bounds within a tolerance set by the solver's accuracy.

With ``dilation`` the LMIs are the dilated ones of Apkarian, Tuan and Bernussou (IEEE
TAC 46(12), 2001) and Ebihara and Hagiwara (Automatica 40(11), 2004): one Lyapunov
matrix per objective, coupled through a common slack to which SGC97's change of
variables applies (:func:`_problem_dilated`).

Time limit: Clarabel's own ``time_limit`` setting (checked at every interior-point
iteration), not the worker process of :mod:`asecli.lti.bounded`, which is for Fortran
calls that cannot be interrupted: an interior-point iteration here takes a fraction of
a second, and Ctrl-C reaches the solve (docs/mixed.md, "Numerical care").
"""
from __future__ import annotations

import dataclasses
import time
import warnings

import numpy as np

from ..errors import InvalidInput, NumericalError
from ..lti.abscissa import spectral_abscissa
from ..lti.norms import h2_norm, linf_norm, sigma_max_sweep
from .absorb import shifted_plant

__all__ = ["MixedResult", "mixed_synthesis", "channel_indices", "structural_part",
           "minimal_part", "regularised_plant", "EPS_MARGIN", "SOLVER_TOL", "REG_EPS"]

# Strict-feasibility margin of every LMI in the scaled coordinates (objectives of
# order one after the scaling): well above Clarabel's feasibility
# tolerance, so a "solved" point is strictly feasible, and far below the objective's
# scale, so it does not move the optimum measurably (checked by the Riccati tests).
EPS_MARGIN = 1e-7
# Clarabel's relative gap and feasibility tolerances.
SOLVER_TOL = 1e-8
# Clarabel's statuses whose point is used: "optimal", and "optimal_inaccurate" (Clarabel's
# AlmostSolved) with its reduced feasibility tolerance set to SOLVER_TOL in _run, so that
# the point is as feasible as an optimal one and only the duality gap is looser (5e-5):
# the bounds are evaluated at the point and the controller checked on the plant either
# way (docs/mixed.md, "Absorbed weights": the compressible cases stop there).
SOLVED = ("optimal", "optimal_inaccurate")
# Relative tolerance of the bisection on the objective (_bisect), as SB10AD's γ-bisection.
OBJ_RTOL = 1e-3
# Size of the regularising inputs and outputs in the scaled coordinates
# (regularised_plant; docs/mixed.md, "Singular plants").
REG_EPS = 1e-3
# Scales α of the dilated LMIs' slack tried in turn (scaled time, where the plant's
# poles are of order one around ω₀), the best certified design kept.
DILATIONS = (1.0, 3.0, 10.0, 30.0)
# Factors of the H2 channel's input scale β (the LQG optimum) tried in turn by a mixed
# design's minimised problem: SGC97's common Lyapunov matrix makes the two channels'
# LMIs compatible only for β large enough, and the bound grows with β (docs/mixed.md,
# "Absorbed weights": case 4 solves at 3, not at 1; its bound at 10 is 3.3 × that at 3).
H2_SCALES = (1.0, 3.0, 10.0)
# Eigenvalues of the LQG Riccati solutions below this fraction of the largest mark a
# singular direction (case 1: 1e-33 … 3.5e-16, against 2e-8 for the smallest regular one).
REG_NULL = 1e-10
# Hankel singular values of the LMIs' plant (scaled, w and u to z and y) below this
# fraction of the largest mark states it does not need (minimal_part): the compressible
# cases' aerodynamic lag states, 1e-10 … 1e-22 of the largest (Model 1's smallest kept:
# 2.8e-8 on case 1), whose near-singular Lyapunov directions stop Clarabel.
MINIMAL_RTOL = 1e-9


@dataclasses.dataclass
class MixedResult:
    """A mixed (or single-objective LMI) design.

    ``gamma_bound`` and ``h2_bound`` are the LMI certificate's bounds (None for an
    objective switched off); ``gamma_inf`` and ``h2_norm`` are the closed loop's norms
    of the H∞ and H2 channels recomputed by the independent routes (AB13DD checked by a
    σ̄ sweep; the Gramian, of the strictly proper part when the channel has a
    feedthrough ``d11_norm`` set aside). ``optimum`` is the bisection's objective (scaled),
    ``cond_factors`` the condition number of M (= that of N, from the SVD of I − XY),
    ``cert_rtol`` the tolerance of the certificate check.
    """

    controller: object
    closed_loop: object
    gamma_inf: float | None
    h2_norm: float | None
    gamma_bound: float | None
    h2_bound: float | None
    optimum: float
    hinf_channel: tuple          # (inputs, outputs)
    h2_channel: tuple
    trade_off: dict
    cond_factors: float
    cond_xy: tuple               # condition numbers of X and Y (scaled)
    cert_rtol: float
    spectral_abscissa: float
    solver: dict
    d11_norm: float
    time_s: float
    regularisation: float = 0.0   # eps of regularised_plant (0: the plant's own)

    def to_dict(self) -> dict:
        """The JSON record (``asecli synth --json``, controller provenance)."""
        return {"gamma_inf": self.gamma_inf, "h2_norm": self.h2_norm,
                "gamma_bound": self.gamma_bound, "h2_bound": self.h2_bound,
                "hinf_channel": {"inputs": self.hinf_channel[0], "outputs": self.hinf_channel[1]},
                "h2_channel": {"inputs": self.h2_channel[0], "outputs": self.h2_channel[1]},
                "trade_off": dict(self.trade_off), "cond_factors": self.cond_factors,
                "cond_x": self.cond_xy[0], "cond_y": self.cond_xy[1],
                "cert_rtol": self.cert_rtol, "spectral_abscissa": self.spectral_abscissa,
                "solver": dict(self.solver), "d11_norm": self.d11_norm,
                "regularisation": self.regularisation, "synthesis_time_s": self.time_s}

    def summary(self) -> str:
        parts = []
        if self.gamma_inf is not None:
            parts.append(f"γ∞ = {self.gamma_inf:.6g} (LMI bound {self.gamma_bound:.6g})")
        if self.h2_norm is not None:
            parts.append(f"|T|2 = {self.h2_norm:.6g} (LMI bound {self.h2_bound:.6g})")
        return (f"LMI ({', '.join(f'{k} = {v:g}' for k, v in self.trade_off.items()) or 'single objective'}): "
                + "; ".join(parts) + f"; cond(M) = {self.cond_factors:.3g}, "
                f"{self.solver['iterations']} Clarabel iterations, {self.time_s:.2f} s")


# ------------------------------------------------------------------ channels

def channel_indices(P, nmeas, ncon, inputs, outputs) -> tuple:
    """Column indices of ``inputs`` among the plant's exogenous inputs w and row indices
    of ``outputs`` among its performance outputs z, each name checked."""
    nw, nz = P.ninputs - ncon, P.noutputs - nmeas
    w, z = list(P.input_labels[:nw]), list(P.output_labels[:nz])
    bad = [s for s in inputs if s not in w] + [s for s in outputs if s not in z]
    if bad:
        raise InvalidInput(f"mixed synthesis: {', '.join(bad)} not among the plant's "
                           f"exogenous inputs {w} or performance outputs {z}")
    return [w.index(s) for s in inputs], [z.index(s) for s in outputs]


# ------------------------------------------------------------------ scaling

@dataclasses.dataclass(frozen=True)
class _Scaled:
    A: np.ndarray
    B1: np.ndarray
    B2: np.ndarray
    C1: np.ndarray
    C2: np.ndarray
    D11: np.ndarray
    D12: np.ndarray
    D21: np.ndarray
    omega0: float       # time scale [rad/s]: s = ω₀ s̃
    su: np.ndarray      # u = su ũ
    sy: np.ndarray      # ỹ = y / sy
    state_scale: np.ndarray   # x = diag(state_scale) x̃


def _scale(b) -> _Scaled:
    """Time scaling, diagonal state balancing and control/measurement normalisation
    (module docstring): none changes the closed loop's H∞ norm, the H2 norm scales by
    √ω₀, which :func:`mixed_synthesis` undoes."""
    from scipy.linalg import matrix_balance

    mags = np.abs(np.linalg.eigvals(b.A))
    mags = mags[mags > 0]
    omega0 = float(np.sqrt(mags.min() * mags.max())) if mags.size else 1.0
    A = b.A / omega0
    B1, B2 = b.B1 / omega0, b.B2 / omega0
    n = A.shape[0]
    # balance the state coupling together with the input and output maps
    big = np.zeros((n + 1, n + 1))
    big[:n, :n] = np.abs(A)
    big[:n, n] = np.abs(np.hstack([B1, B2])).max(axis=1)
    big[n, :n] = np.abs(np.vstack([b.C1, b.C2])).max(axis=0)
    _, (t, _) = matrix_balance(big, permute=False, separate=True)
    t = t[:n] / t[n]
    A = A * (1 / t)[:, None] * t[None, :]
    B1, B2 = B1 / t[:, None], B2 / t[:, None]
    C1, C2 = b.C1 * t[None, :], b.C2 * t[None, :]
    su = 1 / np.maximum(np.linalg.norm(np.vstack([B2, b.D12]), axis=0), 1e-300)
    sy = np.maximum(np.linalg.norm(np.hstack([C2, b.D21]), axis=1), 1e-300)
    return _Scaled(A, B1, B2 * su[None, :], C1, C2 / sy[:, None], b.D11, b.D12 * su[None, :],
                   b.D21 / sy[:, None], omega0, su, sy, t)


def _control_riccati(A, B2, C1, D12):
    """Stabilising solution X2 of the LQG control Riccati equation (scipy), or None when
    it does not apply (D12 not of full column rank, no stabilising solution, or a
    non-finite one: on case 11's plant with its weights absorbed, a calibration step of
    the regularisation meets an equation whose balancing inside scipy produces NaN)."""
    from scipy.linalg import solve_continuous_are

    try:
        with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
            X = solve_continuous_are(A, B2, C1.T @ C1, D12.T @ D12, s=C1.T @ D12)
    except (np.linalg.LinAlgError, ValueError):
        return None
    return X if np.all(np.isfinite(X)) else None


def _filter_riccati(A, C2, B1, D21):
    """Stabilising solution Y2 of the LQG filter Riccati equation (scipy), or None when
    it does not apply (D21 not of full row rank, no stabilising solution)."""
    return _control_riccati(A.T, C2.T, B1.T, D21.T)


def _lqg(s: _Scaled, channel):
    """(ν, X2, Y2): the optimal H2 norm of ``channel`` in scaled time and the
    stabilising solutions of the LQG control and filter Riccati equations, or None when
    the equations do not apply (rank-deficient D12 or D21 on the channel)."""
    cols, rows = channel
    B1, C1, D12, D21 = s.B1[:, cols], s.C1[rows], s.D12[rows], s.D21[:, cols]
    X2 = _control_riccati(s.A, s.B2, C1, D12)
    Y2 = _filter_riccati(s.A, s.C2, B1, D21)
    if X2 is None or Y2 is None:
        return None
    R1 = D12.T @ D12
    try:
        F2 = -np.linalg.solve(R1, s.B2.T @ X2 + D12.T @ C1)
    except np.linalg.LinAlgError:
        return None
    nu2 = np.trace(B1.T @ X2 @ B1) + np.trace(F2 @ Y2 @ F2.T @ R1)
    if not (np.isfinite(nu2) and nu2 > 0):
        return None
    return float(np.sqrt(nu2)), X2, Y2


def _balance(s: _Scaled, P1, P2) -> _Scaled:
    """``s`` in the state coordinates x = T x̃ where T⁻¹ P1 T⁻ᵀ = Tᵀ P2 T is diagonal
    (P1 transforms as a covariance, P2 as its dual; eigenvalues floored at 1e-12 of the
    largest where one is only semidefinite)."""
    w, V = np.linalg.eigh(0.5 * (P1 + P1.T))
    w = np.maximum(w, 1e-12 * w.max())
    R = V * np.sqrt(w)[None, :]                   # P1 ≈ R Rᵀ
    sig2, U = np.linalg.eigh(R.T @ (0.5 * (P2 + P2.T)) @ R)
    sig = np.sqrt(np.maximum(sig2, 1e-12 * sig2.max()))
    T = R @ U / np.sqrt(sig)[None, :]
    Ti = np.linalg.inv(T)
    return dataclasses.replace(s, A=Ti @ s.A @ T, B1=Ti @ s.B1, B2=Ti @ s.B2, C1=s.C1 @ T,
                               C2=s.C2 @ T)


def _lqg_balanced(s: _Scaled, channel) -> _Scaled:
    """The coordinates of an H∞-only design: where the LQG filter and control Riccati
    solutions of ``channel`` are one diagonal Σ (Jonckheere and Silverman, IEEE TAC
    28(10), 1983), which keeps the LMI's X and Y of comparable size on the test plant.
    Unchanged when the Riccati equations do not apply."""
    lqg = _lqg(s, channel)
    return s if lqg is None else _balance(s, lqg[2], lqg[1])


def _lmi_balanced(s: _Scaled, channel, beta) -> _Scaled:
    """The coordinates of a design with an H2 objective: where the LMI's X and Y at the
    LQG optimum of the H2 ``channel`` (inputs divided by ``beta``) are one diagonal R,
    with unit control and measurement maps again.

    With the closed loop's Lyapunov matrix 𝒫 (𝒫⁻¹ ≽ its controllability Gramian W),
    X = (𝒫⁻¹)₁₁ and Y = 𝒫₁₁; at the LQG optimum X is the plant state's covariance
    W₁₁ and Y⁻¹ = ((W⁻¹)₁₁)⁻¹ the filter's error covariance. Where a state is almost
    exactly known, Y is huge. Balancing X against Y (R² the eigenvalues of XY, all
    ≥ 1) gives R from 1 to 1.9e4 on case 1's regularised plant, where the LQG-balanced
    coordinates (:func:`_lqg_balanced`, characteristic values 2e-8 … 1.6) left Clarabel
    at an inaccurate point (docs/mixed.md, "Numerical care"). Unchanged when the
    Riccati equations do not apply."""
    from scipy.linalg import solve_continuous_lyapunov

    sc = dataclasses.replace(s, B1=s.B1 / beta, D21=s.D21 / beta)
    lqg = _lqg(sc, channel)
    if lqg is None:
        return s
    _, X2, Y2 = lqg
    cols, rows = channel
    B1, C1, D12, D21 = sc.B1[:, cols], sc.C1[rows], sc.D12[rows], sc.D21[:, cols]
    F = -np.linalg.solve(D12.T @ D12, s.B2.T @ X2 + D12.T @ C1)
    L = -np.linalg.solve(D21 @ D21.T, s.C2 @ Y2 + D21 @ B1.T).T
    n = s.A.shape[0]
    # the LQG controller x̂' = (A + B2 F + L C2) x̂ − L y, u = F x̂ (D22 = 0)
    Acl = np.block([[s.A, s.B2 @ F], [-L @ s.C2, s.A + s.B2 @ F + L @ s.C2]])
    Bcl = np.vstack([B1, -L @ D21])
    try:
        W = solve_continuous_lyapunov(Acl, -Bcl @ Bcl.T)
        X, Y = W[:n, :n], np.linalg.inv(W)[:n, :n]
    except (np.linalg.LinAlgError, ValueError):
        return s
    if not (np.all(np.isfinite(W)) and np.linalg.eigvalsh(0.5 * (X + X.T)).min() > 0):
        return s
    return _unit_io(_balance(s, X, Y))


def _unit_io(s: _Scaled) -> _Scaled:
    """``s`` with the controls' columns of [B2; D12] and the measurements' rows of
    [C2, D21] of unit norm again after a change of state coordinates (as
    :func:`_scale`; measured: without it Clarabel stops with a numerical error on
    case 1's H2 design)."""
    fu = 1 / np.maximum(np.linalg.norm(np.vstack([s.B2, s.D12]), axis=0), 1e-300)
    fy = np.maximum(np.linalg.norm(np.hstack([s.C2, s.D21]), axis=1), 1e-300)
    return dataclasses.replace(s, B2=s.B2 * fu[None, :], D12=s.D12 * fu[None, :],
                               C2=s.C2 / fy[:, None], D21=s.D21 / fy[:, None],
                               su=s.su * fu, sy=s.sy * fy)


# ------------------------------------------------- structural part, regularisation

def structural_part(P, nmeas, ncon, *, hinf_channel=None, h2_channel=None):
    """The plant restricted to the objectives' signals and to the states that matter to
    them, exactly: inputs the channels' w and the controls u, outputs the channels' z
    and the measurements y, and only the states reached from those inputs and reaching
    those outputs through the nonzero pattern of (A, B, C). A state outside is zero
    for all time (not reached) or has no effect on the outputs (not reaching), whatever
    the controller, so every channel's closed-loop transfer is that of the full plant
    (case 1's performance channel: the states of W_q2 and W_s2, driven only by the δq
    and sensor channels, leave; they are stable weights, and the loop is re-checked
    on the full plant). Returns the restricted plant (named signals)."""
    import control as ct

    from .riccati import _partition

    b = _partition(P, nmeas, ncon)
    w = [q for ch in (hinf_channel, h2_channel) if ch for q in ch[0]]
    z = [q for ch in (hinf_channel, h2_channel) if ch for q in ch[1]]
    w = [q for q in b.w if q in w]
    z = [q for q in b.z if q in z]
    cols = [list(P.input_labels).index(q) for q in w + b.u]
    rows = [list(P.output_labels).index(q) for q in z + b.y]
    A, B, C, D = (np.asarray(M, dtype=float) for M in (P.A, P.B, P.C, P.D))
    G = A != 0                         # G[i, j]: state j drives state i

    def closure(start, step):
        seen = set(np.flatnonzero(start))
        frontier = list(seen)
        while frontier:
            new = set(np.flatnonzero(step(frontier))) - seen
            seen |= new
            frontier = list(new)
        return seen

    reached = closure(np.any(B[:, cols] != 0, axis=1), lambda f: np.any(G[:, f], axis=1))
    reaching = closure(np.any(C[rows] != 0, axis=0), lambda f: np.any(G[f], axis=0))
    keep = sorted(reached & reaching)
    return ct.ss(A[np.ix_(keep, keep)], B[np.ix_(keep, cols)], C[np.ix_(rows, keep)],
                 D[np.ix_(rows, cols)], inputs=w + b.u, outputs=z + b.y,
                 states=[P.state_labels[i] for i in keep], name=f"{P.name}_part")


def minimal_part(P, nmeas, ncon, rtol=MINIMAL_RTOL):
    """``(P_min, record)``: ``P`` without the states that its Hankel singular values
    mark as not needed, by balanced truncation of its stable part (SLICOT AB09AD via
    :func:`asecli.lti.reduction.reduce`; unstable poles kept), in the LMIs' scaled
    coordinates (:func:`_scale`: time, states, controls and measurements normalised),
    every state with σᵢ < ``rtol`` σ₁ dropped; same signals, D unchanged.

    An approximation, not exact: the scaled plant w, u → z, y changes by at most
    2 Σ σ_dropped in H∞ norm (``record["error_bound"]``, relative to σ₁ in
    ``record["error_bound_rel"]``), and the LMI bounds are those of the truncated
    plant; the controller's loop is therefore checked on the full plant as always,
    which is what certifies it (docs/mixed.md, "Absorbed weights"). ``P`` itself when
    nothing is dropped (``record["dropped"]`` 0)."""
    import control as ct

    from ..lti.reduction import hankel_singular_values, reduce
    from .riccati import _partition

    b = _partition(P, nmeas, ncon)
    s = _scale(b)
    nw, nz = s.B1.shape[1], s.C1.shape[0]
    scaled = ct.ss(s.A, np.hstack([s.B1, s.B2]), np.vstack([s.C1, s.C2]), np.zeros(P.D.shape))
    hsv = hankel_singular_values(scaled)
    small = hsv.hsv < rtol * hsv.hsv[0] if hsv.hsv.size else np.zeros(0, dtype=bool)
    tail = float(2 * hsv.hsv[small].sum())
    record = dict(dropped=int(small.sum()), rtol=rtol, error_bound=tail,
                  error_bound_rel=tail / float(hsv.hsv[0]) if hsv.hsv.size else 0.0)
    if not small.any():
        return P, record
    r = reduce(scaled, P.nstates - int(small.sum()), "balanced")
    # back to P's units: A = ω₀ Ã, B = ω₀ [B̃1, B̃2 / su], C = [C̃1; sy C̃2]
    A, B, C = (np.asarray(M, dtype=float) for M in (r.A, r.B, r.C))
    B = s.omega0 * np.hstack([B[:, :nw], B[:, nw:] / s.su[None, :]])
    C = np.vstack([C[:nz], C[nz:] * s.sy[:, None]])
    record["dropped"] = P.nstates - r.nstates
    return ct.ss(s.omega0 * A, B, C, P.D, inputs=list(P.input_labels),
                 outputs=list(P.output_labels),
                 states=[f"xmin[{i}]" for i in range(r.nstates)],
                 name=f"{P.name}_minimal"), record


def regularised_plant(P, nmeas, ncon, *, hinf_channel=None, h2_channel=None,
                      eps=REG_EPS):
    """The plant with each objective's channel made regular, and the channels' names.

    On the case plants the channels are singular (docs/mixed.md, "Singular plants"):
    the states of W_cmd, W_model and W_act are known to the controller exactly (θ_cmd
    is measured through W_cmd's feedthrough, W_act sees only u) and W_s2's state is not
    seen in z, so the LQG Riccati solutions of the channel are singular and the LMI's
    X, Y would have to grow without bound along those directions. Each channel gets
    extra inputs and outputs, in the scaled coordinates of the LMIs (:func:`_scale`),
    only where it is singular:

    - noise ε‖[B1 ; D21]‖ on the measurements D21 leaves without noise (left null
      space of D21), and effort ε‖[C1, D12]‖ on the controls D12 does not weigh;
    - then, from the channel's LQG filter and control Riccati solutions Y2 and X2,
      process noise along every eigenvector of Y2 with an eigenvalue below
      ``REG_NULL`` times its largest, and an output along every such eigenvector of
      X2 (after the noise), each sized by :func:`_calibrate` so that it raises the
      channel's LQG optimum ν² by ε² (ε = ``eps``).

    The original channel is a sub-block (rows and columns) of the regularised one, with
    A, B2, C2, D22 unchanged, so for any controller its H∞ and H2 norms are at most the
    regularised channel's: an LMI bound on the regularised plant is a bound on the
    plant's own channel. Returns ``(P_reg, hinf_channel, h2_channel)``, the channels as
    ``(inputs, outputs)`` name tuples including the extra signals ``<hinf|h2>_reg_w<k>``
    and ``<hinf|h2>_reg_z<k>`` (None stays None).
    """
    import control as ct

    from .riccati import _partition

    if not (np.isfinite(eps) and eps > 0):
        raise InvalidInput(f"mixed synthesis: regularisation = {eps}: must be finite and > 0")
    b = _partition(P, nmeas, ncon)
    s = _scale(b)
    t = s.state_scale
    # scaled → original coordinates: B = ω₀ T B̃, D21 = sy D̃21, C = C̃ T⁻¹, D12 = D̃12 / su
    to_b, to_d21 = s.omega0 * t[:, None], s.sy[:, None]
    to_c, to_d12 = 1 / t[None, :], 1 / s.su[None, :]
    B1, D21, C1, D12 = [b.B1], [b.D21], [b.C1], [b.D12]
    w, z = list(b.w), list(b.z)
    chans = {}
    for label, ch in (("hinf", hinf_channel), ("h2", h2_channel)):
        if ch is None:
            chans[label] = None
            continue
        cols, rows = channel_indices(P, nmeas, ncon, *ch)
        Bw, Dw, Cz, Dz = _channel_regularisation(s, cols, rows, eps)
        win = [f"{label}_reg_w{k}" for k in range(Bw.shape[1])]
        zout = [f"{label}_reg_z{k}" for k in range(Cz.shape[0])]
        B1.append(to_b * Bw)
        D21.append(to_d21 * Dw)
        C1.append(Cz * to_c)
        D12.append(Dz * to_d12)
        chans[label] = (tuple(ch[0]) + tuple(win), tuple(ch[1]) + tuple(zout))
        w, z = w + win, z + zout
    B1, D21 = np.hstack(B1), np.hstack(D21)
    C1, D12 = np.vstack(C1), np.vstack(D12)
    D11 = np.zeros((len(z), len(w)))
    D11[:b.D11.shape[0], :b.D11.shape[1]] = b.D11
    P_reg = ct.ss(b.A, np.hstack([B1, b.B2]), np.vstack([C1, b.C2]),
                  np.block([[D11, D12], [D21, b.D22]]), inputs=w + b.u, outputs=z + b.y,
                  states=list(b.states), name=f"{P.name}_regularised")
    return P_reg, chans["hinf"], chans["h2"]


def _null_directions(M, rtol):
    """Orthonormal eigenvectors of the symmetric positive semidefinite ``M`` whose
    eigenvalues are below ``rtol`` times the largest."""
    lam, V = np.linalg.eigh(0.5 * (M + M.T))
    return V[:, lam <= rtol * max(lam.max(), 0.0)]


def _channel_regularisation(s: _Scaled, cols, rows, eps):
    """(Bw, Dw, Cz, Dz): the extra input columns (B1; D21) and output rows (C1, D12) of
    one channel in scaled coordinates (:func:`regularised_plant`)."""
    from scipy.linalg import null_space

    n, m2, p2 = s.A.shape[0], s.B2.shape[1], s.C2.shape[0]
    B1, D21, C1, D12 = s.B1[:, cols], s.D21[:, cols], s.C1[rows], s.D12[rows]
    # measurements without noise, controls without effort
    Ny, Nu = null_space(D21.T), null_space(D12)
    noise = eps * np.linalg.norm(np.vstack([B1, D21]), 2) * Ny
    effort = eps * np.linalg.norm(np.hstack([C1, D12]), 2) * Nu.T
    B1, D21 = np.hstack([B1, np.zeros((n, Ny.shape[1]))]), np.hstack([D21, noise])
    C1, D12 = np.vstack([C1, np.zeros((Nu.shape[1], n))]), np.vstack([D12, effort])
    X2 = _control_riccati(s.A, s.B2, C1, D12)
    Y2 = _filter_riccati(s.A, s.C2, B1, D21)
    if X2 is None or Y2 is None:      # the LQG problem does not apply: rank fixes only
        return B1[:, len(cols):], D21[:, len(cols):], C1[len(rows):], D12[len(rows):]
    R1 = D12.T @ D12
    F2 = -np.linalg.solve(R1, s.B2.T @ X2 + D12.T @ C1)

    def cost(X, Y, F, B):
        """The channel's LQG cost ν² from the Riccati solutions, gain and inputs."""
        return np.trace(B.T @ X @ B) + np.trace(F @ Y @ F.T @ R1)

    def with_noise(c, v):       # process noise c v: Y2 changes, X2 and F2 do not
        B = np.hstack([B1, c * v[:, None]])
        Y = _filter_riccati(s.A, s.C2, B, np.hstack([D21, np.zeros((p2, 1))]))
        return np.inf if Y is None else cost(X2, Y, F2, B)

    # Each singular direction at the size that raises the LQG optimum by eps² ν²,
    # first the inputs, then the outputs against the filter with those inputs (a mode
    # neither excited nor seen would otherwise be made large at both ends).
    Bx = [_calibrate(lambda c, v=v: with_noise(c, v), cost(X2, Y2, F2, B1) * (1 + eps ** 2),
                     np.linalg.norm(B1, 2)) * v for v in _null_directions(Y2, REG_NULL).T]
    Bx = np.column_stack(Bx) if Bx else np.zeros((n, 0))
    B1 = np.hstack([B1, Bx])
    D21 = np.hstack([D21, np.zeros((p2, Bx.shape[1]))])
    Y2 = _filter_riccati(s.A, s.C2, B1, D21)
    if Y2 is None:
        raise NumericalError("mixed synthesis: the regularised filter Riccati equation "
                             "has no stabilising solution")

    def with_output(c, v):      # output c vᵀx: X2 and the control gain change
        C, D = np.vstack([C1, c * v[None, :]]), np.vstack([D12, np.zeros((1, m2))])
        X = _control_riccati(s.A, s.B2, C, D)
        if X is None:
            return np.inf
        return cost(X, Y2, -np.linalg.solve(R1, s.B2.T @ X + D.T @ C), B1)

    Cx = [_calibrate(lambda c, v=v: with_output(c, v), cost(X2, Y2, F2, B1) * (1 + eps ** 2),
                     np.linalg.norm(C1, 2)) * v for v in _null_directions(X2, REG_NULL).T]
    Cx = np.vstack(Cx) if Cx else np.zeros((0, n))
    C1 = np.vstack([C1, Cx])
    D12 = np.vstack([D12, np.zeros((Cx.shape[0], m2))])
    return B1[:, len(cols):], D21[:, len(cols):], C1[len(rows):], D12[len(rows):]


def _calibrate(cost, target, ref, steps=10):
    """The size c of one regularising direction at which ``cost(c)`` (the channel's LQG
    optimum, increasing in c) reaches ``target``, by bisection on log c within
    [1e-6, 1] × ``ref`` (to a factor 1.03); the upper end, the size of the channel's
    own inputs or outputs, when the direction costs less than that there (it is then
    nearly free: not excited, or not seen)."""
    lo, hi = np.log(1e-6 * ref), np.log(ref)
    if cost(np.exp(hi)) <= target:
        return float(np.exp(hi))
    for _ in range(steps):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if cost(np.exp(mid)) <= target else (lo, mid)
    return float(np.exp(lo))


# ------------------------------------------------------------------ the LMIs

def _problem(s: _Scaled, hinf, h2, trade, objective_cap=None, h2_scale=1.0,
             minimise=False):
    """The cvxpy feasibility problem: the LMIs, with the objective ≤ ``objective_cap``
    unless it is None (with ``minimise``, the objective minimised instead).
    ``hinf``/``h2`` are (w columns, z rows) or None; ``trade`` the trade-off. Returns
    the problem, the variables and the LMI blocks that :func:`_point_bounds` evaluates."""
    import cvxpy as cp

    n = s.A.shape[0]
    m2, p2 = s.B2.shape[1], s.C2.shape[0]
    X = cp.Variable((n, n), symmetric=True)
    Y = cp.Variable((n, n), symmetric=True)
    Ah = cp.Variable((n, n))
    Bh = cp.Variable((n, p2))
    Ch = cp.Variable((m2, n))
    Dh = _feedthrough(s, h2)
    I = np.eye(n)
    eps = EPS_MARGIN
    Acl = cp.bmat([[s.A @ X + s.B2 @ Ch, s.A + s.B2 @ Dh @ s.C2],
                   [Ah, Y @ s.A + Bh @ s.C2]])
    He = Acl + Acl.T
    Xcl = cp.bmat([[X, I], [I, Y]])
    cons = [Xcl >> eps * np.eye(2 * n)]
    gamma = nu2 = None
    parts = {}

    def sym(M):   # cvxpy needs the symmetry of a bmat explicit
        return 0.5 * (M + M.T)

    if hinf is not None:
        cols, rows = hinf
        B1, C1, D11 = s.B1[:, cols], s.C1[rows], s.D11[np.ix_(rows, cols)]
        D12, D21 = s.D12[rows], s.D21[:, cols]
        Bcl = cp.vstack([B1 + s.B2 @ Dh @ D21, Y @ B1 + Bh @ D21])
        Ccl = cp.hstack([C1 @ X + D12 @ Ch, C1 + D12 @ Dh @ s.C2])
        Dcl = D11 + D12 @ Dh @ D21
        gamma = cp.Variable(nonneg=True)
        nw, nz = len(cols), len(rows)
        L = cp.bmat([[He, Bcl, Ccl.T],
                     [Bcl.T, -gamma * np.eye(nw), Dcl.T],
                     [Ccl, Dcl, -gamma * np.eye(nz)]])
        cons.append(sym(L) << -eps * np.eye(2 * n + nw + nz))
        parts["hinf"] = (L, gamma, nw + nz)
    if h2 is not None:
        cols, rows = h2
        # inputs divided by h2_scale: the LMI's ν is the channel's H2 norm / h2_scale
        B1, C1 = s.B1[:, cols] / h2_scale, s.C1[rows]
        D12, D21 = s.D12[rows], s.D21[:, cols] / h2_scale
        Bcl = cp.vstack([B1 + s.B2 @ Dh @ D21, Y @ B1 + Bh @ D21])
        Ccl = cp.hstack([C1 @ X + D12 @ Ch, C1 + D12 @ Dh @ s.C2])
        nw, nz = len(cols), len(rows)
        Q = cp.Variable((nz, nz), symmetric=True)
        H2 = cp.bmat([[He, Bcl], [Bcl.T, -np.eye(nw)]])
        cons += [sym(H2) << -eps * np.eye(2 * n + nw),
                 sym(cp.bmat([[Xcl, Ccl.T], [Ccl, Q]])) >> eps * np.eye(2 * n + nz)]
        nu2 = cp.trace(Q)
        parts["h2"] = (H2, Xcl, Ccl, Q)
    prob = _conic_problem(gamma, nu2, trade, cons, objective_cap, minimise)
    return prob, dict(X=X, Y=Y, Ah=Ah, Bh=Bh, Ch=Ch, Dh=Dh), parts


def _feedthrough(s: _Scaled, h2):
    """D̂ = Dk as a cvxpy expression. With an H2 channel, 𝒟₂ = D12₂ Dk D21₂ must vanish
    exactly (D11 of the channel is set aside, as SB10HD's ``ignore_d11`` does), so Dk is
    parametrised on the null spaces, Dk = Nᵤ Z N_yᵀ with D12₂ Nᵤ = 0 and D21₂ᵀ N_y = 0:
    an equality constraint would hold only to the solver's tolerance, and the H2 norm
    of a loop with any feedthrough is infinite."""
    import cvxpy as cp
    from scipy.linalg import null_space

    m2, p2 = s.B2.shape[1], s.C2.shape[0]
    if h2 is None:
        return cp.Variable((m2, p2))
    cols, rows = h2
    Nu = null_space(s.D12[rows]) if rows else np.eye(m2)
    Ny = null_space(s.D21[:, cols].T) if cols else np.eye(p2)
    if Nu.shape[1] == 0 or Ny.shape[1] == 0:
        return cp.Constant(np.zeros((m2, p2)))
    return Nu @ cp.Variable((Nu.shape[1], Ny.shape[1])) @ Ny.T


def _problem_dilated(s: _Scaled, hinf, h2, trade, alpha, objective_cap=None,
                     h2_scale=1.0, minimise=False):
    """As :func:`_problem`, with the extended (dilated) LMIs: one Lyapunov matrix per
    objective, coupled only through a common slack matrix (docs/mixed.md, "Dilated
    LMIs"; after Apkarian, Tuan and Bernussou, IEEE TAC 46(12), 2001, and Ebihara and
    Hagiwara, Automatica 40(11), 2004).

    Each objective's condition He(𝒫𝒜) + R ≺ 0 (SGC97's, R holding ℬ's, 𝒞's and γ's
    blocks) becomes, by Finsler's lemma on ξ = 𝒜x + ℬw with the multiplier
    [Gᵀ; αGᵀ; 0] of [−I, 𝒜, ℬ],

        [[−He(G), 𝒫 + Gᵀ𝒜 − αG, Gᵀℬ, 0], [·, α He(Gᵀ𝒜), αGᵀℬ, 𝒞ᵀ], [·, ·, R']] ≺ 0,

    sufficient for every α > 0 (on ξ = 𝒜x + ℬw it is the original) and necessary for
    α large (G = 𝒫/α). G is common to the objectives, 𝒫 is not. With G𝒴 = 𝒵,
    𝒴 = [[X, I], [Mᵀ, 0]], 𝒵 = [[I, Wᵀ], [0, Nᵀ]] and the congruence diag(𝒴, 𝒴, I),
    SGC97's change of variables (Y → W; X, W not symmetric) makes every block affine:
    Gᵀ𝒜𝒴 → 𝔸 = [[AX + B2Ĉ, A + B2D̂C2], [Â, WA + B̂C2]], 𝒴ᵀG𝒴 → 𝔾 = [[Xᵀ, S], [I, Wᵀ]]
    with S = XᵀWᵀ + M Nᵀ, Gᵀℬ → 𝔹 = [[B1 + B2D̂D21], [WB1 + B̂D21]], 𝒞𝒴 → ℂ as in SGC97,
    and 𝒴ᵀ𝒫ⱼ𝒴 → a free symmetric 𝐏ⱼ per objective (𝐏∞ ≻ 0; the H2 channel's
    [[𝐏₂, ℂ₂ᵀ], [ℂ₂, Q]] ≻ 0). The controller is reconstructed from M Nᵀ = S − XᵀWᵀ
    (:func:`_reconstruct`). SGC97's point (X, Y, 𝒳) gives a point here with W = Y,
    S = I, 𝐏ⱼ = 𝒳 for α large enough, so for such α the bound is never worse."""
    import cvxpy as cp

    n = s.A.shape[0]
    m2, p2 = s.B2.shape[1], s.C2.shape[0]
    X, W, S, Ah = (cp.Variable((n, n)) for _ in range(4))
    Bh = cp.Variable((n, p2))
    Ch = cp.Variable((m2, n))
    Dh = _feedthrough(s, h2)
    eps = EPS_MARGIN
    AA = cp.bmat([[s.A @ X + s.B2 @ Ch, s.A + s.B2 @ Dh @ s.C2],
                  [Ah, W @ s.A + Bh @ s.C2]])
    GG = cp.bmat([[X.T, S], [np.eye(n), W.T]])
    cons, parts = [], {}
    gamma = nu2 = None

    def sym(M):   # cvxpy needs the symmetry of a bmat explicit
        return 0.5 * (M + M.T)

    def channel(cols, rows, scale):
        """(𝔹, ℂ, D12, D21) of one channel, its inputs divided by ``scale``."""
        B1, C1 = s.B1[:, cols] / scale, s.C1[rows]
        D12, D21 = s.D12[rows], s.D21[:, cols] / scale
        BB = cp.vstack([B1 + s.B2 @ Dh @ D21, W @ B1 + Bh @ D21])
        CC = cp.hstack([C1 @ X + D12 @ Ch, C1 + D12 @ Dh @ s.C2])
        return BB, CC, D12, D21

    def first_rows(P, BB):
        """The ξ and x block rows of the dilated matrix up to the w columns."""
        T = P + AA - alpha * GG
        return [[-(GG + GG.T), T, BB], [T.T, alpha * (AA + AA.T), alpha * BB]]

    if hinf is not None:
        cols, rows = hinf
        BB, CC, D12, D21 = channel(cols, rows, 1.0)
        Dcl = s.D11[np.ix_(rows, cols)] + D12 @ Dh @ D21
        nw, nz = len(cols), len(rows)
        gamma = cp.Variable(nonneg=True)
        P = cp.Variable((2 * n, 2 * n), symmetric=True)
        (r1, r2) = first_rows(P, BB)
        L = cp.bmat([r1 + [np.zeros((2 * n, nz))], r2 + [CC.T],
                     [BB.T, alpha * BB.T, -gamma * np.eye(nw), Dcl.T],
                     [np.zeros((nz, 2 * n)), CC, Dcl, -gamma * np.eye(nz)]])
        cons += [sym(L) << -eps * np.eye(4 * n + nw + nz), P >> eps * np.eye(2 * n)]
        parts["hinf"] = (L, gamma, nw + nz)
        parts["hinf_P"] = P
    if h2 is not None:
        cols, rows = h2
        BB, CC, _, _ = channel(cols, rows, h2_scale)
        nw, nz = len(cols), len(rows)
        P = cp.Variable((2 * n, 2 * n), symmetric=True)
        Q = cp.Variable((nz, nz), symmetric=True)
        (r1, r2) = first_rows(P, BB)
        H2 = cp.bmat([r1, r2, [BB.T, alpha * BB.T, -np.eye(nw)]])
        cons += [sym(H2) << -eps * np.eye(4 * n + nw),
                 sym(cp.bmat([[P, CC.T], [CC, Q]])) >> eps * np.eye(2 * n + nz)]
        nu2 = cp.trace(Q)
        parts["h2"] = (H2, P, CC, Q)
    prob = _conic_problem(gamma, nu2, trade, cons, objective_cap, minimise)
    return prob, dict(X=X, Y=W, S=S, Ah=Ah, Bh=Bh, Ch=Ch, Dh=Dh), parts


def _objective(gamma, nu2, trade, cons):
    """The scalar objective of the LMIs (γ, ν̃², or γ + w ν̃²), appending the H∞ bound
    γ ≤ ``hinf_bound`` to ``cons`` in the primary trade-off form."""
    if gamma is not None and nu2 is not None:
        if "hinf_bound" in trade:
            cons.append(gamma <= trade["hinf_bound"])
            return nu2
        return gamma + trade["h2_weight"] * nu2
    return gamma if gamma is not None else nu2


def _conic_problem(gamma, nu2, trade, cons, objective_cap, minimise):
    """The conic problem of either formulation: its objective (``_objective``), capped at
    ``objective_cap`` when given, minimised or (a feasibility problem) not."""
    import cvxpy as cp

    objective = _objective(gamma, nu2, trade, cons)
    if objective_cap is not None:
        cons.append(objective <= objective_cap)
    return cp.Problem(cp.Minimize(objective if minimise else 0), cons)


def _run(prob, time_limit):
    """Clarabel on one problem: (status, iterations, seconds); a numerical breakdown is
    status ``"solver_error"``, and ``"optimal_inaccurate"`` one whose point is feasible to
    SOLVER_TOL with a looser gap (``SOLVED``)."""
    import cvxpy as cp

    t0 = time.perf_counter()
    try:
        with warnings.catch_warnings():
            # cvxpy warns of an inaccurate solution; its point is used only as SOLVED says
            warnings.filterwarnings("ignore", "Solution may be inaccurate", UserWarning)
            prob.solve(solver=cp.CLARABEL, time_limit=float(time_limit),
                       tol_gap_abs=SOLVER_TOL, tol_gap_rel=SOLVER_TOL, tol_feas=SOLVER_TOL,
                       reduced_tol_feas=SOLVER_TOL, max_iter=400)
    except cp.error.SolverError:
        return "solver_error", 0, time.perf_counter() - t0
    stats = prob.solver_stats
    return prob.status, int(stats.num_iters or 0), time.perf_counter() - t0


def _point_bounds(parts, trade):
    """(γ, ν̃², objective, exact) of a solved point: the smallest bounds for which its
    LMIs hold as evaluated at the point (strictly, without the solver's margin) — γ by
    bisection on the largest eigenvalue of the H∞ LMI's matrix (decreasing in γ),
    ν̃² = trace(𝒞₂ 𝒳⁻¹ 𝒞₂ᵀ) where 𝒳 ≻ 0 and the H2 channel's Lyapunov inequality hold.
    Where the rest of the point misses its LMI at rounding level (at a minimised
    objective's point, on the boundary), the solver's own γ or trace Q is used
    (``exact`` False); the certificate check of the controller decides either way."""
    gamma = nu2 = None
    exact = True
    if "hinf" in parts:
        L, g, k = parts["hinf"]
        E = np.zeros(L.shape)
        E[-k:, -k:] = np.eye(k)
        L0 = 0.5 * (L.value + L.value.T) + float(g.value) * E

        def holds(x):
            return np.linalg.eigvalsh(L0 - x * E).max() < 0

        gamma = float(g.value)
        P = parts.get("hinf_P")       # the dilated LMIs' own H∞ Lyapunov matrix
        if P is not None and np.linalg.eigvalsh(0.5 * (P.value + P.value.T)).min() <= 0:
            exact = False
        elif holds(gamma):
            lo, hi = 0.0, gamma
            for _ in range(60):
                mid = 0.5 * (lo + hi)
                lo, hi = (lo, mid) if holds(mid) else (mid, hi)
            gamma = hi
        else:
            exact = False
    if "h2" in parts:
        H2, Xcl, Ccl, Q = parts["h2"]
        Xv = 0.5 * (Xcl.value + Xcl.value.T)
        nu2 = float(np.trace(Q.value))
        if (np.linalg.eigvalsh(0.5 * (H2.value + H2.value.T)).max() < 0
                and np.linalg.eigvalsh(Xv).min() > 0):
            Cv = Ccl.value
            nu2 = float(np.trace(Cv @ np.linalg.solve(Xv, Cv.T)))
        else:
            exact = False
    if gamma is not None and nu2 is not None:
        objective = nu2 if "hinf_bound" in trade else gamma + trade["h2_weight"] * nu2
    else:
        objective = gamma if gamma is not None else nu2
    return gamma, nu2, objective, exact


def _bisect(s: _Scaled, hinf, h2, trade, h2_scale, lower, deadline, alpha=None,
            probes=None):
    """The LMIs' optimum by bisection on the objective with feasibility problems
    (docs/mixed.md, "Solving"): Clarabel asked to minimise the objective itself stops
    with status optimal far above the optimum on the case plants (case 1, H∞ alone: γ
    1.04 and 1.65 in two coordinate systems against SB10AD's 0.769), where feasibility
    problems at a fixed bound are solved to their interior. ``lower`` is a proven lower
    bound of the objective (0: none). The first probe is at ``lower`` (1 + OBJ_RTOL),
    which ends the search when the bound is attained; then one problem without a cap
    gives a feasible upper end, and geometric bisection narrows the bracket to
    OBJ_RTOL. An H2 design alone has its objective minimised instead of the problem
    without a cap: Clarabel does solve that one (case 1: +0.03 % of SB10HD's optimum,
    where the feasibility problem at the optimum (1 + OBJ_RTOL) fails). A probe whose
    status is not in ``SOLVED`` counts as infeasible (the bracket's lower end is then the
    solver's, not proven). With both objectives the problem with the objective
    minimised comes first, at each H2 scale factor of ``H2_SCALES`` in turn, the
    bisection only if none solves. With ``alpha`` the problem is the dilated one
    (:func:`_problem_dilated`), solved once by Clarabel with the objective minimised
    (docs/mixed.md, "Dilated LMIs"). Returns the best point (its variables, γ, ν̃²,
    objective), the bracket, the probes (appended to ``probes`` if given, also when
    NumericalError is raised) and the stop reason."""
    probes = [] if probes is None else probes

    def probe(cap, minimise=False, factor=1.0):
        """One problem, the H2 inputs divided by ``factor`` × h2_scale (ν̃² and the
        objective of the point returned in the units of h2_scale alone)."""
        remaining = deadline - time.perf_counter()
        if remaining <= 0:
            return None
        r = factor ** 2
        tr = {"h2_weight": trade["h2_weight"] * r} if "h2_weight" in trade else trade
        if alpha is None:
            prob, v, parts = _problem(s, hinf, h2, tr, objective_cap=cap,
                                      h2_scale=h2_scale * factor, minimise=minimise)
        else:
            prob, v, parts = _problem_dilated(s, hinf, h2, tr, alpha, objective_cap=cap,
                                              h2_scale=h2_scale, minimise=minimise)
        status, iters, secs = _run(prob, remaining)
        point, exact = None, None
        if status in SOLVED:
            gamma, nu2, objective, exact = _point_bounds(parts, tr)
            if factor != 1.0 and nu2 is not None:
                nu2 *= r
                objective = nu2 if "hinf_bound" in trade else gamma + trade["h2_weight"] * nu2
            point = dict(v={k: np.atleast_2d(x.value) for k, x in v.items()},
                         gamma=gamma, nu2=nu2, objective=objective, status=status)
        probes.append(dict(cap="minimised" if minimise else None if cap is None
                           else float(cap), status=status, iterations=iters, time_s=secs,
                           exact_bounds=exact, dilation=alpha, h2_scale_factor=factor))
        return point

    lo, best = max(lower, 0.0), None
    if alpha is not None:
        best = probe(None, minimise=True)
        if best is None:
            _no_point(probes)
        return best, (lo, best["objective"]), probes, "minimised"
    if hinf is not None and h2 is not None:
        # Both objectives: the objective minimised in one problem, the H2 inputs scaled
        # by each factor of H2_SCALES in turn until Clarabel solves one (docs/mixed.md,
        # "Absorbed weights": on the case plants with their weights absorbed it solves
        # these where the bisection's capped problems end in numerical errors). The
        # bisection at the first scale is the fallback.
        for factor in H2_SCALES:
            best = probe(None, minimise=True, factor=factor)
            if best is not None:
                return best, (lo, best["objective"]), probes, "minimised"
    if lo > 0:
        best = probe(lo * (1 + OBJ_RTOL))
        if best is None:
            lo *= 1 + OBJ_RTOL
    if best is None and hinf is None:
        best = probe(None, minimise=True)
    if best is None:
        best = probe(None)
    if best is None:
        _no_point(probes)
    hi, stop = best["objective"], "tolerance"
    while hi > lo * (1 + OBJ_RTOL):
        if time.perf_counter() >= deadline:
            stop = "time_limit"
            break
        mid = hi / 10 if lo <= 0 else np.sqrt(lo * hi)
        point = probe(mid)
        if point is not None and point["objective"] < hi:
            best, hi = point, point["objective"]
        elif time.perf_counter() >= deadline:      # cut short by the time limit: no verdict
            stop = "time_limit"
            break
        else:
            lo = mid
    return best, (lo, hi), probes, stop


def _no_point(probes):
    """NumericalError naming the last problem's status: no problem had a point."""
    last = probes[-1]["status"] if probes else "time limit"
    what = {"infeasible": "the LMIs are infeasible (no controller meets the bounds)",
            "infeasible_inaccurate": "the LMIs are infeasible (no controller meets the bounds)",
            "solver_error": "Clarabel stopped with a numerical error (the LMIs are too "
                            "badly conditioned, docs/mixed.md \"Limits\")",
            "user_limit": "the solver's time limit expired"}
    raise NumericalError(f"mixed synthesis: no feasible point: Clarabel status "
                         f"{last!r}: {what.get(last, 'no solution')} "
                         f"({len(probes)} problems solved)")


# ------------------------------------------------------------------ reconstruction

def _reconstruct(s: _Scaled, v):
    """(Ak, Bk, Ck, Dk) in scaled coordinates from (X, Y, Â, B̂, Ĉ, D̂) by SGC97's
    inverse change of variables, with M, N from the SVD of M Nᵀ = I − XY (balanced
    factors), and cond(M). A dilated point (:func:`_problem_dilated`: X and Y = W not
    symmetric, and S) has M Nᵀ = S − XᵀWᵀ and the same formulas otherwise."""
    Ah, Bh, Ch, Dk = (v[k] for k in ("Ah", "Bh", "Ch", "Dh"))
    if "S" in v:
        X, Y = v["X"], v["Y"]
        MN = v["S"] - X.T @ Y.T
    else:
        X, Y = 0.5 * (v["X"] + v["X"].T), 0.5 * (v["Y"] + v["Y"].T)
        MN = np.eye(X.shape[0]) - X @ Y
    U, sig, Vt = np.linalg.svd(MN)
    if sig[-1] <= 0 or not np.all(np.isfinite(sig)):
        raise NumericalError("mixed synthesis: M Nᵀ is singular, the controller cannot "
                             "be reconstructed")
    M = U * np.sqrt(sig)[None, :]
    N = Vt.T * np.sqrt(sig)[None, :]
    cond = float(np.sqrt(sig[0] / sig[-1]))
    Bk = np.linalg.solve(N, Bh - Y @ s.B2 @ Dk)
    Ck = np.linalg.solve(M, (Ch - Dk @ s.C2 @ X).T).T
    inner = Ah - N @ Bk @ s.C2 @ X - Y @ s.B2 @ Ck @ M.T - Y @ (s.A + s.B2 @ Dk @ s.C2) @ X
    Ak = np.linalg.solve(M, np.linalg.solve(N, inner).T).T
    return Ak, Bk, Ck, Dk, cond, (float(np.linalg.cond(X)), float(np.linalg.cond(Y)))


# ------------------------------------------------------------------ synthesis

def mixed_synthesis(P, nmeas, ncon, *, hinf_channel=None, h2_channel=None,
                    hinf_bound=None, h2_weight=None, timeout=120.0,
                    regularisation=REG_EPS, dilation=None, absorb=None) -> MixedResult:
    """Multi-objective output-feedback controller by SGC97's LMIs (module docstring).

    ``hinf_channel`` and ``h2_channel`` are ``(inputs, outputs)`` name lists of the
    plant's exogenous inputs w and performance outputs z, or None to switch that
    objective off (at least one is needed). With both, exactly one trade-off:
    ``hinf_bound`` (H2 minimised subject to γ∞ ≤ bound) or ``h2_weight`` (γ + w·ν²
    minimised, ν the H2 bound). ``timeout`` [s] is Clarabel's time limit for all the
    feasibility problems of the bisection together; on expiry the best point found so
    far is used (``solver["stop_reason"] = "time_limit"``), or NumericalError raised if
    there is none.
    ``dilation``: None for SGC97's common Lyapunov matrix; a number α > 0 for the
    dilated LMIs (:func:`_problem_dilated`, one Lyapunov matrix per objective, α in the
    scaled time); ``"auto"`` for the dilated LMIs at each α of ``DILATIONS`` in turn
    (SGC97 with one objective alone), the certified design with the least objective
    kept (docs/mixed.md, "Dilated LMIs").
    ``absorb``: move the plant's invertible first-order control and measurement weights
    into the controller first (:mod:`asecli.synthesis.absorb`, exact; W_act and W_s2 on
    the case plants); None (the default) does so with both objectives, where it was
    measured to make the case plants' LMIs solvable (docs/mixed.md, "Absorbed
    weights"), and not with one (those solve on the plant as it is, and absorbing adds
    two controller states).
    The LMIs are solved on the channels' :func:`structural_part` of the plant (exact),
    without the states :func:`minimal_part` finds negligible (balanced truncation at
    Hankel singular values below ``MINIMAL_RTOL`` of the largest), made regular by
    :func:`regularised_plant` with ``eps = regularisation`` (0: as it is), and, if that
    gives no certified controller, on the unregularised plant; the controller's loop is
    rebuilt on the plant itself and its norms recomputed and checked there.

    Raises
    ------
    InvalidInput
        Unknown channel names, bad trade-off settings, a D22 ≠ 0 plant.
    NumericalError
        No problem of the bisection has a feasible point (Clarabel reports
        infeasibility, a numerical error or its time limit on every one); the controller
        cannot be reconstructed; or its closed loop fails the certificate check.
    """
    from .riccati import _partition

    t0 = time.perf_counter()
    if hinf_channel is None and h2_channel is None:
        raise InvalidInput("mixed synthesis: both the H∞ and the H2 channel are empty")
    both = hinf_channel is not None and h2_channel is not None
    if both and (hinf_bound is None) == (h2_weight is None):
        raise InvalidInput("mixed synthesis: give exactly one of hinf_bound and h2_weight")
    if not both and (hinf_bound is not None or h2_weight is not None):
        raise InvalidInput("mixed synthesis: hinf_bound / h2_weight need both an H∞ and an "
                           "H2 channel")
    for name, v in (("hinf_bound", hinf_bound), ("h2_weight", h2_weight)):
        if v is not None and not (np.isfinite(v) and v > 0):
            raise InvalidInput(f"mixed synthesis: {name} = {v}: must be finite and > 0")
    if not (np.isfinite(timeout) and timeout > 0):
        raise InvalidInput(f"mixed synthesis: timeout = {timeout}: must be > 0")
    if not (dilation is None or dilation == "auto" or (
            isinstance(dilation, (int, float)) and np.isfinite(dilation) and dilation > 0)):
        raise InvalidInput(f"mixed synthesis: dilation = {dilation!r}: must be None, "
                           "\"auto\" or a number > 0")
    b = _partition(P, nmeas, ncon)
    if np.any(b.D22):
        raise InvalidInput("mixed synthesis: the plant has a feedthrough D22 (y <- u); "
                           "the LMI route needs D22 = 0")
    hinf = channel_indices(P, nmeas, ncon, *hinf_channel) if hinf_channel else None
    h2 = channel_indices(P, nmeas, ncon, *h2_channel) if h2_channel else None
    for label, ch in (("H∞", hinf), ("H2", h2)):
        if ch is not None and (not ch[0] or not ch[1]):
            raise InvalidInput(f"mixed synthesis: the {label} channel needs at least one "
                               "input and one output")
    d11_h2 = b.D11[np.ix_(h2[1], h2[0])] if h2 else np.zeros((0, 0))
    d11_norm = float(np.linalg.norm(d11_h2, 2)) if d11_h2.size else 0.0
    trade = ({"hinf_bound": float(hinf_bound)} if hinf_bound is not None else
             {"h2_weight": float(h2_weight)} if h2_weight is not None else {})
    if not (np.isfinite(regularisation) and regularisation >= 0):
        raise InvalidInput(f"mixed synthesis: regularisation = {regularisation}: must be "
                           "finite and >= 0")
    # the LMIs' plant and channels: the plant with its weights absorbed (or not), the
    # part of it the channels see, regularised (or not); the controller is checked on
    # the full plant P
    shifted = shifted_plant(P, nmeas, ncon) if (both if absorb is None else absorb) else None
    if shifted is not None and not shifted.weights:
        shifted = None
    P_l = structural_part(shifted.P if shifted else P, nmeas, ncon, hinf_channel=hinf_channel,
                          h2_channel=h2_channel)
    P_l, minimal = minimal_part(P_l, nmeas, ncon)
    deadline = time.perf_counter() + timeout
    # SGC97's common Lyapunov matrix (dilation None, and one objective alone, where it
    # is exact), or the dilated LMIs at each α in turn within the time limit
    alphas = ([None] if dilation is None or (dilation == "auto" and not both) else
              list(DILATIONS) if dilation == "auto" else [float(dilation)])
    # The regularised plant first; the plant as it is if that gives no certified
    # controller (docs/mixed.md, "Absorbed weights": on the compressible q-method cases
    # Clarabel fails at its first step on every regularised problem and solves the
    # unregularised one). Not where the regularisation added nothing.
    probes, tried, design, error, unchanged = [], [], None, None, False
    for eps in (float(regularisation), 0.0) if regularisation else (0.0,):
        if design is not None or (eps == 0.0 and (unchanged or
                                                  time.perf_counter() >= deadline)):
            break
        lmi = _lmi_data(P_l, nmeas, ncon, hinf_channel, h2_channel, eps, trade)
        unchanged = lmi.plant.ninputs + lmi.plant.noutputs == P_l.ninputs + P_l.noutputs
        for alpha in alphas:
            if alpha is not None and design is not None and time.perf_counter() >= deadline:
                break
            try:
                best, bracket, _, stop = _bisect(lmi.s, lmi.hinf, lmi.h2, lmi.trade, lmi.beta,
                                                 lmi.lower, deadline, alpha=alpha,
                                                 probes=probes)
                cand = _certified(P, lmi.s, b, best, lmi.beta, nmeas, ncon, hinf, h2, d11_h2,
                                  lift=shifted.controller if shifted else None)
            except NumericalError as e:
                error = e
                tried.append(dict(dilation=alpha, regularisation=eps, error=str(e)))
                continue
            tried.append(dict(dilation=alpha, regularisation=eps,
                              objective=float(best["objective"]),
                              gamma_bound=cand["gamma_bound"], h2_bound=cand["h2_bound"]))
            if design is None or best["objective"] < design[0]["objective"]:
                design = (best, bracket, stop, alpha, cand, lmi, eps)
    if design is None:
        if len(alphas) > 1:
            raise NumericalError(f"mixed synthesis: no certified controller at any dilation "
                                 f"α in {alphas}; at α = {alphas[-1]:g}: {error}")
        raise error
    best, bracket, stop, alpha, c, lmi, eps = design
    names = lambda ch: (list(ch[0]), list(ch[1]))  # noqa: E731
    return MixedResult(
        c["K"], c["cl"], c["gamma_inf"], c["h2_norm"], c["gamma_bound"], c["h2_bound"],
        float(best["objective"]),
        names(hinf_channel) if hinf_channel else ([], []),
        names(h2_channel) if h2_channel else ([], []), trade, c["cond"], c["cond_xy"],
        c["cert_rtol"], c["abscissa"],
        dict(name="Clarabel", status=best["status"],
             stop_reason=stop, formulation="sgc97" if alpha is None else "dilated",
             dilation=alpha, dilations=tried,
             problems=len(probes), iterations=sum(p["iterations"] for p in probes),
             solve_time_s=sum(p["time_s"] for p in probes),
             bracket=[float(x) for x in bracket], lower_bound=float(lmi.lower),
             probes=probes, eps_margin=EPS_MARGIN, tol=SOLVER_TOL, rtol=OBJ_RTOL,
             omega0=lmi.s.omega0,
             h2_scale=lmi.beta, lmi_states=int(lmi.plant.nstates),
             absorbed=[w.to_dict() for w in shifted.weights] if shifted else [],
             minimal=minimal,
             lmi_inputs=lmi.plant.ninputs - ncon, lmi_outputs=lmi.plant.noutputs - nmeas),
        d11_norm, time.perf_counter() - t0, eps)


@dataclasses.dataclass(frozen=True)
class _LmiData:
    plant: object        # the LMIs' plant (structural, minimal, regularised part)
    s: _Scaled
    hinf: tuple | None   # (w columns, z rows) of each channel in it
    h2: tuple | None
    beta: float          # the H2 input scale
    trade: dict          # the trade-off in the scaled units
    lower: float         # proven lower bound of the objective


def _lmi_data(P_l, nmeas, ncon, hinf_channel, h2_channel, eps, trade) -> _LmiData:
    """The LMIs' data from the plant ``P_l`` (structural and minimal part), regularised
    with ``eps`` (0: as it is): scaled coordinates, H2 scale β, balancing for one
    objective alone, the trade-off in scaled units and the objective's lower bound."""
    from .riccati import _partition, gamma_floor

    hinf_ch, h2_ch = hinf_channel, h2_channel
    if eps:
        P_l, hinf_ch, h2_ch = regularised_plant(P_l, nmeas, ncon, hinf_channel=hinf_ch,
                                                h2_channel=h2_ch, eps=eps)
    b_l = _partition(P_l, nmeas, ncon)
    hinf_l = channel_indices(P_l, nmeas, ncon, *hinf_ch) if hinf_ch else None
    h2_l = channel_indices(P_l, nmeas, ncon, *h2_ch) if h2_ch else None

    s = _scale(b_l)
    # H2 in scaled time and inputs: ‖T‖₂ = √ω₀ β ν̃, so the weight on ν̃² is w ω₀ β², with
    # β the LQG estimate of the H2 channel's optimum, so that ν̃ is of order one. The
    # H2 LMIs alone are homogeneous in B1; sharing 𝒳 with the H∞ LMI they are not (a
    # common Lyapunov matrix certifies He(𝒳𝒜) + 𝒳ℬℬᵀ𝒳/γ ≺ 0 for H∞ and the same with
    # γ = 1 for H2), so β also sets how SGC97's bound couples the two (the H2
    # conditions hold for 𝒳/β²): measured, case 1's mixed bound grows in proportion to
    # β, and the best β, a line search, is not sought (docs/mixed.md, "Limits"). The
    # bound remains a certified bound.
    lqg = _lqg(s, h2_l) if h2_l else None
    beta = lqg[0] if lqg else 1.0
    # Coordinates balanced for one channel alone; with both, each channel's balancing
    # makes the other's inputs huge (case 1: the robustness inputs up to 3e7 in the
    # performance channel's X-Y-balanced coordinates, where Clarabel fails at its first
    # step), and the diagonally scaled coordinates are kept.
    if hinf_l is None:
        s = _lmi_balanced(s, h2_l, beta)
    elif h2_l is None:
        s = _lqg_balanced(s, hinf_l)
    scaled_trade = dict(trade)
    if "h2_weight" in trade:
        scaled_trade["h2_weight"] = trade["h2_weight"] * s.omega0 * beta ** 2
    # proven lower bounds of the objective: the H∞ channel's frequency floor, the H2
    # channel's LQG optimum (ν̃ = 1 by the choice of β)
    g_lo = gamma_floor(_channel_system(P_l, nmeas, ncon, hinf_ch), nmeas, ncon).value \
        if hinf_l else 0.0
    nu2_lo = 1.0 if lqg else 0.0
    lower = (g_lo if h2_l is None else nu2_lo if hinf_l is None or "hinf_bound" in trade
             else g_lo + scaled_trade["h2_weight"] * nu2_lo)
    return _LmiData(P_l, s, hinf_l, h2_l, beta, scaled_trade, lower)


def _certified(P, s: _Scaled, b, best, beta, nmeas, ncon, hinf, h2, d11_h2,
               lift=None) -> dict:
    """The controller of a solved point, in real units, with its closed loop on the plant
    ``P`` and the certificate check: the loop stable, its H∞ (AB13DD and the σ̄ sweep)
    and H2 (Gramian) norms recomputed and within the LMI bounds. ``lift`` maps the
    controller of the LMIs' plant to that of ``P`` (:meth:`ShiftedPlant.controller`,
    absorbed weights). Raises NumericalError where the check fails."""
    import control as ct

    from .riccati import closed_loop

    gamma_bound = best["gamma"]
    h2_bound = float(beta * np.sqrt(best["nu2"] * s.omega0)) if best["nu2"] is not None else None
    Ak, Bk, Ck, Dk, cond, cond_xy = _reconstruct(s, best["v"])
    # undo the scalings: controller in real time, real controls and measurements
    w0 = s.omega0
    Ak, Bk = Ak * w0, Bk * w0 / s.sy[None, :]
    Ck, Dk = Ck * s.su[:, None], s.su[:, None] * Dk / s.sy[None, :]
    if not all(np.all(np.isfinite(M)) for M in (Ak, Bk, Ck, Dk)):
        raise NumericalError(f"mixed synthesis: the reconstructed controller has non-finite "
                             f"entries (cond(M) = {cond:.3g})")
    K = ct.ss(Ak, Bk, Ck, Dk, inputs=b.y, outputs=b.u,
              states=[f"xK[{i}]" for i in range(Ak.shape[0])], name="K")
    if lift is not None:
        K = lift(K)
    cl = closed_loop(P, K, nmeas, ncon)
    abscissa = spectral_abscissa(cl.A)
    # Certificate tolerance: the LMIs hold to Clarabel's relative tolerance, so the exact
    # controller of the solution meets the bounds to that order; 100 × it leaves room
    # for the norm routes' own rounding. Not widened with cond(M): an error of the
    # reconstruction through ill-conditioned factors must show as a failed check.
    cert_rtol = 100 * SOLVER_TOL
    if not abscissa < 0:
        raise NumericalError(f"mixed synthesis: the reconstructed controller does not "
                             f"stabilise the plant (closed-loop spectral abscissa "
                             f"{abscissa:.3g}; cond(M) = {cond:.3g})")
    gamma_inf = h2n = None
    problems = []
    if hinf is not None:
        sub = _sub(cl, *hinf)
        gamma_inf = max(linf_norm(sub)[0], sigma_max_sweep(sub)[0])
        if gamma_inf > gamma_bound * (1 + cert_rtol):
            problems.append(f"γ∞ = {gamma_inf:.8g} > LMI bound {gamma_bound:.8g}")
    if h2 is not None:
        h2n = h2_norm(_sub(cl, *h2), feedthrough=d11_h2)
        if not h2n <= h2_bound * (1 + cert_rtol):
            problems.append(f"|T|2 = {h2n:.8g} > LMI bound {h2_bound:.8g}")
    if problems:
        raise NumericalError("mixed synthesis: the reconstructed controller fails the "
                             f"LMI certificate ({'; '.join(problems)}; tolerance "
                             f"{cert_rtol:.2g}, cond(M) = {cond:.3g})")
    return dict(K=K, cl=cl, abscissa=float(abscissa), gamma_inf=gamma_inf, h2_norm=h2n,
                gamma_bound=gamma_bound, h2_bound=h2_bound, cond=cond, cond_xy=cond_xy,
                cert_rtol=cert_rtol)


def _channel_system(P, nmeas, ncon, channel):
    """``P`` with only ``channel``'s (inputs, outputs) and the controls and measurements:
    the plant of that objective alone."""
    import control as ct

    ins = list(channel[0]) + list(P.input_labels[P.ninputs - ncon:])
    outs = list(channel[1]) + list(P.output_labels[P.noutputs - nmeas:])
    cols = [list(P.input_labels).index(q) for q in ins]
    rows = [list(P.output_labels).index(q) for q in outs]
    return ct.ss(P.A, P.B[:, cols], P.C[rows], P.D[np.ix_(rows, cols)], inputs=ins,
                 outputs=outs)


def _sub(cl, cols, rows):
    import control as ct

    return ct.ss(cl.A, cl.B[:, cols], cl.C[rows], cl.D[np.ix_(rows, cols)])
