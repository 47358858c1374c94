// Theodorsen's function (exact and Jones), and the aerodynamic operators of
// each regime against Theodorsen's lift and moment equations written out here.
#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <string>

#include "ase/aero.hpp"
#include "ase/errors.hpp"
#include "ase/model.hpp"
#include "ase/theodorsen.hpp"
#include "test_helpers.hpp"

namespace {

using cd = std::complex<double>;

// Generalised aerodynamic force per unit q, x = [h (down +), alpha (nose up +)],
// force vector [-L, M_ea], from Theodorsen (1935) with the circulatory factor C:
//   L = pi rho b^2 l (h'' + U alpha' - b a alpha'')
//       + 2 pi rho U b l C [h' + U alpha + b (1/2 - a) alpha']
//   M = pi rho b^2 l [b a h'' - U b (1/2 - a) alpha' - b^2 (1/8 + a^2) alpha'']
//       + 2 pi rho U b^2 l (a + 1/2) C [h' + U alpha + b (1/2 - a) alpha']
// at Laplace variable s, with rho = 2/U^2 (unit dynamic pressure).
Eigen::Matrix2cd theodorsen_equations(const ase::Structure& st, double U, cd s, cd C) {
    const double rho = 2.0 / (U * U), a = st.a, b = st.b, l = st.span;
    const double nc = M_PI * rho * b * b * l;
    const double circ = 2.0 * M_PI * rho * U * b * l;
    // Downwash coefficients of h and alpha.
    const cd w_h = s, w_a = U + b * (0.5 - a) * s;
    const cd L_h = nc * s * s + circ * C * w_h;
    const cd L_a = nc * (U * s - b * a * s * s) + circ * C * w_a;
    const cd M_h = nc * b * a * s * s + circ * b * (a + 0.5) * C * w_h;
    const cd M_a = nc * (-U * b * (0.5 - a) * s - b * b * (0.125 + a * a) * s * s) +
                   circ * b * (a + 0.5) * C * w_a;
    Eigen::Matrix2cd Q;
    Q << -L_h, -L_a, M_h, M_a;
    return Q;
}

// Jones' rational approximation written out from the spec's coefficients.
cd jones(cd p) { return 0.5 + (0.10805 * p + 0.006825) / (p * p + 0.3455 * p + 0.01365); }

double max_abs(const Eigen::Matrix2cd& X) { return X.cwiseAbs().maxCoeff(); }

ase::Structure model1_structure() { return ase::load_model(ase_test::model1_path()).structure; }

}  // namespace

// Bisplinghoff, Ashley & Halfman, Aeroelasticity (1955), Table 5-1 (Theodorsen
// 1935, NACA Report 496): C(k) = F + iG to four decimals.
TEST(Theodorsen, MatchesPublishedTable) {
    struct Row {
        double k, F, G;
    };
    for (const Row& r : {Row{0.1, 0.8319, -0.1723}, Row{0.2, 0.7276, -0.1886},
                         Row{0.5, 0.5979, -0.1507}, Row{1.0, 0.5394, -0.1003}}) {
        const cd C = ase::theodorsen(r.k);
        EXPECT_NEAR(C.real(), r.F, 2e-4) << "k = " << r.k;
        EXPECT_NEAR(C.imag(), r.G, 2e-4) << "k = " << r.k;
    }
}

// The engine takes the Bessel functions from POSIX j0/j1/y0/y1 for speed; the standard
// library's cyl_bessel_j/cyl_neumann (an independent implementation) give the same C(k)
// over the reduced frequencies the analyses reach.
TEST(Theodorsen, EqualsTheStandardLibrarysBesselFunctions) {
    int compared = 0;
    for (double lg = -4.0; lg <= 3.0; lg += 0.01) {
        const double k = std::pow(10.0, lg);
        const cd H0(std::cyl_bessel_j(0.0, k), -std::cyl_neumann(0.0, k));
        const cd H1(std::cyl_bessel_j(1.0, k), -std::cyl_neumann(1.0, k));
        const cd C = H1 / (H1 + cd(0.0, 1.0) * H0);
        EXPECT_LE(std::abs(ase::theodorsen(k) - C), 1e-13 * std::abs(C)) << "k = " << k;
        ++compared;
    }
    EXPECT_EQ(compared, 701);
}

