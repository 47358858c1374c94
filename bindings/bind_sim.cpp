// ase::sim types and runs (type conversion only; the GIL is released while integrating).
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <limits>
#include <optional>

#include "ase/sim/controller_file.hpp"
#include "ase/errors.hpp"
#include "ase/sim/freeplay_system.hpp"
#include "ase/sim/metrics.hpp"
#include "ase/sim/simulation.hpp"
#include "bindings.hpp"

namespace py = pybind11;
using namespace ase::sim;
using release = py::call_guard<py::gil_scoped_release>;

namespace {

// A history column as a NumPy array (one copy).
template <class T>
py::array_t<T> array(const std::vector<T>& v) {
    return py::array_t<T>(static_cast<py::ssize_t>(v.size()), v.data());
}

#define ASE_COLUMN(name) .def_property_readonly(#name, [](const SimResult& r) { return array(r.name); })

}  // namespace

void asepy::bind_sim(py::module_& m) {
    py::enum_<Integrator>(m, "Integrator")
        .value("cvode", Integrator::Cvode)
        .value("exact", Integrator::Exact);
    py::enum_<Loop>(m, "Loop")
        .value("aeroelastic", Loop::Aeroelastic)
        .value("plant", Loop::Plant)
        .value("closed_loop", Loop::ClosedLoop);

    py::class_<Freeplay>(m, "Freeplay")
        .def(py::init<>())
        .def_readwrite("delta", &Freeplay::delta, "dead-zone half-width [rad]")
        .def_readwrite("restitution", &Freeplay::restitution, "coefficient of restitution (1 = no damper)");
    py::class_<Pulse>(m, "Pulse")
        .def(py::init<>())
        .def(py::init([](double start, double duration, double force, double moment) {
                 return Pulse{start, duration, force, moment};
             }),
             py::arg("start"), py::arg("duration"), py::arg("force") = 0.0, py::arg("moment") = 0.0)
        .def_readwrite("start", &Pulse::start)
        .def_readwrite("duration", &Pulse::duration)
        .def_readwrite("force", &Pulse::force)
        .def_readwrite("moment", &Pulse::moment);

    py::class_<CommandSignal> cmd(m, "CommandSignal");
    py::enum_<CommandSignal::Kind>(cmd, "Kind")
        .value("none", CommandSignal::Kind::None)
        .value("step", CommandSignal::Kind::Step)
        .value("pulse", CommandSignal::Kind::Pulse)
        .value("sine", CommandSignal::Kind::Sine)
        .value("chirp", CommandSignal::Kind::Chirp)
        .value("table", CommandSignal::Kind::Table);
    cmd.def(py::init<>())
        .def_readwrite("kind", &CommandSignal::kind)
        .def_readwrite("amplitude", &CommandSignal::amplitude)
        .def_readwrite("start", &CommandSignal::start)
        .def_readwrite("duration", &CommandSignal::duration)
        .def_readwrite("frequency", &CommandSignal::frequency)
        .def_readwrite("frequency_end", &CommandSignal::frequency_end)
        .def_readwrite("table_t", &CommandSignal::table_t)
        .def_readwrite("table_value", &CommandSignal::table_value)
        .def("evaluate", &CommandSignal::evaluate, py::arg("t"));
    py::class_<Limiter>(m, "Limiter")
        .def(py::init<>())
        .def_readwrite("max_amplitude", &Limiter::max_amplitude)
        .def_readwrite("max_rate", &Limiter::max_rate);
    py::class_<Controller>(m, "Controller")
        .def(py::init<>())
        .def(py::init([](Eigen::MatrixXd A, Eigen::MatrixXd B, Eigen::MatrixXd C, Eigen::MatrixXd D,
                         double sample_time, std::vector<std::string> inputs,
                         std::vector<std::string> outputs) {
                 return Controller{std::move(A), std::move(B), std::move(C), std::move(D),
                                   sample_time, std::move(inputs), std::move(outputs)};
             }),
             py::arg("A"), py::arg("B"), py::arg("C"), py::arg("D"), py::arg("sample_time"),
             py::arg("inputs"), py::arg("outputs"))
        .def_readwrite("A", &Controller::A)
        .def_readwrite("B", &Controller::B)
        .def_readwrite("C", &Controller::C)
        .def_readwrite("D", &Controller::D)
        .def_readwrite("sample_time", &Controller::sample_time)
        .def_readwrite("inputs", &Controller::inputs)
        .def_readwrite("outputs", &Controller::outputs);
    py::enum_<ControllerForm>(m, "ControllerForm")
        .value("discrete", ControllerForm::Discrete)
        .value("continuous", ControllerForm::Continuous);
    m.def("load_controller", &load_controller, py::arg("path"),
          py::arg("form") = ControllerForm::Discrete,
          "A controller file read by the C++ reader (engine signal names).");
    m.def("engine_signal_name", &engine_signal_name, py::arg("name"));
    py::class_<SensorOptions>(m, "SensorOptions")
        .def(py::init<>())
        .def_readwrite("quantise", &SensorOptions::quantise)
        .def_readwrite("noise_lsb", &SensorOptions::noise_lsb)
        .def_readwrite("resolution", &SensorOptions::resolution)
        .def_readwrite("seed", &SensorOptions::seed)
        .def_readwrite("hold_time", &SensorOptions::hold_time);
    py::class_<CvodeOptions>(m, "CvodeOptions")
        .def(py::init<>())
        .def_readwrite("rtol", &CvodeOptions::rtol)
        .def_readwrite("atol", &CvodeOptions::atol)
        .def_readwrite("max_steps", &CvodeOptions::max_steps)
        .def_readwrite("max_step", &CvodeOptions::max_step);
    py::class_<Recording> rec(m, "Recording");
    py::enum_<Recording::Kind>(rec, "Kind")
        .value("none", Recording::Kind::None)
        .value("every_nth", Recording::Kind::EveryNth)
        .value("ring", Recording::Kind::Ring)
        .value("full", Recording::Kind::Full);
    rec.def(py::init<>())
        .def(py::init([](Recording::Kind kind, std::size_t n) { return Recording{kind, n}; }),
             py::arg("kind"), py::arg("n") = 1)
        .def_readwrite("kind", &Recording::kind)
        .def_readwrite("n", &Recording::n, "every_nth: the stride; ring: the capacity");
    py::class_<FlightSchedule>(m, "FlightSchedule")
        .def(py::init<>())
        .def_readwrite("t", &FlightSchedule::t, "[s], strictly increasing")
        .def_readwrite("speed", &FlightSchedule::speed, "[m/s]")
        .def_readwrite("density", &FlightSchedule::density, "[kg/m^3]")
        .def_readwrite("mach", &FlightSchedule::mach, "empty or one per t (NaN = n/a)")
        .def_readwrite("update_interval", &FlightSchedule::update_interval, "[s]");
    py::class_<TravelStop>(m, "TravelStop")
        .def(py::init<>())
        .def_readwrite("limit", &TravelStop::limit, "[rad] > 0; inf = no stop")
        .def_readwrite("stiffness", &TravelStop::stiffness, "[N m/rad] >= 0; 0 = 100 k_alpha")
        .def_readwrite("restitution", &TravelStop::restitution, "in (0, 1]")
        .def_property_readonly("enabled", &TravelStop::enabled);
    py::class_<Stops>(m, "Stops")
        .def(py::init<>())
        .def_readwrite("fin", &Stops::fin, "on the fin pitch alpha")
        .def_readwrite("shaft", &Stops::shaft, "on the output shaft angle theta");
    py::class_<Fault> fault(m, "Fault", "timed sensor/actuator fault, active for start <= t < end "
                                        "(docs/simulation.md: Faults)");
    py::enum_<Fault::Kind> fault_kinds(fault, "Kind");
    for (const Fault::Kind k :
         {Fault::Kind::SensorStuck, Fault::Kind::SensorHold, Fault::Kind::SensorDropout,
          Fault::Kind::SensorBias, Fault::Kind::SensorNoiseBurst, Fault::Kind::CurrentLoss,
          Fault::Kind::StuckCurrent, Fault::Kind::TorqueConstant, Fault::Kind::JammedShaft})
        fault_kinds.value(to_string(k).c_str(), k);  // (pybind11 copies the name)
    fault.def(py::init<>())
        .def(py::init([](const std::string& kind, double start, double end, double value) {
                 Fault f;
                 f.kind = fault_kind(kind);
                 f.start = start;
                 f.end = end;
                 f.value = value;
                 return f;
             }),
             py::arg("kind"), py::arg("start"),
             py::arg("end") = std::numeric_limits<double>::infinity(), py::arg("value") = 0.0)
        .def_readwrite("kind", &Fault::kind)
        .def_readwrite("start", &Fault::start, "[s]")
        .def_readwrite("end", &Fault::end, "[s]; inf = permanent")
        .def_readwrite("value", &Fault::value,
                       "hold period [s], bias [rad], noise RMS [rad], k_T factor; else 0")
        .def_property_readonly("name", [](const Fault& f) { return to_string(f.kind); })
        .def_property_readonly("is_sensor", &Fault::is_sensor);
    py::class_<SimOptions>(m, "SimOptions")
        .def(py::init<>())
        .def_readwrite("loop", &SimOptions::loop)
        .def_readwrite("integrator", &SimOptions::integrator)
        .def_readwrite("speed", &SimOptions::speed)
        .def_readwrite("q", &SimOptions::q)
        .def_readwrite("t_end", &SimOptions::t_end)
        .def_readwrite("output_rate", &SimOptions::output_rate)
        .def_readwrite("freeplay", &SimOptions::freeplay)
        .def_readwrite("pulses", &SimOptions::pulses)
        .def_readwrite("command", &SimOptions::command)
        .def_readwrite("limiter", &SimOptions::limiter)
        .def_readwrite("has_controller", &SimOptions::has_controller)
        .def_readwrite("controller", &SimOptions::controller)
        .def_readwrite("sensor", &SimOptions::sensor)
        .def_readwrite("saturate", &SimOptions::saturate)
        .def_readwrite("cvode", &SimOptions::cvode)
        .def_readwrite("x0", &SimOptions::x0)
        .def_readwrite("recording", &SimOptions::recording)
        .def_readwrite("schedule", &SimOptions::schedule)
        .def_readwrite("stops", &SimOptions::stops)
        .def_readwrite("faults", &SimOptions::faults)
        .def("validate", &SimOptions::validate);

    py::class_<ContactEvent>(m, "ContactEvent")
        .def_readonly("t", &ContactEvent::t)
        .def_readonly("from_mode", &ContactEvent::from)
        .def_readonly("to_mode", &ContactEvent::to);
    m.def("mode_name", &mode_name, py::arg("mode"));
    py::class_<SimStats>(m, "SimStats")
        .def_readonly("steps", &SimStats::steps)
        .def_readonly("rhs_evals", &SimStats::rhs_evals)
        .def_readonly("jac_evals", &SimStats::jac_evals)
        .def_readonly("error_test_failures", &SimStats::error_test_failures)
        .def_readonly("convergence_failures", &SimStats::convergence_failures)
        .def_readonly("reinits", &SimStats::reinits)
        .def_readonly("events", &SimStats::events)
        .def_readonly("samples", &SimStats::samples)
        .def_readonly("matrix_exponentials", &SimStats::matrix_exponentials)
        .def_readonly("wall_seconds", &SimStats::wall_seconds);
    py::class_<SimResult>(m, "SimResult")
        ASE_COLUMN(t) ASE_COLUMN(h) ASE_COLUMN(alpha) ASE_COLUMN(theta) ASE_COLUMN(gap)
        ASE_COLUMN(alpha_dot) ASE_COLUMN(current) ASE_COLUMN(torque) ASE_COLUMN(sensor)
        ASE_COLUMN(command) ASE_COLUMN(z_q_h) ASE_COLUMN(z_q_alpha) ASE_COLUMN(mode)
        .def_readonly("events", &SimResult::events)
        .def_readonly("stats", &SimResult::stats)
        .def_readonly("completed", &SimResult::completed)
        .def_readonly("message", &SimResult::message)
        .def("throw_if_failed", &SimResult::throw_if_failed);

    m.def("simulate", &simulate, py::arg("model"), py::arg("options"), release(),
          "Full run to options.t_end; a numerical failure returns completed = False.");

    py::class_<Simulator>(m, "Simulator")
        .def(py::init<const ase::AeroelasticModel&, const SimOptions&>(), py::arg("model"),
             py::arg("options"))
        .def("input_names", &Simulator::input_names)
        .def("output_names", &Simulator::output_names)
        .def("input_index", &Simulator::input_index, py::arg("name"))
        .def("output_index", &Simulator::output_index, py::arg("name"))
        .def("set_inputs", &Simulator::set_inputs, py::arg("values"))
        .def("set_input", &Simulator::set_input, py::arg("index"), py::arg("value"))
        .def("output", &Simulator::output, py::arg("index"))
        // Into a caller's float64 array (no allocation), or a new one of all outputs.
        // Into a caller's contiguous, writeable float64 array (no allocation; the first
        // out.size outputs), or a new array of all outputs. Never a silent converted copy.
        .def("read_outputs",
             [](const Simulator& s, std::optional<py::array> out) -> py::array {
                 if (!out) {
                     py::array_t<double> a(static_cast<py::ssize_t>(s.output_names().size()));
                     s.read_outputs(a.mutable_data(), static_cast<std::size_t>(a.size()));
                     return std::move(a);
                 }
                 if (!out->dtype().is(py::dtype::of<double>()) ||
                     !(out->flags() & py::array::c_style) || !out->writeable())
                     throw ase::InvalidInput(
                         "read_outputs out: must be a contiguous, writeable float64 array");
                 s.read_outputs(static_cast<double*>(out->mutable_data()),
                                static_cast<std::size_t>(out->size()));
                 return *out;
             },
             py::arg("out") = py::none())
        .def("prepare", &Simulator::prepare)
        .def("advance_to", &Simulator::advance_to, py::arg("t"), release())
        .def_property_readonly("time", &Simulator::time)
        .def("set_time", &Simulator::set_time, py::arg("t"))
        .def("set_flight", &Simulator::set_flight, py::arg("speed"), py::arg("density"),
             py::arg("mach") = std::numeric_limits<double>::quiet_NaN())
        .def_property_readonly("speed", &Simulator::speed)
        .def_property_readonly("density", &Simulator::density)
        .def("save_state",
             [](const Simulator& s) {
                 const auto b = s.save_state();
                 return py::bytes(reinterpret_cast<const char*>(b.data()), b.size());
             })
        .def("restore_state",
             [](Simulator& s, const py::bytes& blob) {
                 const std::string b = blob;
                 s.restore_state(std::vector<std::uint8_t>(b.begin(), b.end()));
             },
             py::arg("blob"))
        .def("outputs", &Simulator::outputs)
        .def("state", &Simulator::state)
        .def("state_names", &Simulator::state_names)
        .def("reset", &Simulator::reset)
        .def("stats", &Simulator::stats, py::return_value_policy::copy)
        .def("history", &Simulator::history, py::return_value_policy::copy);

    // Per-mode matrices of the piecewise-linear loop (independent reference integrators).
    py::class_<ModeSystem>(m, "ModeSystem")
        .def_readonly("A", &ModeSystem::A)
        .def_readonly("E", &ModeSystem::E)
        .def_readonly("f", &ModeSystem::f);
    py::class_<Guard>(m, "Guard")
        .def_readonly("c", &Guard::c)
        .def_readonly("e", &Guard::e)
        .def_readonly("d", &Guard::d)
        .def_readonly("direction", &Guard::direction)
        .def_readonly("target", &Guard::target)
        .def("value", &Guard::value, py::arg("z"), py::arg("u"));
    py::class_<FreeplaySystem>(m, "FreeplaySystem")
        .def(py::init<const ase::AeroelasticModel&, const SimOptions&>(), py::arg("model"),
             py::arg("options"))
        .def_property_readonly("n_states", &FreeplaySystem::n_states)
        .def_property_readonly("n_plant_states", &FreeplaySystem::n_plant_states)
        .def_property_readonly("n_inputs", &FreeplaySystem::n_inputs)
        .def_property_readonly("state_names", &FreeplaySystem::state_names)
        .def_property_readonly("input_names", &FreeplaySystem::input_names)
        .def("mode", &FreeplaySystem::mode, py::arg("id"))
        .def("guards", &FreeplaySystem::guards, py::arg("id"))
        .def("initial_mode", &FreeplaySystem::initial_mode, py::arg("z"), py::arg("u"))
        .def("gap", &FreeplaySystem::gap, py::arg("z"))
        .def("gap_rate", &FreeplaySystem::gap_rate, py::arg("z"))
        .def("alpha", &FreeplaySystem::alpha, py::arg("z"))
        .def("contact_force", &FreeplaySystem::contact_force, py::arg("z"), py::arg("mode"))
        .def("signal_row", &FreeplaySystem::signal_row, py::arg("name"))
        .def_property_readonly("stiffness", &FreeplaySystem::stiffness)
        .def_property_readonly("delta", &FreeplaySystem::delta)
        .def_property_readonly("contact_damping", &FreeplaySystem::contact_damping);

    py::class_<LcoMetrics>(m, "LcoMetrics")
        .def_readonly("amplitude", &LcoMetrics::amplitude)
        .def_readonly("mean", &LcoMetrics::mean)
        .def_readonly("frequency_hz", &LcoMetrics::frequency_hz)
        .def_readonly("crossings", &LcoMetrics::crossings)
        .def_readonly("settled", &LcoMetrics::settled)
        .def_readonly("decayed", &LcoMetrics::decayed)
        .def_readonly("amplitude_first_half", &LcoMetrics::amplitude_first_half)
        .def_readonly("amplitude_second_half", &LcoMetrics::amplitude_second_half);
    m.def("detect_lco", &detect_lco, py::arg("t"), py::arg("y"), py::arg("fraction") = 0.25,
          py::arg("amplitude_floor") = 1e-9, py::arg("rel_tol") = 0.05);
    py::class_<StepMetrics>(m, "StepMetrics")
        .def_readonly("rise_time", &StepMetrics::rise_time)
        .def_readonly("settling_time", &StepMetrics::settling_time)
        .def_readonly("overshoot_pct", &StepMetrics::overshoot_pct)
        .def_readonly("ess_mean", &StepMetrics::ess_mean)
        .def_readonly("ess_half_pp", &StepMetrics::ess_half_pp)
        .def_readonly("max_spring_deflection", &StepMetrics::max_spring_deflection)
        .def_readonly("cr1", &StepMetrics::cr1)
        .def_readonly("cr2", &StepMetrics::cr2)
        .def_readonly("cr3", &StepMetrics::cr3)
        .def_readonly("cr4", &StepMetrics::cr4);
    m.def("step_metrics", &step_metrics, py::arg("result"), py::arg("amplitude"),
          py::arg("step_time") = 0.0);
    m.def("separation_time", &separation_time, py::arg("t"), py::arg("a"), py::arg("b"),
          py::arg("threshold"));
}
