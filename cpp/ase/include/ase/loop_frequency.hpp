#pragma once
// Stability limits in q with the aerodynamics as a frequency-domain transfer
// (docs/aero-error.md): the exact aerodynamics of the model (exact Theodorsen, all-terms
// indicial transfers, exact linearised supersonic functions), which no finite state space
// holds, or, as the check of the route, the state-space realisation's own transfer.
//
// The aerodynamic forces enter the fin as generalised forces q Q(s) x, x = [h, α]. Without
// them (q = 0) the system — fin alone, or the ASE plant closed with its controller — is a
// state space G(s) from those forces to x, so the loop's characteristic function is
//   det(sI − A0) · det(I − q Q(s) G(s)).
// The neutrally stable points are the real q = 1/ν of the eigenvalues ν of Q(jω) G(jω)
// (the k-method determinant of pk.hpp, extended to the loop); how many roots lie in the
// right half plane between them is counted by the Nyquist criterion on
// det(I − q Q(jω) G(jω)) over ω in [0, ∞) plus the unstable eigenvalues of A0 — exact for
// non-rational Q, which is analytic in the right half plane.
#include "ase/aeroelastic.hpp"
#include "ase/flutter.hpp"
#include "ase/loop_search.hpp"

namespace ase {

// Which generalised force per unit q closes the loop.
enum class FrequencyAero {
    Exact,     // AeroelasticModel::exact_force
    Realised,  // the state-space model's own Q(jω) (AeroOperator::transfer): the check
};

struct FrequencySearchOptions {
    // Log-spaced ω grid from 10^-decades_below min|λ(A0)| to 10^decades_above max|λ(A0)|,
    // points_per_decade per decade, plus ω = 0. Each grid interval is bisected (in ln ω)
    // while the phase of det(I − q Q G) turns by more than π/4 across it, up to
    // max_refinements times, for the Nyquist count of every tested q. The top of the grid
    // stands for ω → ∞: one decade above the fastest pole M(jω) is at its asymptote.
    int points_per_decade = 400;
    double decades_below = 3.0, decades_above = 1.0;
    int max_refinements = 40;
    // Each complex pole λ of A0 also gets 2 points_per_pole + 1 equally spaced
    // frequencies over Im λ ± 20 |Re λ|, its resonance, which the log grid may step over.
    // Crossings the scan still misses are found by bisecting the count in q.
    int points_per_pole = 40;
};

// First instabilities of the loop above and below q0 on [q_lo, q_hi] at airspeed U: the
// neutral-stability q nearest q0 on each side beyond which the Nyquist count of unstable
// roots leaves 0 (Crossing.eigenvalue = jω there, no mode label); from an unstable q0 only
// unstable_at_start (as loop_q_search_rebuild without boundary_when_unstable).
// evaluations = frequency responses computed. Throws InvalidInput for U <= 0 or a range
// not containing q0, NumericalError when A0 has an eigenvalue on the imaginary axis or
// the count does not resolve to an integer.
SearchResult loop_q_search_frequency(const ControlLoop& loop, double speed, double q0,
                                     double q_lo, double q_hi, FrequencyAero aero,
                                     const FrequencySearchOptions& options = {});

// The fin alone (shaft held, no actuator or controller): the open-loop counterpart, whose
// boundaries with the exact aerodynamics are the p-k method's zero-damping crossings.
SearchResult q_search_frequency(const AeroelasticModel& model, double speed, double q0,
                                double q_lo, double q_hi, FrequencyAero aero,
                                const FrequencySearchOptions& options = {});

}  // namespace ase
