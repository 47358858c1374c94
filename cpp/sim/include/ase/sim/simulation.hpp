#pragma once
// Time-domain simulation of the AE / ASE loop with pitch freeplay (docs/simulation.md).
//
// The plant is the linear model of ase::shaft_lft (AE run, shaft grounded θ = 0) or
// ase::ase_plant (EMA on the shaft), closed at δq = 0, with its linear pitch spring
// k_αθ (α − θ) replaced by the freeplay contact law of docs/simulation.md. Between contact
// events the loop is linear (one mode per contact state and torque-saturation state),
// so two independent integrators apply:
//   - Integrator::Cvode: SUNDIALS CVODE, BDF + Newton with the exact Newton matrix
//     I − γ A of the active mode (factored by the integrator), root functions for every
//     mode change, reinitialised at events, controller samples and input discontinuities;
//   - Integrator::Exact: exact matrix-exponential stepping (ZOH of the piecewise-constant
//     inputs) with events located inside the step on the exact solution.
// Units are SI; angles in rad. Nothing here depends on Python.
#include <Eigen/Dense>
#include <cstdint>
#include <limits>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "ase/aeroelastic.hpp"

namespace ase::sim {

enum class Integrator { Cvode, Exact };

// Aeroelastic: AE block, shaft grounded (freeplay acts on α); inputs F_ext, M_ext.
// Plant: AE block + EMA driven by an externally set current; inputs F_ext, M_ext, current.
// ClosedLoop: Plant + controller; inputs F_ext, M_ext, command.
enum class Loop { Aeroelastic, Plant, ClosedLoop };

std::string to_string(Integrator i);
std::string to_string(Loop l);

// Freeplay contact model (docs/simulation.md).
struct Freeplay {
    double delta = 0;        // dead-zone half-width δ [rad], >= 0 (total gap 2δ)
    // Coefficient of restitution ε in (0, 1]; 1 switches the contact damper off
    // (the source's default). c_c = 2 ζ √(k_c J_eff), ζ = −ln ε / √(π² + ln² ε).
    double restitution = 1;
};

// Rectangular force/moment pulse on the AE block (LCO initiation).
struct Pulse {
    double start = 0;     // [s]
    double duration = 0;  // [s], > 0
    double force = 0;     // F_ext [N] (plunge DOF)
    double moment = 0;    // M_ext [N m] (pitch DOF)
};

// Command generator (fin angle [rad]); sampled at the controller instants (discrete
// controller) or at the output instants (continuous controller) and held in between.
struct CommandSignal {
    enum class Kind { None, Step, Pulse, Sine, Chirp, Table };
    Kind kind = Kind::None;
    double amplitude = 0;    // [rad]
    double start = 0;        // [s]
    double duration = 0;     // pulse length / chirp length [s]
    double frequency = 0;    // sine / chirp start frequency [Hz]
    double frequency_end = 0;  // chirp end frequency [Hz]
    std::vector<double> table_t, table_value;  // Table: linear interpolation, held at ends

    double evaluate(double t) const;
};

// Command limiter (logic on the sampled command, not a filter).
struct Limiter {
    double max_amplitude = std::numeric_limits<double>::infinity();  // [rad]
    double max_rate = std::numeric_limits<double>::infinity();       // [rad/s]
};

// Linear controller given as plain matrices and signal names.
//   sample_time > 0: discrete x[k+1] = A x[k] + B u[k], y[k] = C x[k] + D u[k], ZOH output;
//   sample_time = 0: continuous ẋ = A x + B u, y = C x + D u.
// Inputs from {"command", "alpha_meas", "h", "alpha", "h_dot", "alpha_dot", "theta"}
// ("alpha_meas" is the sensor output, the others exact plant signals) [rad, m, /s];
// the single output must be "current" [A].
struct Controller {
    Eigen::MatrixXd A, B, C, D;
    double sample_time = 0;  // [s]
    std::vector<std::string> inputs, outputs;
};

// Encoder model: uniform noise of ±noise_lsb LSB added to α, then quantisation.
struct SensorOptions {
    bool quantise = false;
    double noise_lsb = 0;      // noise half-width in LSB (spec: 1); 0 = none
    double resolution = 0;     // LSB [rad]; 0 = the model's 360°/2^bits
    std::uint64_t seed = 1;    // std::mt19937_64 seed (reproducible)
    // Sample-and-hold period of the sensor for a continuous controller with a
    // quantised/noisy sensor [s]; 0 = the output interval.
    double hold_time = 0;
};

struct CvodeOptions {
    double rtol = 1e-8;
    double atol = 1e-10;      // absolute tolerance on every state
    long max_steps = 100000;  // per output interval
    double max_step = 0;      // [s]; 0 = unlimited
};

struct SimOptions {
    Loop loop = Loop::Aeroelastic;
    Integrator integrator = Integrator::Cvode;
    double speed = 0;  // [m/s]; 0 = the model's flight-point airspeed
    // Dynamic pressure [Pa] at that airspeed (the q convention of docs/user-guide.md: only the density
    // changes); NaN = the flight point's.
    double q = std::numeric_limits<double>::quiet_NaN();
    double t_end = 1;           // [s], > 0
    double output_rate = 2500;  // [Hz], > 0
    Freeplay freeplay;
    std::vector<Pulse> pulses;
    CommandSignal command;
    Limiter limiter;
    bool has_controller = false;
    Controller controller;
    SensorOptions sensor;
    bool saturate = true;  // T = sat(k_T i, ±T_peak)
    CvodeOptions cvode;
    // Initial plant state (size of the plant's states, see Simulator::state_names);
    // empty = rest.
    Eigen::VectorXd x0;

