// The only translation unit that includes SUNDIALS: CVODE (BDF, Newton with the exact
// Newton matrix of the active mode, root functions on the mode's guards).
#include <cvode/cvode.h>
#include <cvode/cvode_ls.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sundials/sundials_linearsolver.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <exception>
#include <limits>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <type_traits>
#include <utility>

#include "ase/errors.hpp"
#include "integrators.hpp"

namespace ase::sim::detail {
namespace {

// ---- owning, move-only wrappers with custom deleters --------------------------------
struct ContextDeleter {
    void operator()(SUNContext c) const { SUNContext_Free(&c); }
};
struct VectorDeleter {
    void operator()(N_Vector v) const { N_VDestroy(v); }
};
struct SolverDeleter {
    void operator()(SUNLinearSolver s) const { SUNLinSolFree(s); }
};
struct CvodeDeleter {
    void operator()(void* mem) const { CVodeFree(&mem); }
};
using ContextPtr = std::unique_ptr<std::remove_pointer_t<SUNContext>, ContextDeleter>;
using VectorPtr = std::unique_ptr<std::remove_pointer_t<N_Vector>, VectorDeleter>;
using SolverPtr = std::unique_ptr<std::remove_pointer_t<SUNLinearSolver>, SolverDeleter>;
using CvodePtr = std::unique_ptr<void, CvodeDeleter>;

// ---- vector kernels -------------------------------------------------------------------
// The SUNDIALS of the development platform (Debian 6.4.1+dfsg1-3) is compiled without
// optimisation: its serial-vector kernels were ~45 % of a closed-loop run (8 states,
// ~17 BDF steps per 0.4 ms controller sample, dozens of vector operations per step).
// The integrator's vectors keep the serial layout but carry these kernels; CVODE's
// internal vectors are clones and inherit them. Operations not replaced here (not on
// CVODE's BDF path with this setup) keep the library's.
// (Plain loops: at n ≈ 8 Eigen's alignment handling for runtime sizes costs as much as
// the arithmetic.)
template <class F>
void each(N_Vector z, F f) {
    const sunindextype n = NV_LENGTH_S(z);
    for (sunindextype i = 0; i < n; ++i) f(i);
}

void k_linearsum(realtype a, N_Vector x, realtype b, N_Vector y, N_Vector z) {
    const realtype *xd = NV_DATA_S(x), *yd = NV_DATA_S(y);
    realtype* zd = NV_DATA_S(z);
    each(z, [&](sunindextype i) { zd[i] = a * xd[i] + b * yd[i]; });
}
void k_const(realtype c, N_Vector z) {
    realtype* zd = NV_DATA_S(z);
    each(z, [&](sunindextype i) { zd[i] = c; });
}
void k_prod(N_Vector x, N_Vector y, N_Vector z) {
    const realtype *xd = NV_DATA_S(x), *yd = NV_DATA_S(y);
    realtype* zd = NV_DATA_S(z);
    each(z, [&](sunindextype i) { zd[i] = xd[i] * yd[i]; });
}
void k_div(N_Vector x, N_Vector y, N_Vector z) {
    const realtype *xd = NV_DATA_S(x), *yd = NV_DATA_S(y);
    realtype* zd = NV_DATA_S(z);
    each(z, [&](sunindextype i) { zd[i] = xd[i] / yd[i]; });
}
void k_scale(realtype c, N_Vector x, N_Vector z) {
    const realtype* xd = NV_DATA_S(x);
    realtype* zd = NV_DATA_S(z);
    each(z, [&](sunindextype i) { zd[i] = c * xd[i]; });
}
void k_abs(N_Vector x, N_Vector z) {
    const realtype* xd = NV_DATA_S(x);
    realtype* zd = NV_DATA_S(z);
    each(z, [&](sunindextype i) { zd[i] = std::abs(xd[i]); });
}
void k_inv(N_Vector x, N_Vector z) {
    const realtype* xd = NV_DATA_S(x);
    realtype* zd = NV_DATA_S(z);
    each(z, [&](sunindextype i) { zd[i] = 1.0 / xd[i]; });
}
void k_addconst(N_Vector x, realtype b, N_Vector z) {
    const realtype* xd = NV_DATA_S(x);
    realtype* zd = NV_DATA_S(z);
    each(z, [&](sunindextype i) { zd[i] = xd[i] + b; });
}
realtype k_maxnorm(N_Vector x) {
    const realtype* xd = NV_DATA_S(x);
    realtype m = 0;
    each(x, [&](sunindextype i) { m = std::max(m, std::abs(xd[i])); });
    return m;
}
realtype k_wrmsnorm(N_Vector x, N_Vector w) {
    const realtype *xd = NV_DATA_S(x), *wd = NV_DATA_S(w);
    realtype s = 0;
    each(x, [&](sunindextype i) { s += (xd[i] * wd[i]) * (xd[i] * wd[i]); });
    return std::sqrt(s / static_cast<realtype>(NV_LENGTH_S(x)));
}
// The fused operations run element by element: z may be one of the inputs.
int k_linearcombination(int nv, realtype* c, N_Vector* X, N_Vector z) {
    realtype* zd = NV_DATA_S(z);
    each(z, [&](sunindextype j) {
        realtype s = 0;
        for (int i = 0; i < nv; ++i) s += c[i] * NV_DATA_S(X[i])[j];
        zd[j] = s;
    });
    return 0;
}
int k_scaleaddmulti(int nv, realtype* a, N_Vector x, N_Vector* Y, N_Vector* Z) {
    for (int i = 0; i < nv; ++i) {
        const realtype *xd = NV_DATA_S(x), *yd = NV_DATA_S(Y[i]);
        realtype* zd = NV_DATA_S(Z[i]);
        each(x, [&](sunindextype j) { zd[j] = a[i] * xd[j] + yd[j]; });
    }
    return 0;
}
int k_scalevectorarray(int nv, realtype* c, N_Vector* X, N_Vector* Z) {
    for (int i = 0; i < nv; ++i) k_scale(c[i], X[i], Z[i]);
    return 0;
}

void use_compiled_kernels(N_Vector v) {
    N_Vector_Ops o = v->ops;
    o->nvlinearsum = k_linearsum;
    o->nvconst = k_const;
    o->nvprod = k_prod;
    o->nvdiv = k_div;
    o->nvscale = k_scale;
    o->nvabs = k_abs;
    o->nvinv = k_inv;
    o->nvaddconst = k_addconst;
    o->nvmaxnorm = k_maxnorm;
    o->nvwrmsnorm = k_wrmsnorm;
    o->nvlinearcombination = k_linearcombination;
    o->nvscaleaddmulti = k_scaleaddmulti;
    o->nvscalevectorarray = k_scalevectorarray;
}

template <class P>
P created(P p, const char* what) {
    if (!p) throw NumericalError(std::string("SUNDIALS: could not create ") + what);
    return p;
}

// Data the C callbacks see. Callbacks are noexcept: they store the exception.
struct CallbackData {
    const ModeSystem* sys = nullptr;  // active mode
    const std::vector<Guard>* guards = nullptr;
    Eigen::VectorXd u, fu;  // inputs and E u + f
    std::exception_ptr error;
    std::string last_message;  // from the SUNDIALS error handler
};

// Per mode: the linear system and its guards.
struct ModeData {
    ModeSystem sys;
    std::vector<Guard> guards;
};

// Newton matrix I − γ A of the active mode, factored and solved here (a SUNDIALS
// "matrix-embedded" linear solver: CVODE passes only right-hand sides). Each mode is
// linear, so this is the exact Newton matrix; it is re-factored when γ or the mode
// changed (about every second solve: γ follows the step size and order). CVODE's dense
// path instead re-forms and re-factors I − γ' J from a saved Jacobian only when γ has
// drifted by 30 %, iterates with the stale γ' in between, and was a third of the run
// time. Plain loops: at n ≈ 8 Eigen's dynamic-size LU spends more in dispatch than in
// arithmetic.
class NewtonSolver {
public:
    void* cvode = nullptr;
    long factorizations = 0;

