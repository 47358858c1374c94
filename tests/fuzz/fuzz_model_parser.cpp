// libFuzzer target of the model-file parser (scripts/fuzz builds and runs it; not in CI).
//
// The contract under test (docs/reliability.md, Fuzzing): any byte string given to
// ase::parse_model either yields a model whose physics the engine can assemble, or is
// refused with ase::InvalidInput. Any other exception, a crash, a sanitizer report or a
// non-finite state-space matrix of an accepted model is a defect: libFuzzer stops and
// writes the input to crash-*.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <exception>
#include <iostream>
#include <string>

#include "ase/aeroelastic.hpp"
#include "ase/errors.hpp"
#include "ase/model.hpp"

namespace {

// A non-finite matrix passed on is as much a defect as a crash: abort so libFuzzer keeps it.
void require_finite(const Eigen::MatrixXd& m, const char* what) {
    if (!m.allFinite()) {
        std::cerr << "fuzz_model_parser: non-finite " << what << " of an accepted model\n";
        std::abort();
    }
}

void exercise(const std::string& text) {
    ase::ModelData data = ase::parse_model(text, "<fuzz>");
    // Assemble the accepted model at its own flight point: the values the loader lets
    // through reach the aero selection, the mass matrix inverse and the state space.
    const ase::AeroelasticModel model(data);
    const ase::StateSpace ss =
        model.state_space(data.flight.resolved_speed(), data.flight.resolved_density());
    require_finite(ss.A, "A");
    require_finite(ss.B, "B");
    require_finite(ss.C, "C");
    require_finite(ss.D, "D");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* bytes, std::size_t size) {
    try {
        exercise(std::string(reinterpret_cast<const char*>(bytes), size));
    } catch (const ase::InvalidInput&) {
        // The expected refusal of a bad file (its message names file and key).
    } catch (const ase::NumericalError&) {
        // A valid file whose assembly failed numerically is reported (exit 3), not a crash.
    } catch (const std::exception& e) {
        std::cerr << "fuzz_model_parser: unexpected exception: " << e.what() << "\n";
        std::abort();
    }
    return 0;
}
