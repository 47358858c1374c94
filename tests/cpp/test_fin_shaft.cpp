// The pivoted fin on its shaft (docs/beam.md: The pivoted fin on its shaft) from the C++
// API: the shaft data the ASE plant, the freeplay and the DF LCO read (fin_shaft), against
// closed forms and the modal matrices, and the shaft spring in the plant's outputs.
#include <gtest/gtest.h>

#include <cmath>

#include "ase/aeroelastic.hpp"
#include "ase/ase_plant.hpp"
#include "ase/errors.hpp"
#include "ase/fin_shaft.hpp"
#include "test_helpers.hpp"

namespace {

constexpr double kShaft = 0.25, kShaftStiffness = 2.0e5;  // [-], [N m/rad]

// Goland's section as an all-movable fin on its shaft: uniform, `elements` elements, the
// given number of modes and strips.
ase::ModelData pivoted_fin(int elements, int modes) {
    ase::ModelData d = ase_test::goland_beam();
    d.beam->beam.root = ase::BeamRoot::Pivot;
    d.beam->beam.shaft = kShaft;
    d.beam->beam.k_shaft = kShaftStiffness;
    d.beam->beam.elements = elements;
    d.beam->modes = modes;
    d.beam->strips = elements;
    return d;
}

std::ptrdiff_t index_of(const std::vector<std::string>& names, const std::string& name) {
    for (std::size_t i = 0; i < names.size(); ++i)
        if (names[i] == name) return static_cast<std::ptrdiff_t>(i);
    return -1;
}

}  // namespace

// The rigid rotation θ about the shaft moves the elastic axis by w = d θ and twists every
// section by θ: its inertia about the shaft is L (m d² + 2 S d + I_ea) for a uniform fin.
TEST(FinShaft, RigidPitchInertiaIsTheParallelAxisSum) {
    const ase::ModelData d = pivoted_fin(8, 4);
    const ase::BeamStation& s = d.beam->beam.stations.front();
    const double dist = (s.elastic_axis - kShaft) * s.chord;
    const double S = s.mass_per_length * (s.cg - s.elastic_axis) * s.chord;
    const double closed =
        d.beam->beam.span * (s.mass_per_length * dist * dist + 2 * S * dist + s.inertia_per_length);
    EXPECT_NEAR(ase::rigid_pitch_inertia(d.beam->beam), closed, 1e-10 * closed);
    const ase::AeroelasticModel m(d);
    const ase::FinShaft f = ase::fin_shaft(m, "the test");
    EXPECT_EQ(f.stiffness, kShaftStiffness);
    EXPECT_NEAR(f.inertia, closed, 1e-10 * closed);
}

// ψ is the root pitch per unit modal coordinate: the moment M at the shaft does the work
// ψᵀη M, and the inertia felt there with the rest free is 1/(ψᵀ M⁻¹ ψ) with the model's
// own (modal) mass matrix.
TEST(FinShaft, FreeInertiaIsTheInverseOfTheShaftsMobility) {
    const ase::AeroelasticModel m(pivoted_fin(8, 4));
    const ase::FinShaft f = ase::fin_shaft(m, "the test");
    ASSERT_EQ(f.pitch.size(), 4);
    ASSERT_GT(f.pitch.norm(), 0.0);
    const double mobility = f.pitch.dot(m.mass().ldlt().solve(f.pitch));
    EXPECT_NEAR(f.free_inertia, 1.0 / mobility, 1e-10 / mobility);
    // Fewer than every mode: the fin feels less than its rigid inertia (the modes left out
    // would carry the rest), never more.
    EXPECT_LT(f.free_inertia, f.inertia);
}

// With every mode of the FE model kept, the static rotation under a unit moment at the
// shaft is ψᵀ K⁻¹ ψ in modal coordinates, and exactly 1/k_shaft: the moment passes the
// shaft spring and turns the fin rigidly (the root section rotates with the shaft).
TEST(FinShaft, ShaftFlexibilityWithEveryModeKeptIsOneOverKShaft) {
    const int elements = 4;
    const ase::BeamSystem sys = ase::assemble_beam(pivoted_fin(elements, 1).beam->beam);
    const int all = static_cast<int>(sys.M.rows());
    ASSERT_GT(all, 3 * elements);  // every node's (w, w', φ) but the root's, plus θ
    const ase::AeroelasticModel m(pivoted_fin(elements, all));
    const ase::FinShaft f = ase::fin_shaft(m, "the test");
    ASSERT_EQ(f.pitch.size(), all);
    const double flexibility = f.pitch.dot(m.stiffness().ldlt().solve(f.pitch));
    EXPECT_NEAR(kShaftStiffness * flexibility, 1.0, 1e-8);
    // That static deflection is the rigid rotation θ = 1/k_shaft, whose span-mean plunge
    // of the elastic axis is d θ: hᵀ K⁻¹ ψ = d / k_shaft.
    const ase::BeamStation& s = m.data().beam->beam.stations.front();
    const double dist = (s.elastic_axis - kShaft) * s.chord;
    EXPECT_NEAR(kShaftStiffness * f.plunge.dot(m.stiffness().ldlt().solve(f.pitch)), dist,
                1e-8 * std::abs(dist));
}

// The shaft LFT's spring_torque output is k_shaft (ψᵀη − θ), alpha is ψᵀη: read from its
// C and D by signal name.
TEST(FinShaft, ShaftLftSpringTorqueIsKShaftTimesTheDeflection) {
    const ase::AeroelasticModel m(pivoted_fin(6, 4));
    const ase::FinShaft f = ase::fin_shaft(m, "the test");
    const ase::DqLft lft = ase::shaft_lft(m, 150.0, 5000.0);
    const ase::StateSpace& P = lft.P;
    const auto torque = index_of(P.outputs, "spring_torque");
    const auto alpha = index_of(P.outputs, "alpha");
    const auto theta = index_of(P.inputs, "theta");
    ASSERT_GE(torque, 0);
    ASSERT_GE(alpha, 0);
    ASSERT_GE(theta, 0);
    int found = 0;
    for (int k = 0; k < 4; ++k) {
        const auto eta = index_of(P.states, "eta" + std::to_string(k + 1));
        ASSERT_GE(eta, 0) << k;
        EXPECT_NEAR(P.C(torque, eta), kShaftStiffness * f.pitch(k),
                    1e-12 * kShaftStiffness * f.pitch.cwiseAbs().maxCoeff());
        EXPECT_NEAR(P.C(alpha, eta), f.pitch(k), 1e-12 * f.pitch.cwiseAbs().maxCoeff());
        ++found;
    }
    EXPECT_EQ(found, 4);
    // Only the modal displacements: the rates and aerodynamic lags do not load the spring.
    EXPECT_NEAR(P.C.row(torque).cwiseAbs().sum(),
                kShaftStiffness * f.pitch.cwiseAbs().sum(),
                1e-12 * kShaftStiffness * f.pitch.cwiseAbs().sum());
    EXPECT_EQ(P.D(torque, theta), -kShaftStiffness);
}

TEST(FinShaft, AClampedWingHasNoShaft) {
    const ase::AeroelasticModel m(ase_test::goland_beam());
    try {
        ase::fin_shaft(m, "the freeplay");
        FAIL() << "a clamped beam was given a shaft";
    } catch (const ase::InvalidInput& e) {
        EXPECT_NE(std::string(e.what()).find("the freeplay"), std::string::npos) << e.what();
    }
    EXPECT_THROW(ase::ase_plant(m, 150.0, 5000.0), ase::InvalidInput);
}
