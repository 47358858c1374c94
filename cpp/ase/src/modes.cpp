#include "ase/modes.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "ase/errors.hpp"
#include "balance.hpp"

namespace ase {

Eigen::VectorXcd eigenvalues(const Eigen::MatrixXd& A) {
    if (!A.allFinite()) throw NumericalError("system matrix has non-finite entries");
    Eigen::MatrixXd balanced = A;
    detail::balance_in_place(balanced);
    Eigen::EigenSolver<Eigen::MatrixXd> es(balanced, false);
    if (es.info() != Eigen::Success) throw NumericalError("eigenvalue computation did not converge");
    return es.eigenvalues();
}

namespace {

std::string group_of(const std::string& state) {
    if (state == "h" || state == "h_dot") return "plunge";
    if (state == "alpha" || state == "alpha_dot") return "pitch";
    if (state.rfind("x_aero", 0) == 0) return "aero";
    // A modal model's coordinates eta<k> and eta<k>_dot: the group is the mode, "mode <k>".
    if (state.rfind("eta", 0) == 0) {
        const std::string k = state.substr(3, state.find('_') == std::string::npos
                                                  ? std::string::npos
                                                  : state.find('_') - 3);
        if (!k.empty() && k.find_first_not_of("0123456789") == std::string::npos)
            return "mode " + k;
    }
    if (state.rfind("theta", 0) == 0) return "actuator";
    if (state.rfind("k_", 0) == 0) return "controller";
    return "other";
}

}  // namespace

double max_real_part(const Eigen::MatrixXd& A) { return eigenvalues(A).real().maxCoeff(); }

Eigen::Index critical_index(const Eigen::VectorXcd& ev) {
    Eigen::Index best = 0;
    for (Eigen::Index i = 1; i < ev.size(); ++i) {
        const double tol = 1e-12 * (1.0 + std::abs(ev[best]));
        if (ev[i].real() > ev[best].real() + tol ||
            (std::abs(ev[i].real() - ev[best].real()) <= tol && ev[i].imag() > ev[best].imag()))
            best = i;
    }
    return best;
}

std::complex<double> critical_eigenvalue(const Eigen::MatrixXd& A) {
    const Eigen::VectorXcd ev = eigenvalues(A);
    return ev[critical_index(ev)];
}

double frequency_hz(std::complex<double> lambda) { return std::abs(lambda.imag()) / (2.0 * M_PI); }

double damping_ratio(std::complex<double> lambda) {
    const double r = std::abs(lambda);
    return r == 0.0 ? 0.0 : -lambda.real() / r;
}

namespace {

void check_names(const Eigen::MatrixXd& A, const std::vector<std::string>& names) {
    if (static_cast<Eigen::Index>(names.size()) != A.rows())
        throw InvalidInput("modal_decomposition: state names do not match the matrix size");
}

// Label of the mode with eigenvalue lambda from its right eigenvector v and the entries
// w of its left one (as a row of V⁻¹; any common scaling of either).
std::string mode_label(std::complex<double> lambda, const Eigen::VectorXcd& v,
                       const Eigen::VectorXcd& w, const std::vector<std::string>& names,
                       const Eigen::Matrix2d& mass) {
    // Aerodynamic lag states have real poles, so an oscillatory mode is a structural
    // (or actuator/controller) mode even when its energy sits mostly in the lags, as
    // in supersonic pitch flutter with a dozen lag states: label it by the rest.
    const bool oscillatory = std::abs(lambda.imag()) > 1e-9 * std::abs(lambda);
    std::vector<std::pair<std::string, double>> share;
    for (Eigen::Index i = 0; i < v.size(); ++i) {
        const std::string g = group_of(names[i]);
        if (oscillatory && g == "aero") continue;
        const double p = std::abs(w[i] * v[i]);
        auto it = std::find_if(share.begin(), share.end(), [&](auto& s) { return s.first == g; });
        if (it == share.end()) share.emplace_back(g, p);
        else it->second += p;
    }
    std::string label =
        std::max_element(share.begin(), share.end(),
                         [](auto& x, auto& y) { return x.second < y.second; })->first;
    const auto h_dot = std::find(names.begin(), names.end(), "h_dot");
    const auto a_dot = std::find(names.begin(), names.end(), "alpha_dot");
    const bool by_energy = !mass.isZero() && h_dot != names.end() && a_dot != names.end();
    if (by_energy && (label == "plunge" || label == "pitch")) {
        // Participation factors say which states set the eigenvalue (a sensitivity),
        // not which DOF moves; the kinetic energy is the physical measure of that.
        const Eigen::Vector2cd vel(v[h_dot - names.begin()], v[a_dot - names.begin()]);
        const Eigen::Vector2cd Mv = mass.cast<std::complex<double>>() * vel;
        const double e_h = (std::conj(vel[0]) * Mv[0]).real();
        const double e_a = (std::conj(vel[1]) * Mv[1]).real();
        label = e_h >= e_a ? "plunge" : "pitch";
    }
    return label;
}

}  // namespace

ModalDecomposition modal_decomposition(const Eigen::MatrixXd& A,
                                       const std::vector<std::string>& names,
                                       const Eigen::Matrix2d& mass) {
    check_names(A, names);
    if (!A.allFinite()) throw NumericalError("system matrix has non-finite entries");
    // Balanced as eigenvalues() is (the same eigenvalues); V back in A's coordinates.
    Eigen::MatrixXd balanced = A;
    const Eigen::VectorXd d = detail::balance_in_place(balanced);
    Eigen::EigenSolver<Eigen::MatrixXd> es(balanced, true);
    if (es.info() != Eigen::Success) throw NumericalError("eigenvalue computation did not converge");
    const Eigen::MatrixXcd V = d.cast<std::complex<double>>().asDiagonal() * es.eigenvectors();
    Eigen::PartialPivLU<Eigen::MatrixXcd> lu(V);
    const Eigen::MatrixXcd W = lu.inverse();  // rows: left eigenvectors
    ModalDecomposition out;
    out.eigenvalues = es.eigenvalues();
    for (Eigen::Index k = 0; k < A.rows(); ++k)
        out.labels.push_back(
            mode_label(out.eigenvalues[k], V.col(k), W.row(k).transpose(), names, mass));
    return out;
}

CriticalMode critical_mode(const Eigen::MatrixXd& A, const std::vector<std::string>& names,
                           const Eigen::Matrix2d& mass) {
    check_names(A, names);
    const Eigen::VectorXcd ev = eigenvalues(A);
    CriticalMode out;
    out.eigenvalue = ev[critical_index(ev)];
    // Two steps of inverse iteration with a shift just off the eigenvalue (so the
    // factorisation is not exactly singular) give its right eigenvector x and, through the
    // same factors, its left one y (yᴴ A = λ yᴴ; the row of V⁻¹ is yᴴ up to scale).
    const std::complex<double> shift =
        out.eigenvalue + 1e-10 * (1.0 + std::abs(out.eigenvalue));
    Eigen::MatrixXcd S = A.cast<std::complex<double>>();
    S.diagonal().array() -= shift;
    const Eigen::PartialPivLU<Eigen::MatrixXcd> lu(S);
    const Eigen::Index n = A.rows();
    // A fixed start with every component non-zero and no symmetry.
    Eigen::VectorXcd x = Eigen::VectorXcd::LinSpaced(n, 1.0, 2.0), y = x;
    for (int step = 0; step < 2; ++step) {
        x = lu.solve(x).normalized();
        y = lu.adjoint().solve(y).normalized();
    }
    if (!x.allFinite() || !y.allFinite())
        throw NumericalError("critical mode: inverse iteration did not give an eigenvector");
    out.label = mode_label(out.eigenvalue, x, y.conjugate(), names, mass);
    return out;
}

ModeTracker::ModeTracker(std::vector<std::string> names, const Eigen::Matrix2d& mass)
    : names_(std::move(names)), mass_(mass) {}

void ModeTracker::add(double value, const Eigen::MatrixXd& A) {
    if (!tracks_.empty()) {
        add_eigenvalues(value, eigenvalues(A));
        return;
    }
    const ModalDecomposition md = modal_decomposition(A, names_, mass_);
    labels_ = md.labels;
    tracks_.resize(md.eigenvalues.size());
    for (Eigen::Index i = 0; i < md.eigenvalues.size(); ++i) tracks_[i].push_back(md.eigenvalues[i]);
    values_.push_back(value);
}

void ModeTracker::add_eigenvalues(double value, const Eigen::VectorXcd& ev) {
    const std::size_t n = tracks_.size();
    if (n == 0 || static_cast<std::size_t>(ev.size()) != n)
        throw InvalidInput("ModeTracker: eigenvalue count differs from the first point");
    // Predicted position of each track (linear extrapolation in the parameter).
    const double h2 = value - values_.back();
    const double h1 = values_.size() >= 2 ? values_.back() - values_[values_.size() - 2] : 0.0;
    const double ratio = h1 != 0.0 ? h2 / h1 : 0.0;
    std::vector<std::complex<double>> pred(n);
    for (std::size_t i = 0; i < n; ++i) {
        const auto& t = tracks_[i];
        pred[i] = t.size() >= 2 ? t.back() + ratio * (t.back() - t[t.size() - 2]) : t.back();
    }
    // Greedy assignment: repeatedly take the closest remaining (track, eigenvalue) pair.
    std::vector<double> d(n * n);
    for (std::size_t i = 0; i < n; ++i)
        for (std::size_t j = 0; j < n; ++j) d[i * n + j] = std::norm(pred[i] - ev[j]);
    std::vector<char> track_done(n, 0), eig_done(n, 0);
    for (std::size_t k = 0; k < n; ++k) {
        std::size_t bi = 0, bj = 0;
        double best = std::numeric_limits<double>::infinity();
        for (std::size_t i = 0; i < n; ++i) {
            if (track_done[i]) continue;
            for (std::size_t j = 0; j < n; ++j)
                if (!eig_done[j] && d[i * n + j] < best) { best = d[i * n + j]; bi = i; bj = j; }
        }
        track_done[bi] = eig_done[bj] = 1;
        tracks_[bi].push_back(ev[bj]);
    }
    values_.push_back(value);
}

Sweep ModeTracker::result(const std::string& parameter) const {
    Sweep s;
    s.parameter = parameter;
    s.values = values_;
    for (std::size_t i = 0; i < tracks_.size(); ++i) {
        if (tracks_[i].front().imag() < 0) continue;
        s.modes.push_back({labels_[i], tracks_[i]});
    }
    return s;
}

}  // namespace ase
