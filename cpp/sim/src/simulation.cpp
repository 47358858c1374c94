#include "ase/sim/simulation.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>
#include <set>

#include "ase/errors.hpp"
#include "ase/sim/freeplay_system.hpp"
#include "integrators.hpp"

namespace ase::sim {
namespace {

bool finite_matrix(const Eigen::MatrixXd& M) { return M.allFinite(); }

const std::vector<std::string>& allowed_controller_inputs() {
    static const std::vector<std::string> s = {"command", "alpha_meas", "h", "alpha",
                                               "h_dot",   "alpha_dot",  "theta"};
    return s;
}

std::string joined(const std::vector<std::string>& v) {
    std::string s;
    for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
    return s;
}

// Time grid k * dt with k integer (no drift); the first point strictly after t.
long next_index(double t, double dt) {
    long k = static_cast<long>(std::floor(t / dt + 1e-9));
    while (k * dt <= t * (1 + 1e-15) + 1e-15) ++k;
    return k;
}

}  // namespace

std::string to_string(Integrator i) { return i == Integrator::Cvode ? "cvode" : "exact"; }

std::string to_string(Loop l) {
    switch (l) {
        case Loop::Aeroelastic: return "aeroelastic";
        case Loop::Plant: return "plant";
        default: return "closed-loop";
    }
}

std::string mode_name(int mode) {
    static const char* contact[] = {"free", "contact+", "contact-", "separated+", "separated-"};
    static const char* sat[] = {"", "/sat+", "/sat-"};
    if (mode < 0 || mode >= 15) return "invalid";
    return std::string(contact[mode % 5]) + sat[mode / 5];
}

double CommandSignal::evaluate(double t) const {
    switch (kind) {
        case Kind::None: return 0.0;
        case Kind::Step: return t >= start ? amplitude : 0.0;
        case Kind::Pulse: return (t >= start && t < start + duration) ? amplitude : 0.0;
        case Kind::Sine:
            return t >= start ? amplitude * std::sin(2 * M_PI * frequency * (t - start)) : 0.0;
        case Kind::Chirp: {
            if (t < start || t > start + duration) return 0.0;
            const double s = t - start, rate = (frequency_end - frequency) / duration;
            return amplitude * std::sin(2 * M_PI * (frequency * s + 0.5 * rate * s * s));
        }
        case Kind::Table: {
            if (table_t.empty()) return 0.0;
            if (t <= table_t.front()) return table_value.front();
            if (t >= table_t.back()) return table_value.back();
            const auto it = std::upper_bound(table_t.begin(), table_t.end(), t);
            const auto i = static_cast<std::size_t>(it - table_t.begin());
            const double w = (t - table_t[i - 1]) / (table_t[i] - table_t[i - 1]);
            return (1 - w) * table_value[i - 1] + w * table_value[i];
        }
    }
    return 0.0;
}

void SimOptions::validate() const {
    require(std::isfinite(t_end) && t_end > 0, "t_end [s]", t_end, "finite and > 0");
    require(std::isfinite(output_rate) && output_rate > 0, "output_rate [Hz]", output_rate,
            "finite and > 0");
    require(std::isfinite(speed) && speed >= 0, "speed [m/s]", speed, ">= 0 (0 = flight point)");
    require(std::isnan(q) || (std::isfinite(q) && q >= 0), "q [Pa]", q,
            "finite and >= 0 (NaN = flight point)");
    require(std::isfinite(freeplay.delta) && freeplay.delta >= 0, "freeplay.delta [rad]",
            freeplay.delta, "finite and >= 0");
    require(std::isfinite(freeplay.restitution) && freeplay.restitution > 0 &&
                freeplay.restitution <= 1,
            "freeplay.restitution", freeplay.restitution, "in (0, 1]");
    for (std::size_t i = 0; i < pulses.size(); ++i) {
        const Pulse& p = pulses[i];
        const std::string n = "pulses[" + std::to_string(i) + "].";
        require(std::isfinite(p.start) && p.start >= 0, n + "start [s]", p.start, "finite and >= 0");
        require(std::isfinite(p.duration) && p.duration > 0, n + "duration [s]", p.duration,
                "finite and > 0");
        require(std::isfinite(p.force), n + "force [N]", p.force, "finite");
        require(std::isfinite(p.moment), n + "moment [N m]", p.moment, "finite");
    }
    const CommandSignal& c = command;
    require(std::isfinite(c.amplitude), "command.amplitude [rad]", c.amplitude, "finite");
    require(std::isfinite(c.start) && c.start >= 0, "command.start [s]", c.start, "finite and >= 0");
    if (c.kind == CommandSignal::Kind::Pulse || c.kind == CommandSignal::Kind::Chirp)
        require(std::isfinite(c.duration) && c.duration > 0, "command.duration [s]", c.duration,
                "finite and > 0");
    if (c.kind == CommandSignal::Kind::Sine || c.kind == CommandSignal::Kind::Chirp)
        require(std::isfinite(c.frequency) && c.frequency >= 0, "command.frequency [Hz]",
                c.frequency, "finite and >= 0");
    if (c.kind == CommandSignal::Kind::Chirp)
        require(std::isfinite(c.frequency_end) && c.frequency_end >= 0,
                "command.frequency_end [Hz]", c.frequency_end, "finite and >= 0");
    if (c.kind == CommandSignal::Kind::Table) {
        if (c.table_t.size() != c.table_value.size() || c.table_t.empty())
            throw InvalidInput("command table: table_t and table_value must have the same, "
                               "non-zero length (got " + std::to_string(c.table_t.size()) +
                               " and " + std::to_string(c.table_value.size()) + ")");
        for (std::size_t i = 0; i < c.table_t.size(); ++i) {
            require(std::isfinite(c.table_t[i]) && (i == 0 || c.table_t[i] > c.table_t[i - 1]),
                    "command.table_t[" + std::to_string(i) + "] [s]", c.table_t[i],
                    "finite and strictly increasing");
            require(std::isfinite(c.table_value[i]), "command.table_value[" + std::to_string(i) + "]",
                    c.table_value[i], "finite");
        }
    }
    require(!std::isnan(limiter.max_amplitude) && limiter.max_amplitude > 0,
            "limiter.max_amplitude [rad]", limiter.max_amplitude, "> 0");
    require(!std::isnan(limiter.max_rate) && limiter.max_rate > 0, "limiter.max_rate [rad/s]",
            limiter.max_rate, "> 0");
    require(std::isfinite(sensor.noise_lsb) && sensor.noise_lsb >= 0, "sensor.noise_lsb",
            sensor.noise_lsb, "finite and >= 0");
    require(std::isfinite(sensor.resolution) && sensor.resolution >= 0, "sensor.resolution [rad]",
            sensor.resolution, "finite and >= 0 (0 = the model's)");
    require(std::isfinite(sensor.hold_time) && sensor.hold_time >= 0, "sensor.hold_time [s]",
            sensor.hold_time, "finite and >= 0");
    require(std::isfinite(cvode.rtol) && cvode.rtol > 0 && cvode.rtol < 1, "cvode.rtol",
            cvode.rtol, "in (0, 1)");
    require(std::isfinite(cvode.atol) && cvode.atol > 0, "cvode.atol", cvode.atol, "finite and > 0");
    require(cvode.max_steps > 0, "cvode.max_steps", static_cast<double>(cvode.max_steps), "> 0");
    require(std::isfinite(cvode.max_step) && cvode.max_step >= 0, "cvode.max_step [s]",
            cvode.max_step, "finite and >= 0 (0 = unlimited)");
    if (x0.size() > 0 && !x0.allFinite())
        throw InvalidInput("x0: every initial state must be finite");

    if (loop == Loop::ClosedLoop && !has_controller)
        throw InvalidInput("loop = closed-loop needs a controller (has_controller = false)");
    if (loop != Loop::ClosedLoop && has_controller)
        throw InvalidInput("a controller is given but loop = " + to_string(loop) +
                           " (use closed-loop)");
    if (has_controller) {
        const Controller& K = controller;
        require(std::isfinite(K.sample_time) && K.sample_time >= 0, "controller.sample_time [s]",
                K.sample_time, "finite and >= 0 (0 = continuous)");
        const auto nx = K.A.rows(), nu = static_cast<Eigen::Index>(K.inputs.size()),
                   ny = static_cast<Eigen::Index>(K.outputs.size());
        if (K.A.cols() != nx || K.B.rows() != nx || K.B.cols() != nu || K.C.rows() != ny ||
            K.C.cols() != nx || K.D.rows() != ny || K.D.cols() != nu)
            throw InvalidInput("controller matrices do not match " + std::to_string(nx) +
                               " states, " + std::to_string(nu) + " inputs, " +
                               std::to_string(ny) + " outputs: A " + std::to_string(K.A.rows()) +
                               "x" + std::to_string(K.A.cols()) + ", B " +
                               std::to_string(K.B.rows()) + "x" + std::to_string(K.B.cols()) +
                               ", C " + std::to_string(K.C.rows()) + "x" +
                               std::to_string(K.C.cols()) + ", D " + std::to_string(K.D.rows()) +
                               "x" + std::to_string(K.D.cols()));
        if (!finite_matrix(K.A) || !finite_matrix(K.B) || !finite_matrix(K.C) || !finite_matrix(K.D))
            throw InvalidInput("controller matrices must be finite");
        if (K.outputs != std::vector<std::string>{"current"})
            throw InvalidInput("controller outputs [" + joined(K.outputs) +
                               "]: must be exactly [current]");
        const auto& allowed = allowed_controller_inputs();
        for (std::size_t i = 0; i < K.inputs.size(); ++i) {
            const std::string& s = K.inputs[i];
            if (std::find(allowed.begin(), allowed.end(), s) == allowed.end())
                throw InvalidInput("controller input '" + s + "' is not a plant signal; allowed: " +
                                   joined(allowed));
            if (std::count(K.inputs.begin(), K.inputs.end(), s) > 1)
                throw InvalidInput("controller input '" + s + "' is given more than once");
        }
    }
}

void SimResult::throw_if_failed() const {
    if (!completed) throw NumericalError(message);
}

// ---------------------------------------------------------------------------------------
class Engine {
public:
    Engine(const AeroelasticModel& model, const SimOptions& options)
        : sys_(model, options), opt_(sys_.options()) {
        integrator_ = opt_.integrator == Integrator::Cvode
                          ? detail::make_cvode_integrator(sys_, opt_.cvode)
                          : detail::make_exact_integrator(sys_);
        dt_out_ = 1.0 / opt_.output_rate;
        if (opt_.has_controller && opt_.controller.sample_time > 0) {
            discrete_ = true;
            ts_ = opt_.controller.sample_time;
        } else if (sys_.continuous_controller()) {
            ts_ = opt_.sensor.hold_time > 0 ? opt_.sensor.hold_time : dt_out_;
        }
        lsb_ = opt_.sensor.resolution > 0 ? opt_.sensor.resolution
                                          : model.data().sensor.resolution();
        if (opt_.x0.size() > 0 && opt_.x0.size() != sys_.n_plant_states())
            throw InvalidInput("x0 has " + std::to_string(opt_.x0.size()) +
                               " entries: the plant has " +
                               std::to_string(sys_.n_plant_states()) + " states");
        if (discrete_) {
            for (const std::string& name : opt_.controller.inputs) {
                if (name == "command")
                    k_inputs_.push_back({ControllerInput::Command, {}});
                else if (name == "alpha_meas")
                    k_inputs_.push_back({ControllerInput::Sensor, {}});
                else
                    k_inputs_.push_back({ControllerInput::Plant, sys_.signal_row(name)});
            }
        }
        reset();
    }

