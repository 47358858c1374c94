#pragma once
// Internal: integrators of the piecewise-linear loop over one segment of constant inputs.
#include <Eigen/Dense>
#include <algorithm>
#include <functional>
#include <memory>
#include <vector>

#include "ase/sim/freeplay_system.hpp"

namespace ase::sim::detail {

// Called at each requested output time with the state and the mode there.
using Observer = std::function<void(double t, const Eigen::VectorXd& z, int mode)>;

class SegmentIntegrator {
public:
    virtual ~SegmentIntegrator() = default;
    // Integrates z (in `mode`) from t0 to t1 with the inputs u held, switching modes at
    // the guards (events appended, stats updated) and calling observe at every time of
    // out_times (ascending, inside (t0, t1]). Throws ase::NumericalError on failure.
    virtual void integrate(double t0, double t1, Eigen::VectorXd& z, int& mode,
                           const Eigen::VectorXd& u, const std::vector<double>& out_times,
                           const Observer& observe, std::vector<ContactEvent>& events,
                           SimStats& stats) = 0;
    // Builds what later integrations would build on first use (every reachable mode;
    // exact path: the propagators over the output interval h_out and its fractions), so
    // that integrate() no longer allocates. Results are unchanged. Default: nothing.
    virtual void prepare(double /*h_out*/) {}
};

std::unique_ptr<SegmentIntegrator> make_cvode_integrator(const FreeplaySystem& sys,
                                                         const CvodeOptions& options);
std::unique_ptr<SegmentIntegrator> make_exact_integrator(const FreeplaySystem& sys);

// Matrix exponential of the augmented system over h: z(h) = Phi z + Gu u + Gf.
struct Propagator {
    Eigen::MatrixXd Phi, Gu;
    Eigen::VectorXd Gf;
};
Propagator propagator(const ModeSystem& m, double h);

// y += M x for a small column-major M (y must not overlap x), as a sum of columns in
// plain loops. At the loop's sizes (a few to ~20) Eigen's dynamic-size product spends
// more in dispatch than in arithmetic, and these products are the inner loops of the
// integrators and of the controller update.
inline void add_product(const Eigen::MatrixXd& M, const double* x, double* y) {
    const Eigen::Index r = M.rows(), c = M.cols();
    const double* m = M.data();
    for (Eigen::Index j = 0; j < c; ++j) {
        const double xj = x[j];
        for (Eigen::Index i = 0; i < r; ++i) y[i] += m[i + j * r] * xj;
    }
}

// y = M x, as add_product.
inline void small_product(const Eigen::MatrixXd& M, const double* x, double* y) {
    std::fill(y, y + M.rows(), 0.0);
    add_product(M, x, y);
}

// Guard-switch limit: more than this many events at one instant is chattering.
constexpr int kMaxEventsAtInstant = 100;

}  // namespace ase::sim::detail
