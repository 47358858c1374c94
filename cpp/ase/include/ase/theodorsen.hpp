#pragma once
// Theodorsen's function, exact and R. T. Jones' rational approximation.
#include <complex>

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

}  // namespace ase
