#pragma once
// Aeroelastic (AE) model on n structural degrees of freedom — the typical section's
// (h, alpha), or the kept modes of a [beam] with strip aerodynamics (docs/beam.md): state-space
// assembly at (U, rho) and the δq linear fractional transformation at (U, q0)
// (docs/user-guide.md: Regimes and their validity).
#include <Eigen/Dense>
#include <memory>
#include <string>
#include <vector>

#include "ase/aero.hpp"
#include "ase/aero_reduction.hpp"
#include "ase/aero_selection.hpp"
#include "ase/model.hpp"
#include "ase/state_space.hpp"

namespace ase {

namespace detail {
class StripProjection;
}

// The δq LFT: P has inputs [w_q (n), external generalised forces (n)] and outputs
// [z_q (n), x (n), x_dot (n)]; closing w_q = δq z_q gives the model at q0 + δq (same
// U). z_q = dQ_aero/dq. Typical section (n = 2): inputs [w_q_h, w_q_alpha, F_ext, M_ext],
// outputs [z_q_h, z_q_alpha, h, alpha, h_dot, alpha_dot], z_q in [N/Pa, N m/Pa]; modal
// model: inputs [w_q_eta<k>..., f_eta<k>...], outputs [z_q_eta<k>..., eta<k>...,
// eta<k>_dot...] in modal units.
struct DqLft {
    StateSpace P;
    double speed = 0;  // [m/s]
    double q0 = 0;     // [Pa]
    // Structural mass matrix of (h, alpha) [kg, kg m, kg m^2], for mode labels (zero for
    // a modal model, whose labels are the modes').
    Eigen::Matrix2d structural_mass = Eigen::Matrix2d::Zero();
    // Size of the repeated δq block: the number of generalised forces.
    Eigen::Index channels = 2;

    // A of F_u(P, δq I); throws NumericalError if I - δq D11 is singular.
    Eigen::MatrixXd closed_a(double delta_q) const;
    // The whole closed system F_u(P, δq I) with the exogenous channels.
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
    // The typical section (meaningless for a modal model: see typical_section()).
    const Structure& structure() const { return data_.structure; }

    // Whether the structure is the 2-DOF typical section (else the modes of a [beam]).
    bool typical_section() const { return !modal_; }
    // Throws InvalidInput "<what> needs a typical-section model ([structure]) ..." for a
    // modal model: the analyses built on the typical section's shaft and pitch spring.
    void require_typical_section(const std::string& what) const;
    // Whether the fin sits on a shaft: the typical section, or a [beam] with root = "pivot"
    // (docs/beam.md). require_shaft throws InvalidInput "<what> needs a fin on its shaft ..."
    // otherwise (a clamped beam is a wing): the ASE plant, simulation and DF LCO.
    bool has_shaft() const;
    void require_shaft(const std::string& what) const;

    // Number of structural degrees of freedom n, their names ("h", "alpha" or "eta1",
    // ...) and, for a modal model, the modes' natural frequencies [rad/s] (the typical
    // section's coupled in-vacuo frequencies otherwise).
    Eigen::Index n_dof() const;
    std::vector<std::string> dof_names() const;
    Eigen::VectorXd natural_frequencies() const;
    // Aerodynamic strips (1 for the typical section).
    Eigen::Index n_strips() const;
    // Semichord of reduced frequencies k = ω b / U [m]: the section's b, or the strips'
    // width-weighted mean semichord.
    double reference_semichord() const;

    Eigen::MatrixXd mass() const;       // structural M (n x n; unit for modes)
    // The mass matrix of (h, alpha) for mode labels by kinetic energy (modes.hpp); zero
    // for a modal model, whose modes are labelled by their states.
    Eigen::Matrix2d label_mass() const;
    Eigen::MatrixXd damping() const;    // structural C
    Eigen::MatrixXd stiffness() const;  // structural K (pitch spring grounded)

    // The same fin with pitch spring k_alpha (> 0), sharing this model's aerodynamics
    // (they do not depend on the stiffness): the cheap rebuild of describing-function
    // scans. A pivoted beam keeps its modes and takes k_alpha as its k_shaft: the stiffness
    // becomes K + (k_alpha − k_shaft) ψψᵀ, exact within the kept modes (docs/beam.md).
    // Throws InvalidInput for a non-positive or non-finite k_alpha, or a model without a shaft.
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
    // The independent check of the state-space realisation (k and p-k methods). n x n:
    // a modal model sums its strips' section forces projected on the modes.
    Eigen::MatrixXcd exact_force(double speed, double omega) const;

    // The kept modes of a beam or a mode file and its strips (docs/beam.md).
    struct Strip {
        Structure section;  // a, b and span (the strip's width) of the strip's section
        double y = 0;       // midpoint from the root [m]
        StripShape phi;     // plunge and pitch of the modes at y (2 x n)
    };
    struct Modal {
        Eigen::VectorXd frequency;  // [rad/s]
        Eigen::VectorXd damping_ratio;
        std::vector<Strip> strips;
        // A pivoted beam's shaft: the root's rigid pitch θ per unit modal amplitude, ψ
        // (empty without a shaft), and the k_shaft the modes were computed with.
        Eigen::VectorXd shaft_pitch;
        double k_shaft = 0;
        // aero.finite_span's aspect ratio (given, or from the strips) and the lift-curve
        // slope ratio every strip's circulatory forces are scaled by; 0 and 1 when off.
        double finite_span_aspect_ratio = 0;
        double lift_slope_factor = 1;
    };
    // The modes and strips of a modal model ([beam] or [modal]); null for the typical section.
    const Modal* modal() const { return modal_.get(); }

    // The aerodynamic state reduction of a modal model ([aero] reduction, docs/beam.md):
    // the rational fit that aero(), state_space() and dq_lft() then realise, fitted to the
    // strips' own operator's Q(i k) on [0, k_max]; null when off. exact_force (p-k, k) is
    // not reduced.
    struct Reduction {
        RationalAero fit;
        double k_max = 0;
        double error = 0;    // rational_fit_error over the check grid
        double error_k = 0;  // where it is largest
        Eigen::Index unreduced_lags = 0;  // lag states of the strips' operator
    };
    const Reduction* reduction() const { return reduction_.get(); }

private:
    AeroOperator section_aero(const Structure& section, double speed) const;
    AeroOperator strips_aero(double speed) const;
    Reduction reduce() const;
    // Q(i k) per unit q of the strips' operator at the reduced frequencies k (k = ω b / U, b
    // the reference semichord), summed strip by strip (each strip's lags on their own).
    ForceSamples strip_samples(const Eigen::VectorXd& k) const;
    Eigen::Matrix2cd section_force(const Structure& section, double speed, double omega) const;
    // k_shaft now less k_shaft of the modes (with_pitch_stiffness); 0 without a shaft.
    double shaft_stiffness_change() const;

    ModelData data_;
    // Shared: copies of a model reuse one (possibly expensive) fitted selection.
    std::shared_ptr<const AeroSelection> selection_;
    std::shared_ptr<const Modal> modal_;  // null for the typical section
    // The strips' projection on the modes by families of equal sections (exact_force).
    std::shared_ptr<const detail::StripProjection> projection_;
    std::shared_ptr<const Reduction> reduction_;  // null unless [aero] reduction is set
};

}  // namespace ase
