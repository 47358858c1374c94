// ISA 1976 atmosphere: table values, the Model 1 flight point, inverses,
// range checks and physical consistency (hydrostatics, continuity).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>

#include "ase/atmosphere.hpp"
#include "ase/errors.hpp"
#include "ase/model.hpp"
#include "test_helpers.hpp"

namespace {

constexpr double kG0 = 9.80665;  // standard gravity [m/s^2] (ISA 1976)

void expect_rel(double value, double expected, double rel, const std::string& what) {
    EXPECT_LE(std::abs(value - expected), rel * std::abs(expected))
        << what << ": " << value << " vs " << expected;
}

// Runs f, expects ase::InvalidInput whose message contains `needle`.
template <class F>
void expect_invalid(F f, const std::string& needle) {
    try {
        f();
        ADD_FAILURE() << "expected ase::InvalidInput mentioning '" << needle << "'";
    } catch (const ase::InvalidInput& e) {
        EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
}

}  // namespace

// Reference values: U.S. Standard Atmosphere 1976 (NOAA/NASA/USAF) tables.
TEST(Atmosphere, SeaLevelMatchesIsaTable) {
    const ase::AtmosphereState s = ase::isa(0.0);
    expect_rel(s.temperature, 288.15, 1e-6, "T(0)");
    expect_rel(s.pressure, 101325.0, 1e-6, "p(0)");
    expect_rel(s.density, 1.225, 1e-4, "rho(0)");
    EXPECT_NEAR(s.speed_of_sound, 340.294, 5e-4);  // table value to its last digit
    EXPECT_DOUBLE_EQ(s.altitude, 0.0);
}

TEST(Atmosphere, LayerBasesMatchIsaTable) {
    const ase::AtmosphereState t = ase::isa(11000.0);
    expect_rel(t.temperature, 216.65, 1e-6, "T(11 km)");
    expect_rel(t.pressure, 22632.0, 1e-3, "p(11 km)");
    const ase::AtmosphereState s20 = ase::isa(20000.0);
    expect_rel(s20.temperature, 216.65, 1e-6, "T(20 km)");
    expect_rel(s20.pressure, 5474.9, 1e-3, "p(20 km)");
    const ase::AtmosphereState s32 = ase::isa(32000.0);
    expect_rel(s32.temperature, 228.65, 1e-6, "T(32 km)");
    expect_rel(s32.pressure, 868.02, 2e-3, "p(32 km)");
    const ase::AtmosphereState s47 = ase::isa(47000.0);
    expect_rel(s47.temperature, 270.65, 1e-6, "T(47 km)");
    expect_rel(s47.pressure, 110.91, 2e-3, "p(47 km)");
}

// Inside the layers, against the printed table (U.S. Standard Atmosphere 1976, Table I,
// geometric altitude Z, 5 significant figures): the geometric altitude is converted to
// the geopotential altitude the engine takes, H = r0 Z / (r0 + Z), r0 = 6356.766 km.
// Tolerance 1e-4 relative: one unit in the fifth printed digit.
TEST(Atmosphere, InteriorPointsMatchIsaTable) {
    struct Row { double z, T, p, rho, a; };
    const Row rows[] = {{5000.0, 255.676, 5.4048e4, 7.3643e-1, 320.545},
                        {10000.0, 223.252, 2.6500e4, 4.1351e-1, 299.532},
                        {15000.0, 216.650, 1.2111e4, 1.9476e-1, 295.070},
                        {25000.0, 221.552, 2.5492e3, 4.0084e-2, 298.389}};
    constexpr double r0 = 6356766.0;  // [m] (ISA 1976)
    for (const Row& r : rows) {
        const ase::AtmosphereState s = ase::isa(r0 * r.z / (r0 + r.z));
        const std::string at = " at Z = " + std::to_string(r.z) + " m";
        expect_rel(s.temperature, r.T, 1e-4, "T" + at);
        expect_rel(s.pressure, r.p, 1e-4, "p" + at);
        expect_rel(s.density, r.rho, 1e-4, "rho" + at);
        expect_rel(s.speed_of_sound, r.a, 1e-4, "a" + at);
    }
}

// dp/dh = -rho g0 (hydrostatic equilibrium) checked by a central difference:
// an independent route to the layer pressure laws.
TEST(Atmosphere, PressureIsHydrostatic) {
    const double dh = 1.0;
    for (double h : {-30000.0, 500.0, 8000.0, 15000.0, 26000.0, 40000.0}) {
        const double dpdh = (ase::isa(h + dh).pressure - ase::isa(h - dh).pressure) / (2 * dh);
        expect_rel(dpdh, -ase::isa(h).density * kG0, 1e-6, "dp/dh at " + std::to_string(h));
    }
}

TEST(Atmosphere, Model1FlightPointMatchesSpec) {
    const ase::ModelData m = ase::load_model(ase_test::model1_path());
    ASSERT_TRUE(m.flight.by_altitude);
    // Spec values 16.86 m/s, 1.134 kg/m^3, 161.1 Pa, to half a unit of the last digit.
    EXPECT_NEAR(m.flight.resolved_speed(), 16.86, 0.005);
    EXPECT_NEAR(m.flight.resolved_density(), 1.134, 0.0005);
    EXPECT_NEAR(m.flight.dynamic_pressure(), 161.1, 0.05);
    const ase::AtmosphereState s = ase::isa(800.0);
    EXPECT_DOUBLE_EQ(m.flight.resolved_speed(), 0.05 * s.speed_of_sound);
}

TEST(Atmosphere, AltitudeFromDensityRoundTrips) {
    for (double h : {-50000.0, -30000.0, -1000.0, 0.0, 800.0, 5000.0, 10999.0, 11000.0, 15000.0,
                     20000.0, 26000.0, 32000.0, 40000.0, 47000.0})
        EXPECT_NEAR(ase::altitude_from_density(ase::isa(h).density), h, 1e-6) << "h = " << h;
}

TEST(Atmosphere, AltitudeFromPressureRoundTrips) {
    for (double h : {-50000.0, -5000.0, 0.0, 3000.0, 11000.0, 18000.0, 32000.0, 47000.0})
        EXPECT_NEAR(ase::altitude_from_pressure(ase::isa(h).pressure), h, 1e-6) << "h = " << h;
}

TEST(Atmosphere, AltitudeFromQMachRoundTrips) {
    for (double h : {-10000.0, 0.0, 800.0, 9000.0, 21000.0, 45000.0}) {
        for (double mach : {0.05, 0.8, 2.0}) {
            const double q = 0.5 * ase::kGamma * ase::isa(h).pressure * mach * mach;
            EXPECT_NEAR(ase::altitude_from_q_mach(q, mach), h, 1e-6) << "h = " << h;
            // q = gamma/2 p M^2 equals rho U^2 / 2 with U = M a.
            const ase::AtmosphereState s = ase::isa(h);
            const double U = mach * s.speed_of_sound;
            expect_rel(q, 0.5 * s.density * U * U, 1e-12, "q");
        }
    }
}

TEST(Atmosphere, OutOfRangeInputsThrow) {
    expect_invalid([] { ase::isa(ase::kIsaMaxAltitude + 1.0); }, "altitude");
    expect_invalid([] { ase::isa(ase::kIsaMinAltitude - 1.0); }, "altitude");
    expect_invalid([] { ase::isa(std::numeric_limits<double>::quiet_NaN()); }, "altitude");
    const double rho_max = ase::isa(ase::kIsaMinAltitude).density;
    const double rho_min = ase::isa(ase::kIsaMaxAltitude).density;
    expect_invalid([&] { ase::altitude_from_density(rho_max * 1.01); }, "density");
    expect_invalid([&] { ase::altitude_from_density(rho_min * 0.99); }, "density");
    expect_invalid([] { ase::altitude_from_density(0.0); }, "density");
    expect_invalid([] { ase::altitude_from_density(-1.0); }, "density");
    expect_invalid([] { ase::altitude_from_pressure(1.0); }, "pressure");
    expect_invalid([] { ase::altitude_from_q_mach(0.0, 0.5); }, "dynamic pressure");
    expect_invalid([] { ase::altitude_from_q_mach(100.0, 0.0); }, "mach");
    // Ends of the table are inside.
    EXPECT_NO_THROW(ase::isa(ase::kIsaMinAltitude));
    EXPECT_NO_THROW(ase::isa(ase::kIsaMaxAltitude));
}

// p and T continuous at the layer boundaries: the jump across +-eps is bounded
// by the hydrostatic slope rho g0 and the largest lapse rate (factor 2 margin).
TEST(Atmosphere, PressureAndTemperatureContinuousAtLayerBoundaries) {
    const double eps = 1e-6;
    for (double h : {11000.0, 20000.0, 32000.0}) {
        const ase::AtmosphereState below = ase::isa(h - eps), above = ase::isa(h + eps);
        const ase::AtmosphereState at = ase::isa(h);
        EXPECT_LE(std::abs(above.pressure - below.pressure), 2 * (2 * eps) * at.density * kG0 + 1e-12)
            << "h = " << h;
        EXPECT_LE(std::abs(above.temperature - below.temperature), 2 * (2 * eps) * 0.0065 + 1e-12)
            << "h = " << h;
    }
}
