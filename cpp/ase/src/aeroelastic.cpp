#include "ase/aeroelastic.hpp"

#include <array>
#include <cmath>
#include <complex>

#include <Eigen/Eigenvalues>

#include "ase/errors.hpp"
#include "small_dense.hpp"
#include "strip_projection.hpp"

namespace ase {
namespace {

// (I - δq D11)^-1; δq times it is the gain of the closed δq channel.
Eigen::MatrixXd delta_gain(const Eigen::MatrixXd& D11, double dq) {
    const Eigen::MatrixXd X = Eigen::MatrixXd::Identity(D11.rows(), D11.cols()) - dq * D11;
    if (std::abs(detail::determinant_of(X)) < 1e-12)
        throw NumericalError("δq LFT is ill-posed at δq = " + std::to_string(dq) +
                             " Pa (I - δq D11 singular)");
    return detail::inverse_of(X);
}

}  // namespace

Eigen::MatrixXd DqLft::closed_a(double dq) const {
    const auto n = P.n_states();
    const Eigen::MatrixXd D11 = P.D.topLeftCorner(channels, channels);
    // δq enters the gain before the products (Eigen would otherwise factor the scalar out
    // of a product of dynamic matrices and round differently from the 2-DOF engine).
    const Eigen::MatrixXd Phi = dq * delta_gain(D11, dq);
    return P.A + P.B.leftCols(channels) * Phi * P.C.topRows(channels).leftCols(n);
}

Eigen::MatrixXd DqLft::closed_a_derivative(double dq) const {
    const Eigen::MatrixXd D11 = P.D.topLeftCorner(channels, channels);
    const Eigen::MatrixXd inv = delta_gain(D11, dq);
    return P.B.leftCols(channels) * (inv * inv) * P.C.topRows(channels);
}

StateSpace DqLft::close(double dq) const {
    const Eigen::Index k = channels;
    const auto m = P.n_inputs() - k, p = P.n_outputs() - k;
    const Eigen::MatrixXd D11 = P.D.topLeftCorner(k, k);
    const Eigen::MatrixXd Phi = dq * delta_gain(D11, dq);
    const Eigen::MatrixXd B1 = P.B.leftCols(k), B2 = P.B.rightCols(m);
    const Eigen::MatrixXd C1 = P.C.topRows(k), C2 = P.C.bottomRows(p);
    const Eigen::MatrixXd D12 = P.D.topRightCorner(k, m), D21 = P.D.bottomLeftCorner(p, k);
    const Eigen::MatrixXd D22 = P.D.bottomRightCorner(p, m);
    StateSpace s;
    s.A = P.A + B1 * Phi * C1;
    s.B = B2 + B1 * Phi * D12;
    s.C = C2 + D21 * Phi * C1;
    s.D = D22 + D21 * Phi * D12;
    s.states = P.states;
    s.inputs.assign(P.inputs.begin() + k, P.inputs.end());
    s.outputs.assign(P.outputs.begin() + k, P.outputs.end());
    return s;
}

namespace {

double aero_mach(const ModelData& d) {
    if (d.regime != Regime::Compressible && d.regime != Regime::Piston) return 0.0;
    if (!d.flight.by_altitude)
        throw InvalidInput(d.source + ": regime " + to_string(d.regime) +
                           " has Mach-dependent aerodynamics: give [flight] altitude and mach, "
                           "not speed and density");
    return d.flight.mach;
}

std::array<std::complex<double>, 4> transfers(const IndicialSet& set, std::complex<double> p) {
    return {set.c.transfer(p), set.cM.transfer(p), set.cq.transfer(p), set.cMq.transfer(p)};
}

// The kept modes of the beam and its equal-width strips, each with the section at its
// midpoint (semichord, elastic axis; its width as the section's span) and the modes'
// plunge and pitch there.
AeroelasticModel::Modal modal_model(const BeamModel& b) {
    const BeamModes modes = beam_modes(b.beam, b.modes);
    AeroelasticModel::Modal m;
    m.frequency = modes.frequency;
    m.damping_ratio = Eigen::VectorXd::Constant(b.modes, b.damping_ratio);
    const double width = b.beam.span / b.strips;
    for (int j = 0; j < b.strips; ++j) {
        AeroelasticModel::Strip s;
        s.y = (j + 0.5) * width;
        const BeamStation st = beam_station(b.beam, s.y);
        s.section.b = 0.5 * st.chord;
        s.section.a = 2.0 * st.elastic_axis - 1.0;
        s.section.span = width;
        s.phi = beam_shape_at(modes, s.y);
        m.strips.push_back(std::move(s));
    }
    if (b.beam.root == BeamRoot::Pivot) {
        // The root section turns with the shaft (φ = θ there): ψ is the modes' root pitch.
        m.shaft_pitch = beam_shape_at(modes, 0.0).row(1).transpose();
        m.k_shaft = b.beam.k_shaft;
    }
    return m;
}

// The modes and strips of a mode file, its sections formed as the beam's strips' are.
AeroelasticModel::Modal modal_model(const ModalFile& f) {
    AeroelasticModel::Modal m;
    m.frequency = f.frequency;
    m.damping_ratio = f.damping_ratio;
    for (std::size_t j = 0; j < f.strips.size(); ++j) {
        const ModalFileStrip& fs = f.strips[j];
        const auto r = static_cast<Eigen::Index>(j);
        AeroelasticModel::Strip s;
        s.y = fs.y;
        s.section.b = 0.5 * fs.chord;
        s.section.a = 2.0 * fs.elastic_axis - 1.0;
        s.section.span = fs.width;
        s.phi.resize(2, f.frequency.size());
        s.phi.row(0) = f.plunge.row(r);
        s.phi.row(1) = f.pitch.row(r);
        m.strips.push_back(std::move(s));
    }
    m.shaft_pitch = f.root_pitch;  // empty unless root = pivot
    m.k_shaft = f.k_shaft;
    return m;
}

// The aspect ratio of aero.finite_span: the given one, else that of the wing and its
// mirror image in the root (the wall of a cantilever wing, the body of a fin),
// (2 span)² / (2 area).
double finite_span_aspect_ratio(const AeroOptions& o,
                                const std::vector<AeroelasticModel::Strip>& strips) {
    if (o.aspect_ratio > 0) return o.aspect_ratio;
    double span = 0, area = 0;
    for (const AeroelasticModel::Strip& s : strips) {
        span += s.section.span;
        area += s.section.area();
    }
    return 2.0 * span * span / area;
}

// aero.finite_span on the strips: every section's circulatory forces scaled by the one
// lift-curve slope ratio (validated: "none" or "helmbold"), kept with the modes.
void apply_finite_span(const AeroOptions& o, AeroelasticModel::Modal& modal) {
    if (o.finite_span == "none") return;
    modal.finite_span_aspect_ratio = finite_span_aspect_ratio(o, modal.strips);
    modal.lift_slope_factor = helmbold_lift_slope_factor(modal.finite_span_aspect_ratio);
    for (AeroelasticModel::Strip& s : modal.strips)
        s.section.lift_slope_factor = modal.lift_slope_factor;
}

}  // namespace

AeroelasticModel::AeroelasticModel(ModelData data) : data_(std::move(data)) {
    data_.validate();
    if (!data_.beam && !data_.modal) {
        if (data_.aero.reduction != "none")
            throw InvalidInput(data_.source + ": aero.reduction = \"" + data_.aero.reduction +
                               "\" needs a [beam] model (a typical section's "
                               "lags are reduced by [aero] fit = \"reduced\")");
        selection_ = std::make_shared<const AeroSelection>(select_aero(data_, aero_mach(data_)));
        // Kept with the data: a copy moved to another Mach of the range refits only the
        // amplitudes (AeroOptions::range_exponents).
        data_.aero.range_exponents = selection_->range_exponents;
        return;
    }
    Modal modal = data_.beam ? modal_model(*data_.beam) : modal_model(*data_.modal);
    apply_finite_span(data_.aero, modal);
    modal_ = std::make_shared<const Modal>(std::move(modal));
    projection_ = std::make_shared<const detail::StripProjection>(modal_->strips);
    // The compressible and supersonic indicial functions are selected (and fitted) for one
    // elastic axis: every strip must share it. The incompressible ones take it per strip.
    ModelData reference = data_;
    reference.structure.a = modal_->strips.front().section.a;
    if (data_.regime == Regime::Compressible)
        for (const Strip& s : modal_->strips)
            if (std::abs(s.section.a - reference.structure.a) > 1e-12)
                throw InvalidInput(data_.source + ": regime compressible on a [beam] needs one "
                                   "elastic_axis along the span (the indicial functions are "
                                   "selected for one elastic axis); strip at y = " +
                                   std::to_string(s.y) + " m differs from the root strip's");
    selection_ = std::make_shared<const AeroSelection>(select_aero(reference, aero_mach(data_)));
    if (data_.aero.reduction != "none") reduction_ = std::make_shared<const Reduction>(reduce());
}

ForceSamples AeroelasticModel::strip_samples(const Eigen::VectorXd& k) const {
    // Q per unit q depends on U only through k (p̄ = s b / U): any speed samples it.
    const double U = data_.flight.resolved_speed(), b = reference_semichord();
    const Eigen::Index n = n_dof();
    ForceSamples out;
    out.k = k;
    out.Q.assign(k.size(), Eigen::MatrixXcd::Zero(n, n));
    for (const Strip& s : modal_->strips) {
        const AeroOperator op = section_aero(s.section, U);
        const Eigen::MatrixXcd phi = s.phi.cast<std::complex<double>>();
        for (Eigen::Index m = 0; m < k.size(); ++m)
            out.Q[m].noalias() +=
                phi.transpose() * op.transfer({0.0, k(m) * U / b}) * phi;
    }
    return out;
}

AeroelasticModel::Reduction AeroelasticModel::reduce() const {
    const AeroOptions& o = data_.aero;
    const std::string where = data_.source.empty() ? std::string() : data_.source + ": ";
    const AeroOperator strip = section_aero(modal_->strips.front().section,
                                            data_.flight.resolved_speed());
    if (strip.n_lags() == 0)
        throw InvalidInput(where + "aero.reduction = \"" + o.reduction + "\": regime " +
                           to_string(data_.regime) +
                           " has no aerodynamic lag states to reduce");
    Reduction r;
    r.k_max = o.k_max;
    r.unreduced_lags = strip.n_lags() * n_strips();
    const Eigen::VectorXd beta =
        o.lag_roots.empty() ? default_lag_roots(o.lags, o.k_max)
                            : Eigen::Map<const Eigen::VectorXd>(o.lag_roots.data(),
                                                                o.lag_roots.size()).eval();
    // Fitted on 81 frequencies, its error checked on 321 (between the fitted ones too).
    const ForceSamples fit = strip_samples(Eigen::VectorXd::LinSpaced(81, 0.0, o.k_max));
    const double b = reference_semichord();
    r.fit = rational_form_from_string(o.reduction) == RationalForm::Roger
                ? fit_roger(fit, beta, b)
                : fit_minimum_state(fit, beta, b, /*iterations=*/300);
    r.error = rational_fit_error(r.fit, strip_samples(Eigen::VectorXd::LinSpaced(321, 0.0,
                                                                                 o.k_max)),
                                 &r.error_k);
    return r;
}

void AeroelasticModel::require_typical_section(const std::string& what) const {
    if (modal_)
        throw InvalidInput((data_.source.empty() ? std::string() : data_.source + ": ") + what +
                           " needs a typical-section model ([structure]); this model is a "
                           "[beam] (flutter, sweep, envelope, divergence and matchpoint run on it)");
}

bool AeroelasticModel::has_shaft() const {
    return !modal_ || modal_->shaft_pitch.size() > 0;
}

void AeroelasticModel::require_shaft(const std::string& what) const {
    if (!has_shaft())
        throw InvalidInput((data_.source.empty() ? std::string() : data_.source + ": ") + what +
                           " needs a fin on its shaft: a typical-section model ([structure]) "
                           "or a [beam] with root = \"pivot\"; this model's beam has no shaft "
                           "(a clamped root is a wing; flutter, sweep, envelope, divergence and "
                           "matchpoint run on it)");
}

double AeroelasticModel::shaft_stiffness_change() const {
    if (!modal_ || modal_->shaft_pitch.size() == 0) return 0.0;
    return (data_.beam ? data_.beam->beam.k_shaft : data_.modal->k_shaft) - modal_->k_shaft;
}

Eigen::Index AeroelasticModel::n_dof() const {
    return modal_ ? modal_->frequency.size() : 2;
}

std::vector<std::string> AeroelasticModel::dof_names() const {
    if (!modal_) return {"h", "alpha"};
    std::vector<std::string> out;
    for (Eigen::Index k = 0; k < n_dof(); ++k) out.push_back("eta" + std::to_string(k + 1));
    return out;
}

Eigen::VectorXd AeroelasticModel::natural_frequencies() const {
    if (modal_ && shaft_stiffness_change() == 0.0) return modal_->frequency;
    const Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::MatrixXd> es(stiffness(), mass());
    if (es.info() != Eigen::Success)
        throw NumericalError("natural frequencies: the eigenproblem K x = w^2 M x failed");
    return es.eigenvalues().cwiseMax(0.0).cwiseSqrt();
}

Eigen::Index AeroelasticModel::n_strips() const {
    return modal_ ? static_cast<Eigen::Index>(modal_->strips.size()) : 1;
}

double AeroelasticModel::reference_semichord() const {
    if (!modal_) return structure().b;
    double area = 0, span = 0;
    for (const Strip& s : modal_->strips) {
        area += s.section.b * s.section.span;
        span += s.section.span;
    }
    return area / span;
}

AeroelasticModel AeroelasticModel::with_pitch_stiffness(double k_alpha) const {
    require_shaft("a pitch-stiffness change (describing-function LCO)");
    AeroelasticModel m(*this);
    if (modal_) {
        // The modes stay; stiffness() adds the change of k_shaft on their root pitch.
        require(std::isfinite(k_alpha) && k_alpha > 0, "beam.k_shaft [N m/rad]", k_alpha, "> 0");
        (m.data_.beam ? m.data_.beam->beam.k_shaft : m.data_.modal->k_shaft) = k_alpha;
    } else {
        m.data_.structure.k_alpha = k_alpha;
    }
    m.data_.validate();
    return m;
}

Eigen::MatrixXcd AeroelasticModel::exact_force(double U, double omega) const {
    require(std::isfinite(U) && U > 0, "speed [m/s]", U, "> 0");
    require(std::isfinite(omega) && omega >= 0, "omega [rad/s]", omega, ">= 0");
    if (!modal_) return section_force(structure(), U, omega);
    return projection_->project(
        [&](const Structure& section) { return section_force(section, U, omega); });
}

Eigen::Matrix2cd AeroelasticModel::section_force(const Structure& section, double U,
                                                 double omega) const {
    const AeroSelection& sel = *selection_;
    if (sel.regime == Regime::Piston) return section_aero(section, U).transfer({0.0, omega});
    if (!sel.indicial()) return theodorsen_force(section, U, omega);
    const std::complex<double> p_bar(0.0, omega * section.b / U);
    if (sel.supersonic) {
        const SupersonicIndicial& x = *sel.supersonic;
        return indicial_force(section, U, omega,
                              {x.transfer(IndicialFunction::c, p_bar),
                               x.transfer(IndicialFunction::cM, p_bar),
                               x.transfer(IndicialFunction::cq, p_bar),
                               x.transfer(IndicialFunction::cMq, p_bar)});
    }
    return indicial_force(section, U, omega, transfers(sel.exact, p_bar));
}

Eigen::MatrixXd AeroelasticModel::mass() const {
    if (modal_) return Eigen::MatrixXd::Identity(n_dof(), n_dof());  // unit generalised masses
    const Structure& s = structure();
    Eigen::Matrix2d M;
    M << s.plunge_mass, s.static_moment(), s.static_moment(), s.I_alpha;
    return M;
}

Eigen::Matrix2d AeroelasticModel::label_mass() const {
    return modal_ ? Eigen::Matrix2d::Zero() : Eigen::Matrix2d(mass());
}

Eigen::MatrixXd AeroelasticModel::damping() const {
    if (modal_)
        return (2.0 * modal_->damping_ratio.cwiseProduct(modal_->frequency)).asDiagonal();
    return Eigen::Vector2d(structure().c_h, structure().c_alpha).asDiagonal();
}

Eigen::MatrixXd AeroelasticModel::stiffness() const {
    if (modal_) {
        Eigen::MatrixXd K = modal_->frequency.cwiseAbs2().asDiagonal();
        // A shaft spring changed after the modes were computed acts on their root pitch ψ.
        const double dk = shaft_stiffness_change();
        if (dk != 0.0) K.noalias() += dk * modal_->shaft_pitch * modal_->shaft_pitch.transpose();
        return K;
    }
    return Eigen::Vector2d(structure().k_h, structure().k_alpha).asDiagonal();
}

AeroOperator AeroelasticModel::section_aero(const Structure& section, double speed) const {
    switch (data_.regime) {
        case Regime::Compressible:
            return indicial_operator(section, selection_->state_space, speed);
        case Regime::Piston:
            return piston_operator(section, selection_->mach, speed);
        case Regime::Incompressible:
            if (selection_->wagner) return wagner_operator(section, *selection_->wagner, speed);
            [[fallthrough]];
        default:
            return aero_operator(section, data_.regime, speed);
    }
}

AeroOperator AeroelasticModel::aero(double speed) const {
    if (!modal_) return section_aero(structure(), speed);
    if (reduction_) return reduction_->fit.operator_at(speed);
    return strips_aero(speed);
}

AeroOperator AeroelasticModel::strips_aero(double speed) const {
    std::vector<AeroOperator> sections;
    std::vector<StripShape> phi;
    for (const Strip& s : modal_->strips) {
        sections.push_back(section_aero(s.section, speed));
        phi.push_back(s.phi);
    }
    return project_strips(sections, phi);
}

DqLft AeroelasticModel::dq_lft(double U, double q0) const {
    require(std::isfinite(U) && U > 0, "speed [m/s]", U, "> 0");
    require(std::isfinite(q0), "q0 [Pa]", q0, "finite");
    const AeroOperator op = aero(U);
    const Eigen::Index nd = n_dof(), na = op.n_lags(), n = 2 * nd + na;

    // Accelerations: x'' = Minv (-Ct x' - Kt x + q0 Eq xa + w_q + f_ext).
    const Eigen::MatrixXd M = mass();
    const Eigen::MatrixXd Mt = M + q0 * op.Mq;
    if (std::abs(detail::determinant_of(Mt)) <= 1e-12 * detail::determinant_of(M))
        throw NumericalError("total mass matrix M + q0 Mq is singular at q0 = " +
                             std::to_string(q0) + " Pa");
    const Eigen::MatrixXd Minv = detail::inverse_of(Mt);
    const Eigen::MatrixXd Ct = damping() + q0 * op.Cq, Kt = stiffness() + q0 * op.Kq;

    Eigen::MatrixXd acc(nd, n);  // acceleration rows of A
    const Eigen::MatrixXd q0_Minv = q0 * Minv;  // q0 applied first, as the 2-DOF engine did
    acc << -Minv * Kt, -Minv * Ct, q0_Minv * op.Eq;

    DqLft lft;
    lft.speed = U;
    lft.q0 = q0;
    lft.structural_mass = label_mass();
    lft.channels = nd;
    StateSpace& P = lft.P;
    P.A = Eigen::MatrixXd::Zero(n, n);
    P.A.block(0, nd, nd, nd).setIdentity();
    P.A.middleRows(nd, nd) = acc;
    if (na > 0) {
        P.A.block(2 * nd, 0, na, nd) = op.Ba * op.Wx;
        P.A.block(2 * nd, nd, na, nd) = op.Ba * op.Wv;
        P.A.block(2 * nd, 2 * nd, na, na) = op.Aa;
    }
    // Inputs [w_q (nd), external forces (nd)] all enter as generalised forces.
    P.B = Eigen::MatrixXd::Zero(n, 2 * nd);
    P.B.block(nd, 0, nd, nd) = Minv;
    P.B.block(nd, nd, nd, nd) = Minv;
    // z_q = -Mq x'' - Cq x' - Kq x + Eq xa; x'' carries the w_q feedthrough.
    P.C = Eigen::MatrixXd::Zero(3 * nd, n);
    Eigen::MatrixXd direct(nd, n);
    direct << -op.Kq, -op.Cq, op.Eq;
    P.C.topRows(nd) = direct - op.Mq * acc;
    P.C.bottomRows(2 * nd).leftCols(2 * nd).setIdentity();
    P.D = Eigen::MatrixXd::Zero(3 * nd, 2 * nd);
    P.D.block(0, 0, nd, nd) = -op.Mq * Minv;
    P.D.block(0, nd, nd, nd) = -op.Mq * Minv;
    const std::vector<std::string> dof = dof_names();
    for (const std::string& d : dof) P.states.push_back(d);
    for (const std::string& d : dof) P.states.push_back(d + "_dot");
    P.states.insert(P.states.end(), op.lag_names.begin(), op.lag_names.end());
    for (const std::string& d : dof) P.inputs.push_back("w_q_" + d);
    if (modal_)
        for (const std::string& d : dof) P.inputs.push_back("f_" + d);
    else
        P.inputs.insert(P.inputs.end(), {"F_ext", "M_ext"});
    for (const std::string& d : dof) P.outputs.push_back("z_q_" + d);
    for (const std::string& d : dof) P.outputs.push_back(d);
    for (const std::string& d : dof) P.outputs.push_back(d + "_dot");
    return lft;
}

StateSpace AeroelasticModel::state_space(double U, double rho) const {
    require(std::isfinite(U) && U > 0, "speed [m/s]", U, "> 0");
    require(std::isfinite(rho) && rho >= 0, "density [kg/m^3]", rho, ">= 0");
    return dq_lft(U, 0.5 * rho * U * U).close(0.0);
}

}  // namespace ase