    std::vector<std::string> input_names() const {
        std::vector<std::string> s = {"F_ext", "M_ext"};
        if (opt_.loop == Loop::Plant) s.push_back("current");
        if (opt_.loop == Loop::ClosedLoop) s.push_back("command");
        return s;
    }

    void set_inputs(const std::map<std::string, double>& values) {
        for (const auto& [name, v] : values) {
            if (!std::isfinite(v)) require(false, "input " + name, v, "finite");
            if (name == "F_ext")
                u_(0) = v;
            else if (name == "M_ext")
                u_(1) = v;
            else if (name == "current" && opt_.loop == Loop::Plant)
                u_(2) = saturate(v);
            else if (name == "command" && opt_.loop == Loop::ClosedLoop)
                command_set_ = v;
            else
                throw InvalidInput("input '" + name + "' is not an input of the " +
                                   to_string(opt_.loop) + " loop; inputs: " + joined(input_names()));
        }
    }

    void advance_to(double T) {
        const auto wall0 = std::chrono::steady_clock::now();
        run_to(T);
        add_wall_time(wall0);
    }

    // advance_to without the wall clock (simulate() times the whole run: reading the
    // clock twice per controller sample was 6 % of an exact-path run).
    void run_to(double T) {
        if (!(std::isfinite(T) && T >= t_))  // (message built only on failure)
            require(false, "advance_to t [s]", T, ">= the current time " + std::to_string(t_));
        // Snap onto the output / sample grids to avoid slivers.
        auto snap = [](double x, double dt) {
            const double k = std::round(x / dt);
            return std::abs(x - k * dt) <= 1e-12 * std::max(1.0, std::abs(x)) ? k * dt : x;
        };
        T = snap(T, dt_out_);
        if (ts_ > 0) T = snap(T, ts_);
        while (t_ < T) {
            if (ts_ > 0 && sample_index_ * ts_ <= t_ * (1 + 1e-15) + 1e-15) {
                sample();
                ++sample_index_;
            }
            const double seg_end = ts_ > 0 ? std::min(T, sample_index_ * ts_) : T;
            out_times_.clear();
            for (long k = next_out_; k * dt_out_ <= seg_end * (1 + 1e-14); ++k)
                out_times_.push_back(std::min(k * dt_out_, seg_end));
            if (!out_times_.empty() && std::abs(out_times_.back() - seg_end) <= 1e-12 * std::max(1.0, seg_end))
                out_times_.back() = seg_end;
            integrator_->integrate(t_, seg_end, z_, mode_, u_, out_times_,
                                   [this](double t, const Eigen::VectorXd& z, int mode) {
                                       record(t, z, mode);
                                       ++next_out_;
                                   },
                                   history_.events, stats_);
            t_ = seg_end;
        }
    }

