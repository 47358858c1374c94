// Compressible AE models: indicial state space, aero selection by Mach, exact
// frequency-domain checks, piston theory and match points.
#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <string>

#include "ase/aero.hpp"
#include "ase/aeroelastic.hpp"
#include "ase/atmosphere.hpp"
#include "ase/errors.hpp"
#include "ase/flutter.hpp"
#include "ase/match_point.hpp"
#include "ase/pk.hpp"
#include "ase/theodorsen.hpp"
#include "test_helpers.hpp"

using namespace ase;
using cd = std::complex<double>;

namespace {

ModelData model_file(const std::string& name) {
    return load_model(std::string(ASE_DATA_DIR) + "/models/" + name + ".toml");
}

ModelData at_mach(ModelData d, double mach, double altitude = 0.0) {
    d.flight.by_altitude = true;
    d.flight.mach = mach;
    d.flight.altitude = altitude;
    d.aero.data_dir = std::string(ASE_DATA_DIR) + "/aero";
    return d;
}

// Wagner's function equivalent to R. T. Jones' C(p̄) (partial fractions of
// ½ + (c1 p̄ + c2)/(p̄² + c3 p̄ + c4)): C(p̄) = b0 + Σ b_i p̄/(p̄ + β_i).
ExponentialSum jones_wagner() {
    using J = JonesCoefficients;
    const double disc = std::sqrt(J::c3 * J::c3 - 4 * J::c4);
    const double b1 = 0.5 * (J::c3 - disc), b2 = 0.5 * (J::c3 + disc);
    const double r1 = (J::c2 - J::c1 * b1) / (b2 - b1), r2 = (J::c2 - J::c1 * b2) / (b1 - b2);
    ExponentialSum w;
    w.b0 = 0.5 + J::c2 / J::c4;
    w.b = {-r1 / b1, -r2 / b2};
    w.beta = {b1, b2};
    return w;
}

double max_rel(const Eigen::Matrix2cd& x, const Eigen::Matrix2cd& ref) {
    return (x - ref).cwiseAbs().maxCoeff() / ref.cwiseAbs().maxCoeff();
}

}  // namespace

TEST(Compressible, IncompressibleLimitOfIndicialFormMatchesJones) {
    // Mazelsky-notation set of incompressible flow: Wagner lift at the 3/4 chord, the
    // non-circulatory pitch damping φ'_cMq = -1/16 (spec: -1/(16β), β = 1). What the
    // exponentials cannot carry is the impulsive (δ-function) part: apparent mass and
    // the lift π ρ b² U α̇ acting at mid-chord. Adding exactly those must give the Jones
    // model to rounding, for any EA position.
    for (double a : {-0.6, -0.2, 0.0, 0.4}) {
        Structure s = model_file("model1").structure;
        s.a = a;
        IndicialSet primed;
        primed.c = jones_wagner();
        primed.cMq.b0 = -1.0 / 16.0;
        const IndicialSet ea = mazelsky_to_elastic_axis(primed, a);
        const double U = 25.0, b = s.b, l = s.span;
        const AeroOperator ind = indicial_operator(s, ea, U);
        const AeroOperator jones = aero_operator(s, Regime::Incompressible, U);
        Eigen::Matrix2d C_rem;  // per unit q: lift 2π b² l/U α̇ at mid-chord
        C_rem << 0.0, 2 * M_PI * b * b * l / U, 0.0, -2 * M_PI * b * b * b * l * a / U;
        for (double k : {0.01, 0.05, 0.1, 0.3, 1.0, 3.0}) {
            const cd p(0.0, k * U / b);
            const Eigen::Matrix2cd expected = jones.transfer(p);
            const Eigen::Matrix2cd got =
                ind.transfer(p) - jones.Mq.cast<cd>() * (p * p) - C_rem.cast<cd>() * p;
            EXPECT_LT(max_rel(got, expected), 1e-12) << "a = " << a << ", k = " << k;
        }
    }
}

TEST(Compressible, IndicialStateSpaceRealisesTheExponentialTransfers) {
    // The lag-state realisation against the closed-form transfer of the same sums.
    AeroelasticModel m(at_mach(model_file("model2"), 0.6, 800.0));
    const AeroSelection& sel = m.aero_selection();
    ASSERT_EQ(sel.source, "mazelsky-drischler");
    const double U = m.data().flight.resolved_speed();
    const AeroOperator op = m.aero(U);
    for (double w : {1.0, 10.0, 60.0, 300.0}) {
        const Eigen::Matrix2cd Q = op.transfer(cd(0.0, w));
        EXPECT_LT(max_rel(Q, m.exact_force(U, w)), 1e-12) << "omega = " << w;
    }
}

