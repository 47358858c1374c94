#pragma once
// Match points at fixed Mach (docs/user-guide.md: Match points): the ISA altitude where the flutter
// dynamic pressure at U = M a(h) equals the atmosphere's q = (γ/2) p(h) M². Below
// that altitude the fin flutters at this Mach.
#include <optional>
#include <string>
#include <vector>

#include "ase/aeroelastic.hpp"
#include "ase/flutter.hpp"

namespace ase {

struct MatchPoint {
    double mach = 0, altitude = 0, speed = 0, density = 0, q = 0, frequency_hz = 0;
    std::string mode;
    std::string method;            // "iteration" | "root"
    int iterations = 0;            // iteration steps, or margin evaluations of the root solve
    std::vector<double> history;   // altitudes of the iterates [m]
};

struct MatchOptions {
    // Altitudes searched [m]; below sea level is the ISA's mathematical continuation
    // (the source reports match points down to -35 km, i.e. flutter-free margins).
    double altitude_lo = -35000.0;
    double altitude_hi = 40000.0;
    double tolerance = 1.0;          // on altitude [m] (root) / on U relative 1e-6 (iteration)
    double relative_tolerance = 1e-6;
    double relaxation = 0.8;         // of the iteration, as in the flutter-speed iteration
    int max_iterations = 100;
    int scan_points = 16;            // coarse altitude scan bracketing the match point
    // μ-searches in q at each airspeed: 0.01 Pa. Newton: the flutter root followed from
    // iterate to iterate, a full search confirming the last; any other algorithm: a full
    // μ-search at every iterate.
    SearchOptions search{0.01, 16, true, SearchAlgorithm::Newton, 200};
};

// Flutter q at airspeed U by the nominal μ-method on (0, q_hi]; nullopt if none.
std::optional<Crossing> flutter_q(const AeroelasticModel& model, double speed, double q_hi,
                                  const SearchOptions& options = {});

// The source's iteration (docs/user-guide.md: Match points) from altitude_start: at (ρ_j, U_j) the μ-method
// gives the flutter density ρ_{j+1} = 2 q_f / U_j², whose ISA altitude sets
// U_{j+1} = M a(h_{j+1}); an iterate that is already unstable is relaxed towards the
// previous one. The model's Mach is used. nullopt when no flutter lies within the
// densest searched atmosphere.
std::optional<MatchPoint> match_point_iterative(const AeroelasticModel& model,
                                                double altitude_start,
                                                const MatchOptions& options = {});

// Direct solve: the margin g(h) = q_f(M a(h)) - q_atm(h) is bracketed by a scan from
// altitude_hi down and its root refined by Brent's method. nullopt when the fin is
// flutter-free at this Mach over the whole altitude range.
std::optional<MatchPoint> match_point_direct(const AeroelasticModel& model,
                                             const MatchOptions& options = {});

}  // namespace ase
