// Model files: loading Model 1, TOML parsing errors that name their key,
// physical validation, regime names, and the structural matrices.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "ase/aeroelastic.hpp"
#include "ase/errors.hpp"
#include "ase/model.hpp"
#include "test_helpers.hpp"

namespace {

// A complete valid model (Model 1's data, flight point by altitude and Mach).
const char* kValidToml = R"([model]
name = "t"
regime = "incompressible"

[structure]
a = -0.6
b = 0.15
span = 0.6
mass = 9.83
plunge_mass = 28.7
I_alpha = 0.098
k_h = 10000.0
k_alpha = 55.2
c_h = 53.6
c_alpha = 0.093
x_cg = 0.075

[actuator]
k_T = 2.22
T_cont = 3.53
T_peak = 17.65
J_m = 2.97e-4
c_m = 1.24e-4
N = 29.0

[sensor]
bits = 14

[flight]
altitude = 800.0
mach = 0.05
)";

// kValidToml with the (unique) substring `from` replaced by `to`.
std::string with(const std::string& from, const std::string& to) {
    std::string s = kValidToml;
    const auto pos = s.find(from);
    EXPECT_NE(pos, std::string::npos) << "test bug: '" << from << "' not in the template";
    EXPECT_EQ(s.find(from, pos + 1), std::string::npos) << "test bug: '" << from << "' not unique";
    if (pos != std::string::npos) s.replace(pos, from.size(), to);
    return s;
}

// parse_model must throw InvalidInput naming `needle` (and the source name).
void expect_parse_error(const std::string& text, const std::string& needle) {
    try {
        ase::parse_model(text, "bad.toml");
        ADD_FAILURE() << "expected InvalidInput mentioning '" << needle << "'";
    } catch (const ase::InvalidInput& e) {
        const std::string msg = e.what();
        EXPECT_NE(msg.find(needle), std::string::npos) << msg;
        EXPECT_NE(msg.find("bad.toml"), std::string::npos) << msg;
    }
}

}  // namespace

TEST(ModelLoading, Model1FileFields) {
    const ase::ModelData m = ase::load_model(ase_test::model1_path());
    EXPECT_EQ(m.name, "model1");
    EXPECT_EQ(m.regime, ase::Regime::Incompressible);
    EXPECT_DOUBLE_EQ(m.structure.a, -0.6);
    EXPECT_DOUBLE_EQ(m.structure.b, 0.15);
    EXPECT_DOUBLE_EQ(m.structure.span, 0.6);
    EXPECT_DOUBLE_EQ(m.structure.plunge_mass, 28.7);
    EXPECT_DOUBLE_EQ(m.structure.k_alpha, 55.2);
    EXPECT_DOUBLE_EQ(m.structure.x_cg, 0.075);
    EXPECT_DOUBLE_EQ(m.actuator.N, 29.0);
    EXPECT_EQ(m.sensor.bits, 14);
    EXPECT_TRUE(m.flight.by_altitude);
    EXPECT_DOUBLE_EQ(m.flight.altitude, 800.0);
    EXPECT_DOUBLE_EQ(m.flight.mach, 0.05);
    EXPECT_DOUBLE_EQ(m.structure.area(), 2 * 0.15 * 0.6);
}

TEST(ModelLoading, ValidTextParsesIncludingSpeedDensityFlightPoint) {
    const ase::ModelData m = ase::parse_model(kValidToml, "ok.toml");
    EXPECT_EQ(m.source, "ok.toml");
    const ase::ModelData v = ase::parse_model(
        with("altitude = 800.0\nmach = 0.05", "speed = 20.0\ndensity = 1.1"), "ok.toml");
    EXPECT_FALSE(v.flight.by_altitude);
    EXPECT_DOUBLE_EQ(v.flight.resolved_speed(), 20.0);
    EXPECT_DOUBLE_EQ(v.flight.resolved_density(), 1.1);
    EXPECT_DOUBLE_EQ(v.flight.dynamic_pressure(), 0.5 * 1.1 * 400.0);
    // Integers are accepted where numbers are expected.
    EXPECT_DOUBLE_EQ(ase::parse_model(with("k_h = 10000.0", "k_h = 10000"), "ok.toml").structure.k_h,
                     10000.0);
}