    void add_wall_time(std::chrono::steady_clock::time_point since) {
        stats_.wall_seconds +=
            std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
    }

    double time() const { return t_; }

    std::map<std::string, double> outputs() const {
        const auto s = sys_.signals(z_, u_, mode_);
        return {{"h", s.h},
                {"alpha", s.alpha},
                {"theta", s.theta},
                {"gap", s.gap},
                {"alpha_dot", s.alpha_dot},
                {"current", s.current},
                {"torque", s.torque},
                {"sensor", sensor_value()},
                {"command", command_},
                {"z_q_h", s.z_q_h},
                {"z_q_alpha", s.z_q_alpha},
                {"mode", static_cast<double>(mode_)}};
    }

    Eigen::VectorXd state() const {
        if (!discrete_) return z_;
        Eigen::VectorXd s(z_.size() + xk_.size());
        s << z_, xk_;
        return s;
    }

    std::vector<std::string> state_names() const {
        std::vector<std::string> n = sys_.state_names();
        for (Eigen::Index i = 0; i < xk_.size(); ++i) n.push_back("controller_" + std::to_string(i));
        return n;
    }

    void reset() {
        t_ = 0;
        z_ = Eigen::VectorXd::Zero(sys_.n_states());
        if (opt_.x0.size() > 0) z_.head(sys_.n_plant_states()) = opt_.x0;
        u_ = Eigen::VectorXd::Zero(sys_.n_inputs());
        xk_ = Eigen::VectorXd::Zero(discrete_ ? opt_.controller.A.rows() : 0);
        command_set_ = command_ = 0;
        sensor_ = 0;
        sampled_ = false;
        sample_index_ = 0;
        next_out_ = 0;
        rng_.seed(opt_.sensor.seed);
        stats_ = SimStats{};
        history_ = SimResult{};
        mode_ = sys_.initial_mode(z_, u_);
        record(0.0, z_, mode_);
        next_out_ = 1;
    }

