// Mode labels by kinetic-energy fractions (modal_decomposition with the mass matrix),
// checked against the real generalised eigenproblem K phi = omega^2 M phi solved here.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>
#include <cmath>
#include <string>
#include <vector>

#include "ase/aeroelastic.hpp"
#include "ase/model.hpp"
#include "ase/modes.hpp"

namespace {

using namespace ase;

// Undamped 2-DOF (h, alpha) first-order system for M q'' + K q = 0.
Eigen::MatrixXd undamped(const Eigen::Matrix2d& M, const Eigen::Matrix2d& K) {
    Eigen::MatrixXd A = Eigen::MatrixXd::Zero(4, 4);
    A.topRightCorner(2, 2).setIdentity();
    A.bottomLeftCorner(2, 2) = -M.inverse() * K;
    return A;
}

// "plunge" or "pitch" of the mode of frequency omega [rad/s] from the real mode shape.
std::string energy_label(const Eigen::Matrix2d& M, const Eigen::Matrix2d& K, double omega) {
    Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::Matrix2d> es(K, M);
    Eigen::Index k = 0;
    for (Eigen::Index i = 1; i < 2; ++i)
        if (std::abs(std::sqrt(es.eigenvalues()[i]) - omega) <
            std::abs(std::sqrt(es.eigenvalues()[k]) - omega))
            k = i;
    const Eigen::Vector2d phi = es.eigenvectors().col(k);
    const Eigen::Vector2d Mphi = M * phi;
    return phi[0] * Mphi[0] >= phi[1] * Mphi[1] ? "plunge" : "pitch";
}

TEST(Modes, StructuralLabelsFollowKineticEnergyFractions) {
    const std::vector<std::string> names{"h", "alpha", "h_dot", "alpha_dot"};
    // Model 1's mass matrix; strongly coupled stiffnesses so the labels are not obvious.
    Eigen::Matrix2d M;
    M << 28.7, 0.73725, 0.73725, 0.098;
    int checked = 0;
    for (double k_alpha : {20.0, 55.2, 150.0, 400.0}) {
        Eigen::Matrix2d K;
        K << 10000.0, 0.0, 0.0, k_alpha;
        const ModalDecomposition md = modal_decomposition(undamped(M, K), names, M);
        for (Eigen::Index i = 0; i < 4; ++i) {
            if (md.eigenvalues[i].imag() <= 0) continue;
            EXPECT_EQ(md.labels[i], energy_label(M, K, md.eigenvalues[i].imag()))
                << "k_alpha " << k_alpha << ", omega " << md.eigenvalues[i].imag();
            ++checked;
        }
    }
    EXPECT_EQ(checked, 8);
}

// critical_mode (eigenvalues + inverse iteration) against the whole decomposition's
// critical eigenvalue and label, on Models 1-3 over q from far below to far above
// flutter: every state group (structure, lags, static and oscillatory roots) occurs.
TEST(Modes, CriticalModeMatchesFullDecomposition) {
    int checked = 0;
    for (const char* name : {"model1", "model2", "model3"}) {
        ModelData d = load_model(std::string(ASE_DATA_DIR) + "/models/" + name + ".toml");
        d.aero.data_dir = std::string(ASE_DATA_DIR) + "/aero";
        const AeroelasticModel m(d);
        const double U = d.flight.resolved_speed();
        for (double q : {0.0, 100.0, 1000.0, 5000.0, 20000.0, 67000.0, 150000.0}) {
            const StateSpace ss = m.state_space(U, 2.0 * q / (U * U));
            const ModalDecomposition md = modal_decomposition(ss.A, ss.states, m.mass());
            const Eigen::Index k = critical_index(md.eigenvalues);
            const CriticalMode cm = critical_mode(ss.A, ss.states, m.mass());
            EXPECT_EQ(cm.eigenvalue, md.eigenvalues[k]) << name << " q " << q;
            EXPECT_EQ(cm.label, md.labels[k]) << name << " q " << q;
            ++checked;
        }
    }
    EXPECT_EQ(checked, 21);
}

// A lightly damped mode (−0.01 ± 15j 1/s) beside fast poles (−1e5 … −3e5 1/s), coupled
// by an exact similarity T A T⁻¹ (T dense, well conditioned) and seen in coordinates
// scaled by 1e-6 … 1e6, as a closed loop's controller states are: the eigenvalues are
// known exactly, and the balanced solve recovers the slow real part to 1e-8 1/s (Eigen's
// solver on B itself: off by 1.4e-6, measured).
TEST(Modes, BalancedEigenvaluesOfABadlyScaledLoop) {
    Eigen::MatrixXd A = Eigen::MatrixXd::Zero(5, 5);
    A.topLeftCorner(2, 2) << -0.01, 15.0, -15.0, -0.01;
    A(2, 2) = -1e5;
    A(3, 3) = -2e5;
    A(4, 4) = -3e5;
    Eigen::MatrixXd T(5, 5);
    for (int r = 0; r < 5; ++r)
        for (int c = 0; c < 5; ++c) T(r, c) = r == c ? 2.0 : ((r + 2 * c) % 3 == 0 ? 0.5 : -0.3);
    const Eigen::VectorXd s = (Eigen::VectorXd(5) << 1e6, 1.0, 1e-6, 1e3, 1e-3).finished();
    const Eigen::MatrixXd B =
        s.asDiagonal() * T * A * T.inverse() * s.cwiseInverse().asDiagonal();
    ASSERT_GT(B.cwiseAbs().maxCoeff(), 1e15);
    EXPECT_NEAR(max_real_part(B), -0.01, 1e-8);
    const Eigen::VectorXcd ev = eigenvalues(B);
    const Eigen::Index k = critical_index(ev);
    EXPECT_NEAR(std::abs(ev[k].imag()), 15.0, 1e-8);
}

}  // namespace
