// A flight-software test harness around the simulator (no Python): the plant is Model 1
// with its EMA (Loop::Plant, exact integrator, 0.1° pitch freeplay, q̄ = 400 Pa), the
// controller is the harness's own code, a PD on the shaft angle θ its resolver senses,
//     i_k = K_p (θ_cmd − θ_k) − K_d (θ_k − θ_(k−1)) / T,
// computed at 2500 Hz (T = 0.4 ms) for a 1° step command; the simulator holds the current
// between ticks. Every tick: read θ by index, compute i, set it by index, advance one
// period; nothing allocates inside the loop (indices looked up, modes and propagators
// built by prepare(), no history recorded, the harness's own record preallocated).
//
// The same PD written as a discrete state-space controller (x_k = θ_(k−1)) and run by the
// library's own closed loop (Loop::ClosedLoop) must give the same fin angle: the harness
// loop and the library loop agree, or the example fails (exit 1). It prints the freeplay
// limit cycle the loop settles into and the per-tick wall time.
//   usage: ase_sim_stepping MODEL.toml [t_end]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>
#include <vector>

#include "ase/errors.hpp"
#include "ase/sim/metrics.hpp"
#include "ase/sim/simulation.hpp"

namespace {

constexpr double kDeg = M_PI / 180.0;
constexpr double kRate = 2500.0;         // controller rate [Hz]
constexpr double kT = 1.0 / kRate;       // tick [s]
constexpr double kKp = 50.0;             // [A/rad]
constexpr double kKd = 1.0;              // [A s/rad]
constexpr double kCommand = 1.0 * kDeg;  // step command [rad]

// The user's controller: plain state, no allocation.
struct PdController {
    double previous = 0;  // θ at the previous tick [rad]
    double step(double command, double theta) {
        const double i = kKp * (command - theta) - kKd * (theta - previous) / kT;
        previous = theta;
        return i;
    }
};

ase::sim::SimOptions plant_options(double t_end) {
    ase::sim::SimOptions o;
    o.integrator = ase::sim::Integrator::Exact;
    o.q = 400.0;
    o.t_end = t_end;
    o.output_rate = kRate;
    o.freeplay.delta = 0.1 * kDeg;
    return o;
}

}  // namespace

int main(int argc, char** argv) {
    if (argc < 2) {
        std::fprintf(stderr, "usage: %s MODEL.toml [t_end]\n", argv[0]);
        return 2;
    }
    try {
        const ase::AeroelasticModel model(ase::load_model(argv[1]));
        const double t_end = argc > 2 ? std::atof(argv[2]) : 10.0;
        if (!(t_end > 0.1)) {
            std::fprintf(stderr, "error: t_end = %s: must be > 0.1 s\n", argv[2]);
            return 2;
        }
        const auto ticks = static_cast<std::size_t>(std::llround(t_end * kRate));

        // --- the harness loop -------------------------------------------------------
        ase::sim::SimOptions o = plant_options(t_end);
        o.loop = ase::sim::Loop::Plant;
        o.recording.kind = ase::sim::Recording::Kind::None;
        ase::sim::Simulator sim(model, o);
        const std::size_t in_current = sim.input_index("current");
        const std::size_t out_theta = sim.output_index("theta");
        const std::size_t out_alpha = sim.output_index("alpha");
        sim.prepare();
        std::vector<double> t(ticks + 1), alpha(ticks + 1), tick_us(ticks);
        PdController pd;
        for (std::size_t k = 0; k <= ticks; ++k) {
            t[k] = static_cast<double>(k) * kT;
            alpha[k] = sim.output(out_alpha);
            if (k == ticks) break;
            const auto c0 = std::chrono::steady_clock::now();
            sim.set_input(in_current, pd.step(kCommand, sim.output(out_theta)));
            sim.advance_to(static_cast<double>(k + 1) * kT);
            tick_us[k] = std::chrono::duration<double, std::micro>(
                             std::chrono::steady_clock::now() - c0).count();
        }

        // --- the library's closed loop with the same PD -----------------------------
        //   x_(k+1) = θ_k,  i_k = (K_d/T) x_k + K_p θ_cmd − (K_p + K_d/T) θ_k
        ase::sim::SimOptions c = plant_options(t_end);
        c.loop = ase::sim::Loop::ClosedLoop;
        c.has_controller = true;
        ase::sim::Controller& K = c.controller;
        K.A = Eigen::MatrixXd::Zero(1, 1);
        K.B = Eigen::MatrixXd(1, 2);
        K.B << 0.0, 1.0;
        K.C = Eigen::MatrixXd::Constant(1, 1, kKd / kT);
        K.D = Eigen::MatrixXd(1, 2);
        K.D << kKp, -(kKp + kKd / kT);
        K.sample_time = kT;
        K.inputs = {"command", "theta"};
        K.outputs = {"current"};
        ase::sim::Simulator lib(model, c);
        lib.set_inputs({{"command", kCommand}});
        lib.advance_to(t_end);
        const ase::sim::SimResult& ref = lib.history();

        if (ref.alpha.size() != alpha.size()) {
            std::fprintf(stderr, "error: %zu library samples for %zu harness samples\n",
                         ref.alpha.size(), alpha.size());
            return 1;
        }
        double diff = 0;
        for (std::size_t k = 0; k < alpha.size(); ++k)
            diff = std::max(diff, std::abs(alpha[k] - ref.alpha[k]));

        const auto lco = ase::sim::detect_lco(t, alpha, 0.25, 1e-4 * kDeg);
        std::sort(tick_us.begin(), tick_us.end());
        const auto pct = [&](double p) {
            return tick_us[static_cast<std::size_t>(p * static_cast<double>(ticks - 1))];
        };
        std::printf("PD on theta (Kp %g A/rad, Kd %g A s/rad) at %g Hz, q = %g Pa, freeplay "
                    "+-%g deg, %g deg step, %.1f s: %ld contact events\n",
                    kKp, kKd, kRate, o.q, o.freeplay.delta / kDeg, kCommand / kDeg, t_end,
                    sim.stats().events);
        std::printf("fin: LCO %.4f deg about %.4f deg at %.3f Hz (settled %d)\n",
                    lco.amplitude / kDeg, lco.mean / kDeg, lco.frequency_hz,
                    static_cast<int>(lco.settled));
        std::printf("tick wall time [us] (OS preemption included): median %.2f  p99 %.2f  "
                    "max %.2f\n", pct(0.5),
                    pct(0.99), tick_us.back());
        std::printf("harness loop vs library closed loop: max |d alpha| = %.3e deg\n", diff / kDeg);
        // Both run the same engine on the same tick grid; only the order of the PD's
        // arithmetic differs (a few ulp of the current), so the fin angles agree to
        // rounding carried through the loop: 1e-9 rad is ~1e-6 of the LCO amplitude.
        return diff <= 1e-9 ? 0 : 1;
    } catch (const ase::InvalidInput& e) {
        std::fprintf(stderr, "error: %s\n", e.what());
        return 2;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "error: %s\n", e.what());
        return 3;
    }
}