TEST(ModelLoading, MissingFileThrows) {
    EXPECT_THROW(ase::load_model(std::string(ASE_DATA_DIR) + "/models/does_not_exist.toml"),
                 ase::InvalidInput);
}

TEST(ModelParsing, MalformedTomlThrows) {
    expect_parse_error(with("[structure]", "[structure"), "malformed TOML");
}

// Found by scripts/fuzz (tests/fuzz/crashes/model/table-header-non-key-character.toml): toml++ 3.3
// failed an assertion (abort) on a table header starting with a non-key character; the
// assertion shows in builds without NDEBUG (scripts/sanitize).
TEST(ModelParsing, TableHeaderStartingWithANonKeyCharacterIsMalformed) {
    expect_parse_error(std::string("[\b\0mmodel00b1\"]]\nregime = \"incoamm", 34),
                       "bad.toml:1: malformed TOML");
    expect_parse_error("[)odel]\ne = \"incoamm", "bad.toml:1: malformed TOML");
}

// Found by scripts/fuzz (tests/fuzz/crashes/model/non-ascii-outside-a-string.toml):
// toml++ 3.3 reached __builtin_unreachable on a non-ASCII character where it expected
// whitespace (most of U+00A1..U+0499); strings and comments may hold any of them.
TEST(ModelParsing, NonAsciiOutsideStringsIsMalformedInsideStringsAndCommentsAccepted) {
    expect_parse_error(with("span = 0.6", "span = 0.6 \xcf\x97"),
                       "malformed TOML: a non-ASCII character outside a string or comment");
    expect_parse_error("\t[\xcf\x97]\n", "bad.toml:1: malformed TOML: a non-ASCII");
    const ase::ModelData m = ase::parse_model(
        "\xEF\xBB\xBF" + with("name = \"t\"", "name = \"\xce\xb1\xc2\xb0 \\\" \xcf\x97\" # \xc2\xb0 \"\n"
                                              "# ''' \xcf\x97"),
        "ok.toml");
    EXPECT_EQ(m.name, "\xce\xb1\xc2\xb0 \" \xcf\x97");
}

TEST(ModelParsing, MissingTableIsNamed) {
    expect_parse_error(with("[model]\nname = \"t\"\nregime = \"incompressible\"\n", ""),
                       "missing table [model]");
}

// Fin-only analyses need neither [actuator] nor [sensor]; the ASE plant refuses the model.
TEST(ModelParsing, ActuatorAndSensorTablesAreOptional) {
    const std::string actuator =
        "[actuator]\nk_T = 2.22\nT_cont = 3.53\nT_peak = 17.65\nJ_m = 2.97e-4\n"
        "c_m = 1.24e-4\nN = 29.0\n";
    std::string text = with(actuator, "");
    const std::string sensor = "[sensor]\nbits = 14\n";
    text.replace(text.find(sensor), sensor.size(), "");
    const ase::ModelData m = ase::parse_model(text, "fin.toml");
    EXPECT_FALSE(m.has_actuator);
    EXPECT_EQ(m.sensor.bits, 14);
    EXPECT_TRUE(ase::parse_model(kValidToml, "ok.toml").has_actuator);
}

TEST(ModelParsing, MisspeltAndMisplacedKeysAreDiagnosed) {
    expect_parse_error(with("k_alpha = 55.2", "k_alhpa = 55.2"),
                       "unknown key 'k_alhpa' in [structure] (did you mean 'k_alpha'?)");
    expect_parse_error(with("mach = 0.05", "mach = 0.05\nk_h = 1.0"),
                       "key 'k_h' belongs in [structure], not [flight]");
    expect_parse_error(with("[structure]", "[strucutre]"),
                       "unknown table [strucutre] (did you mean [structure]?)");
}