    const SimStats& stats() const { return stats_; }
    const SimResult& history() {
        history_.stats = stats_;
        return history_;
    }
    // The history moved out (simulate(): the engine ends with the run).
    SimResult take_history() {
        history();
        return std::move(history_);
    }

    // Capacity for a run to t_end (simulate()): growing 13 histories by doubling copied
    // them and touched twice the memory (page faults were ~10 % of an exact-path run).
    void reserve_history() {
        const auto n = static_cast<std::size_t>(std::ceil(opt_.t_end * opt_.output_rate)) + 2;
        SimResult& r = history_;
        for (auto* v : {&r.t, &r.h, &r.alpha, &r.theta, &r.gap, &r.alpha_dot, &r.current,
                        &r.torque, &r.sensor, &r.command, &r.z_q_h, &r.z_q_alpha})
            v->reserve(n);
        r.mode.reserve(n);
    }

private:
    double saturate(double i) const {
        if (!opt_.saturate) return i;
        const double imax = sys_.torque_limit() / sys_.torque_constant();
        return std::clamp(i, -imax, imax);
    }

    double sensor_value() const {
        return sampled_ ? sensor_ : sys_.alpha(z_);
    }

    double measure() {
        double a = sys_.alpha(z_);
        if (opt_.sensor.noise_lsb > 0) {
            std::uniform_real_distribution<double> noise(-opt_.sensor.noise_lsb * lsb_,
                                                         opt_.sensor.noise_lsb * lsb_);
            a += noise(rng_);
        }
        if (opt_.sensor.quantise) a = lsb_ * std::round(a / lsb_);
        return a;
    }