    void set_mode(const ModeData& m) {
        A_ = &m.sys.A;
        const auto n = A_->rows();
        lu_.resize(n, n);
        piv_.resize(static_cast<std::size_t>(n));
        fixed_.clear();
        for (Eigen::Index r = 0; r < n; ++r)
            if (A_->row(r).isZero(0)) fixed_.push_back(r);
        fixed_b_.resize(fixed_.size());
        gamma_ = std::numeric_limits<double>::quiet_NaN();
    }

    // x = (I − γ A)⁻¹ b; false if I − γ A is singular to working precision.
    bool solve(double gamma, const double* b, double* x) {
        const Eigen::Index n = lu_.rows();
        if (!(gamma == gamma_) && !factor(gamma)) return false;
        const double* a = lu_.data();  // column-major, a[i + j n]: L below (unit), U on/above
        for (std::size_t j = 0; j < fixed_.size(); ++j) fixed_b_[j] = b[fixed_[j]];  // (x may be b)
        std::copy(b, b + n, x);
        for (Eigen::Index k = 0; k < n; ++k) {
            std::swap(x[k], x[piv_[static_cast<std::size_t>(k)]]);
            for (Eigen::Index i = k + 1; i < n; ++i) x[i] -= a[i + k * n] * x[k];
        }
        for (Eigen::Index k = n - 1; k >= 0; --k) {
            x[k] /= a[k + k * n];
            for (Eigen::Index i = 0; i < k; ++i) x[i] -= a[i + k * n] * x[k];
        }
        // A row of I − γ A that is the unit row (no dynamics: a jammed shaft) solves to
        // b there exactly; pivoting may have mixed rounding into it. (The correction of
        // a state without dynamics is then exactly 0: it stays put to the bit.)
        for (std::size_t j = 0; j < fixed_.size(); ++j) x[fixed_[j]] = fixed_b_[j];
        return true;
    }

private:
    // LU with partial pivoting of I − γ A, right-looking, in place.
    bool factor(double gamma) {
        const Eigen::Index n = lu_.rows();
        const double* m = A_->data();
        double* a = lu_.data();
        for (Eigen::Index i = 0; i < n * n; ++i) a[i] = -gamma * m[i];
        for (Eigen::Index k = 0; k < n; ++k) a[k + k * n] += 1.0;
        for (Eigen::Index k = 0; k < n; ++k) {
            Eigen::Index p = k;
            for (Eigen::Index i = k + 1; i < n; ++i)
                if (std::abs(a[i + k * n]) > std::abs(a[p + k * n])) p = i;
            piv_[static_cast<std::size_t>(k)] = p;
            if (!(a[p + k * n] != 0.0 && std::isfinite(a[p + k * n]))) {
                gamma_ = std::numeric_limits<double>::quiet_NaN();
                return false;
            }
            if (p != k)
                for (Eigen::Index j = 0; j < n; ++j) std::swap(a[k + j * n], a[p + j * n]);
            const double inv = 1.0 / a[k + k * n];
            for (Eigen::Index i = k + 1; i < n; ++i) a[i + k * n] *= inv;
            for (Eigen::Index j = k + 1; j < n; ++j) {
                const double akj = a[k + j * n];
                for (Eigen::Index i = k + 1; i < n; ++i) a[i + j * n] -= a[i + k * n] * akj;
            }
        }
        gamma_ = gamma;
        ++factorizations;
        return true;
    }