TEST(Theodorsen, LimitsAtZeroAndInfinity) {
    EXPECT_EQ(ase::theodorsen(0.0), cd(1.0, 0.0));
    // Continuity at 0: C(k) = 1 - O(k log k).
    EXPECT_NEAR(std::abs(ase::theodorsen(1e-6) - 1.0), 0.0, 1e-4);
    // C -> 1/2 as k -> infinity.
    EXPECT_LT(std::abs(ase::theodorsen(1e4) - 0.5), 1e-3);
    EXPECT_THROW(ase::theodorsen(-0.1), ase::InvalidInput);
}

TEST(Theodorsen, JonesApproximationAtZeroIsOne) {
    EXPECT_NEAR(std::abs(ase::theodorsen_jones(0.0) - 1.0), 0.0, 1e-15);
    EXPECT_NEAR(std::abs(ase::theodorsen_jones(cd(0.0, 1e6)) - 0.5), 0.0, 1e-6);
}

// Jones' approximation is good to about 1.5 % of |C| on the flutter range of k.
TEST(Theodorsen, JonesApproximatesExactOnImaginaryAxis) {
    double worst = 0;
    for (int i = 0; i <= 400; ++i) {
        const double k = 0.01 + (2.0 - 0.01) * i / 400;
        worst = std::max(worst, std::abs(ase::theodorsen_jones(cd(0.0, k)) - ase::theodorsen(k)));
    }
    EXPECT_LT(worst, 0.015);
    EXPECT_GT(worst, 1e-3);  // an approximation, not the exact function
}

// Jones' original form 1 - 0.165 p/(p+0.0455) - 0.335 p/(p+0.3) expands to
// 1/2 + (0.1080075 p + 0.006825)/(p^2 + 0.3455 p + 0.01365); the engine's c1 is
// the rounded 0.10805, so the two differ by exactly (0.10805 - 0.1080075) p / den.
TEST(Theodorsen, JonesMatchesOriginalFormUpToRoundedC1) {
    for (cd p : {cd(0.0, 0.05), cd(0.0, 0.3), cd(0.2, 1.0), cd(-0.01, 0.5), cd(2.0, 0.0)}) {
        const cd original = 1.0 - 0.165 * p / (p + 0.0455) - 0.335 * p / (p + 0.3);
        const cd expected_diff = (0.10805 - 0.1080075) * p / (p * p + 0.3455 * p + 0.01365);
        EXPECT_LT(std::abs(ase::theodorsen_jones(p) - original - expected_diff), 1e-14)
            << "p = " << p;
        EXPECT_LT(std::abs(ase::theodorsen_jones(p) - jones(p)), 1e-15);
    }
}

TEST(AeroOperator, IncompressibleEqualsTheodorsenWithJonesC) {
    const ase::Structure st = model1_structure();
    for (double U : {5.0, 16.86, 40.0}) {
        const ase::AeroOperator op = ase::aero_operator(st, ase::Regime::Incompressible, U);
        EXPECT_EQ(op.n_lags(), 2);
        // On the imaginary axis and off it (the realisation is a rational function of s).
        for (cd s : {cd(0.0, 0.0), cd(0.0, 3.0), cd(0.0, 21.7), cd(0.0, 150.0), cd(-2.0, 10.0),
                     cd(1.5, 30.0)}) {
            const Eigen::Matrix2cd expected = theodorsen_equations(st, U, s, jones(s * st.b / U));
            EXPECT_LE(max_abs(op.transfer(s) - expected), 1e-12 * (1 + max_abs(expected)))
                << "U = " << U << ", s = " << s;
        }
    }
}

