#pragma once
// Flutter searches on the AE model (docs/user-guide.md: Flutter methods): p-method sweeps,
// nominal μ-method (exact eigenvalue search over the repeated real δq),
// real-μ frequency sweep, flutter speed at fixed density, divergence, envelope.
#include <complex>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "ase/aeroelastic.hpp"
#include "ase/modes.hpp"

namespace ase {

// Called with (done, total) during long operations; may be empty.
using Progress = std::function<void(int, int)>;

Sweep p_sweep_q(const DqLft& lft, const std::vector<double>& q_values,
                const Progress& progress = {});
Sweep p_sweep_speed(const AeroelasticModel& model, double density,
                    const std::vector<double>& speeds, const Progress& progress = {});

struct Crossing {
    double value = 0;          // varied quantity at the crossing (q [Pa] or U [m/s])
    double q = 0;              // absolute dynamic pressure [Pa]
    double delta_q = 0;        // q - q0 [Pa] (0 for speed searches)
    double speed = 0;          // [m/s]
    double frequency_hz = 0;
    std::complex<double> eigenvalue;
    std::string mode;          // label of the critical mode
};

// Newton: mu_search follows the critical eigenvalue from the scan's bracket by Newton's
// method on det(I − δq M(jω)) = 0 (one eigen-decomposition to start, two to certify the
// sign change within the tolerance) and falls back on Brent where that fails; the other
// searches, which have no δq LFT, use Brent for it.
enum class SearchAlgorithm { Bisection, Brent, Newton };

struct SearchOptions {
    double tolerance = 0.01;   // on the varied quantity (Pa or m/s)
    int scan_points = 16;      // coarse scan per direction that brackets the first crossing
    bool count_crossings = true;  // finish the scan to count further boundaries (else stop
                                  // at the first bracket: same first crossing, fewer evaluations)
    SearchAlgorithm algorithm = SearchAlgorithm::Brent;
    int max_iterations = 200;
    // Adaptive scan (mu_search, loop_q_search_rebuild): steps bounded by the eigenvalues'
    // first-order reach of the imaginary axis (dλ/dq from left/right eigenvectors), never
    // shorter than the uniform scan's step (range / scan_points) nor longer than
    // max_stride of them: long steps where the loop is well damped, uniform ones near a
    // crossing.
    bool adaptive_scan = false;
    int max_stride = 8;
    // Start already unstable: false stops there (unstable_at_start, no crossings: what the
    // match-point and closed-loop drivers expect); true scans on from the start in each
    // direction for the first sign change, the boundary of the unstable region that holds
    // the start (upper/lower are then where the system becomes stable).
    bool boundary_when_unstable = false;
};

struct SearchResult {
    double lo = 0, hi = 0;      // searched range of the varied quantity
    bool unstable_at_start = false;
    // Nearest sign change of the margin on each side of the start: stable -> unstable from
    // a stable start, unstable -> stable from an unstable one (boundary_when_unstable).
    std::optional<Crossing> upper, lower;
    int upper_crossings = 0;    // sign changes seen on the scan above / below the start
    int lower_crossings = 0;
    int evaluations = 0;
};

// Nominal μ-method: first instability of F_u(P, δq I2) for δq in (0, q_hi - q0]
// (upper) and [q_lo - q0, 0) (lower). Absolute bounds in Pa; q_lo may be negative
// (mathematical continuation), q_lo <= q0 <= q_hi required.
SearchResult mu_search(const DqLft& lft, double q_lo, double q_hi,
                       const SearchOptions& options = {});

// p-method counterpart of mu_search: the model rebuilt at rho = 2q/U^2 for every
// q (no LFT), the independent route for the δq closure.
SearchResult q_search_rebuild(const AeroelasticModel& model, double speed, double q0, double q_lo,
                              double q_hi, const SearchOptions& options = {});

// Same search, varying U at fixed density (model rebuilt at every U).
SearchResult speed_search(const AeroelasticModel& model, double density, double speed0,
                          double speed_lo, double speed_hi, const SearchOptions& options = {});

// Genuine frequency sweep of real μ for the repeated real δq block (δq I2, or δq In on
// a modal model's n channels, one per mode): at each ω the real
// eigenvalues λ of M(jω) = C1 (jωI - A)^-1 B1 + D11 give destabilising δq = 1/λ.
// Returns the smallest positive (sign = +1) or negative (sign = -1) such δq,
// found where an eigenvalue of M crosses the real axis.
struct RealMuPeak {
    double mu = 0;             // 1/|δq*| [1/Pa]
    double delta_q = 0;        // [Pa]
    double omega = 0;          // [rad/s]
};
std::optional<RealMuPeak> real_mu_sweep(const DqLft& lft, int sign,
                                        const std::vector<double>& omegas);
// Both signs from one sweep (the same frequency responses serve both).
struct RealMuPeaks {
    std::optional<RealMuPeak> positive, negative;  // smallest δq > 0 and δq < 0
};
RealMuPeaks real_mu_peaks(const DqLft& lft, const std::vector<double>& omegas);

// Flutter speed at fixed density by the source's iteration (docs/user-guide.md: Flutter methods):
// U_{j+1} = sqrt(2 q_j / rho) with q_j from the μ-method at U_j; relaxation
// U_j = U_{j-1} + n (U_j - U_{j-1}) when the start point is already unstable.
struct FlutterSpeed {
    double speed = 0, q = 0, frequency_hz = 0;
    std::string mode;
    int iterations = 0;
    std::vector<double> history;  // U_j [m/s]
};
struct IterationOptions {
    double relative_tolerance = 0.01;
    double relaxation = 0.8;
    int max_iterations = 100;
    double q_span = 2000.0;   // μ-search span above q_j [Pa]
};
// std::nullopt when no instability lies within q_span of an iterate.
std::optional<FlutterSpeed> flutter_speed_iterative(const AeroelasticModel& model, double density,
                                                    double speed_start,
                                                    const IterationOptions& options = {});

// Divergence (static) dynamic pressure: smallest q > 0 with det(K - q Q(0)) = 0.
// std::nullopt where none exists (EA ahead of the aerodynamic centre).
std::optional<double> divergence_q(const AeroelasticModel& model);

// Flutter envelope: flutter speed (direct root solve in U) at each altitude.
struct EnvelopePoint {
    double altitude = 0, density = 0, speed = 0, q = 0, frequency_hz = 0, mach = 0;
};
std::vector<EnvelopePoint> flutter_envelope(const AeroelasticModel& model,
                                            const std::vector<double>& altitudes,
                                            double speed_lo, double speed_hi,
                                            const SearchOptions& options = {},
                                            const Progress& progress = {});

}  // namespace ase
