"""Exact absorption of invertible control and measurement weights into the controller.

A weight that sits between the controller and the plant's own signals — W_act on the
control (e_act = W_act u, its state driven by u alone) or W_s2 on a measurement
(alpha_meas = … + W_s2 w_s, its state driven by w_s alone) — can be moved into the
controller exactly when it is biproper and minimum phase ("loop shifting": the
achievable closed loops are the same, K ↔ K̃ one to one). With ũ = W_act u and
ỹ = W_s2⁻¹ y the plant P̃ seen by K̃ has, in place of each weight's state, one state
of the weight's inverse, whose pole is the weight's zero: on the bundled cases W_act's
10 kHz pole is replaced by its 100 Hz zero and W_s2's 100 kHz pole by its 10 Hz zero,
so the synthesis plant spans 3.5 decades of pole magnitude instead of 6.5
(docs/mixed.md, "Absorbed weights"). The controller of the plant P is then

    K = W_act⁻¹ K̃ W_s2⁻¹,

two states more than K̃, and every closed-loop transfer w → z of (P, K) equals that
of (P̃, K̃): nothing is approximated, so a bound proven for (P̃, K̃) holds for (P, K).
The closed loop (P, K) has in addition the two cancelled weight modes (the weights'
own stable poles), which :func:`~asecli.synthesis.riccati.closed_loop` keeps, so its
stability is checked on P itself.

The weights are found from the plant's structure, not from names: a state coupled to
no other state, driven by one column and seen by one row whose feedthrough d between
them is nonzero; on the control side the column is a control and the row a
performance output depending on that state and control alone, on the measurement side
the column an exogenous input feeding that measurement alone. Only weights whose zero
is slower than their pole (|a − b c / d| < |a|: a lead, whose fast pole makes the LMIs
stiff) and stable are absorbed.
"""
from __future__ import annotations

import dataclasses

import numpy as np

__all__ = ["AbsorbedWeight", "ShiftedPlant", "absorbable_weights", "shifted_plant"]


@dataclasses.dataclass(frozen=True)
class AbsorbedWeight:
    """One first-order weight moved into the controller: its ``state``, the ``signal``
    driving it (a control, or an exogenous input), the ``output`` it is seen in (a
    performance output, or a measurement), ``side`` ("control" or "measurement"), its
    pole and zero [rad/s] (a, a − b c / d) and its scalar realisation (a, b, c, d)."""

    state: str
    signal: str
    output: str
    side: str
    pole: float
    zero: float
    abcd: tuple

    def to_dict(self) -> dict:
        return {"state": self.state, "signal": self.signal, "output": self.output,
                "side": self.side, "pole_rad_s": self.pole, "zero_rad_s": self.zero}


def _matrices(P):
    return tuple(np.array(np.atleast_2d(M), dtype=float) for M in (P.A, P.B, P.C, P.D))


def absorbable_weights(P, nmeas, ncon) -> tuple:
    """The weights of ``P`` (last ``ncon`` inputs controls, last ``nmeas`` outputs
    measurements) that :func:`shifted_plant` absorbs (module docstring)."""
    A, B, C, D = _matrices(P)
    n = A.shape[0]
    nw, nz = P.ninputs - ncon, P.noutputs - nmeas
    found = []
    for i in range(n):
        coupled = np.flatnonzero(A[i]).tolist() + np.flatnonzero(A[:, i]).tolist()
        cols, rows = np.flatnonzero(B[i]), np.flatnonzero(C[:, i])
        if set(coupled) - {i} or len(cols) != 1 or len(rows) != 1:
            continue
        j, r = int(cols[0]), int(rows[0])
        a, b, c, d = A[i, i], B[i, j], C[r, i], D[r, j]
        if d == 0 or not (a < 0 and a - b * c / d < 0 and abs(a - b * c / d) < abs(a)):
            continue
        if j >= nw and r < nz:       # control weight: the row sees this state and control only
            if np.count_nonzero(C[r]) != 1 or np.count_nonzero(D[r]) != 1:
                continue
            side = "control"
        elif j < nw and r >= nz:     # measurement weight: the input feeds this row alone
            if np.count_nonzero(B[:, j]) != 1 or np.count_nonzero(D[:, j]) != 1:
                continue
            side = "measurement"
        else:
            continue
        found.append(AbsorbedWeight(str(P.state_labels[i]), str(P.input_labels[j]),
                                    str(P.output_labels[r]), side, float(a),
                                    float(a - b * c / d), (a, b, c, d)))
    return tuple(found)


