#pragma once
// Private: diagonal balancing before a nonsymmetric eigenvalue solve. Eigen's EigenSolver,
// unlike LAPACK's dgeev, does not balance, and a closed loop with controller poles near
// 1e5 1/s beside structural modes near 1 1/s has entries up to 4e9: its eigenvalues'
// real parts then err by about 0.03–0.08 1/s, which moved case 13's closed-loop limit
// by 23 Pa (μ-method) and 180 Pa (p-method) at 166 kPa (docs/validation.md). Scaling by
// powers of two (Parlett and Reinsch's iteration, no permutation) changes no entry's
// mantissa, so the balanced matrix is exactly similar to A.
#include <cmath>

#include <Eigen/Dense>

namespace ase::detail {

// Replaces A by D⁻¹ A D and returns the diagonal of D.
inline Eigen::VectorXd balance_in_place(Eigen::MatrixXd& A) {
    constexpr double kRadix = 2.0;
    const Eigen::Index n = A.rows();
    Eigen::VectorXd d = Eigen::VectorXd::Ones(n);
    for (bool changed = true; changed;) {
        changed = false;
        for (Eigen::Index i = 0; i < n; ++i) {
            const double c = A.col(i).cwiseAbs().sum() - std::abs(A(i, i));
            const double r = A.row(i).cwiseAbs().sum() - std::abs(A(i, i));
            if (!(c > 0.0) || !(r > 0.0)) continue;
            // f, a power of two, brings c f² within a factor of two of r.
            double f = 1.0, cf2 = c;
            while (cf2 < r / kRadix) { f *= kRadix; cf2 *= kRadix * kRadix; }
            while (cf2 > r * kRadix) { f /= kRadix; cf2 /= kRadix * kRadix; }
            // Scale only where it lowers the row + column norm by more than 5 %.
            if (c * f + r / f < 0.95 * (c + r)) {
                A.row(i) /= f;
                A.col(i) *= f;
                d[i] *= f;
                changed = true;
            }
        }
    }
    return d;
}

}  // namespace ase::detail
