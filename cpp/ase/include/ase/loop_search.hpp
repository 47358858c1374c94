#pragma once
// Searches on a closed loop (docs/user-guide.md: Closed-loop analyses): the physical ASE plant of a fin closed with a
// continuous controller by signal names, rebuilt and closed again at every evaluated
// point. The rebuilt-plant limits are the independent route beside mu_search on the
// loop's δq LFT; the grid searches find every stability boundary along airspeed
// (envelopes), altitude (Mach lines) and the equivalent pitch stiffness of freeplay
// (describing-function LCOs).
#include <vector>

#include "ase/aeroelastic.hpp"
#include "ase/closed_loop.hpp"
#include "ase/flutter.hpp"

namespace ase {

// ase_plant(model) in feedback with the controller K (close_loop's signal pairs).
class ControlLoop {
public:
    // Throws InvalidInput when the signals do not connect (checked on the plant at the
    // model's flight speed) or the controller is not a valid system.
    ControlLoop(AeroelasticModel model, StateSpace controller, SignalPairs measurements,
                SignalPairs controls);

    const AeroelasticModel& model() const { return model_; }
    const StateSpace& controller() const { return controller_; }

    // The closed loop at airspeed U [m/s] around q0 [Pa] (q0 < 0 is the mathematical
    // continuation of the plant); δq channel first.
    DqLft lft(double speed, double q0) const;
    // The same with the fin's pitch spring k_αθ replaced by k_alpha (> 0) [N m/rad].
    DqLft lft(double speed, double q0, double k_alpha) const;
    // The same controller and signals on another model (e.g. reselected at another Mach).
    ControlLoop with_model(AeroelasticModel model) const;

private:
    DqLft close(const AeroelasticModel& model, double speed, double q0) const;

    AeroelasticModel model_;
    StateSpace controller_;
    SignalPairs measurements_, controls_;
};

// p-method limits of the loop: the plant rebuilt at each q (absolute [Pa], at airspeed U)
// and closed again; the two-sided first-crossing search of mu_search (same options, same
// result fields) from q0 on [q_lo, q_hi]. Crossing modes are labelled from the loop's
// states. Throws InvalidInput for a range not containing q0 or U <= 0.
SearchResult loop_q_search_rebuild(const ControlLoop& loop, double speed, double q0, double q_lo,
                                   double q_hi, const SearchOptions& options = {});

// A stability boundary found on a grid.
struct LoopBoundary {
    double value = 0;             // varied quantity at the boundary, refined to the tolerance
    bool becomes_stable = false;  // the loop is unstable on the grid's start side of it
};

// Every sign change of the loop's spectral abscissa along a grid of one quantity.
struct GridBoundaries {
    std::vector<LoopBoundary> boundaries;  // in grid order
    bool unstable_at_start = false;        // at the first grid point
    bool unstable_at_end = false;          // at the last grid point
    int evaluations = 0;
};

// Options of the grid searches: each sign change between neighbouring grid points is
// refined by `algorithm` to `tolerance` in the varied quantity.
struct GridOptions {
    double tolerance = 1e-3;
    SearchAlgorithm algorithm = SearchAlgorithm::Bisection;
    int max_iterations = 200;
};

// One altitude of loop_envelope.
struct LoopEnvelopeLine {
    double altitude = 0, density = 0;      // [m], [kg/m^3]
    double speed_lo = 0, speed_hi = 0;     // scanned airspeeds [m/s]
    GridBoundaries speed;                  // boundaries in airspeed, increasing speed
};

// Stability boundaries in airspeed per ISA altitude: the loop at (U, ½ρ(h)U²) on `points`
// equally spaced speeds from speed_lo up to where q reaches q_max [Pa] or the Mach
// reaches max_mach (at least 2 speed_lo). Throws InvalidInput for q_max <= 0,
// points < 2, no altitudes, or a model with Mach-dependent aerodynamics.
std::vector<LoopEnvelopeLine> loop_envelope(const ControlLoop& loop,
                                            const std::vector<double>& altitudes, double q_max,
                                            int points, const GridOptions& options,
                                            double speed_lo = 0.5, double max_mach = 0.8,
                                            const Progress& progress = {});

// Stability boundaries along the ISA line at the loop model's Mach (U = M a(h),
// q = ½ρ(h)U²), altitudes scanned in the given order (the caller's grid, e.g. from the
// top down). Throws InvalidInput for fewer than two altitudes or a model without Mach.
GridBoundaries loop_mach_line(const ControlLoop& loop, const std::vector<double>& altitudes,
                              const GridOptions& options);

// A describing-function LCO of the loop with freeplay in the transmission: the
// equivalent stiffness k_eq of the fin's spring k_αθ where the loop is neutrally stable.
struct LoopLcoCrossing {
    double k_eq = 0;                 // [N m/rad]
    double frequency_hz = 0;         // of the critical eigenvalue at k_eq
    bool stable = false;             // unstable just below k_eq, stable just above
    // |α| / |α − θ| of the critical eigenvector: fin pitch per spring deflection.
    double pitch_per_deflection = 0;
};

struct LoopLco {
    std::vector<LoopLcoCrossing> crossings;  // increasing k_eq
    bool linear_unstable = false;            // the loop with the full spring k_αθ
    int evaluations = 0;
};

// k_eq scanned on scan_points equal intervals of [0, k_αθ] (k_eq = 0 taken as 1e-9 k_αθ,
// a free hinge) and each boundary refined to tolerance·k_αθ; the loop at (U, q) must
// have outputs "alpha" and "theta". Throws InvalidInput for U <= 0, q < 0,
// scan_points < 1 or a non-positive tolerance.
LoopLco loop_lco_crossings(const ControlLoop& loop, double speed, double q, int scan_points,
                           const GridOptions& options);

}  // namespace ase
