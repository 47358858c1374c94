#pragma once
// Private: the spectral abscissa max Re λ(A) with one reused eigenvalue solver, so a
// search that evaluates it hundreds of times allocates its Schur workspace once. Same
// algorithm as max_real_part (bit-identical values), on the balanced matrix.
#include <cmath>
#include <limits>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>

#include "ase/aeroelastic.hpp"
#include "ase/errors.hpp"
#include "balance.hpp"
#include "small_dense.hpp"

namespace ase::detail {

class SpectralAbscissa {
public:
    double operator()(const Eigen::MatrixXd& A) {
        if (!A.allFinite()) throw NumericalError("system matrix has non-finite entries");
        balanced_ = A;
        balance_in_place(balanced_);
        solver_.compute(balanced_, false);
        if (solver_.info() != Eigen::Success)
            throw NumericalError("eigenvalue computation did not converge");
        return solver_.eigenvalues().real().maxCoeff();
    }

private:
    Eigen::EigenSolver<Eigen::MatrixXd> solver_;
    Eigen::MatrixXd balanced_;
};

// The spectral abscissa of A(p) at one p and, for each direction of p, its first-order
// reach: the smallest |Re λ| / |Re λ'| over the stable eigenvalues moving towards the
// imaginary axis in that direction, λ' = yᴴ A' x / (yᴴ x) with A' = dA/dp = Bp Cp (right
// eigenvectors x, left ones the rows of X⁻¹). +inf where no eigenvalue moves towards the
// axis. A nearly defective eigenvalue (condition number κ > 1e6) counts with |λ'| in
// both directions.
struct AbscissaReach {
    double abscissa = 0;
    double reach_up = 0;    // towards larger p
    double reach_down = 0;  // towards smaller p
};

class ReachingAbscissa {
public:
    AbscissaReach operator()(const Eigen::MatrixXd& A, const Eigen::MatrixXd& Bp,
                             const Eigen::MatrixXd& Cp) {
        if (!A.allFinite()) throw NumericalError("system matrix has non-finite entries");
        // In balanced coordinates D⁻¹ A D the rate is that of D⁻¹ Bp and Cp D.
        balanced_ = A;
        const Eigen::VectorXd d = balance_in_place(balanced_);
        solver_.compute(balanced_, true);
        if (solver_.info() != Eigen::Success)
            throw NumericalError("eigenvalue computation did not converge");
        const Eigen::VectorXcd& lam = solver_.eigenvalues();
        AbscissaReach r;
        r.abscissa = lam.real().maxCoeff();
        r.reach_up = r.reach_down = std::numeric_limits<double>::infinity();
        X_ = solver_.eigenvectors();
        lu_.compute(X_);
        Xinv_ = lu_.inverse();
        W_ = Xinv_ * (d.cwiseInverse().asDiagonal() * Bp).cast<std::complex<double>>();
        Z_ = (Cp * d.asDiagonal()).cast<std::complex<double>>() * X_;
        for (Eigen::Index i = 0; i < lam.size(); ++i) {
            // Eigenvalue condition number |x| |y| / |yᴴ x| (columns of X have unit norm).
            const double kappa = Xinv_.row(i).norm();
            const double rate = (W_.row(i) * Z_.col(i)).value().real();
            if (!std::isfinite(kappa) || !std::isfinite(rate)) {
                r.reach_up = r.reach_down = 0.0;
                return r;
            }
            const double gap = -lam[i].real();
            if (gap <= 0) continue;
            if (kappa > kMaxCondition) {
                // Nearly defective (two eigenvalues about to meet or just split): the
                // sign of its rate means little, its size bounds the motion of the pair
                // over a step (the split grows like a square root, slower than the
                // tangent), so it counts in both directions.
                const double reach = gap / std::abs(rate);
                r.reach_up = std::min(r.reach_up, reach);
                r.reach_down = std::min(r.reach_down, reach);
                continue;
            }
            if (rate == 0.0) continue;
            double& reach = rate > 0 ? r.reach_up : r.reach_down;
            reach = std::min(reach, gap / std::abs(rate));
        }
        return r;
    }

    // The closed δq LFT at δq: A(δq) = A + B1 δq (I − δq D11)⁻¹ C1, A' = B1 (I − δq D11)⁻² C1.
    AbscissaReach operator()(const DqLft& lft, double dq) {
        const Eigen::Index k = lft.channels;
        const Eigen::MatrixXd X =
            Eigen::MatrixXd::Identity(k, k) - dq * lft.P.D.topLeftCorner(k, k);
        const Eigen::MatrixXd inv = inverse_of(X);
        return (*this)(lft.closed_a(dq), lft.P.B.leftCols(k) * (inv * inv),
                       lft.P.C.topRows(k));
    }

private:
    static constexpr double kMaxCondition = 1e6;
    Eigen::EigenSolver<Eigen::MatrixXd> solver_;
    Eigen::MatrixXd balanced_;
    Eigen::PartialPivLU<Eigen::MatrixXcd> lu_;
    Eigen::MatrixXcd X_, Xinv_, W_, Z_;
};

}  // namespace ase::detail
