// The beam finite elements (ase/beam.hpp) against closed forms and an exact solution of
// the beam's differential equations: uniform cantilever bending β_n L and torsion
// (2n-1)π/2 with the convergence order of each element, the bending–torsion coupled
// cantilever against the exact transfer matrix of its ODEs, the rigid fin on its pivot.
#include <gtest/gtest.h>

#include <unsupported/Eigen/MatrixFunctions>

#include <algorithm>
#include <cmath>
#include <vector>

#include "ase/beam.hpp"
#include "ase/errors.hpp"

namespace {

using ase::BeamData;
using ase::BeamRoot;
using ase::BeamStation;

// The Goland wing's section (Goland 1945): span 6.096 m, chord 1.8288 m, elastic axis at
// 33 % and centre of mass at 43 % of the chord.
BeamStation goland(double cg = 0.43) {
    BeamStation s;
    s.chord = 1.8288;
    s.elastic_axis = 0.33;
    s.cg = cg;
    s.mass_per_length = 35.71;
    s.inertia_per_length = 8.64;
    s.EI = 9.77e6;
    s.GJ = 0.987e6;
    return s;
}

BeamData cantilever(const BeamStation& s, int elements) {
    BeamData b;
    b.span = 6.096;
    b.stations = {s};
    b.elements = elements;
    return b;
}

// Closed forms of the uncoupled uniform cantilever (cg on the elastic axis).
constexpr double kBetaL[] = {1.8751040687, 4.6940911330, 7.8547574382, 10.9955407349};

double bending(const BeamData& b, int n) {
    const BeamStation& s = b.stations[0];
    const double bl = kBetaL[n];
    return bl * bl / (b.span * b.span) * std::sqrt(s.EI / s.mass_per_length);
}

double torsion(const BeamData& b, int n) {
    const BeamStation& s = b.stations[0];
    return (2 * n + 1) * M_PI / (2 * b.span) * std::sqrt(s.GJ / s.inertia_per_length);
}

// With the centre of mass on the elastic axis the modes are pure bending (no twist) or
// pure torsion (no deflection): the FE frequencies of one kind, ascending.
std::vector<double> of_kind(const ase::BeamModes& m, bool bending_kind) {
    std::vector<double> out;
    for (Eigen::Index j = 0; j < m.frequency.size(); ++j) {
        double w = 0, phi = 0;
        for (Eigen::Index r = 0; r < m.shapes.rows(); r += 3) {
            w = std::max(w, std::abs(m.shapes(r, j)));
            phi = std::max(phi, std::abs(m.shapes(r + 2, j)));
        }
        if ((w > phi) == bending_kind) out.push_back(m.frequency(j));
    }
    return out;
}

TEST(Beam, UniformCantileverMatchesClosedFormsAndConverges) {
    const BeamStation s = goland(0.33);  // uncoupled: cg on the elastic axis
    std::vector<double> fb[2], ft[2];
    for (int k = 0; k < 2; ++k) {
        const BeamData b = cantilever(s, k == 0 ? 10 : 20);
        const auto m = ase::beam_modes(b, 20);
        fb[k] = of_kind(m, true);
        ft[k] = of_kind(m, false);
        ASSERT_GE(fb[k].size(), 4u);
        ASSERT_GE(ft[k].size(), 3u);
    }
    const BeamData b = cantilever(s, 20);
    for (int n = 0; n < 4; ++n) {
        const double w = bending(b, n);
        const double e10 = fb[0][n] / w - 1, e20 = fb[1][n] / w - 1;
        EXPECT_GT(e20, 0) << "consistent mass bounds from above, mode " << n;
        // Hermite cubics: error O(h^4), halving h divides it by about 16 ...
        EXPECT_GT(e10 / e20, 13.0) << "bending mode " << n;
        EXPECT_LT(e10 / e20, 17.0) << "bending mode " << n;
        // ... so Richardson's extrapolation of the two meshes is far closer than either.
        const double richardson = (16 * fb[1][n] - fb[0][n]) / 15;
        EXPECT_LT(std::abs(richardson / w - 1), 0.1 * e20) << "bending mode " << n;
    }
    for (int n = 0; n < 3; ++n) {
        const double w = torsion(b, n);
        const double e10 = ft[0][n] / w - 1, e20 = ft[1][n] / w - 1;
        EXPECT_GT(e20, 0) << n;
        // Linear elements: O(h^2), a ratio near 4.
        EXPECT_GT(e10 / e20, 3.5) << "torsion mode " << n;
        EXPECT_LT(e10 / e20, 4.5) << "torsion mode " << n;
    }
}

TEST(Beam, TorsionElementsGiveTheirExactDiscreteFrequencies) {
    // Uncoupled twist on linear elements with consistent mass: the discrete modes are
    // sin(k y_j) with the continuum's k = (2n-1)π/(2L) (they meet both end conditions),
    // so the FE frequency is exactly ω sqrt(6 (1 - cos θ) / (θ² (2 + cos θ))), θ = k h.
    const BeamData b = cantilever(goland(0.33), 20);
    const auto m = ase::beam_modes(b, 12);
    const double h = b.span / b.elements;
    for (int n = 0; n < 3; ++n) {
        const double w = torsion(b, n), th = (2 * n + 1) * M_PI / (2 * b.span) * h;
        const double discrete = w * std::sqrt(6 * (1 - std::cos(th)) / (th * th * (2 + std::cos(th))));
        EXPECT_NEAR(of_kind(m, false).at(n) / discrete, 1.0, 1e-10) << "torsion mode " << n;
    }
}

// The exact frequency equation of the uniform coupled cantilever: the ODEs
//   EI w'''' = ω² (m w + S φ),  GJ φ'' = -ω² (S w + I φ)
// as y' = A(ω) y, y = (w, w', w'', w''', φ, φ'); clamped root y0 = y1 = y4 = 0, free tip
// w'' = w''' = φ' = 0: det of rows (2, 3, 5) × columns (2, 3, 5) of exp(A L).
double frequency_determinant(const BeamData& b, double w) {
    const BeamStation& s = b.stations[0];
    const double S = s.mass_per_length * (s.cg - s.elastic_axis) * s.chord, w2 = w * w;
    Eigen::Matrix<double, 6, 6> A = Eigen::Matrix<double, 6, 6>::Zero();
    A(0, 1) = A(1, 2) = A(2, 3) = A(4, 5) = 1;
    A(3, 0) = w2 * s.mass_per_length / s.EI;
    A(3, 4) = w2 * S / s.EI;
    A(5, 0) = -w2 * S / s.GJ;
    A(5, 4) = -w2 * s.inertia_per_length / s.GJ;
    const Eigen::Matrix<double, 6, 6> P = (A * b.span).exp();
    const int idx[3] = {2, 3, 5};
    Eigen::Matrix3d D;
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) D(i, j) = P(idx[i], idx[j]);
    return D.determinant();
}

