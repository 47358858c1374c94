#include "ase/aeroelastic.hpp"

#include <array>
#include <cmath>
#include <complex>

#include "ase/errors.hpp"

namespace ase {
namespace {

constexpr Eigen::Index kDelta = 2;  // size of the δq I2 block

// (I - δq D11)^-1; δq times it is the gain of the closed δq channel.
Eigen::Matrix2d delta_gain(const Eigen::Matrix2d& D11, double dq) {
    const Eigen::Matrix2d X = Eigen::Matrix2d::Identity() - dq * D11;
    if (std::abs(X.determinant()) < 1e-12)
        throw NumericalError("δq LFT is ill-posed at δq = " + std::to_string(dq) +
                             " Pa (I - δq D11 singular)");
    return X.inverse();
}

}  // namespace

Eigen::MatrixXd DqLft::closed_a(double dq) const {
    const auto n = P.n_states();
    const Eigen::Matrix2d D11 = P.D.topLeftCorner(kDelta, kDelta);
    return P.A + P.B.leftCols(kDelta) * (dq * delta_gain(D11, dq)) * P.C.topRows(kDelta).leftCols(n);
}

Eigen::MatrixXd DqLft::closed_a_derivative(double dq) const {
    const Eigen::Matrix2d D11 = P.D.topLeftCorner(kDelta, kDelta);
    const Eigen::Matrix2d inv = delta_gain(D11, dq);
    return P.B.leftCols(kDelta) * (inv * inv) * P.C.topRows(kDelta);
}

StateSpace DqLft::close(double dq) const {
    const auto m = P.n_inputs() - kDelta, p = P.n_outputs() - kDelta;
    const Eigen::Matrix2d D11 = P.D.topLeftCorner(kDelta, kDelta);
    const Eigen::MatrixXd Phi = dq * delta_gain(D11, dq);
    const Eigen::MatrixXd B1 = P.B.leftCols(kDelta), B2 = P.B.rightCols(m);
    const Eigen::MatrixXd C1 = P.C.topRows(kDelta), C2 = P.C.bottomRows(p);
    const Eigen::MatrixXd D12 = P.D.topRightCorner(kDelta, m), D21 = P.D.bottomLeftCorner(p, kDelta);
    const Eigen::MatrixXd D22 = P.D.bottomRightCorner(p, m);
    StateSpace s;
    s.A = P.A + B1 * Phi * C1;
    s.B = B2 + B1 * Phi * D12;
    s.C = C2 + D21 * Phi * C1;
    s.D = D22 + D21 * Phi * D12;
    s.states = P.states;
    s.inputs.assign(P.inputs.begin() + kDelta, P.inputs.end());
    s.outputs.assign(P.outputs.begin() + kDelta, P.outputs.end());
    return s;
}

namespace {

double aero_mach(const ModelData& d) {
    if (d.regime != Regime::Compressible && d.regime != Regime::Piston) return 0.0;
    if (!d.flight.by_altitude)
        throw InvalidInput(d.source + ": regime " + to_string(d.regime) +
                           " has Mach-dependent aerodynamics: give [flight] altitude and mach, "
                           "not speed and density");
    return d.flight.mach;
}

std::array<std::complex<double>, 4> transfers(const IndicialSet& set, std::complex<double> p) {
    return {set.c.transfer(p), set.cM.transfer(p), set.cq.transfer(p), set.cMq.transfer(p)};
}

}  // namespace

AeroelasticModel::AeroelasticModel(ModelData data) : data_(std::move(data)) {
    data_.validate();
    selection_ = std::make_shared<const AeroSelection>(select_aero(data_, aero_mach(data_)));
}

AeroelasticModel AeroelasticModel::with_pitch_stiffness(double k_alpha) const {
    AeroelasticModel m(*this);
    m.data_.structure.k_alpha = k_alpha;
    m.data_.validate();
    return m;
}

Eigen::Matrix2cd AeroelasticModel::exact_force(double U, double omega) const {
    require(std::isfinite(U) && U > 0, "speed [m/s]", U, "> 0");
    require(std::isfinite(omega) && omega >= 0, "omega [rad/s]", omega, ">= 0");
    const AeroSelection& sel = *selection_;
    if (sel.regime == Regime::Piston) return aero(U).transfer({0.0, omega});
    if (!sel.indicial()) return theodorsen_force(structure(), U, omega);
    const std::complex<double> p_bar(0.0, omega * structure().b / U);
    if (sel.supersonic) {
        const SupersonicIndicial& x = *sel.supersonic;
        return indicial_force(structure(), U, omega,
                              {x.transfer(IndicialFunction::c, p_bar),
                               x.transfer(IndicialFunction::cM, p_bar),
                               x.transfer(IndicialFunction::cq, p_bar),
                               x.transfer(IndicialFunction::cMq, p_bar)});
    }
    return indicial_force(structure(), U, omega, transfers(sel.exact, p_bar));
}

Eigen::Matrix2d AeroelasticModel::mass() const {
    const Structure& s = structure();
    Eigen::Matrix2d M;
    M << s.plunge_mass, s.static_moment(), s.static_moment(), s.I_alpha;
    return M;
}

Eigen::Matrix2d AeroelasticModel::damping() const {
    return Eigen::Vector2d(structure().c_h, structure().c_alpha).asDiagonal();
}

Eigen::Matrix2d AeroelasticModel::stiffness() const {
    return Eigen::Vector2d(structure().k_h, structure().k_alpha).asDiagonal();
}

AeroOperator AeroelasticModel::aero(double speed) const {
    switch (data_.regime) {
        case Regime::Compressible:
            return indicial_operator(structure(), selection_->state_space, speed);
        case Regime::Piston:
            return piston_operator(structure(), selection_->mach, speed);
        case Regime::Incompressible:
            if (selection_->wagner) return wagner_operator(structure(), *selection_->wagner, speed);
            [[fallthrough]];
        default:
            return aero_operator(structure(), data_.regime, speed);
    }
}

DqLft AeroelasticModel::dq_lft(double U, double q0) const {
    require(std::isfinite(U) && U > 0, "speed [m/s]", U, "> 0");
    require(std::isfinite(q0), "q0 [Pa]", q0, "finite");
    const AeroOperator op = aero(U);
    const auto na = op.n_lags(), n = 4 + na;

    // Accelerations: x'' = Minv (-Ct x' - Kt x + q0 Eq xa + w_q + f_ext).
    const Eigen::Matrix2d Mt = mass() + q0 * op.Mq;
    if (std::abs(Mt.determinant()) <= 1e-12 * mass().determinant())
        throw NumericalError("total mass matrix M + q0 Mq is singular at q0 = " +
                             std::to_string(q0) + " Pa");
    const Eigen::Matrix2d Minv = Mt.inverse();
    const Eigen::Matrix2d Ct = damping() + q0 * op.Cq, Kt = stiffness() + q0 * op.Kq;

    Eigen::MatrixXd acc(2, n);  // acceleration rows of A
    acc << -Minv * Kt, -Minv * Ct, q0 * Minv * op.Eq;

    DqLft lft;
    lft.speed = U;
    lft.q0 = q0;
    lft.structural_mass = mass();
    StateSpace& P = lft.P;
    P.A = Eigen::MatrixXd::Zero(n, n);
    P.A.block(0, 2, 2, 2).setIdentity();
    P.A.middleRows(2, 2) = acc;
    if (na > 0) {
        P.A.block(4, 0, na, 2) = op.Ba * op.Wx;
        P.A.block(4, 2, na, 2) = op.Ba * op.Wv;
        P.A.block(4, 4, na, na) = op.Aa;
    }
    // Inputs [w_q (2), F_ext, M_ext] all enter as generalised forces.
    P.B = Eigen::MatrixXd::Zero(n, 4);
    P.B.block(2, 0, 2, 2) = Minv;
    P.B.block(2, 2, 2, 2) = Minv;
    // z_q = -Mq x'' - Cq x' - Kq x + Eq xa; x'' carries the w_q feedthrough.
    P.C = Eigen::MatrixXd::Zero(6, n);
    Eigen::MatrixXd direct(2, n);
    direct << -op.Kq, -op.Cq, op.Eq;
    P.C.topRows(2) = direct - op.Mq * acc;
    P.C.bottomRows(4).leftCols(4).setIdentity();
    P.D = Eigen::MatrixXd::Zero(6, 4);
    P.D.block(0, 0, 2, 2) = -op.Mq * Minv;
    P.D.block(0, 2, 2, 2) = -op.Mq * Minv;
    P.states = {"h", "alpha", "h_dot", "alpha_dot"};
    P.states.insert(P.states.end(), op.lag_names.begin(), op.lag_names.end());
    P.inputs = {"w_q_h", "w_q_alpha", "F_ext", "M_ext"};
    P.outputs = {"z_q_h", "z_q_alpha", "h", "alpha", "h_dot", "alpha_dot"};
    return lft;
}

StateSpace AeroelasticModel::state_space(double U, double rho) const {
    require(std::isfinite(U) && U > 0, "speed [m/s]", U, "> 0");
    require(std::isfinite(rho) && rho >= 0, "density [kg/m^3]", rho, ">= 0");
    return dq_lft(U, 0.5 * rho * U * U).close(0.0);
}

}  // namespace ase
