// C API (include/ase/ase.h): every function, its error paths, and the wrapper against
// the C++ Simulator driven directly with hand-built options (the independent route for
// the options text and the index mapping).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "ase/ase.h"
#include "ase/model.hpp"
#include "ase/sim/controller_file.hpp"
#include "ase/sim/simulation.hpp"

namespace {

const std::string kModel = std::string(ASE_DATA_DIR) + "/models/model1.toml";
constexpr double kDeg = M_PI / 180.0;
const char* kFreeplayRun = "integrator = \"exact\"\nq = 500.0\nfreeplay_deg = 0.2\n";

struct Sim {
    ase_sim* p = nullptr;
    ~Sim() { ase_sim_free(p); }
};

std::size_t index_of(ase_sim* s, const char* name, bool input) {
    std::size_t i = 999;
    EXPECT_EQ((input ? ase_sim_input_index : ase_sim_output_index)(s, name, &i), ASE_OK)
        << ase_last_error();
    return i;
}

// Model 1's freeplay pulse run through the C API: gap at every tick of 2500 Hz.
std::vector<double> pulse_run(ase_sim* s, double t_end) {
    const std::size_t m = index_of(s, "M_ext", true), gap = index_of(s, "gap", false);
    std::vector<double> out;
    EXPECT_EQ(ase_sim_set_input(s, m, 1.0), ASE_OK);
    const int n = static_cast<int>(std::lround(t_end * 2500));
    for (int k = 1; k <= n; ++k) {
        EXPECT_EQ(ase_sim_advance(s, k / 2500.0), ASE_OK) << ase_last_error();
        if (k == 25) EXPECT_EQ(ase_sim_set_input(s, m, 0.0), ASE_OK);
        double y = NAN;
        EXPECT_EQ(ase_sim_get_output(s, gap, &y), ASE_OK);
        out.push_back(y);
    }
    return out;
}

TEST(CApi, MatchesTheCppSimulatorWithHandBuiltOptions) {
    Sim c;
    ASSERT_EQ(ase_sim_create(kModel.c_str(), kFreeplayRun, &c.p), ASE_OK) << ase_last_error();
    const std::vector<double> via_c = pulse_run(c.p, 2.0);

    const ase::AeroelasticModel model(ase::load_model(kModel));
    ase::sim::SimOptions o;
    o.integrator = ase::sim::Integrator::Exact;
    o.q = 500.0;
    o.freeplay.delta = 0.2 * kDeg;
    o.recording.kind = ase::sim::Recording::Kind::None;
    ase::sim::Simulator sim(model, o);
    std::vector<double> direct;
    sim.set_inputs({{"M_ext", 1.0}});
    for (int k = 1; k <= 5000; ++k) {
        sim.advance_to(k / 2500.0);
        if (k == 25) sim.set_inputs({{"M_ext", 0.0}});
        direct.push_back(sim.outputs().at("gap"));
    }
    ASSERT_EQ(via_c.size(), direct.size());
    double peak = 0;
    for (double g : direct) peak = std::max(peak, std::abs(g));
    ASSERT_GT(peak, 0.2 * kDeg);  // the fin hits the freeplay edges: contacts happened
    for (std::size_t k = 0; k < direct.size(); ++k) ASSERT_EQ(via_c[k], direct[k]) << k;
}

TEST(CApi, ClosedLoopMatchesTheCppSimulatorWithTheSameControllerAndEncoder) {
    const std::string k = std::string(ASE_DATA_DIR) + "/controllers/case01-K.reduced.json";
    const std::string text = "loop = \"closed\"\ncontroller = \"" + k +
                             "\"\nfreeplay_deg = 0.05\n"
                             "[sensor]\nquantise = true\nnoise_lsb = 1.0\nseed = 7\n";
    Sim c;
    ASSERT_EQ(ase_sim_create(kModel.c_str(), text.c_str(), &c.p), ASE_OK) << ase_last_error();
    const std::size_t cmd = index_of(c.p, "command", true), alpha = index_of(c.p, "alpha", false);

    const ase::AeroelasticModel model(ase::load_model(kModel));
    ase::sim::SimOptions o;
    o.loop = ase::sim::Loop::ClosedLoop;
    o.has_controller = true;
    o.controller = ase::sim::load_controller(k);
    o.freeplay.delta = 0.05 * kDeg;
    o.sensor.quantise = true;
    o.sensor.noise_lsb = 1.0;
    o.sensor.seed = 7;
    o.recording.kind = ase::sim::Recording::Kind::None;
    ase::sim::Simulator sim(model, o);
    ASSERT_EQ(ase_sim_set_input(c.p, cmd, 1.0 * kDeg), ASE_OK);
    sim.set_input(sim.input_index("command"), 1.0 * kDeg);
    double peak = 0;
    for (int n = 1; n <= 2500; ++n) {
        ASSERT_EQ(ase_sim_advance(c.p, n / 2500.0), ASE_OK) << ase_last_error();
        sim.advance_to(n / 2500.0);
        double y = NAN;
        ASSERT_EQ(ase_sim_get_output(c.p, alpha, &y), ASE_OK);
        ASSERT_EQ(y, sim.output(sim.output_index("alpha"))) << n;
        peak = std::max(peak, std::abs(y));
    }
    EXPECT_GT(peak, 0.9 * kDeg);  // the fin follows the 1° command
}

TEST(CApi, NamesCountsAndIndices) {
    Sim s;
    ASSERT_EQ(ase_sim_create(kModel.c_str(), nullptr, &s.p), ASE_OK) << ase_last_error();
    std::size_t n_in = 0, n_out = 0;
    ASSERT_EQ(ase_sim_input_count(s.p, &n_in), ASE_OK);
    ASSERT_EQ(ase_sim_output_count(s.p, &n_out), ASE_OK);
    const ase::AeroelasticModel model(ase::load_model(kModel));
    const ase::sim::Simulator ref(model, ase::sim::SimOptions{});
    ASSERT_EQ(n_in, ref.input_names().size());
    ASSERT_EQ(n_out, ref.output_names().size());
    for (std::size_t i = 0; i < n_in; ++i) {
        const char* name = nullptr;
        ASSERT_EQ(ase_sim_input_name(s.p, i, &name), ASE_OK);
        EXPECT_EQ(name, ref.input_names()[i]);
        EXPECT_EQ(index_of(s.p, name, true), i);
    }
    for (std::size_t j = 0; j < n_out; ++j) {
        const char* name = nullptr;
        ASSERT_EQ(ase_sim_output_name(s.p, j, &name), ASE_OK);
        EXPECT_EQ(name, ref.output_names()[j]);
        EXPECT_EQ(index_of(s.p, name, false), j);
    }
    const char* name = nullptr;
    EXPECT_EQ(ase_sim_input_name(s.p, n_in, &name), ASE_INVALID_INPUT);
    EXPECT_NE(std::string(ase_last_error()).find("out of range"), std::string::npos);
    EXPECT_EQ(ase_sim_output_name(s.p, n_out, &name), ASE_INVALID_INPUT);
    std::size_t i = 7;
    EXPECT_EQ(ase_sim_input_index(s.p, "current", &i), ASE_INVALID_INPUT);  // not in this loop
    EXPECT_NE(std::string(ase_last_error()).find("'current'"), std::string::npos);
    EXPECT_EQ(i, 7u);  // outputs untouched on failure
    EXPECT_EQ(ase_sim_output_index(s.p, "gapp", &i), ASE_INVALID_INPUT);
    EXPECT_NE(std::string(ase_last_error()).find("'gapp'"), std::string::npos);
    EXPECT_EQ(ase_sim_output_index(s.p, nullptr, &i), ASE_INVALID_INPUT);
}

TEST(CApi, GetOutputsEqualsGetOutputAndChecksTheCount) {
    Sim s;
    ASSERT_EQ(ase_sim_create(kModel.c_str(), kFreeplayRun, &s.p), ASE_OK);
    pulse_run(s.p, 0.1);
    std::size_t n = 0;
    ASSERT_EQ(ase_sim_output_count(s.p, &n), ASE_OK);
    std::vector<double> all(n, NAN);
    ASSERT_EQ(ase_sim_get_outputs(s.p, all.data(), n), ASE_OK);
    for (std::size_t j = 0; j < n; ++j) {
        double y = NAN;
        ASSERT_EQ(ase_sim_get_output(s.p, j, &y), ASE_OK);
        EXPECT_EQ(y, all[j]);
    }
    EXPECT_EQ(ase_sim_get_outputs(s.p, all.data(), n - 1), ASE_INVALID_INPUT);
    double y = 0;
    EXPECT_EQ(ase_sim_get_output(s.p, n, &y), ASE_INVALID_INPUT);
}

TEST(CApi, BadModelPathAndBadOptionsNameTheFileAndKey) {
    ase_sim* s = reinterpret_cast<ase_sim*>(0x1);
    EXPECT_EQ(ase_sim_create("/nonexistent/model.toml", nullptr, &s), ASE_INVALID_INPUT);
    EXPECT_NE(std::string(ase_last_error()).find("/nonexistent/model.toml"), std::string::npos);
    EXPECT_EQ(s, reinterpret_cast<ase_sim*>(0x1));  // untouched
    s = nullptr;
    struct Case {
        const char* text;
        const char* expect;
    };
    const Case cases[] = {
        {"freeplay_dge = 0.2\n", "did you mean 'freeplay_deg'"},
        {"freeplay_deg = \"0.2\"\n", "freeplay_deg must be a number"},
        {"restitution = 2.0\n", "restitution"},
        {"loop = \"open\"\n", "loop = 'open': must be one of"},
        {"loop = \"closed\"\n", "needs controller"},
        {"controller = \"K.json\"\n", "loop is not 'closed'"},
        {"loop = \"closed\"\ncontroller = \"/nonexistent/K.json\"\n", "/nonexistent/K.json"},
        {"[sensor]\nnoise_lsb = -1\n", "[sensor] noise_lsb"},
        {"[cvode]\nrtol = 0\n", "[cvode] rtol"},
        {"[recording]\nkind = \"ring\"\nn = 0\n", "[recording] n"},
        {"[limiter]\nmax_rate_deg = 1\n", "did you mean 'max_rate_deg_s'"},
        {"q = [1, 2\n", "malformed TOML"},
        // toml++ 3.3 has undefined behaviour on this (scripts/fuzz, on the model parser):
        // refused before parsing, as in model files
        {"q = 1 \xcf\x97\n", "a non-ASCII character outside a"},
        {"[stops]\nfin_deg = -1\n", "[stops] fin_deg"},
        {"[stops]\nfin_deg = 1\nrestitution = 0\n", "[stops] restitution"},
        {"[stops]\nshaft_deg = 1\n", "[stops] shaft_deg"},  // the AE run grounds the shaft
        {"faults = 1\n", "faults must be an array of tables"},
        {"[[faults]]\nkind = \"stuck\"\n", "[[faults]] #1 needs start"},
        {"[[faults]]\nkind = \"jam\"\nstart = 0\n", "fault kind 'jam': must be one of"},
        {"[[faults]]\nkind = \"bias\"\nstart = 0\n", "bias needs bias_deg"},
        {"[[faults]]\nkind = \"stuck\"\nstart = 0\nfactor = 1\n",
         "factor is not a parameter of stuck"},
        {"[[faults]]\nkind = \"hold\"\nstart = 0\nperiod = 0\n", "[[faults]] #1 period"},
        {"[[faults]]\nkind = \"stuck\"\nstart = 1\nend = 0.5\n", "end [s]"},
        {"[[faults]]\nkind = \"stuck\"\nstart = 0\nduration = 1\n", "unknown key 'duration'"},
        {"[[faults]]\nkind = \"current_loss\"\nstart = 0\n", "actuator faults need"},
    };
    for (const Case& c : cases) {
        EXPECT_EQ(ase_sim_create(kModel.c_str(), c.text, &s), ASE_INVALID_INPUT) << c.text;
        EXPECT_NE(std::string(ase_last_error()).find(c.expect), std::string::npos)
            << c.text << " -> " << ase_last_error();
        EXPECT_NE(std::string(ase_last_error()).find("options"), std::string::npos);
        EXPECT_EQ(s, nullptr);
    }
    EXPECT_EQ(ase_sim_create(nullptr, nullptr, &s), ASE_INVALID_INPUT);
    EXPECT_EQ(ase_sim_create(kModel.c_str(), nullptr, nullptr), ASE_INVALID_INPUT);
}

// The [stops] table reaches the engine: the pulse drives the fin onto a 0.01° stop
// (mode digit (mode / 15) % 5 of the fin stop, docs/simulation.md), past it only by the
// impact penetration v √(I_α/k_s) at the free run's largest pitch rate v (an upper bound:
// the stop slows the fin), while without the stop it swings further.
TEST(CApi, StopsTable) {
    const auto run = [](const std::string& text, bool& touched, double& rate) {
        Sim s;
        EXPECT_EQ(ase_sim_create(kModel.c_str(), text.c_str(), &s.p), ASE_OK) << ase_last_error();
        const std::size_t m = index_of(s.p, "M_ext", true), mode = index_of(s.p, "mode", false),
                          alpha = index_of(s.p, "alpha", false),
                          alpha_dot = index_of(s.p, "alpha_dot", false);
        EXPECT_EQ(ase_sim_set_input(s.p, m, 1.0), ASE_OK);
        touched = false;
        double peak = 0;
        rate = 0;
        for (int k = 1; k <= 250; ++k) {
            if (k == 26) EXPECT_EQ(ase_sim_set_input(s.p, m, 0.0), ASE_OK);
            EXPECT_EQ(ase_sim_advance(s.p, k / 2500.0), ASE_OK) << ase_last_error();
            double y = 0, a = 0, ad = 0;
            EXPECT_EQ(ase_sim_get_output(s.p, mode, &y), ASE_OK);
            EXPECT_EQ(ase_sim_get_output(s.p, alpha, &a), ASE_OK);
            EXPECT_EQ(ase_sim_get_output(s.p, alpha_dot, &ad), ASE_OK);
            touched = touched || (static_cast<int>(y) / 15) % 5 != 0;
            peak = std::max(peak, std::abs(a));
            rate = std::max(rate, std::abs(ad));
        }
        return peak;
    };
    const ase::ModelData d = ase::load_model(kModel);
    const double ks = 1e3 * d.structure.k_alpha, L = 0.01 * M_PI / 180;
    bool touched = false;
    double v = 0, v_held = 0;
    const double free = run(kFreeplayRun, touched, v);
    EXPECT_FALSE(touched);
    const double held = run(std::string(kFreeplayRun) + "[stops]\nfin_deg = 0.01\nstiffness = " +
                                std::to_string(ks) + "\n",
                            touched, v_held);
    EXPECT_TRUE(touched);
    EXPECT_GT(held, L);
    EXPECT_LE(held, L + v * std::sqrt(d.structure.I_alpha / ks));
    EXPECT_GT(free, 2 * held);
}

// The [[faults]] tables reach the engine: a plant run through the C API equals, bit for
// bit, the C++ Simulator with the same faults built by hand (degrees -> rad).
TEST(CApi, FaultsTables) {
    const std::string text =
        "loop = \"plant\"\nintegrator = \"exact\"\nq = 500.0\n"
        "[[faults]]\nkind = \"current_loss\"\nstart = 0.01\nend = 0.03\n"
        "[[faults]]\nkind = \"bias\"\nstart = 0.005\nbias_deg = 0.5\n"
        "[[faults]]\nkind = \"torque_constant\"\nstart = 0.02\nfactor = 0.5\n";
    Sim c;
    ASSERT_EQ(ase_sim_create(kModel.c_str(), text.c_str(), &c.p), ASE_OK) << ase_last_error();
    const ase::AeroelasticModel model(ase::load_model(kModel));
    ase::sim::SimOptions o;
    o.loop = ase::sim::Loop::Plant;
    o.integrator = ase::sim::Integrator::Exact;
    o.q = 500.0;
    o.recording.kind = ase::sim::Recording::Kind::None;
    using K = ase::sim::Fault::Kind;
    o.faults = {{K::CurrentLoss, 0.01, 0.03, 0.0}, {K::SensorBias, 0.005, INFINITY, 0.5 * kDeg},
                {K::TorqueConstant, 0.02, INFINITY, 0.5}};
    ase::sim::Simulator sim(model, o);
    const std::size_t cur = index_of(c.p, "current", true);
    ASSERT_EQ(ase_sim_set_input(c.p, cur, 0.5), ASE_OK);
    sim.set_inputs({{"current", 0.5}});
    int biased = 0;
    double alpha_prev = 0;
    for (int k = 1; k <= 125; ++k) {
        ASSERT_EQ(ase_sim_advance(c.p, k / 2500.0), ASE_OK) << ase_last_error();
        sim.advance_to(k / 2500.0);
        for (const char* name : {"sensor", "theta", "current", "torque"}) {
            double y = NAN;
            ASSERT_EQ(ase_sim_get_output(c.p, index_of(c.p, name, false), &y), ASE_OK);
            ASSERT_EQ(y, sim.outputs().at(name)) << name << " at tick " << k;
        }
        // The reading at tick k is the sample at tick k-1: the bias on it from 5 ms on.
        if (k - 1 >= 13) {
            EXPECT_EQ(sim.outputs().at("sensor"), alpha_prev + 0.5 * kDeg) << k;
            ++biased;
        }
        alpha_prev = sim.outputs().at("alpha");
    }
    EXPECT_GT(biased, 100);
    EXPECT_NE(alpha_prev, 0.0);
}

TEST(CApi, AdvanceAndInputErrors) {
    Sim s;
    ASSERT_EQ(ase_sim_create(kModel.c_str(), kFreeplayRun, &s.p), ASE_OK);
    ASSERT_EQ(ase_sim_advance(s.p, 0.01), ASE_OK);
    double t = 0;
    ASSERT_EQ(ase_sim_time(s.p, &t), ASE_OK);
    EXPECT_EQ(t, 0.01);
    EXPECT_EQ(ase_sim_advance(s.p, 0.005), ASE_INVALID_INPUT);  // t < time
    EXPECT_NE(std::string(ase_last_error()).find("0.005"), std::string::npos) << ase_last_error();
    EXPECT_EQ(ase_sim_advance(s.p, NAN), ASE_INVALID_INPUT);
    EXPECT_EQ(ase_sim_advance(s.p, 0.01), ASE_OK);  // equal: a no-op
    EXPECT_EQ(ase_sim_set_input(s.p, 99, 1.0), ASE_INVALID_INPUT);
    EXPECT_EQ(ase_sim_set_input(s.p, 0, INFINITY), ASE_INVALID_INPUT);
    EXPECT_EQ(ase_sim_set_time(s.p, -1.0), ASE_INVALID_INPUT);
    ASSERT_EQ(ase_sim_set_time(s.p, 5.0), ASE_OK);
    ASSERT_EQ(ase_sim_time(s.p, &t), ASE_OK);
    EXPECT_EQ(t, 5.0);
}

TEST(CApi, NullHandleIsInvalidInput) {
    std::size_t n = 0;
    double x = 0;
    EXPECT_EQ(ase_sim_input_count(nullptr, &n), ASE_INVALID_INPUT);
    EXPECT_NE(std::string(ase_last_error()).find("sim is NULL"), std::string::npos);
    EXPECT_EQ(ase_sim_advance(nullptr, 1.0), ASE_INVALID_INPUT);
    EXPECT_EQ(ase_sim_get_output(nullptr, 0, &x), ASE_INVALID_INPUT);
    EXPECT_EQ(ase_sim_set_flight(nullptr, 1, 1, NAN), ASE_INVALID_INPUT);
    EXPECT_EQ(ase_sim_reset(nullptr), ASE_INVALID_INPUT);
    ase_sim_free(nullptr);  // ignored
}

TEST(CApi, StateRoundTripReproducesTheRunBitForBit) {
    Sim s;
    ASSERT_EQ(ase_sim_create(kModel.c_str(), kFreeplayRun, &s.p), ASE_OK);
    pulse_run(s.p, 1.0);
    std::size_t size = 0;
    ASSERT_EQ(ase_sim_get_state(s.p, nullptr, 0, &size), ASE_OK);
    ASSERT_GT(size, 0u);
    std::vector<unsigned char> blob(size);
    std::size_t small = 0;
    EXPECT_EQ(ase_sim_get_state(s.p, blob.data(), size - 1, &small), ASE_INVALID_INPUT);
    EXPECT_EQ(small, size);  // the size needed
    ASSERT_EQ(ase_sim_get_state(s.p, blob.data(), size, &size), ASE_OK);
    const std::size_t gap = index_of(s.p, "gap", false);
    auto run_on = [&] {
        std::vector<double> y;
        for (int k = 2501; k <= 3750; ++k) {
            EXPECT_EQ(ase_sim_advance(s.p, k / 2500.0), ASE_OK);
            double v = NAN;
            ase_sim_get_output(s.p, gap, &v);
            y.push_back(v);
        }
        return y;
    };
    const std::vector<double> first = run_on();
    ASSERT_EQ(ase_sim_set_state(s.p, blob.data(), blob.size()), ASE_OK) << ase_last_error();
    double t = 0;
    ASSERT_EQ(ase_sim_time(s.p, &t), ASE_OK);
    EXPECT_EQ(t, 1.0);
    const std::vector<double> again = run_on();
    ASSERT_EQ(first, again);

    // A corrupt blob is refused and the state kept.
    std::vector<unsigned char> bad = blob;
    bad[bad.size() / 2] ^= 0x5a;
    ASSERT_EQ(ase_sim_time(s.p, &t), ASE_OK);
    const double before = t;
    EXPECT_EQ(ase_sim_set_state(s.p, bad.data(), bad.size()), ASE_INVALID_INPUT);
    EXPECT_FALSE(std::string(ase_last_error()).empty());
    EXPECT_EQ(ase_sim_set_state(s.p, blob.data(), blob.size() - 3), ASE_INVALID_INPUT);
    EXPECT_EQ(ase_sim_set_state(s.p, nullptr, 10), ASE_INVALID_INPUT);
    ASSERT_EQ(ase_sim_time(s.p, &t), ASE_OK);
    EXPECT_EQ(t, before);

    // A blob of another loop is foreign.
    Sim plant;
    ASSERT_EQ(ase_sim_create(kModel.c_str(), "loop = \"plant\"\n", &plant.p), ASE_OK)
        << ase_last_error();
    EXPECT_EQ(ase_sim_set_state(plant.p, blob.data(), blob.size()), ASE_INVALID_INPUT);
}

TEST(CApi, ResetGoesBackToTheStart) {
    Sim s;
    ASSERT_EQ(ase_sim_create(kModel.c_str(), kFreeplayRun, &s.p), ASE_OK);
    const std::vector<double> a = pulse_run(s.p, 0.5);
    ASSERT_EQ(ase_sim_reset(s.p), ASE_OK);
    double t = 1;
    ASSERT_EQ(ase_sim_time(s.p, &t), ASE_OK);
    EXPECT_EQ(t, 0.0);
    EXPECT_EQ(pulse_run(s.p, 0.5), a);
}

TEST(CApi, SetFlightToTheSameConditionChangesNothingAndChecksItsArguments) {
    Sim a, b;
    ASSERT_EQ(ase_sim_create(kModel.c_str(), kFreeplayRun, &a.p), ASE_OK);
    ASSERT_EQ(ase_sim_create(kModel.c_str(), kFreeplayRun, &b.p), ASE_OK);
    const ase::ModelData m = ase::load_model(kModel);
    const double U = m.flight.resolved_speed(), rho = 2 * 500.0 / (U * U);
    ASSERT_EQ(ase_sim_set_flight(b.p, U, rho, NAN), ASE_OK) << ase_last_error();
    EXPECT_EQ(pulse_run(a.p, 1.0), pulse_run(b.p, 1.0));
    EXPECT_EQ(ase_sim_set_flight(b.p, -1.0, rho, NAN), ASE_INVALID_INPUT);
    EXPECT_NE(std::string(ase_last_error()).find("speed"), std::string::npos) << ase_last_error();
    EXPECT_EQ(ase_sim_set_flight(b.p, U, NAN, NAN), ASE_INVALID_INPUT);
}

TEST(CApi, NumericalFailureIsItsOwnCode) {
    Sim s;
    // CVODE limited to one step per output interval cannot cross the pulse.
    ASSERT_EQ(ase_sim_create(kModel.c_str(),
                             "q = 500.0\nfreeplay_deg = 0.2\n[cvode]\nmax_steps = 1\n", &s.p),
              ASE_OK)
        << ase_last_error();
    const std::size_t m = index_of(s.p, "M_ext", true);
    ASSERT_EQ(ase_sim_set_input(s.p, m, 1.0), ASE_OK);
    EXPECT_EQ(ase_sim_advance(s.p, 0.5), ASE_NUMERICAL_ERROR);
    EXPECT_FALSE(std::string(ase_last_error()).empty());
}

TEST(CApi, HandlesRunInParallelAndErrorsAreThreadLocal) {
    Sim ref;
    ASSERT_EQ(ase_sim_create(kModel.c_str(), kFreeplayRun, &ref.p), ASE_OK);
    const std::vector<double> expected = pulse_run(ref.p, 0.5);
    std::vector<double> got[2];
    std::string error_seen[2];
    auto work = [&](int i) {
        Sim s;
        if (ase_sim_create(kModel.c_str(), kFreeplayRun, &s.p) != ASE_OK) return;
        got[i] = pulse_run(s.p, 0.5);
        if (i == 1) ase_sim_advance(s.p, -1.0);  // an error on this thread only
        error_seen[i] = ase_last_error();
    };
    // An error of this thread's own; the workers' errors must not replace its message.
    ASSERT_EQ(ase_sim_output_index(ref.p, "main-thread", nullptr), ASE_INVALID_INPUT);
    const std::string main_before = ase_last_error();
    ASSERT_NE(main_before.find("index is NULL"), std::string::npos) << main_before;
    std::thread t0(work, 0), t1(work, 1);
    t0.join();
    t1.join();
    EXPECT_EQ(got[0], expected);
    EXPECT_EQ(got[1], expected);
    EXPECT_FALSE(error_seen[1].empty());
    EXPECT_EQ(error_seen[0], "");
    EXPECT_EQ(std::string(ase_last_error()), main_before);
}

TEST(CApi, Version) { EXPECT_STREQ(ase_version(), ASE_VERSION); }

}  // namespace
