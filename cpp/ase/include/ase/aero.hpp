#pragma once
// Aerodynamic operators of the typical section, per unit dynamic pressure at a
// fixed airspeed U. Every regime has the form (docs/user-guide.md: Regimes and their validity)
//
//   Q_aero = q (-Mq x'' - Cq x' - Kq x + Eq x_a),   x = [h, alpha]
//   x_a'   = Aa x_a + Ba (Wx x + Wv x')
//
// so aerodynamic forces are linear in q at fixed U (what the δq LFT perturbs).
#include <Eigen/Dense>
#include <array>
#include <complex>
#include <string>
#include <vector>

#include "ase/indicial.hpp"
#include "ase/model.hpp"

namespace ase {

struct AeroOperator {
    Eigen::Matrix2d Mq = Eigen::Matrix2d::Zero();  // apparent mass per unit q [s^2 m^-1 ...]
    Eigen::Matrix2d Cq = Eigen::Matrix2d::Zero();
    Eigen::Matrix2d Kq = Eigen::Matrix2d::Zero();
    Eigen::MatrixXd Eq;       // 2 x na
    Eigen::MatrixXd Aa;       // na x na
    Eigen::MatrixXd Ba;       // na x nw
    Eigen::MatrixXd Wx, Wv;   // nw x 2 (downwash combinations feeding the lags)
    std::vector<std::string> lag_names;

    Eigen::Index n_lags() const { return Aa.rows(); }
    // Generalised aerodynamic force matrix per unit q at Laplace variable s:
    // Q(s) = -Mq s^2 - Cq s - Kq + Eq (sI - Aa)^-1 Ba (Wx + s Wv).
    Eigen::Matrix2cd transfer(std::complex<double> s) const;
};

// State-space aerodynamics of a regime at airspeed U (> 0). Throws InvalidInput
// for the Mach-dependent regimes (compressible, piston): AeroelasticModel selects those.
AeroOperator aero_operator(const Structure& s, Regime regime, double speed);

// Indicial (Duhamel) aerodynamics of an EA-notation set at airspeed U: one lag
// state per distinct β and downwash input (w1 = α + ḣ/U, w2 = α̇); no apparent mass.
AeroOperator indicial_operator(const Structure& s, const IndicialSet& ea_set, double speed);

// Incompressible unsteady aerodynamics with Wagner's function given as exponentials
// φ(s) = b0 + Σ b_i e^{-β_i s} (C(p̄) = b0 + Σ b_i p̄/(p̄ + β_i)): the Jones operator with
// one lag state per term in place of Jones' two. Throws InvalidInput for U <= 0 or a bad sum.
AeroOperator wagner_operator(const Structure& s, const ExponentialSum& wagner, double speed);

// First-order piston theory (Δp = 2 ρ a∞ w local), quasi-steady: no lags.
AeroOperator piston_operator(const Structure& s, double mach, double speed);

// Generalised force per unit q at s = j omega of indicial functions given by their
// transfers T = p̄ L{φ}(p̄) at p̄ = j omega b / U, in the order c, cM, cq, cMq.
Eigen::Matrix2cd indicial_force(const Structure& s, double speed, double omega,
                                const std::array<std::complex<double>, 4>& transfers);

// Exact Theodorsen generalised force per unit q at s = j omega (omega >= 0), for
// the k and p-k methods: the same operator as the Jones model with C(k) exact.
Eigen::Matrix2cd theodorsen_force(const Structure& s, double speed, double omega);

}  // namespace ase
