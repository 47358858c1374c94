#include "ase/theodorsen.hpp"

#include <cmath>
#include <math.h>  // POSIX j0, j1, y0, y1

#include "ase/errors.hpp"

namespace ase {

std::complex<double> theodorsen(double k) {
    require(std::isfinite(k) && k >= 0, "reduced frequency k", k, ">= 0");
    if (k == 0.0) return {1.0, 0.0};
    // Hankel functions of the second kind: H_n(2) = J_n - i Y_n. The POSIX integer-order
    // Bessel functions, not std::cyl_bessel_j/cyl_neumann: those compute J and Y together
    // at each of their four calls, 12 times the cost (0.49 against 0.04 µs per C(k), most
    // of a p-k iteration's aerodynamics); C(k) agrees to 1e-13 (tests/cpp/test_theodorsen.cpp).
    const std::complex<double> H0(::j0(k), -::y0(k));
    const std::complex<double> H1(::j1(k), -::y1(k));
    const std::complex<double> i(0.0, 1.0);
    return H1 / (H1 + i * H0);
}

std::complex<double> theodorsen_jones(std::complex<double> p) {
    using J = JonesCoefficients;
    return 0.5 + (J::c1 * p + J::c2) / (p * p + J::c3 * p + J::c4);
}

WagnerFunction::WagnerFunction() {
    // ln x from -30 to ln 60: below, Im C(x e^{iπ})/x -> -π contributes < 1e-13; above,
    // Im C decays as e^{-2x}. The integrand is smooth in ln x, where the trapezoidal
    // rule converges fast (checked against φ(0) = 1/2 and the transform in the tests).
    constexpr int kNodes = 3000;
    const double u_lo = -30.0, u_hi = std::log(60.0), h = (u_hi - u_lo) / (kNodes - 1);
    const std::complex<double> i_pi(0.0, M_PI);
    x_.reserve(kNodes);
    weight_.reserve(kNodes);
    for (int j = 0; j < kNodes; ++j) {
        const double x = std::exp(u_lo + j * h);
        const double K0 = std::cyl_bessel_k(0.0, x), K1 = std::cyl_bessel_k(1.0, x);
        const double I0 = std::cyl_bessel_i(0.0, x), I1 = std::cyl_bessel_i(1.0, x);
        const std::complex<double> C = (-K1 - i_pi * I1) / (K0 - K1 - i_pi * (I0 + I1));
        const double end = (j == 0 || j == kNodes - 1) ? 0.5 : 1.0;
        x_.push_back(x);
        weight_.push_back(end * h * C.imag() / M_PI);  // dx / x = d(ln x)
    }
}

double WagnerFunction::operator()(double s) const {
    require(std::isfinite(s) && s >= 0, "Wagner function argument s", s, ">= 0");
    double sum = 0.0;
    for (std::size_t j = 0; j < x_.size(); ++j) sum += weight_[j] * std::exp(-x_[j] * s);
    return 1.0 + sum;
}

FitOptions wagner_fit_options() {
    FitOptions o;
    o.s_max = 100.0;
    o.samples = 1001;
    return o;
}

ExponentialFit wagner_fit(int terms, const FitOptions& options) {
    const WagnerFunction phi;
    return fit_exponentials([&](double s) { return phi(s); }, 1.0, terms, options);
}

}  // namespace ase