// Convenience inputs, converted by a = 2 p/100 - 1, k_h = m_p (2 pi f_h)^2,
// k_alpha = I_alpha (2 pi f_alpha)^2, x_cg = b (2 c/100 - 1 - a); both forms refused.
TEST(ModelParsing, ConvenienceInputsAreConvertedAndEchoed) {
    const double two_pi = 2.0 * M_PI;
    const ase::ModelData m =
        ase::parse_model(with("a = -0.6\n", "elastic_axis_pct = 30.0\n"), "ok.toml");
    EXPECT_NEAR(m.structure.a, -0.4, 1e-15);
    ASSERT_EQ(m.converted.size(), 1u);
    EXPECT_EQ(m.converted[0].key, "structure.a");
    EXPECT_EQ(m.converted[0].from, "structure.elastic_axis_pct");
    const ase::ModelData f = ase::parse_model(with("k_h = 10000.0", "f_h = 3.0"), "ok.toml");
    EXPECT_NEAR(f.structure.k_h, 28.7 * std::pow(two_pi * 3.0, 2), 1e-9);
    const ase::ModelData g = ase::parse_model(with("k_alpha = 55.2", "f_alpha = 4.0"), "ok.toml");
    EXPECT_NEAR(g.structure.k_alpha, 0.098 * std::pow(two_pi * 4.0, 2), 1e-12);
    const ase::ModelData c = ase::parse_model(with("x_cg = 0.075", "cg_pct = 45.0"), "ok.toml");
    EXPECT_NEAR(c.structure.x_cg, 0.15 * (0.9 - 1.0 + 0.6), 1e-15);
    expect_parse_error(with("k_h = 10000.0", "k_h = 10000.0\nf_h = 3.0"),
                       "give either k_h or f_h, not both");
}

TEST(ModelParsing, MissingKeyIsNamed) {
    expect_parse_error(with("k_h = 10000.0\n", ""), "k_h");
    expect_parse_error(with("mach = 0.05\n", ""), "mach");
}

TEST(ModelParsing, UnknownKeyIsNamed) {
    expect_parse_error(with("x_cg = 0.075\n", "x_cg = 0.075\nstiffness_extra = 1.0\n"),
                       "stiffness_extra");
}

TEST(ModelParsing, UnknownTableIsNamed) {
    expect_parse_error(std::string(kValidToml) + "\n[controller]\ngain = 1.0\n", "controller");
}

TEST(ModelParsing, WrongTypeIsNamed) {
    expect_parse_error(with("b = 0.15", "b = \"0.15\""), "b must be a number");
    expect_parse_error(with("bits = 14", "bits = 14.5"), "bits");
    expect_parse_error(with("regime = \"incompressible\"", "regime = \"supersonic\""), "regime");
}

TEST(ModelValidation, ElasticAxisOutsideChordIsNamed) {
    expect_parse_error(with("a = -0.6", "a = 1.0"), "structure.a");
    expect_parse_error(with("a = -0.6", "a = -1.0"), "structure.a");
    expect_parse_error(with("a = -0.6", "a = 1.5"), "structure.a");
}

TEST(ModelValidation, NonPositiveMassIsNamed) {
    expect_parse_error(with("mass = 9.83", "mass = 0.0"), "structure.mass");
    expect_parse_error(with("mass = 9.83", "mass = -9.83"), "structure.mass");
}

