#pragma once
// Controller files as asecli writes them (`asecli synth`, asecli.io.controller: JSON,
// "format": "asecli-controller", version 1; docs/controller-export.md), read into the
// simulator's Controller so that C++ harnesses run the same files as `asecli simulate`.
#include <string>
#include <vector>

#include "ase/sim/simulation.hpp"

namespace ase::sim {

// Which half of the file: the stored Tustin discretisation at the file's sample rate
// (what `asecli simulate` runs by default) or the continuous controller.
enum class ControllerForm { Discrete, Continuous };

struct ControllerSignal {
    std::string name;  // as in the file (theta_cmd, alpha_meas, u, ...)
    std::string unit;  // as in the file ("rad", "A"; "" if none was given)
};

// Everything of a controller file a harness needs. The Controllers carry the engine's
// signal names (engine_signal_name), ready for SimOptions::controller.
struct ControllerFile {
    std::string name;
    std::vector<ControllerSignal> inputs, outputs;  // file order = matrix column/row order
    std::vector<std::string> states;
    double sample_rate_hz = 0;  // [Hz]; discrete.sample_time = 1 / sample_rate_hz
    Controller continuous, discrete;
};

// The engine's name of a controller-file signal: theta_cmd -> command, u -> current,
// every other name unchanged (the mapping of asecli.simulation.engine_controller).
std::string engine_signal_name(const std::string& file_name);

// Reads and checks a controller file as the Python reader (asecli.io.controller.load_controller)
// does: format and version, every key present, signal names unique, matrix shapes against
// the state, input and output counts, finite entries (NaN/Inf refused), discrete.method = tustin,
// dt = 1/sample_rate_hz, and the discrete half equal to the Tustin discretisation of the
// continuous one (a hand-edited file with inconsistent halves is refused).
// Throws ase::InvalidInput naming the file and the key.
ControllerFile read_controller_file(const std::string& path);

// The controller of a file, discrete (default) or continuous, with the engine's signal
// names; throws as read_controller_file.
Controller load_controller(const std::string& path,
                           ControllerForm form = ControllerForm::Discrete);

}  // namespace ase::sim
