#include <pybind11/eigen.h>
#include <pybind11/functional.h>
#include <pybind11/stl.h>

#include "ase/loop_frequency.hpp"
#include "ase/loop_search.hpp"
#include "bindings.hpp"

namespace py = pybind11;
using namespace ase;
using release = py::call_guard<py::gil_scoped_release>;

void asepy::bind_loops(py::module_& m) {
    py::class_<ControlLoop>(m, "ControlLoop")
        .def(py::init<AeroelasticModel, StateSpace, SignalPairs, SignalPairs>(), py::arg("model"),
             py::arg("controller"), py::arg("measurements"), py::arg("controls"),
             "ase_plant(model) in feedback with a continuous controller by signal names "
             "(close_loop's pairs); checked once here.")
        .def_property_readonly("model", &ControlLoop::model)
        .def_property_readonly("controller", &ControlLoop::controller)
        .def("lft", py::overload_cast<double, double>(&ControlLoop::lft, py::const_),
             py::arg("speed"), py::arg("q0"), "Closed-loop δq LFT at (speed, q0).")
        .def("lft", py::overload_cast<double, double, double>(&ControlLoop::lft, py::const_),
             py::arg("speed"), py::arg("q0"), py::arg("k_alpha"),
             "Closed-loop δq LFT with the fin's pitch spring replaced by k_alpha.")
        .def("with_model", &ControlLoop::with_model, py::arg("model"));

    m.def("loop_q_search_rebuild", &loop_q_search_rebuild, py::arg("loop"), py::arg("speed"),
          py::arg("q0"), py::arg("q_lo"), py::arg("q_hi"), py::arg("options") = SearchOptions{},
          release(), "p-method limits of a closed loop (plant rebuilt at every q).");

    py::enum_<FrequencyAero>(m, "FrequencyAero")
        .value("exact", FrequencyAero::Exact)
        .value("realised", FrequencyAero::Realised);
    py::class_<FrequencySearchOptions>(m, "FrequencySearchOptions")
        .def(py::init<>())
        .def_readwrite("points_per_decade", &FrequencySearchOptions::points_per_decade)
        .def_readwrite("decades_below", &FrequencySearchOptions::decades_below)
        .def_readwrite("decades_above", &FrequencySearchOptions::decades_above)
        .def_readwrite("max_refinements", &FrequencySearchOptions::max_refinements)
        .def_readwrite("points_per_pole", &FrequencySearchOptions::points_per_pole);
    m.def("loop_q_search_frequency", &loop_q_search_frequency, py::arg("loop"), py::arg("speed"),
          py::arg("q0"), py::arg("q_lo"), py::arg("q_hi"), py::arg("aero"),
          py::arg("options") = FrequencySearchOptions{}, release(),
          "Limits of a closed loop with frequency-domain aerodynamics (exact or the "
          "realisation's transfer): determinant crossings and a Nyquist count.");
    m.def("q_search_frequency", &q_search_frequency, py::arg("model"), py::arg("speed"),
          py::arg("q0"), py::arg("q_lo"), py::arg("q_hi"), py::arg("aero"),
          py::arg("options") = FrequencySearchOptions{}, release(),
          "The same for the fin alone (shaft held): open-loop limits in q.");

    py::class_<LoopBoundary>(m, "LoopBoundary")
        .def_readonly("value", &LoopBoundary::value)
        .def_readonly("becomes_stable", &LoopBoundary::becomes_stable);
    py::class_<GridBoundaries>(m, "GridBoundaries")
        .def_readonly("boundaries", &GridBoundaries::boundaries)
        .def_readonly("unstable_at_start", &GridBoundaries::unstable_at_start)
        .def_readonly("unstable_at_end", &GridBoundaries::unstable_at_end)
        .def_readonly("evaluations", &GridBoundaries::evaluations);
    py::class_<GridOptions>(m, "GridOptions")
        .def(py::init<>())
        .def_readwrite("tolerance", &GridOptions::tolerance)
        .def_readwrite("algorithm", &GridOptions::algorithm)
        .def_readwrite("max_iterations", &GridOptions::max_iterations);

    py::class_<LoopEnvelopeLine>(m, "LoopEnvelopeLine")
        .def_readonly("altitude", &LoopEnvelopeLine::altitude)
        .def_readonly("density", &LoopEnvelopeLine::density)
        .def_readonly("speed_lo", &LoopEnvelopeLine::speed_lo)
        .def_readonly("speed_hi", &LoopEnvelopeLine::speed_hi)
        .def_readonly("speed", &LoopEnvelopeLine::speed);
    m.def("loop_envelope", [](const ControlLoop& loop, const std::vector<double>& h, double q_max,
                              int points, const GridOptions& o, double speed_lo, double max_mach,
                              py::object cb) {
        const Progress p = progress_from(cb);
        py::gil_scoped_release nogil;
        return loop_envelope(loop, h, q_max, points, o, speed_lo, max_mach, p);
    }, py::arg("loop"), py::arg("altitudes"), py::arg("q_max"), py::arg("points"),
       py::arg("options") = GridOptions{}, py::arg("speed_lo") = 0.5, py::arg("max_mach") = 0.8,
       py::arg("progress") = py::none(),
       "Stability boundaries of a closed loop in airspeed per ISA altitude.");
    m.def("loop_mach_line", &loop_mach_line, py::arg("loop"), py::arg("altitudes"),
          py::arg("options") = GridOptions{}, release(),
          "Stability boundaries of a closed loop along the ISA line at its model's Mach.");

    py::class_<LoopLcoCrossing>(m, "LoopLcoCrossing")
        .def_readonly("k_eq", &LoopLcoCrossing::k_eq)
        .def_readonly("frequency_hz", &LoopLcoCrossing::frequency_hz)
        .def_readonly("stable", &LoopLcoCrossing::stable)
        .def_readonly("pitch_per_deflection", &LoopLcoCrossing::pitch_per_deflection);
    py::class_<LoopLco>(m, "LoopLco")
        .def_readonly("crossings", &LoopLco::crossings)
        .def_readonly("linear_unstable", &LoopLco::linear_unstable)
        .def_readonly("evaluations", &LoopLco::evaluations);
    m.def("loop_lco_crossings", &loop_lco_crossings, py::arg("loop"), py::arg("speed"),
          py::arg("q"), py::arg("scan_points") = 200, py::arg("options") = GridOptions{},
          release(), "Describing-function LCO crossings (k_eq) of a closed loop with freeplay.");
}
