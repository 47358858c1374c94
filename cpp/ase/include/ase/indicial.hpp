#pragma once
// Indicial (step-response) aerodynamic functions for the compressible regimes
// (docs/user-guide.md: Regimes and their validity). s = U t / b is the distance travelled in semichords.
//
// Lift and moment about the elastic axis (EA), "Theodorsen" notation:
//   L    = q S      [2π ∫φ_c  ẇ1 dτ + 4π (b/U) ∫φ_cq  ẇ2 dτ]
//   M_ea = q S (2b) [2π ∫φ_cM ẇ1 dτ + 4π (b/U) ∫φ_cMq ẇ2 dτ]
//   w1 = α + ḣ/U,  w2 = α̇.
#include <complex>
#include <functional>
#include <string>
#include <vector>

namespace ase {

// φ(s) = b0 + Σ b_i exp(-β_i s), β_i > 0.
struct ExponentialSum {
    double b0 = 0.0;
    std::vector<double> b, beta;

    double operator()(double s) const;
    double initial_value() const;               // φ(0) = b0 + Σ b_i
    double final_value() const { return b0; }   // φ(∞)
    std::size_t terms() const { return b.size(); }
    // Response of ∫φ(s - σ) w'(σ) dσ to w in the reduced Laplace variable p̄ = p b/U:
    // b0 + Σ b_i p̄ / (p̄ + β_i).
    std::complex<double> transfer(std::complex<double> p_bar) const;
    // Throws InvalidInput (naming `what`) for non-finite coefficients, β <= 0, or
    // b and beta of different lengths.
    void check(const std::string& what) const;
};

ExponentialSum operator+(const ExponentialSum& x, const ExponentialSum& y);
ExponentialSum operator*(double k, const ExponentialSum& x);
// Terms with equal β (relative 1e-12) merged, zero terms dropped.
ExponentialSum simplified(const ExponentialSum& x);

// The four functions of one Mach number.
struct IndicialSet {
    double mach = 0.0;
    std::string source;  // e.g. "mazelsky-drischler", "generic-subsonic", "supersonic-linear"
    ExponentialSum c, cM, cq, cMq;
};

// Mazelsky notation (pivot at the 3/4 chord, moment about the 1/4 chord) to the EA
// notation for EA position a (semichords aft of mid-chord): X = a/2 - 1/4,
// Y = a/2 + 1/4, φ_c = φ'_c, φ_cM = φ'_cM + Y φ'_c, φ_cq = φ'_cq - X φ'_c,
// φ_cMq = φ'_cMq + Y φ'_cq - X φ'_cM - X Y φ'_c.
IndicialSet mazelsky_to_elastic_axis(const IndicialSet& mazelsky, double a);

// Least-squares fit of `terms` exponentials to φ on s ∈ [0, s_max] (samples s_k = k h,
// h = s_max / (samples - 1)) with b0 fixed. For given exponents the amplitudes are the
// linear least-squares solution, so only log β is iterated (variable projection,
// Levenberg–Marquardt), subject to
//   0.1 / s_max <= β_1,  β_{i+1} >= min_exponent_ratio β_i,  β_n <= 1 / h,
// and started from fixed spreads of exponents and from the (terms - 1)-term optimum
// with one exponent added, so a fit with more terms never has a larger residual.
// The returned optimum may lie on these bounds, which the counts below report: at a
// pair at the minimum ratio the residual would fall further as the two exponents
// approach, towards a merged pair with diverging, cancelling amplitudes.
// residual = Σ (fit - φ)^2 over the samples; β ascending. Throws InvalidInput for bad
// arguments and NumericalError when no start reaches a stationary point.
struct ExponentialFit {
    ExponentialSum fit;
    double residual = 0.0;
    int iterations = 0;                // LM iterations over all starts, fewer terms included
    int pairs_at_min_ratio = 0;        // neighbours with β_{i+1} = min_exponent_ratio β_i
    int exponents_at_band_edge = 0;    // β at 0.1 / s_max or 1 / h
};
struct FitOptions {
    double s_max = 35.0;
    int samples = 351;
    int max_iterations = 500;          // per start
    double min_exponent_ratio = 1.05;  // fit_exponentials only
};
ExponentialFit fit_exponentials(const std::function<double(double)>& phi, double b0, int terms,
                                const FitOptions& options = {});

}  // namespace ase