    // Throws ase::InvalidInput naming the parameter, value and allowed range.
    void validate() const;
};

struct ContactEvent {
    double t = 0;     // [s]
    int from = 0, to = 0;  // mode ids, see mode_name
};

// Mode id = contact + 5 * saturation; contact 0 free, 1 contact+, 2 contact−,
// 3 separated+ (g > δ but the damped force would pull), 4 separated−;
// saturation 0 none, 1 +T_peak, 2 −T_peak.
std::string mode_name(int mode);

struct SimStats {
    // CVODE, summed over reinitialisations (steps: also the exact path's propagations);
    // jac_evals counts factorisations of the Newton matrix I − γ A (A, the Jacobian of
    // the active mode, is exact and built once per mode).
    long steps = 0, rhs_evals = 0, jac_evals = 0, error_test_failures = 0,
         convergence_failures = 0;
    long reinits = 0;        // CVODE reinitialisations
    long events = 0;         // contact/saturation mode changes
    long samples = 0;        // controller sample instants
    // Exact path: one per mode and recurring step length, and one per flow over an odd
    // length at an event with ‖A‖₁ |s| > 4 (shorter ones use the Taylor series).
    long matrix_exponentials = 0;
    double wall_seconds = 0;
};

// Time histories at the output rate (t = 0, 1/rate, ...). SI, angles [rad].
// At an instant where held inputs change (controller sample, pulse edge) the recorded
// value is the left limit (before the update): current[k] is the ZOH value that drove
// (t[k-1], t[k]], sensor[k] the last sample before t[k]. States are continuous anyway.
// gap = α − θ; sensor = the sampled encoder value (α itself when nothing samples it);
// command = the limited command; mode = contact/saturation mode id (mode_name).
struct SimResult {
    std::vector<double> t, h, alpha, theta, gap, alpha_dot, current, torque, sensor, command,
        z_q_h, z_q_alpha;
    std::vector<int> mode;
    std::vector<ContactEvent> events;
    SimStats stats;
    bool completed = true;  // false: a numerical failure stopped the run; data up to it kept
    std::string message;

    // Throws ase::NumericalError(message) unless completed.
    void throw_if_failed() const;
};

class Engine;  // implementation

// Stepping interface for test harnesses (and the engine of simulate()).
//   Simulator sim(model, options);          // validates, builds the modes, t = 0
//   sim.set_inputs({{"M_ext", 1.0}});        // held from now on
//   sim.advance_to(0.01);                   // integrates, records outputs
//   sim.set_inputs({{"M_ext", 0.0}});
//   sim.advance_to(1.0);
//   auto y = sim.outputs();                 // {"alpha": ..., ...} at time()
// Pulses and the command generator of the options are ignored; the inputs are what
// set_inputs holds. The controller (if any) runs at its sample instants.
class Simulator {
public:
    Simulator(const AeroelasticModel& model, const SimOptions& options);
    ~Simulator();
    Simulator(Simulator&&) noexcept;
    Simulator& operator=(Simulator&&) noexcept;
    Simulator(const Simulator&) = delete;
    Simulator& operator=(const Simulator&) = delete;

    // Names accepted by set_inputs: "F_ext", "M_ext", then "current" (Loop::Plant) or
    // "command" (Loop::ClosedLoop). Throws InvalidInput for unknown names or non-finite values.
    std::vector<std::string> input_names() const;
    void set_inputs(const std::map<std::string, double>& values);
    // Integrates to t (>= time()); throws InvalidInput for t < time() and
    // ase::NumericalError (time, state norm, CVODE flag) on failure.
    void advance_to(double t);
    double time() const;
    // h, alpha, theta, gap, alpha_dot, current, torque, sensor, command, z_q_h, z_q_alpha
    // and mode at time().
    std::map<std::string, double> outputs() const;
    Eigen::VectorXd state() const;  // plant states then controller states
    std::vector<std::string> state_names() const;
    // Back to t = 0, options.x0, zero inputs, sensor noise re-seeded; history cleared.
    void reset();
    const SimStats& stats() const;
    // History recorded at the output rate since the last reset (completed = true).
    const SimResult& history() const;

private:
    std::unique_ptr<Engine> engine_;
};

// Full run: the pulses and command generator of the options drive a Simulator to
// t_end. A numerical failure does not throw: the result has completed = false and the
// message; InvalidInput is thrown before integration.
SimResult simulate(const AeroelasticModel& model, const SimOptions& options);

}  // namespace ase::sim