double exact_root_near(const BeamData& b, double w0) {
    // A sign change of the determinant within ±2 % of the FE frequency, then bisection.
    double lo = 0.98 * w0, hi = 1.02 * w0;
    double flo = frequency_determinant(b, lo);
    if ((flo > 0) == (frequency_determinant(b, hi) > 0)) return NAN;
    for (int it = 0; it < 200 && hi - lo > 1e-13 * w0; ++it) {
        const double mid = 0.5 * (lo + hi), fm = frequency_determinant(b, mid);
        if ((fm > 0) == (flo > 0)) { lo = mid; flo = fm; } else { hi = mid; }
    }
    return 0.5 * (lo + hi);
}

TEST(Beam, CoupledCantileverMatchesTheExactFrequencyEquation) {
    const BeamData b = cantilever(goland(), 40);
    const auto m = ase::beam_modes(b, 3);
    for (int j = 0; j < 3; ++j) {
        const double exact = exact_root_near(b, m.frequency(j));
        ASSERT_TRUE(std::isfinite(exact)) << "no exact root near mode " << j;
        // Linear twist elements: O(h^2) on the torsion-dominated modes, 40 elements.
        EXPECT_NEAR(m.frequency(j) / exact, 1.0, 1e-3) << "mode " << j << ": FE "
                                                       << m.frequency(j) << " exact " << exact;
        EXPECT_GE(m.frequency(j), exact * (1 - 1e-12)) << "consistent mass bounds from above";
    }
}