TEST(AeroOperator, QuasiSteadyEqualsTheodorsenWithCOne) {
    const ase::Structure st = ase_test::hodges_pierce_section().structure;
    const double U = 2.0;
    const ase::AeroOperator op = ase::aero_operator(st, ase::Regime::QuasiSteady, U);
    EXPECT_EQ(op.n_lags(), 0);
    for (cd s : {cd(0.0, 0.0), cd(0.0, 0.7), cd(0.3, 2.0)}) {
        const Eigen::Matrix2cd expected = theodorsen_equations(st, U, s, 1.0);
        EXPECT_LE(max_abs(op.transfer(s) - expected), 1e-12 * (1 + max_abs(expected))) << s;
    }
}

TEST(AeroOperator, TheodorsenForceUsesExactC) {
    const ase::Structure st = model1_structure();
    const double U = 16.86;
    for (double w : {0.0, 1.0, 21.7, 80.0}) {
        const double k = w * st.b / U;
        const Eigen::Matrix2cd expected =
            theodorsen_equations(st, U, cd(0.0, w), ase::theodorsen(k));
        EXPECT_LE(max_abs(ase::theodorsen_force(st, U, w) - expected),
                  1e-12 * (1 + max_abs(expected)))
            << "omega = " << w;
    }
    EXPECT_THROW(ase::theodorsen_force(st, U, -1.0), ase::InvalidInput);
    EXPECT_THROW(ase::theodorsen_force(st, 0.0, 1.0), ase::InvalidInput);
}

// Steady strip: L = 2 pi q S (alpha + h'/U), M_ea = b (a + 1/2) L.
TEST(AeroOperator, SteadyLiftAndMoment) {
    const ase::Structure st = model1_structure();
    const double U = 16.86, S = st.area();
    const ase::AeroOperator op = ase::aero_operator(st, ase::Regime::Steady, U);
    EXPECT_EQ(op.n_lags(), 0);
    const Eigen::Matrix2cd Q0 = op.transfer(0.0);
    const double lift_slope = 2.0 * M_PI * S;  // dL/dalpha per unit q
    EXPECT_NEAR(Q0(0, 1).real(), -lift_slope, 1e-12 * lift_slope);
    EXPECT_NEAR(Q0(1, 1).real(), st.b * (st.a + 0.5) * lift_slope, 1e-12 * lift_slope);
    EXPECT_EQ(Q0(0, 0), cd(0.0));
    EXPECT_EQ(Q0(1, 0), cd(0.0));
    EXPECT_LE(Q0.imag().cwiseAbs().maxCoeff(), 0.0);
    // Plunge rate acts as an angle of attack h'/U; no apparent mass.
    const double w = 20.0;
    const Eigen::Matrix2cd Qw = op.transfer(cd(0.0, w));
    EXPECT_LT(std::abs(Qw(0, 0) - cd(0.0, -lift_slope * w / U)), 1e-12 * lift_slope * w / U);
    EXPECT_LT(std::abs(Qw(1, 0) - cd(0.0, st.b * (st.a + 0.5) * lift_slope * w / U)),
              1e-12 * lift_slope * w / U);
    EXPECT_LT((Qw.col(1) - Q0.col(1)).cwiseAbs().maxCoeff(), 1e-12 * lift_slope);
}

// At s = 0 every incompressible regime gives the steady lift (C(0) = 1).
TEST(AeroOperator, AllIncompressibleRegimesAgreeStatically) {
    const ase::Structure st = model1_structure();
    const Eigen::Matrix2cd Qs = ase::aero_operator(st, ase::Regime::Steady, 10.0).transfer(0.0);
    for (ase::Regime r : {ase::Regime::QuasiSteady, ase::Regime::Incompressible})
        EXPECT_LE(max_abs(ase::aero_operator(st, r, 10.0).transfer(0.0) - Qs), 1e-12 * max_abs(Qs))
            << ase::to_string(r);
}

TEST(AeroOperator, NonPositiveSpeedThrows) {
    const ase::Structure st = model1_structure();
    EXPECT_THROW(ase::aero_operator(st, ase::Regime::Incompressible, 0.0), ase::InvalidInput);
    EXPECT_THROW(ase::aero_operator(st, ase::Regime::Steady, -3.0), ase::InvalidInput);
}
