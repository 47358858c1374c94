#pragma once
// Post-processing of time histories (docs/simulation.md): step metrics and LCO detection.
// SI units (angles in rad, current in A); the reporting layer converts to degrees.
#include <vector>

#include "ase/sim/simulation.hpp"

namespace ase::sim {

// Settled oscillation over the last `fraction` of the record.
struct LcoMetrics {
    double amplitude = 0;     // half peak-to-peak over the window
    double mean = 0;          // mid-range (max + min)/2 over the window
    double frequency_hz = 0;  // from upward crossings of the mid-range; 0 if fewer than 2
    int crossings = 0;        // upward mid-range crossings in the window
    // Amplitudes of the two halves of the window agree within rel_tol and the
    // amplitude exceeds amplitude_floor: a sustained (limit-cycle) oscillation.
    bool settled = false;
    bool decayed = false;     // amplitude <= amplitude_floor
    double amplitude_first_half = 0, amplitude_second_half = 0;
};

// Throws InvalidInput for mismatched/short series or fraction outside (0, 1].
LcoMetrics detect_lco(const std::vector<double>& t, const std::vector<double>& y,
                      double fraction = 0.25, double amplitude_floor = 1e-9,
                      double rel_tol = 0.05);

struct StepMetrics {
    double rise_time = 0;      // t_r5%: first time the response reaches 95 % of the step,
                               // after step_time [s]; NaN if never
    double settling_time = 0;  // after which |α − step| stays within 5 % of |step| [s]; NaN if never
    double overshoot_pct = 0;  // M_p [%]
    double ess_mean = 0, ess_half_pp = 0;  // steady-state error step − α, last 25 % [rad]
    double max_spring_deflection = 0;      // δαθ: max |α − θ| [rad]
    double cr1 = 0;  // max |current| from the step to the steady part [A]
    double cr2 = 0;  // mean current in the steady part [A]
    double cr3 = 0;  // standard deviation of the current in the steady part [A]
    double cr4 = 0;  // max |current| in the steady part [A]
};

// Step of `amplitude` [rad] applied at step_time, response α of the result.
// The closed-loop bandwidth ω_n is a frequency-response quantity, not computed here.
StepMetrics step_metrics(const SimResult& result, double amplitude, double step_time = 0);

// Sensitivity check of docs/simulation.md (rerun with the pulse scaled by 1.01): the first
// time at which two histories on the same grid differ by more than threshold; NaN if
// they never do. Throws InvalidInput for mismatched lengths or threshold <= 0.
double separation_time(const std::vector<double>& t, const std::vector<double>& a,
                       const std::vector<double>& b, double threshold);

}  // namespace ase::sim
