// Controller files read in C++ (ase::sim::load_controller): the file asecli wrote for
// case 1 (data/controllers/case01-K.reduced.json, `asecli synth`) gives the names, units,
// sizes and sample time it states, matrices whose discrete half has the continuous half's
// frequency response at the Tustin-warped frequency (an identity checked here by direct
// evaluation, independent of the reader's own consistency check), a controller the
// closed-loop simulator accepts; every defect of a file is refused with its file and key.
#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <fstream>
#include <sstream>
#include <string>

#include "ase/errors.hpp"
#include "ase/sim/controller_file.hpp"
#include "ase/sim/simulation.hpp"
#include "test_helpers.hpp"

namespace {

using ase::sim::Controller;
using ase::sim::ControllerFile;
using ase::sim::ControllerForm;

std::string fixture_path() {
    return std::string(ASE_DATA_DIR) + "/controllers/case01-K.reduced.json";
}

std::string fixture_text() {
    std::ifstream in(fixture_path());
    std::ostringstream s;
    s << in.rdbuf();
    return s.str();
}

// G(s) = C (s I − A)⁻¹ B + D at a complex point.
Eigen::MatrixXcd response(const Controller& K, std::complex<double> s) {
    const Eigen::Index n = K.A.rows();
    const Eigen::MatrixXcd M = s * Eigen::MatrixXcd::Identity(n, n) - K.A.cast<std::complex<double>>();
    return K.C.cast<std::complex<double>>() * M.partialPivLu().solve(K.B.cast<std::complex<double>>()) +
           K.D.cast<std::complex<double>>();
}

TEST(ControllerFile, ReadsTheFileAsecliWrote) {
    const ControllerFile f = ase::sim::read_controller_file(fixture_path());
    EXPECT_EQ(f.name, "K");
    ASSERT_EQ(f.inputs.size(), 2u);
    ASSERT_EQ(f.outputs.size(), 1u);
    EXPECT_EQ(f.inputs[0].name, "theta_cmd");
    EXPECT_EQ(f.inputs[0].unit, "rad");
    EXPECT_EQ(f.inputs[1].name, "alpha_meas");
    EXPECT_EQ(f.inputs[1].unit, "rad");
    EXPECT_EQ(f.outputs[0].name, "u");
    EXPECT_EQ(f.outputs[0].unit, "A");
    // The reduced order of case 1 (synthesis.reduced_order = 14).
    ASSERT_EQ(f.states.size(), 14u);
    EXPECT_EQ(f.states.front(), "xK[0]");
    EXPECT_EQ(f.sample_rate_hz, 2500.0);

    for (const Controller* K : {&f.continuous, &f.discrete}) {
        EXPECT_EQ(K->A.rows(), 14);
        EXPECT_EQ(K->A.cols(), 14);
        EXPECT_EQ(K->B.cols(), 2);
        EXPECT_EQ(K->C.rows(), 1);
        EXPECT_EQ(K->D.size(), 2);
        EXPECT_EQ(K->inputs, (std::vector<std::string>{"command", "alpha_meas"}));
        EXPECT_EQ(K->outputs, std::vector<std::string>{"current"});
    }
    EXPECT_EQ(f.continuous.sample_time, 0.0);
    EXPECT_EQ(f.discrete.sample_time, 0.0004);  // the file's dt, as written (shortest repr)

    // Tustin maps s = (2/T) (z − 1)/(z + 1): K_d(e^{jωT}) = K_c(j (2/T) tan(ωT/2)) for
    // every ω below Nyquist, whatever realisation either half is stored in.
    const double T = f.discrete.sample_time;
    double peak = 0;
    for (const double hz : {0.01, 0.3, 3.0, 30.0, 300.0, 1200.0}) {
        const double w = 2 * M_PI * hz;
        const Eigen::MatrixXcd Gd = response(f.discrete, std::polar(1.0, w * T));
        const Eigen::MatrixXcd Gc = response(f.continuous, {0.0, 2 / T * std::tan(w * T / 2)});
        peak = std::max(peak, Gc.cwiseAbs().maxCoeff());
        EXPECT_LT((Gd - Gc).cwiseAbs().maxCoeff(), 1e-8 * Gc.cwiseAbs().maxCoeff()) << hz << " Hz";
    }
    EXPECT_GT(peak, 1.0);  // a real controller, not a zero one passing trivially

    const Controller Kd = ase::sim::load_controller(fixture_path());
    EXPECT_EQ(Kd.A, f.discrete.A);
    EXPECT_EQ(Kd.D, f.discrete.D);
    const Controller Kc = ase::sim::load_controller(fixture_path(), ControllerForm::Continuous);
    EXPECT_EQ(Kc.A, f.continuous.A);
    EXPECT_EQ(Kc.sample_time, 0.0);
}

TEST(ControllerFile, RunsInTheClosedLoopSimulator) {
    const ase::AeroelasticModel model(ase::load_model(ase_test::model1_path()));
    ase::sim::SimOptions o;
    o.loop = ase::sim::Loop::ClosedLoop;
    o.integrator = ase::sim::Integrator::Exact;
    o.has_controller = true;
    o.controller = ase::sim::load_controller(fixture_path());
    o.t_end = 0.2;
    ase::sim::Simulator sim(model, o);
    sim.set_inputs({{"command", 1.0 * M_PI / 180}});
    sim.advance_to(0.2);
    EXPECT_GE(sim.stats().samples, 500);  // every 0.4 ms
    const double alpha = sim.outputs().at("alpha");
    EXPECT_TRUE(std::isfinite(alpha));
    EXPECT_GT(alpha, 0.0);  // the fin follows a positive command
}

// The fixture with `from` (first occurrence after `anchor`) replaced by `to`, in a file.
std::string edited(const std::string& anchor, const std::string& from, const std::string& to) {
    std::string text = fixture_text();
    const std::size_t a = text.find(anchor);
    const std::size_t at = a == std::string::npos ? a : text.find(from, a);
    if (at == std::string::npos) throw std::logic_error("test edit: '" + from + "' not found");
    text.replace(at, from.size(), to);
    const std::string path = ::testing::TempDir() + "/edited-K.json";
    std::ofstream(path) << text;
    return path;
}

// The first number of discrete.A ("A": [ [ x, ... ) replaced by `to`.
std::string edited_discrete_a(const std::string& to) {
    const std::string text = fixture_text();
    const std::size_t d = text.find("\"discrete\"");
    const std::size_t a = text.find("\"A\"", d);
    const std::size_t start = text.find_first_of("-0123456789", a + 3);
    const std::size_t end = text.find_first_of(",\n]", start);
    return edited("\"discrete\"", text.substr(start, end - start), to);
}

void expect_refused(const std::string& path, const std::string& key) {
    try {
        ase::sim::load_controller(path);
        ADD_FAILURE() << "accepted; expected a refusal naming " << key;
    } catch (const ase::InvalidInput& e) {
        const std::string msg = e.what();
        EXPECT_NE(msg.find(path), std::string::npos) << msg;
        EXPECT_NE(msg.find(key), std::string::npos) << msg;
    }
}

TEST(ControllerFile, RefusesDefectsNamingFileAndKey) {
    expect_refused("/nonexistent/K.json", "no such controller file");
    expect_refused(edited("\"discrete\"", "\"method\": \"tustin\"", "\"method\": \"tustin\","),
                   "not valid JSON");
    expect_refused(edited("", "\"asecli-controller\"", "\"other\""), "format");
    expect_refused(edited("", "\"version\": 1", "\"version\": 2"), "version");
    expect_refused(edited("\"discrete\"", "\"dt\"", "\"dt_s\""), "missing key discrete.dt");
    expect_refused(edited("\"continuous\"", "\"B\"", "\"b\""), "missing key continuous.B");
    expect_refused(edited("\"inputs\"", "\"name\"", "\"label\""), "missing key inputs[].name");
    expect_refused(edited("\"inputs\"", "\"theta_cmd\"", "\"alpha_meas\""),
                   "inputs: signal name 'alpha_meas' repeats");
    expect_refused(edited("\"provenance\"", "{", "[], \"x\": {"), "provenance must be a JSON object");
    expect_refused(edited("\"discrete\"", "\"tustin\"", "\"zoh\""), "discrete must be Tustin");
    expect_refused(edited("\"discrete\"", "\"dt\": 0.0004", "\"dt\": 0.0005"),
                   "discrete must be Tustin");
    // One more state name than the matrices have.
    expect_refused(edited("\"states\"", "[", "[\"extra\","), "continuous.A must be a finite 15x15");
    // Non-finite entries: NaN is not JSON at all, "nan" is no number, 1e999 overflows.
    expect_refused(edited_discrete_a("NaN"), "not valid JSON (last key read: discrete.A)");
    expect_refused(edited_discrete_a("\"nan\""), "discrete.A must be a finite 14x14 matrix");
    expect_refused(edited_discrete_a("1e999"), "not valid JSON (last key read: discrete.A)");
    // A hand edit of one half only.
    expect_refused(edited_discrete_a("0.5"), "discrete.A is not the Tustin discretisation");
}

}  // namespace
