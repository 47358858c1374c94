#pragma once
// Aeroelastic (AE) typical-section model: state-space assembly at (U, rho) and
// the δq linear fractional transformation at (U, q0) (docs/user-guide.md: Regimes and their validity).
#include <Eigen/Dense>
#include <memory>

#include "ase/aero.hpp"
#include "ase/aero_selection.hpp"
#include "ase/model.hpp"
#include "ase/state_space.hpp"

namespace ase {

// The δq LFT: P has inputs [w_q (2), F_ext, M_ext] and outputs
// [z_q (2), h, alpha, h_dot, alpha_dot]; closing w_q = δq z_q gives the model
// at q0 + δq (same U). z_q = dQ_aero/dq [N/Pa, N m/Pa].
struct DqLft {
    StateSpace P;
    double speed = 0;  // [m/s]
    double q0 = 0;     // [Pa]
    // Structural mass matrix of (h, alpha) [kg, kg m, kg m^2], for mode labels.
    Eigen::Matrix2d structural_mass = Eigen::Matrix2d::Zero();

    // A of F_u(P, δq I2); throws NumericalError if I - δq D11 is singular.
    Eigen::MatrixXd closed_a(double delta_q) const;
    // The whole closed system F_u(P, δq I2) with the exogenous channels.
    StateSpace close(double delta_q) const;
    // d(closed_a)/d(δq), for Newton/secant steps on critical eigenvalues.
    Eigen::MatrixXd closed_a_derivative(double delta_q) const;
};

class AeroelasticModel {
public:
    // Compressible and piston regimes take their Mach from data.flight (which must then
    // be given by altitude and Mach); the aerodynamics are selected (and fitted) once
    // here. Throws InvalidInput when no aero model applies at that Mach.
    explicit AeroelasticModel(ModelData data);

    const ModelData& data() const { return data_; }
    const Structure& structure() const { return data_.structure; }

    Eigen::Matrix2d mass() const;       // structural M
    Eigen::Matrix2d damping() const;    // structural C
    Eigen::Matrix2d stiffness() const;  // structural K (pitch spring grounded)

    // The same fin with pitch spring k_alpha (> 0), sharing this model's aerodynamics
    // (they do not depend on the stiffness): the cheap rebuild of describing-function
    // scans. Throws InvalidInput for a non-positive or non-finite k_alpha.
    AeroelasticModel with_pitch_stiffness(double k_alpha) const;

    // Model at airspeed U and density rho (inputs F_ext, M_ext; outputs
    // h, alpha, h_dot, alpha_dot). Throws InvalidInput for U <= 0 or rho < 0.
    StateSpace state_space(double speed, double density) const;
    // δq LFT at airspeed U around q0 (q0 may be 0).
    DqLft dq_lft(double speed, double q0) const;
    AeroOperator aero(double speed) const;

    // Mach of the aerodynamics (0 for the incompressible regimes) and what was chosen.
    double mach() const { return selection_->mach; }
    const AeroSelection& aero_selection() const { return *selection_; }

    // Exact frequency-domain generalised force per unit q at s = j omega, omega >= 0:
    // exact Theodorsen (incompressible), all-terms indicial transfer (subsonic
    // tables), the exact linearised functions (supersonic), piston theory itself.
    // The independent check of the state-space realisation (k and p-k methods).
    Eigen::Matrix2cd exact_force(double speed, double omega) const;

private:
    ModelData data_;
    // Shared: copies of a model reuse one (possibly expensive) fitted selection.
    std::shared_ptr<const AeroSelection> selection_;
};

}  // namespace ase