TEST(Compressible, DqLftClosureEqualsRebuiltModel) {
    for (double mach : {0.5, 0.3, 1.2}) {
        AeroelasticModel m(at_mach(model_file("model3"), mach));
        const double U = m.data().flight.resolved_speed(), q0 = m.data().flight.dynamic_pressure();
        const DqLft lft = m.dq_lft(U, q0);
        for (double dq : {-0.3 * q0, 0.5 * q0}) {
            const Eigen::MatrixXd closed = lft.closed_a(dq);
            const Eigen::MatrixXd rebuilt = m.dq_lft(U, q0 + dq).close(0.0).A;
            EXPECT_LT((closed - rebuilt).norm(), 1e-9 * rebuilt.norm()) << "M " << mach;
        }
    }
}

TEST(Compressible, AutoSelectionFollowsTheMach) {
    const ModelData d = model_file("model3");
    EXPECT_EQ(AeroelasticModel(at_mach(d, 0.5)).aero_selection().source, "mazelsky-drischler");
    EXPECT_EQ(AeroelasticModel(at_mach(d, 0.7)).aero_selection().source, "mazelsky-drischler");
    EXPECT_EQ(AeroelasticModel(at_mach(d, 0.3)).aero_selection().source, "generic-subsonic");
    EXPECT_EQ(AeroelasticModel(at_mach(d, 0.8)).aero_selection().source, "generic-subsonic");
    EXPECT_EQ(AeroelasticModel(at_mach(d, 1.2)).aero_selection().source, "supersonic-linear");
    for (double transonic : {0.85, 1.0, 1.19})
        EXPECT_THROW(AeroelasticModel(at_mach(d, transonic)), InvalidInput) << transonic;
}

TEST(Compressible, ExplicitAeroModelOutsideItsRangeIsRefused) {
    ModelData d = at_mach(model_file("model2"), 0.55);
    d.aero.indicial = "mazelsky-drischler";
    EXPECT_THROW(AeroelasticModel{d}, InvalidInput);
    d = at_mach(model_file("model2"), 0.7);
    d.aero.indicial = "supersonic-linear";
    EXPECT_THROW(AeroelasticModel{d}, InvalidInput);
    d = at_mach(model_file("model3"), 1.5);
    d.aero.indicial = "generic-subsonic";
    EXPECT_THROW(AeroelasticModel{d}, InvalidInput);
    d = model_file("model2");
    d.flight.by_altitude = false;
    d.flight.speed = 170.0;
    d.flight.density = 1.1;
    EXPECT_THROW(AeroelasticModel{d}, InvalidInput);  // Mach unknown
}

TEST(Compressible, PublishedM4DefectIsReportedAndCorrectionSelectable) {
    const ModelData d = at_mach(model_file("model2"), 0.5, 800.0);
    const AeroSelection published = AeroelasticModel(d).aero_selection();
    ASSERT_EQ(published.warnings.size(), 1u);
    EXPECT_NE(published.warnings[0].find("phi'_cMq"), std::string::npos);
    ModelData c = d;
    c.aero.corrected_m4 = true;
    EXPECT_TRUE(AeroelasticModel(c).aero_selection().warnings.empty());
    EXPECT_TRUE(AeroelasticModel(at_mach(model_file("model2"), 0.6, 800.0))
                    .aero_selection()
                    .warnings.empty());
}

TEST(Compressible, PistonTheoryWarnsBelowMach16AndIsRefusedSubsonic) {
    ModelData d = at_mach(model_file("model3"), 1.3);
    d.regime = Regime::Piston;
    EXPECT_EQ(AeroelasticModel(d).aero_selection().warnings.size(), 1u);
    d.flight.mach = 2.0;
    EXPECT_TRUE(AeroelasticModel(d).aero_selection().warnings.empty());
    d.flight.mach = 0.7;
    EXPECT_THROW(AeroelasticModel{d}, InvalidInput);
}

