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
six decades), states diagonally balanced, controls and measurements normalised (none of
which changes a closed-loop norm once undone; the H2 norm scales by √ω₀ with time, which
is undone too); the strict inequalities are imposed with a margin ``eps`` (≼ −εI, 𝒳 ≽ εI);
after the optimum, a second solve at (1 + ``backoff``) times the optimal objective
minimises the size of 𝒳, which keeps I − XY, and so the factors M and N, well
conditioned. The reconstructed controller's closed loop is rebuilt by
:func:`~asecli.synthesis.riccati.closed_loop` and its norms recomputed by the independent
routes (AB13DD and a σ̄ sweep for H∞, the Gramian for H2), which must lie below the
LMI's bounds within a tolerance set by the solver's accuracy and the factors' condition.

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

__all__ = ["MixedResult", "mixed_synthesis", "channel_indices", "EPS_MARGIN",
           "SOLVER_TOL"]

# Strict-feasibility margin of every LMI in the scaled coordinates (X, Y of order 1
# after the scaling and the conditioning solve): well above Clarabel's feasibility
# tolerance, so a "solved" point is strictly feasible, and far below the objective's
# scale, so it does not move the optimum measurably (checked by the Riccati tests).
EPS_MARGIN = 1e-7
# Clarabel's relative gap and feasibility tolerances.
SOLVER_TOL = 1e-8
# Objective slack of the conditioning solve (fraction of the optimal objective).
BACKOFF = 1e-3


