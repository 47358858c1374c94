#include "ase/sim/freeplay_system.hpp"

#include <algorithm>
#include <cmath>

#include "ase/ase_plant.hpp"
#include "ase/errors.hpp"

namespace ase::sim {
namespace {

using Eigen::Index;
using Eigen::MatrixXd;
using Eigen::RowVectorXd;
using Eigen::VectorXd;

constexpr int kModes = 5;  // contact modes per saturation mode

Index find_name(const std::vector<std::string>& names, const std::string& name) {
    const auto it = std::find(names.begin(), names.end(), name);
    if (it == names.end())
        throw std::logic_error("freeplay system: plant signal '" + name + "' missing");
    return it - names.begin();
}

}  // namespace

FreeplaySystem::FreeplaySystem(const AeroelasticModel& model, const SimOptions& options)
    : opt_(options) {
    opt_.validate();
    const ModelData& data = model.data();
    const double U = opt_.speed > 0 ? opt_.speed : data.flight.resolved_speed();
    const double q = std::isnan(opt_.q) ? data.flight.dynamic_pressure() : opt_.q;
    const bool ae = opt_.loop == Loop::Aeroelastic;
    const DqLft lft = ae ? shaft_lft(model, U, q) : ase_plant(model, U, q);
    S_ = lft.close(0.0);
    Cz_ = lft.P.C.topRows(2);
    Dz_ = lft.P.D.topRows(2).rightCols(3);
    np_ = S_.n_states();

    const Actuator& act = data.actuator;
    k_ = data.structure.k_alpha;
    delta_ = opt_.freeplay.delta;
    kt_ = act.k_T;
    tp_ = act.T_peak;
    N_ = act.N;

    ch_ = S_.C.row(find_name(S_.outputs, "h"));
    ca_ = S_.C.row(find_name(S_.outputs, "alpha"));
    cad_ = S_.C.row(find_name(S_.outputs, "alpha_dot"));
    bF_ = S_.B.col(find_name(S_.inputs, "F_ext"));
    bM_ = S_.B.col(find_name(S_.inputs, "M_ext"));
    if (ae) {
        ct_ = RowVectorXd::Zero(np_);
        bcur_ = VectorXd::Zero(np_);
        bcorr_ = bM_;
    } else {
        ct_ = S_.C.row(find_name(S_.outputs, "theta"));
        bcur_ = S_.B.col(find_name(S_.inputs, "current"));
        // A torque τ on the output shaft reaches the rotor as τ/N: bcur τ/(k_T N).
        bcorr_ = bM_ - bcur_ / (kt_ * act.N);
    }
    cg_ = ca_ - ct_;
    cgd_ = cad_;
    if (!ae) cgd_(find_name(S_.states, "theta_m_dot")) -= 1.0 / act.N;

    // Contact damper from the coefficient of restitution (docs/simulation.md); none for δ = 0.
    const double eps = opt_.freeplay.restitution;
    if (eps < 1.0 && delta_ > 0) {
        const double le = std::log(eps);
        const double zeta = -le / std::sqrt(M_PI * M_PI + le * le);
        const double Ia = data.structure.I_alpha;
        // Grounded shaft: the output side is rigid, J_eff = I_α.
        const double j_eff = ae ? Ia : Ia * (act.J_m * act.N * act.N) / (Ia + act.J_m * act.N * act.N);
        cc_ = 2.0 * zeta * std::sqrt(k_ * j_eff);
    }

    state_names_ = S_.states;
    input_names_ = {"F_ext", "M_ext"};
    if (opt_.loop == Loop::Plant) input_names_.push_back("current");
    if (opt_.loop == Loop::ClosedLoop) {
        const Controller& K = opt_.controller;
        cont_ = K.sample_time == 0;
        if (!cont_) {
            input_names_.push_back("current");
        } else {
            nk_ = K.A.rows();
            sat_modes_ = opt_.saturate;
            input_names_.push_back("command");
            input_names_.push_back("alpha_meas_held");
            for (Index i = 0; i < nk_; ++i) state_names_.push_back("controller_" + std::to_string(i));
        }
    }
    n_ = np_ + nk_;
    m_ = static_cast<Index>(input_names_.size());

    if (cont_) {
        const Controller& K = opt_.controller;
        const bool held = opt_.sensor.quantise || opt_.sensor.noise_lsb > 0;
        const Index nw = static_cast<Index>(K.inputs.size());
        MatrixXd Wz = MatrixXd::Zero(nw, n_), Wu = MatrixXd::Zero(nw, m_);
        for (Index j = 0; j < nw; ++j) {
            const std::string& s = K.inputs[j];
            if (s == "command")
                Wu(j, 2) = 1.0;
            else if (s == "alpha_meas" && held)
                Wu(j, 3) = 1.0;
            else
                Wz.row(j).head(np_) = signal_row(s == "alpha_meas" ? "alpha" : s);
        }
        Bk_z_ = K.B * Wz;
        Bk_u_ = K.B * Wu;
        iz_ = K.D.row(0) * Wz;
        iz_.tail(nk_) += K.C.row(0);
        iu_ = K.D.row(0) * Wu;
    }
}

RowVectorXd FreeplaySystem::signal_row(const std::string& name) const {
    if (name == "h") return ch_;
    if (name == "alpha" || name == "alpha_meas") return ca_;
    if (name == "alpha_dot") return cad_;
    if (name == "theta") return ct_;
    if (name == "h_dot") return S_.C.row(find_name(S_.outputs, "h_dot"));
    throw InvalidInput("controller input '" + name + "' is not a plant signal");
}

ModeSystem FreeplaySystem::mode(int id) const {
    const int c = id % kModes, s = id / kModes;
    ModeSystem M;
    M.A = MatrixXd::Zero(n_, n_);
    M.E = MatrixXd::Zero(n_, m_);
    M.f = VectorXd::Zero(n_);
    // Correction moment k g − F on the fin (and −(k g − F)/N on the rotor).
    RowVectorXd r = RowVectorXd::Zero(np_);
    double r0 = 0;
    if (c == 0 || c == 3 || c == 4) {
        r = k_ * cg_;
    } else {
        r = -cc_ * cgd_;
        r0 = (c == 1 ? 1.0 : -1.0) * k_ * delta_;
    }
    M.A.topLeftCorner(np_, np_) = S_.A + bcorr_ * r;
    M.f.head(np_) = bcorr_ * r0;
    M.E.col(0).head(np_) = bF_;
    M.E.col(1).head(np_) = bM_;
    if (opt_.loop == Loop::Plant || (opt_.loop == Loop::ClosedLoop && !cont_)) {
        M.E.col(2).head(np_) = bcur_;
    } else if (cont_) {
        const Controller& K = opt_.controller;
        M.A.bottomRows(nk_) = Bk_z_;
        M.A.bottomRightCorner(nk_, nk_) += K.A;
        M.E.bottomRows(nk_) = Bk_u_;
        if (s == 0) {
            M.A.topRows(np_) += bcur_ * iz_;
            M.E.topRows(np_) += bcur_ * iu_;
        } else {
            M.f.head(np_) += bcur_ * ((s == 1 ? 1.0 : -1.0) * tp_ / kt_);
        }
    }
    return M;
}

std::vector<Guard> FreeplaySystem::guards(int id) const {
    const int c = id % kModes, s = id / kModes;
    std::vector<Guard> g;
    const RowVectorXd zero_u = RowVectorXd::Zero(m_);
    RowVectorXd cg = RowVectorXd::Zero(n_), cgd = RowVectorXd::Zero(n_);
    cg.head(np_) = cg_;
    cgd.head(np_) = cgd_;
    auto add = [&](const RowVectorXd& row, const RowVectorXd& e, double d, int dir, int target) {
        g.push_back(Guard{row, e, d, dir, target});
    };
    if (delta_ > 0) {
        const int base = kModes * s;
        const RowVectorXd fp = k_ * cg + cc_ * cgd;  // damped contact force, + side
        const bool damped = cc_ > 0;
        switch (c) {
            case 0:
                add(cg, zero_u, -delta_, +1, base + 1);
                add(cg, zero_u, delta_, -1, base + 2);
                break;
            case 1:
                if (damped) add(fp, zero_u, -k_ * delta_, -1, base + 3);
                add(cg, zero_u, -delta_, -1, base + 0);
                break;
            case 2:
                if (damped) add(fp, zero_u, k_ * delta_, +1, base + 4);
                add(cg, zero_u, delta_, +1, base + 0);
                break;
            case 3:
                add(cg, zero_u, -delta_, -1, base + 0);
                add(fp, zero_u, -k_ * delta_, +1, base + 1);
                break;
            case 4:
                add(cg, zero_u, delta_, +1, base + 0);
                add(fp, zero_u, k_ * delta_, -1, base + 2);
                break;
            default:
                break;
        }
    }
    if (cont_ && sat_modes_) {
        const RowVectorXd tz = kt_ * iz_, tu = kt_ * iu_;
        if (s == 0) {
            add(tz, tu, -tp_, +1, c + kModes);
            add(tz, tu, tp_, -1, c + 2 * kModes);
        } else if (s == 1) {
            add(tz, tu, -tp_, -1, c);
        } else {
            add(tz, tu, tp_, +1, c);
        }
    }
    return g;
}

int FreeplaySystem::initial_mode(const VectorXd& z, const VectorXd& u) const {
    int c = 1;  // δ = 0: the linear spring (contact+ with δ = 0 and no damper)
    if (delta_ > 0) {
        const double g = gap(z), gd = gap_rate(z);
        // On a boundary the gap rate decides (entering contact or not).
        if (g > delta_ || (g == delta_ && gd > 0))
            c = (cc_ > 0 && k_ * (g - delta_) + cc_ * gd < 0) ? 3 : 1;
        else if (g < -delta_ || (g == -delta_ && gd < 0))
            c = (cc_ > 0 && k_ * (g + delta_) + cc_ * gd > 0) ? 4 : 2;
        else
            c = 0;
    }
    int s = 0;
    if (cont_ && sat_modes_) {
        const double T = kt_ * (iz_.dot(z) + iu_.dot(u));
        s = T > tp_ ? 1 : (T < -tp_ ? 2 : 0);
    }
    return c + kModes * s;
}

double FreeplaySystem::contact_force(const VectorXd& z, int mode) const {
    const int c = mode % kModes;
    const double g = gap(z), gd = gap_rate(z);
    if (c == 1) return k_ * (g - delta_) + cc_ * gd;
    if (c == 2) return k_ * (g + delta_) + cc_ * gd;
    return 0.0;
}

double FreeplaySystem::current(const VectorXd& z, const VectorXd& u, int mode) const {
    if (opt_.loop == Loop::Aeroelastic) return 0.0;
    if (!cont_) return u(2);
    const int s = mode / kModes;
    if (s == 1) return tp_ / kt_;
    if (s == 2) return -tp_ / kt_;
    return iz_.dot(z) + iu_.dot(u);
}

FreeplaySystem::Signals FreeplaySystem::signals(const VectorXd& z, const VectorXd& u,
                                                int mode) const {
    Signals s{};
    const auto xp = z.head(np_);
    s.h = ch_.dot(xp);
    s.alpha = ca_.dot(xp);
    s.theta = ct_.dot(xp);
    s.gap = cg_.dot(xp);
    s.alpha_dot = cad_.dot(xp);
    s.current = current(z, u, mode);
    s.torque = kt_ * s.current;
    const double corr = k_ * s.gap - contact_force(z, mode);
    // Through the P inputs [F_ext, M_ext, theta | current]: the correction enters as an
    // extra M_ext and (with the EMA) as −corr/(k_T N) of current.
    Eigen::Vector3d v(u(0), u(1) + corr, 0.0);
    if (opt_.loop != Loop::Aeroelastic) v(2) = s.current - corr / (kt_ * N_);
    const Eigen::Vector2d zq = Cz_ * xp + Dz_ * v;
    s.z_q_h = zq(0);
    s.z_q_alpha = zq(1);
    return s;
}

}  // namespace ase::sim
