#pragma once
// A plant in feedback with a controller, joined by signal names (docs/user-guide.md: Closed-loop analyses). The
// closed loop keeps the plant's δq channel in front, so it is again a DqLft: the
// μ-method, p-sweeps and the rebuilt-plant route all apply to it unchanged.
#include <string>
#include <utility>
#include <vector>

#include "ase/aeroelastic.hpp"

namespace ase {

// (controller signal, plant signal) pairs.
using SignalPairs = std::vector<std::pair<std::string, std::string>>;

// Closes `plant` with the controller `K`:
//   measurements: controller input ← plant output, for each pair;
//   controls:     controller output → plant input, for each pair.
// Controller inputs not in `measurements` become exogenous inputs of the loop (e.g. the
// command theta_cmd), appended after the plant inputs that are not driven by the
// controller; the loop's outputs are the plant's, then the controller's.
// States: the plant's, then the controller's prefixed "K.". The algebraic loop through
// the feedthroughs is solved exactly (I − D_yu D_K must be invertible).
// Throws InvalidInput for unknown or repeated signal names, a controller output left
// unconnected, or a plant δq channel (inputs 0–1) driven by the controller;
// NumericalError if the loop is ill-posed.
DqLft close_loop(const DqLft& plant, const StateSpace& K, const SignalPairs& measurements,
                 const SignalPairs& controls);

}  // namespace ase
