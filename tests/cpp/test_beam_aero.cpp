// The engine on n structural modes (a [beam] model with strip aerodynamics, docs/beam.md):
// the n-channel δq LFT against the model rebuilt at each q, its derivative against finite
// differences, Newton's root refinement on det(I − δq M(jω)) against Brent's, the strip sum
// against its definition, and what refuses a modal model.
#include <gtest/gtest.h>

#include <cmath>

#include "ase/aeroelastic.hpp"
#include "test_helpers.hpp"
#include "ase/errors.hpp"
#include "ase/flutter.hpp"
#include "ase/lco.hpp"
#include "ase/pk.hpp"
#include "dq_response.hpp"

namespace {

// A uniform cantilever wing with Goland's section, 6 modes, 10 strips, at 100 m/s.
ase::ModelData wing(ase::Regime regime = ase::Regime::Incompressible) {
    return ase_test::goland_beam(regime);
}

TEST(BeamAero, ModalLftClosesToTheModelRebuiltAtEachQ) {
    const ase::AeroelasticModel m(wing());
    const double U = 100.0, q0 = 3000.0;
    const ase::DqLft lft = m.dq_lft(U, q0);
    ASSERT_EQ(lft.channels, 6);
    EXPECT_EQ(lft.P.n_states(), 2 * 6 + 10 * 2);
    EXPECT_EQ(lft.P.inputs.front(), "w_q_eta1");
    EXPECT_EQ(lft.P.outputs.back(), "eta6_dot");
    for (double dq : {-2500.0, 1000.0, 6000.0}) {
        const Eigen::MatrixXd A = m.state_space(U, 2.0 * (q0 + dq) / (U * U)).A;
        EXPECT_LE((lft.closed_a(dq) - A).norm(), 1e-10 * A.norm()) << dq;
    }
    const double h = 1e-2;
    const Eigen::MatrixXd fd = (lft.closed_a(500.0 + h) - lft.closed_a(500.0 - h)) / (2 * h);
    const Eigen::MatrixXd d = lft.closed_a_derivative(500.0);
    EXPECT_LE((fd - d).norm(), 1e-6 * d.norm());
}

TEST(BeamAero, StripSumIsTheProjectionOfEachStripsSectionForce) {
    const ase::AeroelasticModel m(wing());
    ASSERT_NE(m.modal(), nullptr);
    const double U = 120.0, w = 30.0;
    Eigen::MatrixXcd sum = Eigen::MatrixXcd::Zero(6, 6);
    for (const auto& s : m.modal()->strips) {
        const Eigen::MatrixXcd phi = s.phi.cast<std::complex<double>>();
        sum += phi.transpose() * ase::theodorsen_force(s.section, U, w) * phi;
    }
    const Eigen::MatrixXcd Q = m.exact_force(U, w);
    EXPECT_LE((Q - sum).norm(), 1e-12 * sum.norm());
    // The state-space strips (Jones) are within Jones' approximation of it.
    const Eigen::MatrixXcd Qs = m.aero(U).transfer({0.0, w});
    EXPECT_LE((Qs - Q).norm(), 0.03 * Q.norm());
    EXPECT_GT((Qs - Q).norm(), 1e-6 * Q.norm());
}

TEST(BeamAero, NewtonRefinementAgreesWithBrentOnSixChannels) {
    const ase::AeroelasticModel m(wing());
    // Near the wing's flutter speed the first boundary in q is its flutter (oscillatory,
    // where Newton applies), below its divergence near 39 kPa.
    const ase::DqLft lft = m.dq_lft(137.0, 0.0);
    ase::SearchOptions brent, newton;
    brent.tolerance = newton.tolerance = 1e-4;
    newton.algorithm = ase::SearchAlgorithm::Newton;
    const ase::SearchResult a = ase::mu_search(lft, 0.0, 3e4, brent);
    const ase::SearchResult b = ase::mu_search(lft, 0.0, 3e4, newton);
    ASSERT_TRUE(a.upper && b.upper);
    EXPECT_GT(a.upper->frequency_hz, 5.0);
    EXPECT_NEAR(a.upper->q, b.upper->q, 2e-4);
    EXPECT_EQ(a.upper->mode, "mode 2");
    // Newton on det(I − δq M(jω)) with six channels (Jacobi's formula for the derivatives),
    // started 2 % off, lands on Brent's root.
    ase::detail::DqChannelResponse M(lft.P, lft.channels);
    const auto root = ase::detail::newton_dq_root(M, 1.02 * a.upper->q,
                                                  2 * M_PI * a.upper->frequency_hz * 0.98, 0.0,
                                                  3e4, 1e-9);
    ASSERT_TRUE(root);
    EXPECT_NEAR(root->delta, a.upper->q, 1e-3);
    EXPECT_NEAR(root->omega, 2 * M_PI * a.upper->frequency_hz, 1e-4);
}

TEST(BeamAero, TypicalSectionAnalysesRefuseAModalModel) {
    const ase::AeroelasticModel m(wing());
    EXPECT_FALSE(m.typical_section());
    EXPECT_THROW(m.with_pitch_stiffness(10.0), ase::InvalidInput);
    EXPECT_THROW(ase::DescribingFunctionLco(m, 100.0, 1000.0), ase::InvalidInput);
}

// The real-μ sweep on the six δq channels (δq I6): the smallest positive destabilising δq
// where an eigenvalue of M(jω) is real is the μ-method search's first boundary, flutter
// below the divergence, at its frequency.
TEST(BeamAero, RealMuSweepOnSixChannelsIsTheMuSearchsBoundary) {
    const ase::AeroelasticModel m(wing());
    const ase::DqLft lft = m.dq_lft(137.0, 0.0);
    ASSERT_EQ(lft.channels, 6);
    ase::SearchOptions o;
    o.tolerance = 1e-4;
    const ase::SearchResult mu = ase::mu_search(lft, 0.0, 3e4, o);
    ASSERT_TRUE(mu.upper);
    std::vector<double> w(600);
    for (std::size_t k = 0; k < w.size(); ++k) w[k] = 1.0 + 0.5 * static_cast<double>(k);
    const ase::RealMuPeaks peaks = ase::real_mu_peaks(lft, w);
    ASSERT_TRUE(peaks.positive);
    EXPECT_NEAR(peaks.positive->delta_q, mu.upper->q, 1e-6 * mu.upper->q + 2e-4);
    EXPECT_NEAR(peaks.positive->omega, 2 * M_PI * mu.upper->frequency_hz,
                1e-6 * peaks.positive->omega);
    EXPECT_NEAR(peaks.positive->mu, 1.0 / peaks.positive->delta_q, 1e-15);
}

// The k method at fixed speed on six degrees of freedom: where a root q(ω) of the
// flutter determinant is real, p = iω solves the p-k equations at that q, so its first
// boundary above the start is the p-k search's (at fixed U, q varied), at its frequency.
TEST(BeamAero, KMethodAtFixedSpeedOnSixModesIsThePkBoundary) {
    const ase::AeroelasticModel m(wing());
    ase::SearchOptions o;
    o.tolerance = 1e-3;
    const double U = 137.0;
    const ase::SearchResult k = ase::k_flutter(m, false, U, 100.0, 100.0, 3e4, o);
    const ase::SearchResult pk = ase::pk_flutter(m, false, U, 100.0, 100.0, 3e4, o);
    ASSERT_TRUE(k.upper);
    ASSERT_TRUE(pk.upper);
    EXPECT_GT(k.upper->frequency_hz, 5.0);  // flutter, not the divergence
    EXPECT_NEAR(k.upper->q, pk.upper->q, 0.01);
    EXPECT_NEAR(k.upper->frequency_hz, pk.upper->frequency_hz, 1e-5 * pk.upper->frequency_hz);
    EXPECT_FALSE(k.unstable_at_start);
}

TEST(BeamAero, CompressibleStripsNeedOneElasticAxis) {
    ase::ModelData d = wing(ase::Regime::Compressible);
    d.flight.by_altitude = true;
    d.flight.altitude = 0.0;
    d.flight.mach = 0.5;
    d.aero.indicial = "generic-subsonic";
    const ase::AeroelasticModel uniform(d);
    EXPECT_GT(uniform.dq_lft(uniform.data().flight.resolved_speed(), 0.0).P.n_states(), 12);
    ase::BeamStation tip = d.beam->beam.stations.front();
    tip.y = d.beam->beam.span;
    tip.elastic_axis = 0.4;
    tip.cg = 0.45;
    d.beam->beam.stations.push_back(tip);
    EXPECT_THROW(ase::AeroelasticModel{d}, ase::InvalidInput);
}

}  // namespace
