#pragma once
// Piecewise-linear (per contact / saturation mode) form of the AE or ASE loop with
// freeplay, built from ase::shaft_lft / ase::ase_plant (no aerodynamics re-derived).
//
// The linear plant carries the spring k (α − θ) on the fin and, with the EMA, the
// reaction k (α − θ)/N on the rotor. The freeplay law replaces it by the contact force
// F(g, ġ) (g = α − θ), which is added as a correction moment k g − F through the M_ext
// column on the fin and −(k g − F)/N on the rotor. Per mode:
//     ż = A_m z + E_m u + f_m,   z = [plant states, continuous controller states],
// u = held exogenous inputs [F_ext, M_ext, v...] (v: current for a discrete controller or
// Loop::Plant; command and held sensor value for a continuous controller).
#include <Eigen/Dense>
#include <string>
#include <vector>

#include "ase/sim/simulation.hpp"

namespace ase::sim {

struct ModeSystem {
    Eigen::MatrixXd A, E;
    Eigen::VectorXd f;
};

// A switching surface of one mode: value = c z + e u + d; it fires when the value
// crosses zero in `direction` (+1 rising, −1 falling) and the loop enters `target`.
struct Guard {
    Eigen::RowVectorXd c, e;
    double d = 0;
    int direction = 1;
    int target = 0;
    double value(const Eigen::VectorXd& z, const Eigen::VectorXd& u) const {
        return c.dot(z) + e.dot(u) + d;
    }
};

// The actuator-fault condition a FreeplaySystem is built for (SimOptions::faults): one
// system per condition met in a run, switched at the fault instants.
struct DriveCondition {
    double kt_scale = 1;  // motor torque per current, relative to k_T
    // Normal: the loop's current; Zero: none (current loss); Held: a held value (stuck
    // current: the held "current" input, or "current_held" with a continuous controller).
    enum class Current { Normal, Zero, Held } current = Current::Normal;
    bool jammed = false;  // θ_m and its rate frozen (their rows of every mode are zero)
    bool operator==(const DriveCondition& o) const {
        return kt_scale == o.kt_scale && current == o.current && jammed == o.jammed;
    }
};

class FreeplaySystem {
public:
    // Validates the options (InvalidInput) and builds the plant at (speed, q) under the
    // actuator-fault condition `drive`.
    FreeplaySystem(const AeroelasticModel& model, const SimOptions& options,
                   const DriveCondition& drive = {});

    Eigen::Index n_states() const { return n_; }
    Eigen::Index n_plant_states() const { return np_; }
    Eigen::Index n_inputs() const { return m_; }
    const std::vector<std::string>& state_names() const { return state_names_; }
    const std::vector<std::string>& input_names() const { return input_names_; }

    ModeSystem mode(int id) const;
    std::vector<Guard> guards(int id) const;
    // Mode consistent with the state (ties resolved towards the free / unsaturated mode).
    int initial_mode(const Eigen::VectorXd& z, const Eigen::VectorXd& u) const;

    // Signals of the loop at state z, inputs u, mode.
    double gap(const Eigen::VectorXd& z) const { return cg_.dot(z.head(np_)); }
    double gap_rate(const Eigen::VectorXd& z) const { return cgd_.dot(z.head(np_)); }
    double alpha(const Eigen::VectorXd& z) const { return ca_.dot(z.head(np_)); }
    // Contact force F of the freeplay law in this mode [N m].
    double contact_force(const Eigen::VectorXd& z, int mode) const;
    // Effective current (after saturation) [A].
    double current(const Eigen::VectorXd& z, const Eigen::VectorXd& u, int mode) const;
    struct Signals {
        double h, alpha, theta, gap, alpha_dot, current, torque, z_q_h, z_q_alpha;
    };
    Signals signals(const Eigen::VectorXd& z, const Eigen::VectorXd& u, int mode) const;

    // Every mode the loop can enter (contact states, saturation of a continuous
    // controller, travel-stop states), for building them ahead of a run.
    std::vector<int> reachable_modes() const;
    // Longest step over which no guard of the mode can turn twice: π/(4ω) for the
    // stiffest travel stop in contact (ω = √(k_s/J), the guards oscillate at most that
    // fast); +inf in every other mode.
    double event_step_limit(int mode) const;
    // Moment of the travel stops on the fin and torque on the output shaft in this
    // mode [N m] (0 off the stops).
    double fin_stop_moment(const Eigen::VectorXd& z, int mode) const;
    double shaft_stop_torque(const Eigen::VectorXd& z, int mode) const;

    // Plant signal (controller input name) as a row over z (exact linear signals only).
    Eigen::RowVectorXd signal_row(const std::string& name) const;

    double stiffness() const { return k_; }
    double delta() const { return delta_; }
    double contact_damping() const { return cc_; }
    double torque_limit() const { return tp_; }
    double torque_constant() const { return kt_; }
    bool continuous_controller() const { return cont_; }
    const DriveCondition& drive() const { return drive_; }
    // Index in u of the held current of a stuck-current fault with a continuous
    // controller ("current_held"); -1 without one.
    Eigen::Index held_current_input() const { return held_current_; }
    // Index in z of the motor shaft rate theta_m_dot; -1 in Loop::Aeroelastic.
    Eigen::Index motor_rate_state() const { return motor_rate_; }
    const SimOptions& options() const { return opt_; }
    const StateSpace& plant() const { return S_; }

private:
    SimOptions opt_;
    DriveCondition drive_;
    Eigen::Index held_current_ = -1, motor_rate_ = -1, motor_angle_ = -1;
    StateSpace S_;        // linear plant, δq closed at 0
    Eigen::MatrixXd Cz_, Dz_;  // z_q = Cz x + Dz [F, M, v] (v: theta or current)
    Eigen::Index np_ = 0, nk_ = 0, n_ = 0, m_ = 0;
    std::vector<std::string> state_names_, input_names_;
    Eigen::RowVectorXd cg_, cgd_, ca_, ct_, ch_, cad_;
    Eigen::VectorXd bF_, bM_, bcur_, bcorr_;
    double k_ = 0, delta_ = 0, cc_ = 0, kt_ = 1, tp_ = 0, N_ = 1;
    bool cont_ = false, sat_modes_ = false;
    // A travel stop on the signal y = row z (rate yd z): force k (y ∓ limit) + c ẏ while
    // on it, applied as −force through col; its contact state is digit (id / unit) % 5.
    struct StopLaw {
        bool on = false;
        Eigen::RowVectorXd y, yd;
        Eigen::VectorXd col;
        double limit = 0, k = 0, c = 0, j = 0;  // j: the inertia on the stop
        int unit = 1;
        int state(int id) const { return (id / unit) % 5; }
        double force(const Eigen::VectorXd& xp, int id) const;
    };
    StopLaw fin_stop_, shaft_stop_;
    // Continuous controller: current before saturation = iz z + iu u;
    // controller ẋk = Ak xk + Bk_z z + Bk_u u.
    Eigen::RowVectorXd iz_, iu_;
    Eigen::MatrixXd Bk_z_, Bk_u_;
};

}  // namespace ase::sim