// Positive definiteness of [[m_p, m x_cg], [m x_cg, I_alpha]] needs
// |x_cg| < sqrt(m_p I_alpha)/m = sqrt(28.7 * 0.098)/9.83 = 0.1706 m.
TEST(ModelValidation, NonPositiveDefiniteMassMatrixIsNamed) {
    expect_parse_error(with("x_cg = 0.075", "x_cg = 0.2"), "structure.x_cg");
    expect_parse_error(with("x_cg = 0.075", "x_cg = -0.2"), "structure.x_cg");
    EXPECT_NO_THROW(ase::parse_model(with("x_cg = 0.075", "x_cg = 0.17"), "ok.toml"));
}

TEST(ModelValidation, NegativeDampingIsNamed) {
    expect_parse_error(with("c_h = 53.6", "c_h = -1.0"), "structure.c_h");
    expect_parse_error(with("c_alpha = 0.093", "c_alpha = -0.01"), "structure.c_alpha");
    EXPECT_NO_THROW(ase::parse_model(with("c_h = 53.6", "c_h = 0.0"), "ok.toml"));
}

TEST(ModelValidation, AltitudeOutsideIsaIsNamed) {
    expect_parse_error(with("altitude = 800.0", "altitude = 50000.0"), "flight.altitude");
    expect_parse_error(with("altitude = 800.0", "altitude = -60000.0"), "flight.altitude");
}

TEST(ModelValidation, OtherRangesAreNamed) {
    expect_parse_error(with("plunge_mass = 28.7", "plunge_mass = 5.0"), "structure.plunge_mass");
    expect_parse_error(with("k_alpha = 55.2", "k_alpha = 0.0"), "structure.k_alpha");
    expect_parse_error(with("N = 29.0", "N = 0.0"), "actuator.N");
    expect_parse_error(with("mach = 0.05", "mach = -0.05"), "flight.mach");
    expect_parse_error(with("bits = 14", "bits = 0"), "sensor.bits");
}

TEST(ModelValidation, AeroelasticModelConstructorValidates) {
    ase::ModelData d = ase_test::hodges_pierce_section();
    EXPECT_NO_THROW(d.validate());
    d.structure.x_cg = 0.6;  // x_alpha^2 = 0.36 > r^2 = 0.24: mass matrix not positive definite
    EXPECT_THROW(ase::AeroelasticModel{d}, ase::InvalidInput);
}

TEST(ModelRegime, StringsRoundTrip) {
    for (ase::Regime r : {ase::Regime::Steady, ase::Regime::QuasiSteady, ase::Regime::Incompressible,
                          ase::Regime::Compressible, ase::Regime::Piston})
        EXPECT_EQ(ase::regime_from_string(ase::to_string(r)), r);
    EXPECT_EQ(ase::to_string(ase::Regime::QuasiSteady), "quasi-steady");
    try {
        ase::regime_from_string("Incompressible");  // case matters
        ADD_FAILURE() << "expected InvalidInput";
    } catch (const ase::InvalidInput& e) {
        EXPECT_NE(std::string(e.what()).find("incompressible"), std::string::npos) << e.what();
    }
}

TEST(ModelMatrices, StructuralMatricesFromData) {
    const ase::AeroelasticModel m(ase::load_model(ase_test::model1_path()));
    const Eigen::Matrix2d M = m.mass(), C = m.damping(), K = m.stiffness();
    EXPECT_DOUBLE_EQ(M(0, 0), 28.7);
    EXPECT_DOUBLE_EQ(M(0, 1), 9.83 * 0.075);
    EXPECT_DOUBLE_EQ(M(1, 0), 9.83 * 0.075);
    EXPECT_DOUBLE_EQ(M(1, 1), 0.098);
    EXPECT_DOUBLE_EQ(C(0, 0), 53.6);
    EXPECT_DOUBLE_EQ(C(1, 1), 0.093);
    EXPECT_DOUBLE_EQ(C(0, 1), 0.0);
    EXPECT_DOUBLE_EQ(K(0, 0), 10000.0);
    EXPECT_DOUBLE_EQ(K(1, 1), 55.2);
    EXPECT_DOUBLE_EQ(K(1, 0), 0.0);
}
