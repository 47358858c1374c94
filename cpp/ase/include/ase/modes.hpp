#pragma once
// Eigen-analysis helpers: stability margin, modal participation, labelling and
// tracking of modes along a parameter sweep.
#include <Eigen/Dense>
#include <complex>
#include <string>
#include <vector>

#include "ase/state_space.hpp"

namespace ase {

// Eigenvalues of A; throws NumericalError if the computation fails or A has
// non-finite entries.
Eigen::VectorXcd eigenvalues(const Eigen::MatrixXd& A);
// Largest real part of the eigenvalues of A.
double max_real_part(const Eigen::MatrixXd& A);
// Index of the eigenvalue with the largest real part (the positive-frequency
// member of a pair), and that eigenvalue of A.
Eigen::Index critical_index(const Eigen::VectorXcd& eigenvalues);
std::complex<double> critical_eigenvalue(const Eigen::MatrixXd& A);

double frequency_hz(std::complex<double> eigenvalue);
// Damping ratio -Re/|lambda| (1 for a real stable pole, -1 for a real unstable one).
double damping_ratio(std::complex<double> eigenvalue);

// Labels ("plunge", "pitch", "aero", "actuator", "controller") of each
// eigenvalue of A from modal participation factors |w_k v_k|, which do not
// depend on state scaling. State groups come from the state names. When the
// structural mass matrix M of (h, alpha) is given (non-zero) and A has the states
// h_dot and alpha_dot, a mode whose largest group is structural is labelled by
// its kinetic-energy fractions instead: e_i = Re(conj(v_i) (M v)_i) over the
// velocity part v of the eigenvector (they sum to the mode's kinetic energy, the
// coupling term split between the two DOFs), "plunge" or "pitch", whichever is
// larger.
struct ModalDecomposition {
    Eigen::VectorXcd eigenvalues;
    std::vector<std::string> labels;
};
ModalDecomposition modal_decomposition(
    const Eigen::MatrixXd& A, const std::vector<std::string>& state_names,
    const Eigen::Matrix2d& structural_mass = Eigen::Matrix2d::Zero());

// The critical eigenvalue of A (critical_index) with the label modal_decomposition
// gives it, from the eigenvalues and one inverse iteration for its two eigenvectors:
// about half the cost of the whole decomposition (searches label only their crossing).
struct CriticalMode {
    std::complex<double> eigenvalue;
    std::string label;
};
CriticalMode critical_mode(const Eigen::MatrixXd& A, const std::vector<std::string>& state_names,
                           const Eigen::Matrix2d& structural_mass = Eigen::Matrix2d::Zero());

// One tracked mode across a sweep: eigenvalue per sweep point.
struct TrackedMode {
    std::string label;
    std::vector<std::complex<double>> eigenvalues;
};

struct Sweep {
    std::string parameter;          // "q" [Pa] or "speed" [m/s]
    std::vector<double> values;
    std::vector<TrackedMode> modes;  // only modes with Im >= 0 (one per pair)
};

// Tracks eigenvalues of a sequence of matrices (same state names) by
// nearest-neighbour matching against a linear prediction from the previous
// two points; the label of a mode is the one it has at the first point.
class ModeTracker {
public:
    explicit ModeTracker(std::vector<std::string> state_names,
                         const Eigen::Matrix2d& structural_mass = Eigen::Matrix2d::Zero());
    void add(double value, const Eigen::MatrixXd& A);
    // Same with the eigenvalues already computed (after the first point, whose
    // eigenvectors give the labels).
    void add_eigenvalues(double value, const Eigen::VectorXcd& eigenvalues);
    Sweep result(const std::string& parameter) const;

private:
    std::vector<std::string> names_;
    Eigen::Matrix2d mass_;
    std::vector<double> values_;
    std::vector<std::vector<std::complex<double>>> tracks_;  // all eigenvalues
    std::vector<std::string> labels_;
};

}  // namespace ase
