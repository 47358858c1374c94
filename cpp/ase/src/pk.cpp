#include "ase/pk.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <deque>

#include "ase/errors.hpp"
#include <Eigen/Eigenvalues>

#include "root_find.hpp"
#include "small_dense.hpp"

namespace ase {
namespace {

using cd = std::complex<double>;

// Undamped in-vacuo natural frequencies [rad/s] and their labels.
std::vector<std::pair<double, std::string>> structural_modes(const AeroelasticModel& m) {
    const Eigen::Index nd = m.n_dof();
    Eigen::MatrixXd A = Eigen::MatrixXd::Zero(2 * nd, 2 * nd);
    A.topRightCorner(nd, nd).setIdentity();
    A.bottomLeftCorner(nd, nd) = -detail::inverse_of(m.mass()) * m.stiffness();
    std::vector<std::string> names = m.dof_names();
    for (Eigen::Index i = 0; i < nd; ++i) names.push_back(names[i] + "_dot");
    const ModalDecomposition md = modal_decomposition(A, names, m.label_mass());
    std::vector<std::pair<double, std::string>> out;
    for (Eigen::Index i = 0; i < 2 * nd; ++i)
        if (md.eigenvalues[i].imag() > 0) out.emplace_back(md.eigenvalues[i].imag(), md.labels[i]);
    std::sort(out.begin(), out.end());
    return out;
}

// Label of the in-vacuo mode nearest in frequency to omega.
std::string nearest_mode(const std::vector<std::pair<double, std::string>>& modes, double omega) {
    const auto it = std::min_element(modes.begin(), modes.end(), [&](auto& x, auto& y) {
        return std::abs(x.first - omega) < std::abs(y.first - omega);
    });
    return it->second;
}

// One eigenvalue of A = [0 I; −Km −Cm] continued as Km and Cm change with ω: Newton's
// method on T(λ) = λ² I + λ Cm + Km (A's eigenvalues are T's), an n × n complex
// factorisation per step instead of A's 2n × 2n real Schur form. Without an eigenvector
// estimate the step is Newton's on det T, λ ← λ − 1/tr(T(λ)⁻¹ T'(λ)); once one is known
// (the dominant column of T⁻¹ T' near the eigenvalue), the step is Newton's on
// T(λ) x = 0 with x_k = 1, which needs one solve instead of n: u = T(λ)⁻¹ T'(λ) x,
// λ ← λ − 1/u_k, x ← u/u_k, and x carries over to the next ω. Both converge
// quadratically at a simple eigenvalue: converged when the error left after a step,
// e ≈ c |δ|² with c the largest |δ_{k+1}|/|δ_k|² measured on this root (times 10), is
// below 1e-14 relative, so a start already close stops after one step instead of taking
// another that only confirms it. std::nullopt when it does not settle in a few steps (a
// near-double eigenvalue converges only linearly: the caller's full eigendecomposition
// decides there).
class EigenvalueContinuation {
public:
    explicit EigenvalueContinuation(Eigen::Index n)
        : lu_(n), lur_(2 * n), T_(n, n), dT_(n, n), W_(n, n), R_(2 * n, 2 * n), x_(n), u_(n),
          b_(2 * n) {}

