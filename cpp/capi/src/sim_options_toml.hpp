#pragma once
// The simulator options of the C API (and the FMU) as TOML text (docs/c-api.md, "Options").
#include <string>

#include "ase/sim/simulation.hpp"

namespace ase::capi {

// Options parsed from `text`; `source` names the text in error messages ("options").
// Every key is checked (type, range; unknown keys refused with a "did you mean" hint)
// and the result passes SimOptions::validate(). A closed loop reads its controller file
// (key `controller`, a path relative to the working directory). Throws InvalidInput
// naming the key.
sim::SimOptions parse_sim_options(const std::string& text, const std::string& source);

}  // namespace ase::capi