    // Controller (or sensor-hold) instant at t_: limiter, sensor, controller update.
    void sample() {
        ++stats_.samples;
        const double dt = ts_;
        double c = std::clamp(command_set_, -opt_.limiter.max_amplitude, opt_.limiter.max_amplitude);
        if (std::isfinite(opt_.limiter.max_rate)) {
            const double dmax = opt_.limiter.max_rate * dt;
            c = std::clamp(c, command_ - dmax, command_ + dmax);
        }
        command_ = c;
        sensor_ = measure();
        sampled_ = true;
        if (discrete_) {
            const Controller& K = opt_.controller;
            Eigen::VectorXd& w = w_;
            w.resize(static_cast<Eigen::Index>(k_inputs_.size()));
            for (std::size_t j = 0; j < k_inputs_.size(); ++j) {
                const ControllerInput& in = k_inputs_[j];
                w(j) = in.source == ControllerInput::Command  ? command_
                       : in.source == ControllerInput::Sensor ? sensor_
                                                              : in.row.dot(z_.head(sys_.n_plant_states()));
            }
            const double i = K.C.row(0).dot(xk_) + K.D.row(0).dot(w);
            xk_next_.resize(xk_.size());
            detail::small_product(K.A, xk_.data(), xk_next_.data());
            detail::add_product(K.B, w.data(), xk_next_.data());
            xk_.swap(xk_next_);
            u_(2) = saturate(i);
            if (!std::isfinite(u_(2)))
                throw NumericalError("controller output is not finite at t = " + std::to_string(t_) + " s");
        } else {
            u_(2) = command_;
            u_(3) = sensor_;
        }
        // A saturation mode may change with the new inputs (continuous controller).
        if (sys_.continuous_controller()) {
            const int m = sys_.initial_mode(z_, u_);
            if (m / 5 != mode_ / 5) {
                const int next = (mode_ % 5) + 5 * (m / 5);
                history_.events.push_back({t_, mode_, next});
                ++stats_.events;
                mode_ = next;
            }
        }
    }

    void record(double t, const Eigen::VectorXd& z, int mode) {
        const auto s = sys_.signals(z, u_, mode);
        SimResult& r = history_;
        r.t.push_back(t);
        r.h.push_back(s.h);
        r.alpha.push_back(s.alpha);
        r.theta.push_back(s.theta);
        r.gap.push_back(s.gap);
        r.alpha_dot.push_back(s.alpha_dot);
        r.current.push_back(s.current);
        r.torque.push_back(s.torque);
        r.sensor.push_back(sampled_ ? sensor_ : s.alpha);
        r.command.push_back(command_);
        r.z_q_h.push_back(s.z_q_h);
        r.z_q_alpha.push_back(s.z_q_alpha);
        r.mode.push_back(mode);
    }

    // A discrete controller's input: the limited command, the sensor sample, or an exact
    // plant signal (row over the plant states).
    struct ControllerInput {
        enum Source { Command, Sensor, Plant } source;
        Eigen::RowVectorXd row;
    };