    const Eigen::MatrixXd* A_ = nullptr;
    Eigen::MatrixXd lu_;
    std::vector<Eigen::Index> piv_;
    std::vector<Eigen::Index> fixed_;  // rows of A that are zero
    std::vector<double> fixed_b_;       // b at them (solve)
    double gamma_ = std::numeric_limits<double>::quiet_NaN();  // of lu_; NaN = none
};

SUNLinearSolver_Type newton_type(SUNLinearSolver) { return SUNLINEARSOLVER_MATRIX_EMBEDDED; }

// The solve is exact, so CVODE's scaling vectors (for iterative solvers) are not needed;
// accepting them keeps CVODE from computing a substitute tolerance on every solve.
int newton_scaling(SUNLinearSolver, N_Vector, N_Vector) { return SUNLS_SUCCESS; }

int newton_solve(SUNLinearSolver S, SUNMatrix, N_Vector x, N_Vector b, realtype) noexcept {
    auto* m = static_cast<NewtonSolver*>(S->content);
    realtype gamma = 0;
    if (CVodeGetCurrentGamma(m->cvode, &gamma) != CV_SUCCESS) return SUNLS_MEM_NULL;
    // Singular: recoverable, CVODE retries with a smaller step.
    return m->solve(gamma, NV_DATA_S(b), NV_DATA_S(x)) ? SUNLS_SUCCESS : SUNLS_PACKAGE_FAIL_REC;
}

int newton_free(SUNLinearSolver S) {
    SUNLinSolFreeEmpty(S);  // the content is owned by the integrator
    return SUNLS_SUCCESS;
}

int rhs(realtype /*t*/, N_Vector y, N_Vector ydot, void* user) noexcept {
    auto* d = static_cast<CallbackData*>(user);
    try {
        const auto n = d->sys->A.rows();
        Eigen::Map<Eigen::VectorXd> Yd(NV_DATA_S(ydot), n);
        small_product(d->sys->A, NV_DATA_S(y), Yd.data());
        Yd += d->fu;
        return Yd.allFinite() ? 0 : 1;  // non-finite: recoverable, CVODE retries smaller
    } catch (...) {
        d->error = std::current_exception();
        return -1;
    }
}

int roots(realtype /*t*/, N_Vector y, realtype* gout, void* user) noexcept {
    auto* d = static_cast<CallbackData*>(user);
    try {
        // (Guard::value takes a VectorXd: a Map would be copied into a temporary.)
        Eigen::Map<const Eigen::VectorXd> Y(NV_DATA_S(y), NV_LENGTH_S(y));
        const std::vector<Guard>& g = *d->guards;
        for (std::size_t i = 0; i < g.size(); ++i)
            gout[i] = g[i].c.dot(Y) + g[i].e.dot(d->u) + g[i].d;
        return 0;
    } catch (...) {
        d->error = std::current_exception();
        return -1;
    }
}

void error_handler(int /*code*/, const char* module, const char* function, char* msg,
                   void* user) {
    auto* d = static_cast<CallbackData*>(user);
    d->last_message = std::string(module) + "::" + function + ": " + msg;
}

class CvodeIntegrator final : public SegmentIntegrator {
public:
    CvodeIntegrator(const FreeplaySystem& sys, const CvodeOptions& opt)
        : sys_(sys), opt_(opt), n_(sys.n_states()) {
        SUNContext ctx = nullptr;
        if (SUNContext_Create(nullptr, &ctx) != 0 || !ctx)
            throw NumericalError("SUNDIALS: could not create the context");
        ctx_.reset(ctx);
        y_.reset(created(N_VNew_Serial(n_, ctx_.get()), "N_Vector"));
        use_compiled_kernels(y_.get());
        N_VConst(0.0, y_.get());
        ls_.reset(created(SUNLinSolNewEmpty(ctx_.get()), "linear solver"));
        ls_->content = &newton_;
        ls_->ops->gettype = newton_type;
        ls_->ops->setscalingvectors = newton_scaling;
        ls_->ops->solve = newton_solve;
        ls_->ops->free = newton_free;
        mem_.reset(created(CVodeCreate(CV_BDF, ctx_.get()), "CVODE memory"));
        newton_.cvode = mem_.get();
        check(CVodeSetErrHandlerFn(mem_.get(), error_handler, &data_), "CVodeSetErrHandlerFn", 0);
        check(CVodeInit(mem_.get(), rhs, 0.0, y_.get()), "CVodeInit", 0);
        check(CVodeSStolerances(mem_.get(), opt_.rtol, opt_.atol), "CVodeSStolerances", 0);
        check(CVodeSetUserData(mem_.get(), &data_), "CVodeSetUserData", 0);
        check(CVodeSetLinearSolver(mem_.get(), ls_.get(), nullptr), "CVodeSetLinearSolver", 0);
        // With the exact Newton matrix of a linear mode the first Newton iteration solves
        // the corrector equation (to rounding), so the convergence test, made for nonlinear
        // problems, needs no margin: with coefficient 1 it accepts the first iteration
        // exactly when the error test can pass (both compare the correction with the
        // tolerance; a rejected step would fail the error test anyway). The shortcut that
        // takes a small right-hand side itself as the solution (meant for iterative
        // solvers) is confined to negligible ones.
        check(CVodeSetNonlinConvCoef(mem_.get(), 1.0), "CVodeSetNonlinConvCoef", 0);
        check(CVodeSetEpsLin(mem_.get(), 1e-12), "CVodeSetEpsLin", 0);
        check(CVodeSetMaxNumSteps(mem_.get(), opt_.max_steps), "CVodeSetMaxNumSteps", 0);
        if (opt_.max_step > 0)
            check(CVodeSetMaxStep(mem_.get(), opt_.max_step), "CVodeSetMaxStep", 0);
        check(CVodeSetNoInactiveRootWarn(mem_.get()), "CVodeSetNoInactiveRootWarn", 0);
    }