TEST(Compressible, PistonTheoryIsTheHighMachLimitOfTheExactTheory) {
    // Generalised forces per unit q: piston theory misses O(1/M²) terms of the exact
    // linearised theory (Ackeret's 4/β vs 4/M), so the relative difference falls like 1/M².
    ModelData d = at_mach(model_file("model3"), 2.0);
    double previous = INFINITY;
    for (double mach : {2.0, 4.0, 8.0}) {
        d.flight.mach = mach;
        d.regime = Regime::Compressible;
        const AeroelasticModel exact(d);
        d.regime = Regime::Piston;
        const AeroelasticModel piston(d);
        const double U = exact.data().flight.resolved_speed();
        double worst = 0.0;
        for (double k : {0.02, 0.1, 0.2})
            worst = std::max(worst, max_rel(piston.exact_force(U, k * U / d.structure.b),
                                            exact.exact_force(U, k * U / d.structure.b)));
        EXPECT_LT(worst, previous) << "M " << mach;
        EXPECT_LT(worst, 1.5 / (mach * mach)) << "M " << mach;
        previous = worst;
    }
}

TEST(Compressible, SupersonicFitConvergesToExactFrequencyDomainPk) {
    // μ-method on the fitted state space vs p-k on the exact linearised functions (at
    // zero damping p-k is exact). The 3-term default misses by a few % at M 1.2 (k ≈
    // 0.12; reported in docs/compressible.md); a 5-term fit must close the gap.
    for (double mach : {1.2, 2.0}) {
        ModelData d = at_mach(model_file("model3"), mach);
        d.aero.fit_terms = 5;
        const AeroelasticModel m(d);
        const double U = m.data().flight.resolved_speed();
        const double q_hi = 2.0e6;
        const SearchResult mu = mu_search(m.dq_lft(U, 0.0), 0.0, q_hi);
        const SearchResult pk = pk_flutter(m, false, U, 1.0, 0.0, q_hi);
        ASSERT_EQ(mu.upper.has_value(), pk.upper.has_value()) << "M " << mach;
        if (!mu.upper) continue;
        EXPECT_NEAR(mu.upper->q, pk.upper->q, 0.01 * pk.upper->q) << "M " << mach;
        EXPECT_NEAR(mu.upper->frequency_hz, pk.upper->frequency_hz,
                    0.01 * pk.upper->frequency_hz)
            << "M " << mach;
    }
}

TEST(Compressible, MatchPointIterationAndRootSolveAgree) {
    const AeroelasticModel m(at_mach(model_file("model2"), 0.6, 800.0));
    const auto it = match_point_iterative(m, 800.0);
    const auto rt = match_point_direct(m);
    ASSERT_TRUE(it && rt);
    EXPECT_NEAR(it->altitude, rt->altitude, 10.0);
    // At the match point the flutter q at U = M a(h) is the atmosphere's q.
    const auto c = flutter_q(m, rt->speed, 10 * rt->q);
    ASSERT_TRUE(c);
    EXPECT_NEAR(c->q, rt->q, 1e-3 * rt->q);
    EXPECT_NEAR(rt->speed, 0.6 * isa(rt->altitude).speed_of_sound, 1e-9 * rt->speed);
}

TEST(Compressible, IncompressibleModelsHaveNoMatchPoint) {
    const AeroelasticModel m(model_file("model1"));
    EXPECT_THROW(match_point_direct(m), InvalidInput);
}

TEST(Compressible, Model3HasSingleDofPitchFlutterAtMach12Only) {
    // Negative aerodynamic pitch damping at low supersonic Mach (EA at 20 %
    // chord) gives pitch flutter at M 1.2; with Model 3's damping none at M 1.5 and 2.0;
    // piston theory (always stabilising in pitch) cannot see it.
    const ModelData d = at_mach(model_file("model3"), 1.2);
    const double q_hi = 10.0 * d.flight.dynamic_pressure();
    const auto first = [&](const ModelData& x) {
        const AeroelasticModel m(x);
        return flutter_q(m, m.data().flight.resolved_speed(), q_hi);
    };
    const auto f12 = first(d);
    ASSERT_TRUE(f12);
    EXPECT_EQ(f12->mode, "pitch");
    ModelData rigid_plunge = d;  // plunge frozen: the instability is pitch alone
    rigid_plunge.structure.k_h *= 1e6;
    const auto sdof = first(rigid_plunge);
    ASSERT_TRUE(sdof);
    EXPECT_EQ(sdof->mode, "pitch");
    for (double mach : {1.5, 2.0}) EXPECT_FALSE(first(at_mach(model_file("model3"), mach)));
    ModelData piston = d;
    piston.regime = Regime::Piston;
    EXPECT_FALSE(first(piston));
}