    std::optional<cd> solve(const Eigen::MatrixXd& Km, const Eigen::MatrixXd& Cm, cd lambda) {
        double last = 0;  // |δ| of the previous step
        const Eigen::Index n = Km.rows();
        for (int step = 0; step < 8; ++step) {
            const cd l2 = lambda * lambda;
            cd inverse_step;  // −1/δ
            if (have_x_) {
                // T(λ) u = T'(λ) x as the real system [Re T −Im T; Im T Re T]: the same
                // solution, faster here than the complex factorisation, whose pivot search
                // takes a hypot per entry.
                R_.topLeftCorner(n, n) = Km + lambda.real() * Cm;
                R_.topLeftCorner(n, n).diagonal().array() += l2.real();
                R_.bottomLeftCorner(n, n) = lambda.imag() * Cm;
                R_.bottomLeftCorner(n, n).diagonal().array() += l2.imag();
                R_.topRightCorner(n, n) = -R_.bottomLeftCorner(n, n);
                R_.bottomRightCorner(n, n) = R_.topLeftCorner(n, n);
                u_.noalias() = Cm * x_;
                u_ += 2.0 * lambda * x_;
                b_.head(n) = u_.real();
                b_.tail(n) = u_.imag();
                lur_.compute(R_);
                b_ = lur_.solve(b_);
                u_.real() = b_.head(n);
                u_.imag() = b_.tail(n);
                inverse_step = u_(k_);
            } else {
                T_ = Km.cast<cd>() + lambda * Cm.cast<cd>();
                T_.diagonal().array() += l2;
                dT_ = Cm.cast<cd>();
                dT_.diagonal().array() += 2.0 * lambda;
                lu_.compute(T_);
                W_ = lu_.solve(dT_);
                inverse_step = W_.trace();
            }
            // T exactly singular: lambda is the eigenvalue.
            if (!std::isfinite(inverse_step.real()) || !std::isfinite(inverse_step.imag()))
                return lambda;
            if (inverse_step == 0.0) break;
            const cd delta = -1.0 / inverse_step;
            lambda += delta;
            if (have_x_) {
                x_ = u_ / inverse_step;
            } else {
                Eigen::Index col = 0;
                W_.colwise().squaredNorm().maxCoeff(&col);
                x_ = W_.col(col);
                x_.cwiseAbs2().maxCoeff(&k_);
                x_ /= x_(k_);
                have_x_ = true;
            }
            const double d = std::abs(delta), tol = 1e-14 * (1.0 + std::abs(lambda));
            if (d <= tol) return lambda;
            if (step > 0 && d < last) curvature_ = std::max(curvature_, 10.0 * d / (last * last));
            if (curvature_ > 0 && curvature_ * d * d <= tol) return lambda;
            last = d;
        }
        have_x_ = false;
        return std::nullopt;
    }

    // Forget the eigenvector and the convergence constant (the next solve follows another
    // eigenvalue).
    void restart() {
        have_x_ = false;
        curvature_ = 0;
    }

private:
    Eigen::PartialPivLU<Eigen::MatrixXcd> lu_;
    Eigen::PartialPivLU<Eigen::MatrixXd> lur_;
    Eigen::MatrixXcd T_, dT_, W_;
    Eigen::MatrixXd R_;
    Eigen::VectorXcd x_, u_;
    Eigen::VectorXd b_;
    Eigen::Index k_ = 0;  // the component fixed at 1
    bool have_x_ = false;
    double curvature_ = 0;
};

// What the p-k iterations of one model share: the structural matrices and the in-vacuo
// modes (their frequencies start the roots, their labels name them), computed once per
// search rather than at every speed, and the iterations' workspace (one search runs its
// iterations one after another).
struct PkStructure {
    Eigen::MatrixXd Minv, K0, C0;
    std::vector<std::pair<double, std::string>> modes;
    Eigen::MatrixXd A, Km, Cm;
    Eigen::EigenSolver<Eigen::MatrixXd> eigen;
    EigenvalueContinuation continuation;
    explicit PkStructure(const AeroelasticModel& m)
        : Minv(detail::inverse_of(m.mass())),
          K0(m.stiffness()),
          C0(m.damping()),
          modes(structural_modes(m)),
          A(Eigen::MatrixXd::Zero(2 * m.n_dof(), 2 * m.n_dof())),
          Km(m.n_dof(), m.n_dof()),
          Cm(m.n_dof(), m.n_dof()),
          eigen(2 * m.n_dof()),
          continuation(m.n_dof()) {}

