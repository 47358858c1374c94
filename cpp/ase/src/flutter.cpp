#include "ase/flutter.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <optional>

#include <Eigen/Eigenvalues>

#include "ase/atmosphere.hpp"
#include "ase/errors.hpp"
#include "dq_response.hpp"
#include "parallel.hpp"
#include "root_find.hpp"
#include "small_dense.hpp"
#include "spectral_abscissa.hpp"

namespace ase {
namespace {

void check_options(const SearchOptions& o) {
    require(std::isfinite(o.tolerance) && o.tolerance > 0, "tolerance", o.tolerance, "> 0");
    require(o.scan_points >= 1, "scan_points", o.scan_points, ">= 1");
    require(o.max_iterations >= 1, "max_iterations", o.max_iterations, ">= 1");
    require(o.max_stride >= 1, "max_stride", o.max_stride, ">= 1");
}

// Crossing data at a root: the critical eigenvalue and its mode label.
Crossing describe(const Eigen::MatrixXd& A, const std::vector<std::string>& names,
                  const Eigen::Matrix2d& mass) {
    const CriticalMode cm = critical_mode(A, names, mass);
    Crossing c;
    c.eigenvalue = cm.eigenvalue;
    c.mode = cm.label;
    c.frequency_hz = frequency_hz(c.eigenvalue);
    return c;
}

// Eigenvalues along a sweep, computed in parallel, tracked in order.
template <class MatrixAt>
Sweep tracked_sweep(const std::string& parameter, const std::vector<double>& values,
                    MatrixAt matrix_at, const Eigen::Matrix2d& mass, const Progress& progress) {
    const int n = static_cast<int>(values.size());
    if (n < 1) throw InvalidInput(parameter + " sweep needs at least one point");
    const StateSpace first = matrix_at(values[0]);
    ModeTracker tracker(first.states, mass);
    tracker.add(values[0], first.A);
    std::vector<Eigen::VectorXcd> ev(n);
    detail::parallel_for(
        n - 1, [&](int i) { ev[i + 1] = eigenvalues(matrix_at(values[i + 1]).A); },
        [&](int done) {
            if (progress) progress(done + 1, n);
        });
    for (int i = 1; i < n; ++i) tracker.add_eigenvalues(values[i], ev[i]);
    return tracker.result(parameter);
}

}  // namespace

Sweep p_sweep_q(const DqLft& lft, const std::vector<double>& q_values, const Progress& progress) {
    return tracked_sweep("q", q_values, [&](double q) {
        StateSpace s;
        s.A = lft.closed_a(q - lft.q0);
        s.states = lft.P.states;
        return s;
    }, lft.structural_mass, progress);
}

Sweep p_sweep_speed(const AeroelasticModel& model, double density,
                    const std::vector<double>& speeds, const Progress& progress) {
    require(std::isfinite(density) && density >= 0, "density [kg/m^3]", density, ">= 0");
    return tracked_sweep("speed", speeds,
                         [&](double U) { return model.state_space(U, density); }, model.label_mass(),
                         progress);
}

namespace {

// M(jω) of the δq channel in modal form, D11 + Σ_i (C1 x_i)(y_iᴴ B1) / (jω − λ_i) from one
// eigen-decomposition of A: O(n) per frequency. Built only when every eigenvalue is well
// conditioned (|x_i| |y_i| / |y_iᴴ x_i| <= 1e8, so the residues lose at most eight digits);
// otherwise nullopt and the Hessenberg form serves.
class ModalDqResponse {
public:
    static std::optional<ModalDqResponse> build(const StateSpace& P) {
        if (!P.A.allFinite()) throw NumericalError("system matrix has non-finite entries");
        const Eigen::EigenSolver<Eigen::MatrixXd> es(P.A, true);
        if (es.info() != Eigen::Success) return std::nullopt;
        const Eigen::MatrixXcd X = es.eigenvectors();  // unit columns
        const Eigen::PartialPivLU<Eigen::MatrixXcd> lu(X);
        const Eigen::MatrixXcd Y = lu.inverse();
        if (!Y.allFinite() || Y.rowwise().norm().maxCoeff() > 1e8) return std::nullopt;
        const Eigen::MatrixXcd c = P.C.topRows(2).cast<std::complex<double>>() * X;
        const Eigen::MatrixXcd b = Y * P.B.leftCols(2).cast<std::complex<double>>();
        ModalDqResponse m;
        m.lambda_re_ = es.eigenvalues().real();
        m.lambda_im_ = es.eigenvalues().imag();
        for (int e = 0; e < 4; ++e) {
            // Residue of entry (e / 2, e % 2): (C1 x_i)(y_iᴴ B1) for every mode i.
            const Eigen::VectorXcd r = c.row(e / 2).transpose().cwiseProduct(b.col(e % 2));
            m.residue_re_[e] = r.real();
            m.residue_im_[e] = r.imag();
            m.d_[e] = P.D(e / 2, e % 2);
        }
        return m;
    }