    FreeplaySystem sys_;
    const SimOptions& opt_;
    std::vector<ControllerInput> k_inputs_;
    std::unique_ptr<detail::SegmentIntegrator> integrator_;
    double dt_out_ = 0, ts_ = 0, lsb_ = 0;
    bool discrete_ = false;
    double t_ = 0;
    Eigen::VectorXd z_, u_, xk_, xk_next_, w_;  // (xk_next_, w_: sample() buffers)
    int mode_ = 0;
    double command_set_ = 0, command_ = 0, sensor_ = 0;
    bool sampled_ = false;
    long sample_index_ = 0, next_out_ = 0;
    std::mt19937_64 rng_;
    SimStats stats_;
    SimResult history_;
    std::vector<double> out_times_;
};

// ---------------------------------------------------------------------------------------
Simulator::Simulator(const AeroelasticModel& model, const SimOptions& options)
    : engine_(std::make_unique<Engine>(model, options)) {}
Simulator::~Simulator() = default;
Simulator::Simulator(Simulator&&) noexcept = default;
Simulator& Simulator::operator=(Simulator&&) noexcept = default;

std::vector<std::string> Simulator::input_names() const { return engine_->input_names(); }
void Simulator::set_inputs(const std::map<std::string, double>& v) { engine_->set_inputs(v); }
void Simulator::advance_to(double t) { engine_->advance_to(t); }
double Simulator::time() const { return engine_->time(); }
std::map<std::string, double> Simulator::outputs() const { return engine_->outputs(); }
Eigen::VectorXd Simulator::state() const { return engine_->state(); }
std::vector<std::string> Simulator::state_names() const { return engine_->state_names(); }
void Simulator::reset() { engine_->reset(); }
const SimStats& Simulator::stats() const { return engine_->stats(); }
const SimResult& Simulator::history() const { return engine_->history(); }

SimResult simulate(const AeroelasticModel& model, const SimOptions& options) {
    Engine sim(model, options);
    sim.reserve_history();
    const auto wall0 = std::chrono::steady_clock::now();
    // Instants at which the held inputs change: pulse edges and command samples.
    std::set<double> breaks;
    for (const Pulse& p : options.pulses) {
        breaks.insert(p.start);
        breaks.insert(p.start + p.duration);
    }
    const bool has_command =
        options.loop == Loop::ClosedLoop && options.command.kind != CommandSignal::Kind::None;
    double dt_cmd = 0;
    if (has_command)
        dt_cmd = options.controller.sample_time > 0 ? options.controller.sample_time
                                                    : 1.0 / options.output_rate;
    // One map, values overwritten (no allocation per controller sample).
    std::map<std::string, double> v{{"F_ext", 0.0}, {"M_ext", 0.0}};
    if (has_command) v["command"] = 0.0;
    double& vF = v["F_ext"];
    double& vM = v["M_ext"];
    double* vC = has_command ? &v.at("command") : nullptr;
    // Updates v to the inputs at t; true if a value changed. set_inputs (by name) costs
    // more than an exact-path sample, and with pulses and a step command most samples
    // change nothing, so it runs only on a change.
    auto inputs_at = [&](double t) {
        double F = 0, M = 0;
        for (const Pulse& p : options.pulses)
            if (t >= p.start - 1e-12 && t < p.start + p.duration - 1e-12) {
                F += p.force;
                M += p.moment;
            }
        const double c = vC ? options.command.evaluate(t) : 0.0;
        const bool changed = F != vF || M != vM || (vC && c != *vC);
        vF = F;
        vM = M;
        if (vC) *vC = c;
        return changed;
    };
    try {
        double t = 0;
        long k = 0;
        while (t < options.t_end) {
            if (inputs_at(t)) sim.set_inputs(v);
            double next = options.t_end;
            const auto it = breaks.upper_bound(t * (1 + 1e-14) + 1e-14);
            if (it != breaks.end()) next = std::min(next, *it);
            if (has_command) {
                k = next_index(t, dt_cmd);
                next = std::min(next, k * dt_cmd);
            }
            sim.run_to(next);
            t = sim.time();
        }
    } catch (const NumericalError& e) {
        sim.add_wall_time(wall0);
        SimResult r = sim.take_history();
        r.completed = false;
        r.message = e.what();
        return r;
    }
    sim.add_wall_time(wall0);
    return sim.take_history();
}

}  // namespace ase::sim
