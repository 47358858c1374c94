// Embedding example: load a model file and find its flutter dynamic pressure at
// the flight-point airspeed with the nominal μ-method; given a controller file (as
// `asecli synth` writes it), also close the loop with it for a 1° step (ase::sim).
#include <ase/aeroelastic.hpp>
#include <ase/errors.hpp>
#include <ase/flutter.hpp>
#include <ase/sim/controller_file.hpp>
#include <ase/sim/simulation.hpp>
#include <cmath>
#include <cstdio>

namespace {

// 0.5 s of the closed loop after a 1° step command, with the discrete controller of the
// file at the flight point: the fin angle at the end [deg].
double step_response_deg(const ase::AeroelasticModel& model, const ase::sim::Controller& K) {
    ase::sim::SimOptions o;
    o.loop = ase::sim::Loop::ClosedLoop;
    o.has_controller = true;
    o.controller = K;
    o.t_end = 0.5;
    ase::sim::Simulator sim(model, o);
    sim.set_inputs({{"command", M_PI / 180.0}});
    sim.advance_to(o.t_end);
    return sim.outputs().at("alpha") * 180.0 / M_PI;
}

}  // namespace

int main(int argc, char** argv) {
    if (argc != 2 && argc != 3) {
        std::fprintf(stderr, "usage: %s MODEL.toml [K.json]\n", argv[0]);
        return 2;
    }
    try {
        const ase::AeroelasticModel model(ase::load_model(argv[1]));
        const double U = model.data().flight.resolved_speed();
        const double q0 = model.data().flight.dynamic_pressure();
        const ase::SearchResult r = ase::mu_search(model.dq_lft(U, q0), q0, q0 + 2000.0);
        if (!r.upper) {
            std::printf("no flutter within q0 + 2000 Pa\n");
        } else {
            std::printf("flutter q = %.2f Pa at U = %.2f m/s, f = %.3f Hz (%s mode)\n",
                        r.upper->q, U, r.upper->frequency_hz, r.upper->mode.c_str());
        }
        if (argc == 3) {
            const ase::sim::ControllerFile f = ase::sim::read_controller_file(argv[2]);
            const double alpha = step_response_deg(model, f.discrete);
            if (!std::isfinite(alpha)) throw ase::NumericalError("non-finite fin angle");
            std::printf("controller %s: %zu states at %g Hz; 1 deg step: alpha(0.5 s) = %.4f deg\n",
                        f.name.c_str(), f.states.size(), f.sample_rate_hz, alpha);
        }
        return 0;
    } catch (const ase::InvalidInput& e) {
        std::fprintf(stderr, "error: %s\n", e.what());
        return 2;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "numerical failure: %s\n", e.what());
        return 3;
    }
}