    // Km = M⁻¹(K − q Re Q(jω)) and Cm = M⁻¹(C − (q/ω) Im Q(jω)) at speed U.
    void load(const AeroelasticModel& m, double U, double q, double w) {
        const Eigen::MatrixXcd Q = m.exact_force(U, w);
        Km.noalias() = Minv * (K0 - q * Q.real());
        Cm.noalias() = Minv * (C0 - (q / w) * Q.imag());
    }

    // Every eigenvalue of [0 I; −Km −Cm], from A in the states (η, η̇/ω): a similar matrix
    // (the same eigenvalues) with entries of one magnitude, whose Schur form takes fewer
    // steps.
    const Eigen::VectorXcd& eigenvalues(double w, double U) {
        const Eigen::Index nd = Km.rows();
        A.topRightCorner(nd, nd) = Eigen::MatrixXd::Identity(nd, nd) * w;
        A.bottomLeftCorner(nd, nd) = -Km / w;
        A.bottomRightCorner(nd, nd) = -Cm;
        eigen.compute(A, false);
        if (eigen.info() != Eigen::Success)
            throw NumericalError("p-k: eigenvalue computation did not converge at U = " +
                                 std::to_string(U) + " m/s");
        return eigen.eigenvalues();
    }
};

// One p-k root continued from the frequency guess omega. The first iteration takes, of all
// the eigenvalues of A(ω), the one whose frequency is nearest ω; the later ones continue
// that eigenvalue as ω moves (EigenvalueContinuation), falling back to the
// nearest-frequency choice where the continuation does not settle. The root's p is a
// fixed point ω = Im p of whichever eigenvalue it follows.
cd pk_iterate(const AeroelasticModel& m, PkStructure& s, double U, double q, double omega) {
    EigenvalueContinuation& continuation = s.continuation;
    continuation.restart();
    // The fixed point ω = g(ω) = Im p(ω) converges linearly; once two iterates are known,
    // the secant step on g(ω) − ω is taken instead when it lands no farther from the plain
    // step's g(ω) than that step's length (the root followed stays the one the plain
    // iteration approaches, in fewer evaluations of Q).
    double w_prev = 0, g_prev = 0;
    bool have_prev = false;
    // The followed eigenvalue at the last two ω evaluated: the next start is their linear
    // extrapolation to the new ω (fewer Newton steps than starting from the last one).
    struct Followed {
        cd lambda;
        double omega;
    };
    std::optional<Followed> followed, followed_prev;
    for (int it = 0; it < 500; ++it) {
        const double w = std::max(omega, 1e-6);
        s.load(m, U, q, w);
        std::optional<cd> next_root;
        if (followed) {
            cd guess = followed->lambda;
            if (followed_prev && followed->omega != followed_prev->omega)
                guess += (followed->lambda - followed_prev->lambda) *
                         ((w - followed->omega) / (followed->omega - followed_prev->omega));
            next_root = continuation.solve(s.Km, s.Cm, guess);
        }
        if (!next_root) {
            const Eigen::VectorXcd& e = s.eigenvalues(w, U);
            cd nearest = e[0];
            for (Eigen::Index i = 1; i < e.size(); ++i)
                if (std::abs(e[i].imag() - w) < std::abs(nearest.imag() - w)) nearest = e[i];
            next_root = nearest;
            continuation.restart();
            followed.reset();  // a jump: no extrapolation across it
        }
        const cd best = *next_root;
        followed_prev = followed;
        followed = Followed{cd(best.real(), std::abs(best.imag())), w};
        const double w_new = std::abs(best.imag());
        if (std::abs(w_new - omega) <= 1e-11 * (1.0 + omega)) return cd(best.real(), w_new);
        double next = w_new;
        if (have_prev) {
            const double h = w_new - omega, h_prev = g_prev - w_prev;
            if (h != h_prev) {
                const double secant = omega - h * (omega - w_prev) / (h - h_prev);
                if (std::isfinite(secant) && secant > 0 &&
                    std::abs(secant - w_new) <= std::abs(h))
                    next = secant;
            }
        }
        w_prev = omega;
        g_prev = w_new;
        have_prev = true;
        omega = next;
    }
    throw NumericalError("p-k iteration did not converge at U = " + std::to_string(U) +
                         " m/s, q = " + std::to_string(q) + " Pa");
}

// All eigenvalues of A at the converged root p (ω = Im p): the starts of pk_roots'
// further roots.
Eigen::VectorXcd eigenvalues_at(const AeroelasticModel& m, PkStructure& s, double U,
                                double q, cd p) {
    const double w = std::max(p.imag(), 1e-6);
    s.load(m, U, q, w);
    return s.eigenvalues(w, U);
}

// Eigenvalues of a 2 x 2 complex matrix in closed form (the order the k-method's branches
// keep between close points).
std::array<cd, 2> eigenvalues_2x2(const Eigen::MatrixXcd& X) {
    const cd tr = X.trace(), det = Eigen::Matrix2cd(X).determinant();
    const cd disc = std::sqrt(tr * tr / 4.0 - det);
    return {tr / 2.0 + disc, tr / 2.0 - disc};
}

// Flutter-determinant roots q(ω) at fixed U: eigenvalues ν of D(ω)^-1 Q(jω), q = 1/ν
// (two degrees of freedom, in closed form).
std::array<cd, 2> determinant_roots(const AeroelasticModel& m, double U, double w) {
    const Eigen::MatrixXcd D = -w * w * m.mass().cast<cd>() + cd(0, w) * m.damping().cast<cd>() +
                               m.stiffness().cast<cd>();
    return eigenvalues_2x2(detail::inverse_of(D) * m.exact_force(U, w));
}

// The same for n degrees of freedom: the n eigenvalues of D(ω)⁻¹ Q(jω).
Eigen::VectorXcd determinant_roots_n(const AeroelasticModel& m, double U, double w) {
    const Eigen::MatrixXcd D = -w * w * m.mass().cast<cd>() + cd(0, w) * m.damping().cast<cd>() +
                               m.stiffness().cast<cd>();
    const Eigen::ComplexEigenSolver<Eigen::MatrixXcd> es(detail::inverse_of(D) *
                                                         m.exact_force(U, w), false);
    if (es.info() != Eigen::Success)
        throw NumericalError("k method: eigenvalues of the flutter matrix did not converge at "
                             "ω = " + std::to_string(w) + " rad/s");
    return es.eigenvalues();
}

// V-g branch at fixed k and density: Z = (1 + i g)/ω² from
// K^-1 (M - i C/ω + ½ rho b²/k² Q̂(k)) by fixed-point iteration in ω.
struct VgPoint {
    double omega, g;
    cd Z;  // (1 + i g)/ω², carried along the branch so root selection keeps it
};
// std::nullopt where the branch has no oscillatory root (the V-g curve ends there).
std::optional<VgPoint> vg_iterate(const AeroelasticModel& m, double rho, double k, cd Z) {
    const double b = m.reference_semichord();
    const Eigen::MatrixXcd Qhat = m.exact_force(1.0, k / b);  // independent of U at fixed k
    const Eigen::MatrixXd Kinv = detail::inverse_of(m.stiffness());
    if (Z.real() <= 0) return std::nullopt;
    double omega = 1.0 / std::sqrt(Z.real());
    for (int it = 0; it < 500; ++it) {
        const Eigen::MatrixXcd X =
            Kinv.cast<cd>() * (m.mass().cast<cd>() - cd(0, 1.0 / omega) * m.damping().cast<cd>() +
                               (0.5 * rho * b * b / (k * k)) * Qhat);
        cd z;
        if (X.rows() == 2) {
            const auto [z1, z2] = eigenvalues_2x2(X);
            z = std::abs(z1 - Z) <= std::abs(z2 - Z) ? z1 : z2;
        } else {
            // The branch continues through the eigenvalue nearest its last one.
            const Eigen::ComplexEigenSolver<Eigen::MatrixXcd> es(X, false);
            if (es.info() != Eigen::Success) return std::nullopt;
            const Eigen::VectorXcd& e = es.eigenvalues();
            Eigen::Index best = 0;
            for (Eigen::Index i = 1; i < e.size(); ++i)
                if (std::abs(e[i] - Z) < std::abs(e[best] - Z)) best = i;
            z = e[best];
        }
        if (z.real() <= 0) return std::nullopt;
        const double w_new = 1.0 / std::sqrt(z.real());
        Z = z;
        if (std::abs(w_new - omega) <= 1e-11 * omega) return VgPoint{w_new, z.imag() / z.real(), z};
        omega = w_new;
    }
    return std::nullopt;
}

// Picks, from crossing values, the first above and below start.
SearchResult pick_crossings(std::vector<Crossing> all, double start, double lo, double hi) {
    SearchResult r;
    r.lo = lo;
    r.hi = hi;
    for (const Crossing& c : all) {
        if (c.value < lo || c.value > hi) continue;
        if (c.value > start) {
            ++r.upper_crossings;
            if (!r.upper || c.value < r.upper->value) r.upper = c;
        } else {
            ++r.lower_crossings;
            if (!r.lower || c.value > r.lower->value) r.lower = c;
        }
    }
    return r;
}

void check_range(double fixed, double start, double lo, double hi, bool vary_speed) {
    require(std::isfinite(fixed) && fixed > 0, vary_speed ? "density [kg/m^3]" : "speed [m/s]",
            fixed, "> 0");
    require(std::isfinite(lo) && std::isfinite(hi) && hi > lo, "search range width", hi - lo, "> 0");
    require(std::isfinite(start) && start >= lo && start <= hi, "start", start,
            "within the search range");
    if (vary_speed) require(lo > 0, "search range lower bound speed [m/s]", lo, "> 0");
}

}  // namespace

namespace {

std::vector<PkRoot> roots_of(const AeroelasticModel& m, PkStructure& s, double U,
                             double rho) {
    require(std::isfinite(U) && U > 0, "speed [m/s]", U, "> 0");
    require(std::isfinite(rho), "density [kg/m^3]", rho, "finite");
    const double q = 0.5 * rho * U * U;
    std::vector<PkRoot> out;
    auto known = [&](cd p) {
        for (const PkRoot& r : out)
            if (std::abs(r.p - p) <= 1e-6 * (1.0 + std::abs(p))) return true;
        return false;
    };
    // One root per in-vacuo mode, in mode order. Two of these iterations can converge on
    // one root, and then a root that coalesced away from its mode is reached from none
    // (Patil's HALE wing near 32.5 m/s: the flutter root is missed; Model 3 near 409 kPa).
    // Only then, the other oscillatory eigenvalues of each converged iteration's matrix
    // start further iterations, and the distinct roots they reach are appended; a start
    // that does not converge adds nothing (the modes' own must).
    // Two modes' iterations that converge to one root leave one matrix: its eigenvalues
    // are taken once, and a start equal to one already listed is not listed again.
    std::vector<double> starts;
    auto add_starts = [&](const Eigen::VectorXcd& e) {
        for (Eigen::Index i = 0; i < e.size(); ++i) {
            const double w = e[i].imag();
            if (w <= 0 || known(e[i])) continue;
            if (std::none_of(starts.begin(), starts.end(), [&](double x) {
                    return std::abs(x - w) <= 1e-12 * (1.0 + w);
                }))
                starts.push_back(w);
        }
    };
    std::size_t distinct = 0;
    for (const auto& [w0, label] : s.modes) {
        const cd p = pk_iterate(m, s, U, q, w0);
        if (!known(p)) ++distinct;
        out.push_back({p, frequency_hz(p), damping_ratio(p)});
    }
    if (distinct == out.size()) return out;
    const std::vector<PkRoot> own = out;
    for (std::size_t i = 0; i < own.size(); ++i) {
        const bool repeated = std::any_of(own.begin(), own.begin() + i, [&](const PkRoot& r) {
            return std::abs(r.p - own[i].p) <= 1e-12 * (1.0 + std::abs(r.p));
        });
        if (!repeated) add_starts(eigenvalues_at(m, s, U, q, own[i].p));
    }
    const std::size_t cap = 4 * out.size();  // starts tried beyond the modes' own
    for (std::size_t k = 0; k < starts.size() && k < cap; ++k) {
        try {
            const cd p = pk_iterate(m, s, U, q, starts[k]);
            if (known(p)) continue;
            out.push_back({p, frequency_hz(p), damping_ratio(p)});
            add_starts(eigenvalues_at(m, s, U, q, p));
        } catch (const NumericalError&) {
        }
    }
    return out;
}

}  // namespace

std::vector<PkRoot> pk_roots(const AeroelasticModel& m, double U, double rho) {
    PkStructure s(m);
    return roots_of(m, s, U, rho);
}

SearchResult pk_flutter(const AeroelasticModel& m, bool vary_speed, double fixed, double start,
                        double lo, double hi, const SearchOptions& o) {
    check_range(fixed, start, lo, hi, vary_speed);
    PkStructure s(m);
    // (speed, density) of a point of the search.
    auto condition = [&](double x) {
        return vary_speed ? std::pair{x, fixed} : std::pair{fixed, 2.0 * x / (fixed * fixed)};
    };
    // Every point's roots, kept (a deque: references stay valid): the refinement reads the
    // bracket's, the description the root's, each computed once.
    std::deque<std::pair<double, std::vector<PkRoot>>> seen;
    auto roots_at = [&](double x) -> const std::vector<PkRoot>& {
        for (const auto& [xs, r] : seen)
            if (xs == x) return r;
        const auto [U, rho] = condition(x);
        seen.emplace_back(x, roots_of(m, s, U, rho));
        return seen.back().second;
    };
    auto critical = [](const std::vector<PkRoot>& roots) {
        std::size_t best = 0;
        for (std::size_t i = 1; i < roots.size(); ++i)
            if (roots[i].p.real() > roots[best].p.real()) best = i;
        return best;
    };
    detail::CountedFunction margin([&](double x) {
        const std::vector<PkRoot>& roots = roots_at(x);
        return roots[critical(roots)].p.real();
    });
    // The bracket's root is refined on the damping of one mode's root (that mode's
    // iteration, from the same start as in the margin, so the same function there): one
    // p-k iteration per point instead of one per mode. Only when that mode is the least
    // stable at both ends of the bracket (Model 2 at M 0.6 has plunge least stable at the
    // stable end and pitch at the unstable one: plunge crosses first) and every other root
    // is stable at the refined point; otherwise, and for a root reached from a further
    // start, the whole margin is refined.
    auto refine = [&](const detail::Bracket& b) {
        auto whole = [&] {
            return detail::refine_root(margin, b.a, b.b, b.fa, b.fb, o.tolerance, o.algorithm,
                                       o.max_iterations);
        };
        if (b.fa == 0.0 || b.fb == 0.0) return whole();
        const std::size_t j = critical(roots_at(b.b));
        if (j >= s.modes.size() || critical(roots_at(b.a)) != j) return whole();
        detail::CountedFunction damping([&](double x) {
            const auto [U, rho] = condition(x);
            const double q = 0.5 * rho * U * U;  // as roots_of
            return margin.counted(pk_iterate(m, s, U, q, s.modes[j].first).real(), x);
        });
        const double x = detail::refine_root(damping, b.a, b.b, roots_at(b.a)[j].p.real(),
                                             roots_at(b.b)[j].p.real(), o.tolerance,
                                             o.algorithm, o.max_iterations);
        const std::vector<PkRoot>& at = roots_at(x);
        for (std::size_t i = 0; i < at.size(); ++i)
            if (i != j && at[i].p.real() >= 0) return whole();
        return x;
    };
    const auto& labels = s.modes;
    return detail::two_sided_search(
        margin, start, lo, hi, o,
        [&](double x) {
            const std::vector<PkRoot>& roots = roots_at(x);
            const std::size_t best = critical(roots);
            Crossing c;
            c.value = x;
            c.speed = vary_speed ? x : fixed;
            c.q = vary_speed ? 0.5 * fixed * x * x : x;
            c.delta_q = vary_speed ? 0.0 : x - start;
            c.eigenvalue = roots[best].p;
            c.frequency_hz = roots[best].frequency_hz;
            c.mode = best < labels.size() ? labels[best].second
                                          : nearest_mode(labels, roots[best].p.imag());
            return c;
        },
        refine);
}

namespace {

// Whether the p-k roots at the start point have a non-negative real part: the k-method
// finds every g = 0 crossing whatever its direction, so the start's stability comes from here.
bool pk_unstable_at(const AeroelasticModel& m, bool vary_speed, double fixed, double start) {
    const auto roots = vary_speed ? pk_roots(m, start, fixed)
                                  : pk_roots(m, fixed, 2.0 * start / (fixed * fixed));
    for (const PkRoot& r : roots)
        if (r.p.real() >= 0) return true;
    return false;
}

}  // namespace

SearchResult k_flutter(const AeroelasticModel& m, bool vary_speed, double fixed, double start,
                       double lo, double hi, const SearchOptions& o) {
    check_range(fixed, start, lo, hi, vary_speed);
    const bool unstable_at_start = pk_unstable_at(m, vary_speed, fixed, start);
    const auto modes = structural_modes(m);
    const double w_min = modes.front().first, w_max = modes.back().first;
    const int points = std::max(400, 100 * o.scan_points);
    std::vector<Crossing> found;
    auto bisect = [&](double a, double b, auto&& sign_at) {
        const bool sa = sign_at(a);
        for (int it = 0; it < 200 && std::abs(b - a) > 1e-13 * std::abs(b); ++it) {
            const double mid = 0.5 * (a + b);
            (sign_at(mid) == sa ? a : b) = mid;
        }
        return 0.5 * (a + b);
    };
    if (!vary_speed) {
        // ω grid over the structural band; roots q(ω) real where Im ν = 0.
        const double U = fixed;
        std::vector<double> w(points);
        for (int j = 0; j < points; ++j) w[j] = 1e-3 * w_min + (3.0 * w_max) * j / (points - 1);
        auto record = [&](double wc, cd v) {
            if (std::abs(v.imag()) > 1e-6 * std::abs(v) || v.real() == 0.0) return;
            Crossing c;
            c.value = c.q = 1.0 / v.real();
            c.speed = U;
            c.eigenvalue = cd(0.0, wc);
            c.frequency_hz = wc / (2.0 * M_PI);
            c.mode = nearest_mode(modes, wc);
            found.push_back(c);
        };
        if (m.n_dof() == 2) {
            auto nu = [&](double x, int i) { return determinant_roots(m, U, x)[i]; };
            for (int i = 0; i < 2; ++i) {
                for (int j = 1; j < points; ++j) {
                    // Roots keep their order between close grid points except at
                    // coincidences; the sign test below is per ordered root.
                    if ((nu(w[j - 1], i).imag() > 0) == (nu(w[j], i).imag() > 0)) continue;
                    const double wc =
                        bisect(w[j - 1], w[j], [&](double x) { return nu(x, i).imag() > 0; });
                    record(wc, nu(wc, i));
                }
            }
        } else {
            // n degrees of freedom (a modal model): the n roots ν of D(ω)⁻¹ Q(jω), each
            // followed from one grid point to the next by the nearest, and between two
            // points by the root nearest the last one.
            auto roots = [&](double x) { return determinant_roots_n(m, U, x); };
            auto nearest = [](const Eigen::VectorXcd& e, cd ref) {
                Eigen::Index best = 0;
                for (Eigen::Index i = 1; i < e.size(); ++i)
                    if (std::abs(e[i] - ref) < std::abs(e[best] - ref)) best = i;
                return e[best];
            };
            Eigen::VectorXcd prev = roots(w[0]);
            for (int j = 1; j < points; ++j) {
                const Eigen::VectorXcd raw = roots(w[j]);
                Eigen::VectorXcd cur(raw.size());
                std::vector<bool> used(raw.size(), false);
                for (Eigen::Index i = 0; i < prev.size(); ++i) {
                    Eigen::Index best = -1;
                    for (Eigen::Index k = 0; k < raw.size(); ++k)
                        if (!used[k] && (best < 0 || std::abs(raw[k] - prev[i]) <
                                                         std::abs(raw[best] - prev[i])))
                            best = k;
                    used[best] = true;
                    cur[i] = raw[best];
                }
                for (Eigen::Index i = 0; i < prev.size(); ++i) {
                    if ((prev[i].imag() > 0) == (cur[i].imag() > 0)) continue;
                    double a = w[j - 1], b = w[j];
                    cd va = prev[i];
                    const bool sa = va.imag() > 0;
                    for (int it = 0; it < 200 && std::abs(b - a) > 1e-13 * std::abs(b); ++it) {
                        const double mid = 0.5 * (a + b);
                        const cd vm = nearest(roots(mid), va);
                        if ((vm.imag() > 0) == sa) { a = mid; va = vm; } else { b = mid; }
                    }
                    const double wc = 0.5 * (a + b);
                    record(wc, nearest(roots(wc), va));
                }
                prev = cur;
            }
        }
        SearchResult r = pick_crossings(found, start, lo, hi);
        r.unstable_at_start = unstable_at_start;
        for (auto* c : {&r.upper, &r.lower})
            if (*c) (*c)->delta_q = (*c)->q - start;
        return r;
    }
    // V-g at fixed density: k from high to low (speed rising) along each branch.
    const double rho = fixed, b = m.reference_semichord();
    const double k_hi = 2.0 * w_max * b / lo, k_lo = 0.5 * w_min * b / hi;
    std::vector<double> k(points);
    for (int j = 0; j < points; ++j) k[j] = k_hi * std::pow(k_lo / k_hi, double(j) / (points - 1));
    for (std::size_t br = 0; br < modes.size(); ++br) {
        std::optional<VgPoint> prev =
            vg_iterate(m, rho, k[0], cd(1.0 / (modes[br].first * modes[br].first), 0.0));
        for (int j = 1; j < points && prev; ++j) {
            const std::optional<VgPoint> cur = vg_iterate(m, rho, k[j], prev->Z);
            if (!cur) break;
            if ((prev->g > 0) != (cur->g > 0)) {
                const cd Z_guess = prev->Z;
                const bool g_prev = prev->g > 0;
                const double kc = bisect(k[j - 1], k[j], [&](double kk) {
                    const std::optional<VgPoint> p = vg_iterate(m, rho, kk, Z_guess);
                    return p ? p->g > 0 : !g_prev;
                });
                // A sign change across a jump between branches is not a root: keep
                // only points where g really vanishes.
                const std::optional<VgPoint> p = vg_iterate(m, rho, kc, Z_guess);
                if (p && std::abs(p->g) < 1e-8) {
                    Crossing c;
                    c.value = c.speed = p->omega * b / kc;
                    c.q = 0.5 * rho * c.speed * c.speed;
                    c.eigenvalue = cd(0.0, p->omega);
                    c.frequency_hz = p->omega / (2.0 * M_PI);
                    c.mode = modes[br].second;
                    found.push_back(c);
                }
            }
            prev = cur;
        }
    }
    SearchResult r = pick_crossings(found, start, lo, hi);
    r.unstable_at_start = unstable_at_start;
    return r;
}

}  // namespace ase