    void integrate(double t0, double t1, Eigen::VectorXd& z, int& mode, const Eigen::VectorXd& u,
                   const std::vector<double>& out_times, const Observer& observe,
                   std::vector<ContactEvent>& events, SimStats& stats) override {
        data_.u = u;
        stop_ = t1;
        start(t0, z, mode, stats);
        double t = t0;
        for (const double tout : out_times) {
            t = run_to(tout, t, z, mode, events, stats);
            observe(tout, z, mode);
        }
        if (t < t1) t = run_to(t1, t, z, mode, events, stats);
        accumulate(stats);
    }

private:
    // (Re)initialises CVODE at (t, z) in `mode` and stops it at the segment end.
    void start(double t, const Eigen::VectorXd& z, int mode, SimStats& stats) {
        // Mode matrices and guards built once per mode (restarts come every sample).
        if (mode != data_mode_) {
            auto it = modes_.find(mode);
            if (it == modes_.end())
                it = modes_.emplace(mode, ModeData{sys_.mode(mode), sys_.guards(mode)}).first;
            data_.sys = &it->second.sys;
            data_.guards = &it->second.guards;
            newton_.set_mode(it->second);
        }
        data_.fu.noalias() = data_.sys->E * data_.u;
        data_.fu += data_.sys->f;
        Eigen::Map<Eigen::VectorXd>(N_VGetArrayPointer(y_.get()), n_) = z;
        check(CVodeReInit(mem_.get(), t, y_.get()), "CVodeReInit", t);
        ++stats.reinits;
        // The root functions survive CVodeReInit: set them only when the mode changes.
        if (mode != data_mode_) {
            const int ng = static_cast<int>(data_.guards->size());
            check(CVodeRootInit(mem_.get(), ng, ng > 0 ? roots : nullptr), "CVodeRootInit", t);
            if (ng > 0) {
                std::vector<int> dir(ng);
                for (int i = 0; i < ng; ++i) dir[i] = (*data_.guards)[i].direction;
                check(CVodeSetRootDirection(mem_.get(), dir.data()), "CVodeSetRootDirection", t);
            }
            data_mode_ = mode;
        }
        check(CVodeSetStopTime(mem_.get(), stop_), "CVodeSetStopTime", t);
    }

