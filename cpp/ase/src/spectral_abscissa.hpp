#pragma once
// Private: the spectral abscissa max Re λ(A) with one reused eigenvalue solver, so a
// search that evaluates it hundreds of times allocates its Schur workspace once. Same
// algorithm as max_real_part (bit-identical values).
#include <Eigen/Eigenvalues>

#include "ase/errors.hpp"

namespace ase::detail {

class SpectralAbscissa {
public:
    double operator()(const Eigen::MatrixXd& A) {
        if (!A.allFinite()) throw NumericalError("system matrix has non-finite entries");
        solver_.compute(A, false);
        if (solver_.info() != Eigen::Success)
            throw NumericalError("eigenvalue computation did not converge");
        return solver_.eigenvalues().real().maxCoeff();
    }

private:
    Eigen::EigenSolver<Eigen::MatrixXd> solver_;
};

}  // namespace ase::detail