    // Real arithmetic on per-mode arrays: 1/(jω − λ_i) as a conjugate over a modulus
    // (no library complex division, whose inf/NaN care dominates a 2x2 sum).
    Eigen::Matrix2cd operator()(double w) const {
        double re[4] = {d_[0], d_[1], d_[2], d_[3]}, im[4] = {0, 0, 0, 0};
        for (Eigen::Index i = 0; i < lambda_re_.size(); ++i) {
            const double x = -lambda_re_[i], y = w - lambda_im_[i];
            const double inv = 1.0 / (x * x + y * y), sr = x * inv, si = -y * inv;
            for (int e = 0; e < 4; ++e) {
                const double rr = residue_re_[e][i], ri = residue_im_[e][i];
                re[e] += sr * rr - si * ri;
                im[e] += sr * ri + si * rr;
            }
        }
        Eigen::Matrix2cd M;
        for (int e = 0; e < 4; ++e) M(e / 2, e % 2) = {re[e], im[e]};
        return M;
    }

private:
    Eigen::VectorXd lambda_re_, lambda_im_;
    std::array<Eigen::VectorXd, 4> residue_re_, residue_im_;
    std::array<double, 4> d_{};
};

// The flutter root of mu_search's bracket followed from the critical eigenvalue at the
// bracket's secant point: Newton's method on F(δ, ω) = det(I − δ M(jω)) = 0 (δ = q − q0),
// whose roots are the δ putting an eigenvalue of the closed A at jω. The result is
// certified by the spectral abscissa (full eigenvalues) on both sides within tol/2.
// nullopt where the start is a real eigenvalue (ω = 0 makes the Jacobian singular),
// Newton leaves the bracket or stalls, or the certificate fails: Brent then decides.
std::optional<double> newton_flutter_root(const DqLft& lft, detail::DqChannelResponse& M,
                                          detail::CountedFunction& margin,
                                          const detail::Bracket& br, double tol) {
    const auto root = detail::newton_in_bracket(lft, M, br, 1e-3 * tol);
    if (!root) return std::nullopt;
    const double d = root->delta;
    const double x = lft.q0 + d, toward_start = br.a < br.b ? -0.5 * tol : 0.5 * tol;
    // The start side keeps the sign of f(a), the far side that of f(b).
    if ((margin(x + toward_start) < 0) != (br.fa < 0) ||
        (margin(x - toward_start) < 0) != (br.fb < 0))
        return std::nullopt;
    return x;
}

}  // namespace

SearchResult mu_search(const DqLft& lft, double q_lo, double q_hi, const SearchOptions& o) {
    check_options(o);
    require(std::isfinite(q_hi) && q_hi >= lft.q0, "search range upper bound q [Pa]", q_hi,
            ">= q0 = " + std::to_string(lft.q0));
    require(std::isfinite(q_lo) && q_lo <= lft.q0, "search range lower bound q [Pa]", q_lo,
            "<= q0 = " + std::to_string(lft.q0));
    require(q_hi > q_lo, "search range width [Pa]", q_hi - q_lo, "> 0");
    detail::SpectralAbscissa abscissa;
    detail::CountedFunction margin([&](double q) { return abscissa(lft.closed_a(q - lft.q0)); });
    auto crossing = [&](double q) {
        Crossing c = describe(lft.closed_a(q - lft.q0), lft.P.states, lft.structural_mass);
        c.value = c.q = q;
        c.delta_q = q - lft.q0;
        c.speed = lft.speed;
        return c;
    };
    detail::ReachingAbscissa reaching;
    const detail::ScanEvaluator reach = [&](double q) {
        const detail::AbscissaReach r = reaching(lft, q - lft.q0);
        return detail::ScanValue{r.abscissa, r.reach_up, r.reach_down};
    };
    if (o.algorithm != SearchAlgorithm::Newton)
        return detail::two_sided_search(margin, lft.q0, q_lo, q_hi, o, crossing, reach);
    std::optional<detail::DqChannelResponse> M;  // built at the first bracket
    return detail::two_sided_search(margin, lft.q0, q_lo, q_hi, o, crossing,
                                    [&](const detail::Bracket& b) {
        if (!M) M.emplace(lft.P, lft.channels);
        if (const auto x = newton_flutter_root(lft, *M, margin, b, o.tolerance)) return *x;
        return detail::refine_root(margin, b.a, b.b, b.fa, b.fb, o.tolerance,
                                   SearchAlgorithm::Brent, o.max_iterations);
    }, reach);
}

SearchResult q_search_rebuild(const AeroelasticModel& model, double U, double q0, double q_lo,
                              double q_hi, const SearchOptions& o) {
    check_options(o);
    require(std::isfinite(U) && U > 0, "speed [m/s]", U, "> 0");
    require(std::isfinite(q_lo) && std::isfinite(q_hi) && q_lo <= q0 && q0 <= q_hi && q_hi > q_lo,
            "search range [Pa] around q0 = " + std::to_string(q0), q_hi - q_lo,
            "a non-empty range containing q0");
    // Negative q (negative density) is a mathematical continuation: built through
    // the δq closure at q0 = 0, which is exact for the model linear in q.
    auto system = [&](double q) {
        return q >= 0 ? model.state_space(U, 2.0 * q / (U * U)) : model.dq_lft(U, 0.0).close(q);
    };
    detail::CountedFunction margin([&](double q) { return max_real_part(system(q).A); });
    return detail::two_sided_search(margin, q0, q_lo, q_hi, o, [&](double q) {
        const StateSpace ss = system(q);
        Crossing c = describe(ss.A, ss.states, model.label_mass());
        c.value = c.q = q;
        c.delta_q = q - q0;
        c.speed = U;
        return c;
    });
}

SearchResult speed_search(const AeroelasticModel& model, double rho, double U0, double U_lo,
                          double U_hi, const SearchOptions& o) {
    check_options(o);
    require(std::isfinite(rho) && rho >= 0, "density [kg/m^3]", rho, ">= 0");
    require(std::isfinite(U_lo) && U_lo > 0, "search range lower bound speed [m/s]", U_lo, "> 0");
    require(std::isfinite(U_hi) && U_hi > U_lo, "search range upper bound speed [m/s]", U_hi,
            "> lower bound " + std::to_string(U_lo));
    require(std::isfinite(U0) && U0 >= U_lo && U0 <= U_hi, "start speed [m/s]", U0,
            "within the search range");
    detail::CountedFunction margin(
        [&](double U) { return max_real_part(model.state_space(U, rho).A); });
    return detail::two_sided_search(margin, U0, U_lo, U_hi, o, [&](double U) {
        const StateSpace ss = model.state_space(U, rho);
        Crossing c = describe(ss.A, ss.states, model.label_mass());
        c.value = c.speed = U;
        c.q = 0.5 * rho * U * U;
        return c;
    });
}

RealMuPeaks real_mu_peaks(const DqLft& lft, const std::vector<double>& omegas) {
    require(omegas.size() >= 2, "number of frequencies", static_cast<double>(omegas.size()), ">= 2");
    using cd = std::complex<double>;
    const int n = lft.channels;
    require(n >= 1, "number of δq channels", n, ">= 1");
    // The typical section's two channels: M(jω) in modal form where it is well
    // conditioned and its eigenvalues in closed form; a modal model's n channels (one per
    // mode): the Hessenberg form and a complex eigensolver.
    std::optional<ModalDqResponse> modal;
    if (n == 2) modal = ModalDqResponse::build(lft.P);
    std::optional<detail::DqChannelResponse> hessenberg;
    if (!modal) hessenberg.emplace(lft.P, n);
    Eigen::ComplexEigenSolver<Eigen::MatrixXcd> ces(n);
    auto eigenvalues = [&](double w) -> Eigen::VectorXcd {
        if (n == 2) {
            const Eigen::Matrix2cd M = modal ? (*modal)(w) : Eigen::Matrix2cd((*hessenberg)(w));
            const cd tr = M.trace(), det = M.determinant();
            const cd disc = std::sqrt(tr * tr / 4.0 - det);
            return Eigen::Vector2cd(tr / 2.0 + disc, tr / 2.0 - disc);
        }
        ces.compute((*hessenberg)(w), false);
        if (ces.info() != Eigen::Success)
            throw NumericalError("real-μ frequency sweep: eigenvalues of M(jω) did not "
                                 "converge at ω = " + std::to_string(w) + " rad/s");
        return ces.eigenvalues();
    };
    // The eigenvalue of M(ω) continued from `ref` (the nearest).
    auto tracked = [&](double w, cd ref) {
        const Eigen::VectorXcd e = eigenvalues(w);
        Eigen::Index best = 0;
        for (Eigen::Index i = 1; i < e.size(); ++i)
            if (std::abs(e[i] - ref) < std::abs(e[best] - ref)) best = i;
        return e[best];
    };
    // Current eigenvalues in the order of the previous ones: for two, the pairing of the
    // smaller total distance; for more, each previous one in turn takes its nearest
    // remaining one.
    auto paired = [&](const Eigen::VectorXcd& prev, Eigen::VectorXcd cur) {
        if (n == 2) {
            if (std::abs(cur[0] - prev[0]) + std::abs(cur[1] - prev[1]) >
                std::abs(cur[1] - prev[0]) + std::abs(cur[0] - prev[1]))
                std::swap(cur[0], cur[1]);
            return cur;
        }
        Eigen::VectorXcd out(n);
        std::vector<bool> used(n, false);
        for (int i = 0; i < n; ++i) {
            int best = -1;
            for (int j = 0; j < n; ++j)
                if (!used[j] && (best < 0 || std::abs(cur[j] - prev[i]) < std::abs(cur[best] - prev[i])))
                    best = j;
            used[best] = true;
            out[i] = cur[best];
        }
        return out;
    };
    RealMuPeaks best;
    auto consider = [&](cd lambda, double w) {
        const double re = lambda.real();
        if (re == 0.0) return;
        const double dq = 1.0 / re;
        std::optional<RealMuPeak>& b = re > 0 ? best.positive : best.negative;
        if (!b || std::abs(dq) < std::abs(b->delta_q)) b = RealMuPeak{std::abs(re), dq, w};
    };
    Eigen::VectorXcd prev = eigenvalues(omegas[0]);
    for (const cd& l : prev)
        if (omegas[0] == 0.0 && std::abs(l.imag()) <= 1e-12 * std::abs(l)) consider(l, 0.0);
    for (std::size_t k = 1; k < omegas.size(); ++k) {
        const Eigen::VectorXcd cur = paired(prev, eigenvalues(omegas[k]));
        for (int i = 0; i < n; ++i) {
            if ((prev[i].imag() > 0) == (cur[i].imag() > 0)) continue;
            // Im λ changes sign: refine ω where λ is real.
            double a = omegas[k - 1], b = omegas[k];
            cd la = prev[i];
            for (int it = 0; it < 100 && b - a > 1e-12 * (1 + b); ++it) {
                const double m = 0.5 * (a + b);
                const cd lm = tracked(m, la);
                if ((lm.imag() > 0) == (la.imag() > 0)) { a = m; la = lm; } else { b = m; }
            }
            consider(tracked(0.5 * (a + b), la), 0.5 * (a + b));
        }
        prev = cur;
    }
    return best;
}

std::optional<RealMuPeak> real_mu_sweep(const DqLft& lft, int sign,
                                        const std::vector<double>& omegas) {
    require(sign == 1 || sign == -1, "sign", sign, "+1 or -1");
    const RealMuPeaks p = real_mu_peaks(lft, omegas);
    return sign > 0 ? p.positive : p.negative;
}

std::optional<FlutterSpeed> flutter_speed_iterative(const AeroelasticModel& model, double rho,
                                                    double U_start, const IterationOptions& o) {
    require(std::isfinite(rho) && rho > 0, "density [kg/m^3]", rho, "> 0");
    require(std::isfinite(U_start) && U_start > 0, "start speed [m/s]", U_start, "> 0");
    require(o.relaxation > 0 && o.relaxation < 1, "relaxation", o.relaxation, "in (0, 1)");
    FlutterSpeed out;
    double U_prev = 0.0, U = U_start;
    for (int it = 0; it < o.max_iterations; ++it) {
        const double q0 = 0.5 * rho * U * U;
        const SearchResult r = mu_search(model.dq_lft(U, q0), q0, q0 + o.q_span);
        out.history.push_back(U);
        ++out.iterations;
        if (r.unstable_at_start) {
            // Already past flutter at this speed: step back towards the last good iterate.
            U = U_prev > 0 ? U_prev + o.relaxation * (U - U_prev) : o.relaxation * U;
            continue;
        }
        if (!r.upper) return std::nullopt;
        const double U_next = std::sqrt(2.0 * r.upper->q / rho);
        out.speed = U_next;
        out.q = r.upper->q;
        out.frequency_hz = r.upper->frequency_hz;
        out.mode = r.upper->mode;
        if (std::abs(U_next - U) <= o.relative_tolerance * U) {
            out.history.push_back(U_next);
            return out;
        }
        U_prev = U;
        U = U_next;
    }
    throw NumericalError("flutter-speed iteration did not converge in " +
                         std::to_string(o.max_iterations) + " iterations (last U = " +
                         std::to_string(U) + " m/s)");
}

std::optional<double> divergence_q(const AeroelasticModel& model) {
    const double U = model.data().flight.resolved_speed();
    const Eigen::MatrixXd Q0 = model.aero(U).transfer(0.0).real();
    // (K - q Q0) x = 0  <=>  K^-1 Q0 x = (1/q) x.
    const Eigen::MatrixXd X = detail::inverse_of(model.stiffness()) * Q0;
    Eigen::EigenSolver<Eigen::MatrixXd> es(X, false);
    if (es.info() != Eigen::Success)
        throw NumericalError("divergence: eigenvalue computation did not converge");
    std::optional<double> q;
    for (Eigen::Index i = 0; i < X.rows(); ++i) {
        const auto l = es.eigenvalues()[i];
        if (std::abs(l.imag()) > 1e-12 * std::abs(l) || l.real() <= 0) continue;
        const double qi = 1.0 / l.real();
        if (!q || qi < *q) q = qi;
    }
    return q;
}

std::vector<EnvelopePoint> flutter_envelope(const AeroelasticModel& model,
                                            const std::vector<double>& altitudes, double U_lo,
                                            double U_hi, const SearchOptions& o,
                                            const Progress& progress) {
    std::vector<EnvelopePoint> out;
    const int n = static_cast<int>(altitudes.size());
    for (int i = 0; i < n; ++i) {
        const AtmosphereState atm = isa(altitudes[i]);
        const SearchResult r = speed_search(model, atm.density, U_lo, U_lo, U_hi, o);
        if (r.unstable_at_start)
            throw NumericalError("flutter envelope: already unstable at the lowest speed " +
                                 std::to_string(U_lo) + " m/s at altitude " +
                                 std::to_string(altitudes[i]) + " m");
        if (r.upper) {
            EnvelopePoint p;
            p.altitude = altitudes[i];
            p.density = atm.density;
            p.speed = r.upper->speed;
            p.q = r.upper->q;
            p.frequency_hz = r.upper->frequency_hz;
            p.mach = p.speed / atm.speed_of_sound;
            out.push_back(p);
        }
        if (progress) progress(i + 1, n);
    }
    return out;
}

}  // namespace ase