TEST(Beam, ModesAreMassNormalisedAndRootConditionsHold) {
    const BeamData b = cantilever(goland(), 8);
    const auto sys = ase::assemble_beam(b);
    const auto m = ase::beam_modes(b, 4);
    ASSERT_EQ(m.shapes.rows(), 3 * 9);
    EXPECT_EQ(m.shapes.topRows(3).cwiseAbs().maxCoeff(), 0.0);  // clamped root
    // u = T q, so the generalised mass of a nodal shape is q^T M q with q = T^T u.
    const Eigen::MatrixXd q = sys.T.transpose() * m.shapes;
    const Eigen::MatrixXd gm = q.transpose() * sys.M * q;
    EXPECT_LT((gm - Eigen::MatrixXd::Identity(4, 4)).cwiseAbs().maxCoeff(), 1e-10);
}

TEST(Beam, StiffFinOnItsPivotIsTheRigidPitchOscillator) {
    // Rigid rotation θ about the shaft: w = d θ (d = elastic axis aft of the shaft),
    // φ = θ, so I_shaft = L (m d² + 2 S d + I) and ω = sqrt(k_shaft / I_shaft). The FE fin
    // tends to it as its stiffness grows, the error falling as the compliance does.
    const BeamStation s0 = goland();
    const double shaft = 0.25, k_shaft = 5.0e4;
    const double d = (s0.elastic_axis - shaft) * s0.chord;
    const double S = s0.mass_per_length * (s0.cg - s0.elastic_axis) * s0.chord;
    const double I = 6.096 * (s0.mass_per_length * d * d + 2 * S * d + s0.inertia_per_length);
    const double rigid = std::sqrt(k_shaft / I);
    double last = INFINITY;
    for (const double factor : {1e1, 1e2, 1e3}) {
        BeamStation s = s0;
        s.EI *= factor;
        s.GJ *= factor;
        BeamData b = cantilever(s, 10);
        b.root = BeamRoot::Pivot;
        b.shaft = shaft;
        b.k_shaft = k_shaft;
        const auto m = ase::beam_modes(b, 2);
        const double err = std::abs(m.frequency(0) / rigid - 1);
        EXPECT_LE(m.frequency(0), rigid * (1 + 1e-12)) << "flexibility only lowers it";
        EXPECT_LT(err, 0.2 * last) << "factor " << factor;  // ~1/factor
        last = err;
    }
    EXPECT_LT(last, 1e-4);
    BeamData b = cantilever(s0, 10);
    b.root = BeamRoot::Pivot;
    b.shaft = shaft;
    b.k_shaft = 0;
    const auto m = ase::beam_modes(b, 2);
    EXPECT_LT(m.frequency(0), 1e-5 * m.frequency(1));  // a free pivot: the rigid mode
}

TEST(Beam, TaperedPropertiesInterpolateBetweenStations) {
    BeamData b = cantilever(goland(), 4);
    BeamStation tip = goland();
    tip.y = b.span;
    tip.chord = 0.9;
    tip.EI = 1e6;
    b.stations = {goland(), tip};
    const BeamStation mid = ase::beam_station(b, 0.5 * b.span);
    EXPECT_DOUBLE_EQ(mid.chord, 0.5 * (1.8288 + 0.9));
    EXPECT_DOUBLE_EQ(mid.EI, 0.5 * (9.77e6 + 1e6));
    EXPECT_NO_THROW(ase::beam_modes(b, 3));
}

TEST(Beam, BadBeamsAreRefusedNamingTheProperty) {
    auto refused = [](BeamData b, const char* needle) {
        try {
            ase::assemble_beam(b);
            ADD_FAILURE() << "accepted: " << needle;
        } catch (const ase::InvalidInput& e) {
            EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
        }
    };
    BeamData b = cantilever(goland(), 10);
    BeamData x = b;
    x.span = 0;
    refused(x, "beam.span");
    x = b;
    x.elements = 0;
    refused(x, "beam.elements");
    x = b;
    x.stations[0].GJ = NAN;
    refused(x, "GJ");
    x = b;
    x.stations[0].inertia_per_length = 0.5;  // below m d² = 35.71 (0.1 · 1.8288)² = 1.19
    refused(x, "inertia_per_length");
    x = b;
    x.stations = {};
    refused(x, "no section properties");
    x = b;
    BeamStation tip = goland();
    tip.y = 3.0;
    x.stations = {goland(), tip};
    refused(x, "(the tip)");
}

}  // namespace
