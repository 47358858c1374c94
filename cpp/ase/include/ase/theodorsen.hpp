#pragma once
// Theodorsen's function, exact and R. T. Jones' rational approximation.
#include <complex>
#include <vector>

#include "ase/indicial.hpp"

namespace ase {

// Jones' coefficients (docs/user-guide.md: Regimes and their validity); identical to Jones' Wagner-function
// approximation 1 - 0.165 e^{-0.0455 s} - 0.335 e^{-0.3 s}.
struct JonesCoefficients {
    static constexpr double c1 = 0.10805;
    static constexpr double c2 = 0.006825;
    static constexpr double c3 = 0.3455;
    static constexpr double c4 = 0.01365;
};

// Exact C(k) = H1(2)(k) / (H1(2)(k) + i H0(2)(k)) for reduced frequency k > 0.
// C(0) = 1 is returned for k = 0. Throws InvalidInput for k < 0.
std::complex<double> theodorsen(double k);

// Jones' approximation at the complex reduced Laplace variable p_bar = p b / U.
std::complex<double> theodorsen_jones(std::complex<double> p_bar);

// Wagner's function φ(s): lift growth after a step in angle of attack, s = U t / b
// semichords travelled, φ(0) = 1/2, φ(∞) = 1; p̄ L{φ}(p̄) = C(p̄) exactly. Computed from C
// by inverting the Laplace transform around its branch cut (the negative real p̄ axis):
//   φ(s) = 1 + (1/π) ∫_0^∞ Im C(x e^{iπ}) e^{-x s} dx / x,
//   C(x e^{iπ}) = (−K1(x) − iπ I1(x)) / (K0(x) − K1(x) − iπ (I0(x) + I1(x))),
// by the trapezoidal rule in ln x (the quadrature nodes are set up once, here).
class WagnerFunction {
public:
    WagnerFunction();
    // Throws InvalidInput for s < 0 or non-finite s.
    double operator()(double s) const;

private:
    std::vector<double> x_, weight_;  // nodes and weights of the ln-x rule, 1/π included
};

// Least-squares fit of `terms` exponentials to Wagner's function, φ ≈ 1 + Σ b_i e^{-β_i s}
// (fit_exponentials, variable projection on s ∈ [0, s_max]): the rational approximations
// of C(p̄) of increasing order behind [aero] fit = "reduced" of the incompressible regime.
// Its sampling: Wagner's function approaches 1 as 1 − 2/s, far more slowly than the
// compressible functions, so the fitted span is longer than FitOptions' default.
FitOptions wagner_fit_options();
ExponentialFit wagner_fit(int terms, const FitOptions& options = wagner_fit_options());

}  // namespace ase