    // Integrates to tout, switching modes at every guard on the way; z = state at tout.
    double run_to(double tout, double t, Eigen::VectorXd& z, int& mode,
                  std::vector<ContactEvent>& events, SimStats& stats) {
        Eigen::Map<Eigen::VectorXd> Y(N_VGetArrayPointer(y_.get()), n_);
        while (true) {
            // An event (restart) on, or a hair before, tout: CVODE cannot step a zero
            // interval; the state there is the event state.
            if (tout - t <= 1e-14 * std::max(1.0, std::abs(tout))) {
                z = Y;
                return tout;
            }
            realtype tret = t;
            const int flag = CVode(mem_.get(), tout, y_.get(), &tret, CV_NORMAL);
            if (data_.error) std::rethrow_exception(std::exchange(data_.error, nullptr));
            if (flag < 0) {
                accumulate(stats);
                check(flag, "CVode", tret);
            }
            t = tret;
            z = Y;
            if (flag != CV_ROOT_RETURN) return t;
            // A guard of the active mode fired: switch and restart the integrator there.
            const std::vector<Guard>& guards = *data_.guards;
            std::vector<int> found(guards.size(), 0);
            check(CVodeGetRootInfo(mem_.get(), found.data()), "CVodeGetRootInfo", t);
            int next = mode;
            for (std::size_t i = 0; i < found.size(); ++i)
                if (found[i] != 0) {
                    next = guards[i].target;
                    break;
                }
            if (next == mode) continue;
            at_instant_ = (t - last_event_ <= 1e-14 * std::max(1.0, std::abs(t))) ? at_instant_ + 1 : 0;
            last_event_ = t;
            if (at_instant_ > kMaxEventsAtInstant)
                throw NumericalError("freeplay contact chattering at t = " + std::to_string(t) +
                                     " s (" + std::to_string(at_instant_) +
                                     " mode changes at one instant)");
            events.push_back({t, mode, next});
            ++stats.events;
            mode = next;
            accumulate(stats);
            start(t, z, mode, stats);
        }
    }