@dataclasses.dataclass
class MixedResult:
    """A mixed (or single-objective LMI) design.

    ``gamma_bound`` and ``h2_bound`` are the LMI certificate's bounds (None for an
    objective switched off); ``gamma_inf`` and ``h2_norm`` are the closed loop's norms
    of the H∞ and H2 channels recomputed by the independent routes (AB13DD checked by a
    σ̄ sweep; the Gramian, of the strictly proper part when the channel has a
    feedthrough ``d11_norm`` set aside). ``optimum`` is the first solve's objective,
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
                "synthesis_time_s": self.time_s}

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
                   b.D21 / sy[:, None], omega0, su, sy)


def _lqg(s: _Scaled, channel):
    """(ν, X2, Y2): the optimal H2 norm of ``channel`` in scaled time and the
    stabilising solutions of the LQG control and filter Riccati equations (scipy), or
    None when the equations do not apply (rank-deficient D12 or D21 on the channel)."""
    from scipy.linalg import solve_continuous_are

    cols, rows = channel
    B1, C1, D12, D21 = s.B1[:, cols], s.C1[rows], s.D12[rows], s.D21[:, cols]
    try:
        R1, R2 = D12.T @ D12, D21 @ D21.T
        X2 = solve_continuous_are(s.A, s.B2, C1.T @ C1, R1, s=C1.T @ D12)
        Y2 = solve_continuous_are(s.A.T, s.C2.T, B1 @ B1.T, R2, s=B1 @ D21.T)
        F2 = -np.linalg.solve(R1, s.B2.T @ X2 + D12.T @ C1)
        nu2 = np.trace(B1.T @ X2 @ B1) + np.trace(F2 @ Y2 @ F2.T @ R1)
    except (np.linalg.LinAlgError, ValueError):
        return None
    if not (np.isfinite(nu2) and nu2 > 0):
        return None
    return float(np.sqrt(nu2)), X2, Y2


def _lqg_balanced(s: _Scaled, channel, beta) -> _Scaled:
    """The scaled plant in LQG-balanced state coordinates (Jonckheere and Silverman,
    IEEE TAC 28(10), 1983), with ``channel``'s inputs divided by ``beta``. At the H2
    optimum the LMI's Y is the control Riccati solution X2 and X the filter solution Y2,
    so the coordinates where both equal one diagonal Σ keep X and Y of one size; unbalanced,
    an interior-point solver stalls a few per cent above the optimum (one of them 1e4,
    the other 1e-4). Unchanged when the Riccati equations do not apply."""
    lqg = _lqg(dataclasses.replace(s, B1=s.B1 / beta, D21=s.D21 / beta), channel)
    if lqg is None:
        return s
    _, X2, Y2 = lqg
    w, V = np.linalg.eigh(0.5 * (Y2 + Y2.T))
    w = np.maximum(w, 1e-12 * w.max())
    R = V * np.sqrt(w)[None, :]                   # Y2 ≈ R Rᵀ
    sig2, U = np.linalg.eigh(R.T @ X2 @ R)
    sig = np.sqrt(np.maximum(sig2, 1e-12 * sig2.max()))
    T = R @ U / np.sqrt(sig)[None, :]
    Ti = np.linalg.inv(T)
    return dataclasses.replace(s, A=Ti @ s.A @ T, B1=Ti @ s.B1, B2=Ti @ s.B2, C1=s.C1 @ T,
                               C2=s.C2 @ T)


# ------------------------------------------------------------------ the LMIs

def _problem(s: _Scaled, hinf, h2, trade, objective_cap=None, h2_scale=1.0):
    """The cvxpy problem. ``hinf``/``h2`` are (w columns, z rows) or None; ``trade`` the
    trade-off; with ``objective_cap`` the conditioning problem at that objective."""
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
    if h2 is not None:
        cols, rows = h2
        # inputs divided by h2_scale: the LMI's ν is the channel's H2 norm / h2_scale
        B1, C1 = s.B1[:, cols] / h2_scale, s.C1[rows]
        D12, D21 = s.D12[rows], s.D21[:, cols] / h2_scale
        Bcl = cp.vstack([B1 + s.B2 @ Dh @ D21, Y @ B1 + Bh @ D21])
        Ccl = cp.hstack([C1 @ X + D12 @ Ch, C1 + D12 @ Dh @ s.C2])
        nw, nz = len(cols), len(rows)
        Q = cp.Variable((nz, nz), symmetric=True)
        cons += [sym(cp.bmat([[He, Bcl], [Bcl.T, -np.eye(nw)]])) << -eps * np.eye(2 * n + nw),
                 sym(cp.bmat([[Xcl, Ccl.T], [Ccl, Q]])) >> eps * np.eye(2 * n + nz)]
        nu2 = cp.trace(Q)
    if hinf is not None and h2 is not None:
        if "hinf_bound" in trade:
            cons.append(gamma <= trade["hinf_bound"])
            objective = nu2
        else:
            objective = gamma + trade["h2_weight"] * nu2
    else:
        objective = gamma if hinf is not None else nu2
    if objective_cap is not None:
        t = cp.Variable()
        cons += [objective <= objective_cap, Xcl << t * np.eye(2 * n)]
        goal = t
    else:
        goal = objective
    prob = cp.Problem(cp.Minimize(goal), cons)
    return prob, dict(X=X, Y=Y, Ah=Ah, Bh=Bh, Ch=Ch, Dh=Dh), gamma, nu2, objective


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


def _solve(prob, time_limit, stage):
    import cvxpy as cp

    t0 = time.perf_counter()
    try:
        with warnings.catch_warnings():
            # cvxpy warns of an inaccurate solution; the status below says it, as an error
            warnings.filterwarnings("ignore", "Solution may be inaccurate", UserWarning)
            prob.solve(solver=cp.CLARABEL, time_limit=float(time_limit),
                       tol_gap_abs=SOLVER_TOL, tol_gap_rel=SOLVER_TOL, tol_feas=SOLVER_TOL,
                       max_iter=400)
    except cp.error.SolverError:
        raise NumericalError(f"mixed synthesis ({stage}): Clarabel stopped with a numerical "
                             "error (no usable point; the LMIs are too badly conditioned, "
                             "docs/mixed.md \"Limits\")") from None
    status = prob.status
    stats = prob.solver_stats
    info = dict(status=status, iterations=int(stats.num_iters or 0),
                solve_time_s=float(time.perf_counter() - t0))
    if status != cp.OPTIMAL:
        what = {cp.INFEASIBLE: "the LMIs are infeasible (no controller meets the bounds)",
                cp.OPTIMAL_INACCURATE: "the solver stopped at an inaccurate point",
                cp.USER_LIMIT: f"the solver's time limit of {time_limit:g} s expired"}
        raise NumericalError(f"mixed synthesis ({stage}): Clarabel status {status!r}: "
                             + what.get(status, "no solution") + f" after "
                             f"{info['iterations']} iterations")
    return info


# ------------------------------------------------------------------ reconstruction

def _reconstruct(s: _Scaled, v):
    """(Ak, Bk, Ck, Dk) in scaled coordinates from (X, Y, Â, B̂, Ĉ, D̂) by SGC97's
    inverse change of variables, with M, N from the SVD of I − XY (balanced factors),
    and cond(M)."""
    X, Y = v["X"].value, v["Y"].value
    X, Y = 0.5 * (X + X.T), 0.5 * (Y + Y.T)
    Ah, Bh, Ch, Dk = (np.atleast_2d(v[k].value) for k in ("Ah", "Bh", "Ch", "Dh"))
    n = X.shape[0]
    U, sig, Vt = np.linalg.svd(np.eye(n) - X @ Y)
    if sig[-1] <= 0 or not np.all(np.isfinite(sig)):
        raise NumericalError("mixed synthesis: I - XY is singular, the controller cannot "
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
                    hinf_bound=None, h2_weight=None, timeout=120.0) -> MixedResult:
    """Multi-objective output-feedback controller by SGC97's LMIs (module docstring).

    ``hinf_channel`` and ``h2_channel`` are ``(inputs, outputs)`` name lists of the
    plant's exogenous inputs w and performance outputs z, or None to switch that
    objective off (at least one is needed). With both, exactly one trade-off:
    ``hinf_bound`` (H2 minimised subject to γ∞ ≤ bound) or ``h2_weight`` (γ + w·ν²
    minimised, ν the H2 bound). ``timeout`` [s] is Clarabel's time limit per solve.

    Raises
    ------
    InvalidInput
        Unknown channel names, bad trade-off settings, a D22 ≠ 0 plant.
    NumericalError
        The solver reports infeasibility, inaccuracy or its time limit; the controller
        cannot be reconstructed; or its closed loop fails the certificate check.
    """
    import control as ct

    from .riccati import _partition, closed_loop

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

    s = _scale(b)
    # H2 in scaled time and inputs: ‖T‖₂ = √ω₀ β ν̃, so the weight on ν̃² is w ω₀ β², with
    # β the LQG estimate of the H2 channel's optimum, so that ν̃ is of order one. The
    # H2 LMIs alone are homogeneous in B1; sharing 𝒳 with the H∞ LMI they are not (a
    # common Lyapunov matrix certifies He(𝒳𝒜) + 𝒳ℬℬᵀ𝒳/γ ≺ 0 for H∞ and the same with
    # γ = 1 for H2), so β also sets how SGC97's bound couples the two: with the
    # channel's optimum normalised to one, the H2 condition asks for what the H∞ one
    # asks at γ ≈ 1 (docs/mixed.md, "Limits"). The bound remains a certified bound.
    lqg = _lqg(s, h2) if h2 else None
    beta = lqg[0] if lqg else 1.0
    s = _lqg_balanced(s, h2 or hinf, beta)
    scaled_trade = dict(trade)
    if "h2_weight" in trade:
        scaled_trade["h2_weight"] = trade["h2_weight"] * s.omega0 * beta ** 2
    deadline = time.perf_counter() + timeout
    prob, v, gamma, nu2, objective = _problem(s, hinf, h2, scaled_trade, h2_scale=beta)
    info = _solve(prob, timeout, "optimum")
    optimum = float(objective.value)
    bounds = (gamma.value if gamma is not None else None, nu2.value if nu2 is not None else None)
    # Conditioning solve: the same LMIs with the objective within BACKOFF of the optimum
    # and 𝒳 as small as possible. It only improves the factors M, N: if Clarabel cannot
    # solve it accurately, the optimum's own point is kept (and checked as any other).
    cap = optimum * (1 + BACKOFF)
    prob2, v2, gamma2, nu22, _ = _problem(s, hinf, h2, scaled_trade, objective_cap=cap,
                                         h2_scale=beta)
    try:
        info2 = _solve(prob2, max(deadline - time.perf_counter(), 1e-3), "conditioning")
    except NumericalError as e:
        if time.perf_counter() >= deadline:
            raise
        info2 = dict(status=f"kept the optimum's point ({e})", iterations=0, solve_time_s=0.0)
    else:
        v = v2
        bounds = (gamma2.value if gamma2 is not None else None,
                  nu22.value if nu22 is not None else None)
    gamma_bound = float(bounds[0]) if bounds[0] is not None else None
    h2_bound = float(beta * np.sqrt(max(bounds[1], 0.0) * s.omega0)) if bounds[1] is not None else None

    Ak, Bk, Ck, Dk, cond, cond_xy = _reconstruct(s, v)
    # undo the scalings: controller in real time, real controls and measurements
    w0 = s.omega0
    Ak, Bk = Ak * w0, Bk * w0 / s.sy[None, :]
    Ck, Dk = Ck * s.su[:, None], s.su[:, None] * Dk / s.sy[None, :]
    if not all(np.all(np.isfinite(M)) for M in (Ak, Bk, Ck, Dk)):
        raise NumericalError(f"mixed synthesis: the reconstructed controller has non-finite "
                             f"entries (cond(M) = {cond:.3g})")
    K = ct.ss(Ak, Bk, Ck, Dk, inputs=b.y, outputs=b.u,
              states=[f"xK[{i}]" for i in range(Ak.shape[0])], name="K")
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
    names = lambda ch: (list(ch[0]), list(ch[1]))  # noqa: E731
    return MixedResult(
        K, cl, gamma_inf, h2n, gamma_bound, h2_bound, optimum,
        names(hinf_channel) if hinf_channel else ([], []),
        names(h2_channel) if h2_channel else ([], []), trade, cond, cond_xy, cert_rtol,
        float(abscissa),
        dict(name="Clarabel", status=info["status"], conditioning=info2["status"],
             iterations=info["iterations"] + info2["iterations"],
             solve_time_s=info["solve_time_s"] + info2["solve_time_s"],
             eps_margin=EPS_MARGIN, tol=SOLVER_TOL, backoff=BACKOFF, omega0=w0,
             h2_scale=beta),
        d11_norm, time.perf_counter() - t0)


def _sub(cl, cols, rows):
    import control as ct

    return ct.ss(cl.A, cl.B[:, cols], cl.C[rows], cl.D[np.ix_(rows, cols)])