@dataclasses.dataclass(frozen=True)
class ShiftedPlant:
    """``P`` with ``weights`` absorbed: the synthesis plant of K̃ (same signal names,
    same number of states; each absorbed weight's state replaced by its inverse's)."""

    P: object
    original: object
    nmeas: int
    ncon: int
    weights: tuple

    def controller(self, Kt):
        """K = W_act⁻¹ K̃ W_s2⁻¹, the controller of the original plant (named as K̃),
        whose closed loop with it has every w → z transfer of (P̃, K̃)."""
        import control as ct

        Ak, Bk, Ck, Dk = _matrices(Kt)
        Ak = Ak.reshape(Kt.nstates, Kt.nstates)
        Bk, Ck = Bk.reshape(Kt.nstates, Kt.ninputs), Ck.reshape(Kt.noutputs, Kt.nstates)
        nw, nz = self.original.ninputs - self.ncon, self.original.noutputs - self.nmeas
        ins, outs = list(self.original.input_labels), list(self.original.output_labels)
        for wt in self.weights:
            a, b, c, d = wt.abcd
            nk, p, m = Ak.shape[0], Bk.shape[1], Ck.shape[0]
            if wt.side == "measurement":
                # ỹ_k = (y_k − c ξ) / d, ξ' = (a − b c / d) ξ + (b / d) y_k: W⁻¹ on y_k
                k = outs.index(wt.output) - nz
                T = np.eye(p)
                T[k, k] = 1 / d
                g = np.zeros((p, 1))
                g[k, 0] = -c / d
                row = np.zeros((1, p))
                row[0, k] = b / d
                Ak = np.block([[Ak, Bk @ g], [np.zeros((1, nk)), np.array([[a - b * c / d]])]])
                Bk, Ck, Dk = np.vstack([Bk @ T, row]), np.hstack([Ck, Dk @ g]), Dk @ T
            else:
                # u_k = (ũ_k − c x̂) / d with the weight's state copied, x̂' = a x̂ + b u_k
                k = ins.index(wt.signal) - nw
                S = np.eye(m)
                S[k, k] = 1 / d
                h = np.zeros((m, 1))
                h[k, 0] = -c / d
                Ck, Dk = np.hstack([S @ Ck, h]), S @ Dk
                Ak = np.block([[Ak, np.zeros((nk, 1))], [b * Ck[k:k + 1]]])
                Ak[-1, -1] += a
                Bk = np.vstack([Bk, b * Dk[k:k + 1]])
        return ct.ss(Ak, Bk, Ck, Dk, inputs=list(Kt.input_labels),
                     outputs=list(Kt.output_labels),
                     states=[f"xK[{i}]" for i in range(Ak.shape[0])], name=Kt.name)


def shifted_plant(P, nmeas, ncon, weights=None) -> ShiftedPlant:
    """``P`` with ``weights`` (default :func:`absorbable_weights`) absorbed.

    Control weight (state i, control j, output r; e = c xᵢ + d uⱼ): uⱼ = (ũⱼ − c xᵢ)/d
    substituted, so e = ũⱼ and xᵢ' = (a − b c / d) xᵢ + (b / d) ũⱼ. Measurement weight
    (state i, input j, measurement r; y_r = ρ + c xᵢ + d wⱼ with ρ the rest of the row):
    ỹ_r = W⁻¹ y_r, realised by the state e = ξ − xᵢ (ξ the inverse's state), which
    obeys e' = (a − b c / d) e + (b / d) ρ, and ỹ_r = (ρ − c e) / d + wⱼ; xᵢ is no
    longer seen and is replaced by e."""
    import control as ct

    weights = absorbable_weights(P, nmeas, ncon) if weights is None else tuple(weights)
    A, B, C, D = _matrices(P)
    states, ins, outs = list(P.state_labels), list(P.input_labels), list(P.output_labels)
    labels = list(states)
    for wt in weights:
        a, b, c, d = wt.abcd
        i, j, r = states.index(wt.state), ins.index(wt.signal), outs.index(wt.output)
        if wt.side == "control":
            A[:, i] -= B[:, j] * c / d
            C[:, i] -= D[:, j] * c / d
            B[:, j] /= d
            D[:, j] /= d
            C[r, i] = 0.0
        else:
            rho_c, rho_d = C[r].copy(), D[r].copy()
            rho_c[i], rho_d[j] = 0.0, 0.0
            A[i] = (b / d) * rho_c
            A[i, i] = a - b * c / d
            B[i] = (b / d) * rho_d
            C[r] = rho_c / d
            C[r, i] = -c / d
            D[r] = rho_d / d
            D[r, j] = 1.0
        labels[i] = f"{wt.state}_inv"
    Ps = ct.ss(A, B, C, D, inputs=ins, outputs=outs, states=labels, name=f"{P.name}_shifted")
    return ShiftedPlant(Ps, P, nmeas, ncon, weights)