    void accumulate(SimStats& s) {
        long v = 0;
        if (CVodeGetNumSteps(mem_.get(), &v) == CV_SUCCESS) s.steps += v;
        if (CVodeGetNumRhsEvals(mem_.get(), &v) == CV_SUCCESS) s.rhs_evals += v;
        s.jac_evals += std::exchange(newton_.factorizations, 0);
        if (CVodeGetNumErrTestFails(mem_.get(), &v) == CV_SUCCESS) s.error_test_failures += v;
        if (CVodeGetNumNonlinSolvConvFails(mem_.get(), &v) == CV_SUCCESS)
            s.convergence_failures += v;
        // The counters restart at every CVodeReInit, so this runs just before each.
    }

    void check(int flag, const char* call, double t) const {
        if (flag >= 0) return;
        Eigen::Map<const Eigen::VectorXd> Y(N_VGetArrayPointer(y_.get()), n_);
        std::ostringstream msg;
        msg.precision(10);
        // SUNDIALS returns the flag's name in a malloc'd buffer the caller frees
        const std::unique_ptr<char, decltype(&std::free)> name(CVodeGetReturnFlagName(flag),
                                                               &std::free);
        msg << "CVODE failed in " << call << " at t = " << t << " s: "
            << (name ? name.get() : "?") << " (flag " << flag << "), |x| = " << Y.norm();
        if (!data_.last_message.empty()) msg << "; " << data_.last_message;
        throw NumericalError(msg.str());
    }

    const FreeplaySystem& sys_;
    CvodeOptions opt_;
    sunindextype n_;
    CallbackData data_;
    double stop_ = 0;           // segment end (CVodeSetStopTime)
    double last_event_ = -INFINITY;
    int at_instant_ = 0;
    int data_mode_ = -1;  // mode whose matrices and root functions are set
    // (std::map: node addresses stay valid, data_ and newton_ point into it.)
    std::map<int, ModeData> modes_;
    NewtonSolver newton_;
    // Declaration order = reverse destruction order: CVODE memory goes first.
    ContextPtr ctx_;
    VectorPtr y_;
    SolverPtr ls_;
    CvodePtr mem_;
};

}  // namespace

std::unique_ptr<SegmentIntegrator> make_cvode_integrator(const FreeplaySystem& sys,
                                                         const CvodeOptions& options) {
    return std::make_unique<CvodeIntegrator>(sys, options);
}

}  // namespace ase::sim::detail
