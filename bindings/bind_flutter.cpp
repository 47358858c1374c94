#include <pybind11/complex.h>
#include <pybind11/eigen.h>
#include <pybind11/functional.h>
#include <pybind11/stl.h>

#include "ase/flutter.hpp"
#include "ase/lco.hpp"
#include "ase/match_point.hpp"
#include "ase/modes.hpp"
#include "ase/pk.hpp"
#include "bindings.hpp"

namespace py = pybind11;
using namespace ase;
using release = py::call_guard<py::gil_scoped_release>;

void asepy::bind_flutter(py::module_& m) {
    m.def("max_real_part", &max_real_part, py::arg("A"));
    py::class_<ModalDecomposition>(m, "ModalDecomposition")
        .def_readonly("eigenvalues", &ModalDecomposition::eigenvalues)
        .def_readonly("labels", &ModalDecomposition::labels);
    m.def("modal_decomposition", &modal_decomposition, py::arg("A"), py::arg("state_names"),
          py::arg("structural_mass") = Eigen::Matrix2d::Zero().eval());
    py::class_<TrackedMode>(m, "TrackedMode")
        .def_readonly("label", &TrackedMode::label)
        .def_readonly("eigenvalues", &TrackedMode::eigenvalues);
    py::class_<Sweep>(m, "Sweep")
        .def_readonly("parameter", &Sweep::parameter)
        .def_readonly("values", &Sweep::values)
        .def_readonly("modes", &Sweep::modes);

    m.def("p_sweep_q", [](const DqLft& lft, const std::vector<double>& q, py::object cb) {
        const Progress p = progress_from(cb);
        py::gil_scoped_release nogil;
        return p_sweep_q(lft, q, p);
    }, py::arg("lft"), py::arg("q_values"), py::arg("progress") = py::none());
    m.def("p_sweep_speed", [](const AeroelasticModel& a, double rho, const std::vector<double>& U,
                              py::object cb) {
        const Progress p = progress_from(cb);
        py::gil_scoped_release nogil;
        return p_sweep_speed(a, rho, U, p);
    }, py::arg("model"), py::arg("density"), py::arg("speeds"), py::arg("progress") = py::none());

    py::class_<Crossing>(m, "Crossing")
        .def_readonly("value", &Crossing::value)
        .def_readonly("q", &Crossing::q)
        .def_readonly("delta_q", &Crossing::delta_q)
        .def_readonly("speed", &Crossing::speed)
        .def_readonly("frequency_hz", &Crossing::frequency_hz)
        .def_readonly("eigenvalue", &Crossing::eigenvalue)
        .def_readonly("mode", &Crossing::mode);
    py::enum_<SearchAlgorithm>(m, "SearchAlgorithm")
        .value("bisection", SearchAlgorithm::Bisection)
        .value("brent", SearchAlgorithm::Brent)
        .value("newton", SearchAlgorithm::Newton);
    py::class_<SearchOptions>(m, "SearchOptions")
        .def(py::init<>())
        .def_readwrite("tolerance", &SearchOptions::tolerance)
        .def_readwrite("scan_points", &SearchOptions::scan_points)
        .def_readwrite("count_crossings", &SearchOptions::count_crossings)
        .def_readwrite("algorithm", &SearchOptions::algorithm)
        .def_readwrite("max_iterations", &SearchOptions::max_iterations)
        .def_readwrite("adaptive_scan", &SearchOptions::adaptive_scan)
        .def_readwrite("max_stride", &SearchOptions::max_stride)
        .def_readwrite("boundary_when_unstable", &SearchOptions::boundary_when_unstable);
    py::class_<SearchResult>(m, "SearchResult")
        .def_readonly("lo", &SearchResult::lo)
        .def_readonly("hi", &SearchResult::hi)
        .def_readonly("unstable_at_start", &SearchResult::unstable_at_start)
        .def_readonly("upper", &SearchResult::upper)
        .def_readonly("lower", &SearchResult::lower)
        .def_readonly("upper_crossings", &SearchResult::upper_crossings)
        .def_readonly("lower_crossings", &SearchResult::lower_crossings)
        .def_readonly("evaluations", &SearchResult::evaluations);
    m.def("mu_search", &mu_search, py::arg("lft"), py::arg("q_lo"), py::arg("q_hi"),
          py::arg("options") = SearchOptions{}, release());
    m.def("q_search_rebuild", &q_search_rebuild, py::arg("model"), py::arg("speed"), py::arg("q0"),
          py::arg("q_lo"), py::arg("q_hi"), py::arg("options") = SearchOptions{}, release());
    m.def("speed_search", &speed_search, py::arg("model"), py::arg("density"), py::arg("speed0"),
          py::arg("speed_lo"), py::arg("speed_hi"), py::arg("options") = SearchOptions{},
          release());
    py::class_<RealMuPeak>(m, "RealMuPeak")
        .def_readonly("mu", &RealMuPeak::mu)
        .def_readonly("delta_q", &RealMuPeak::delta_q)
        .def_readonly("omega", &RealMuPeak::omega);
    m.def("real_mu_sweep", &real_mu_sweep, py::arg("lft"), py::arg("sign"), py::arg("omegas"),
          release());
    py::class_<RealMuPeaks>(m, "RealMuPeaks")
        .def_readonly("positive", &RealMuPeaks::positive)
        .def_readonly("negative", &RealMuPeaks::negative);
    m.def("real_mu_peaks", &real_mu_peaks, py::arg("lft"), py::arg("omegas"), release(),
          "real_mu_sweep for both signs from one frequency sweep.");

    py::class_<FlutterSpeed>(m, "FlutterSpeed")
        .def_readonly("speed", &FlutterSpeed::speed)
        .def_readonly("q", &FlutterSpeed::q)
        .def_readonly("frequency_hz", &FlutterSpeed::frequency_hz)
        .def_readonly("mode", &FlutterSpeed::mode)
        .def_readonly("iterations", &FlutterSpeed::iterations)
        .def_readonly("history", &FlutterSpeed::history);
    py::class_<IterationOptions>(m, "IterationOptions")
        .def(py::init<>())
        .def_readwrite("relative_tolerance", &IterationOptions::relative_tolerance)
        .def_readwrite("relaxation", &IterationOptions::relaxation)
        .def_readwrite("max_iterations", &IterationOptions::max_iterations)
        .def_readwrite("q_span", &IterationOptions::q_span);
    m.def("flutter_speed_iterative", &flutter_speed_iterative, py::arg("model"), py::arg("density"),
          py::arg("speed_start"), py::arg("options") = IterationOptions{}, release());
    m.def("divergence_q", &divergence_q, py::arg("model"));
    py::class_<EnvelopePoint>(m, "EnvelopePoint")
        .def_readonly("altitude", &EnvelopePoint::altitude)
        .def_readonly("density", &EnvelopePoint::density)
        .def_readonly("speed", &EnvelopePoint::speed)
        .def_readonly("q", &EnvelopePoint::q)
        .def_readonly("frequency_hz", &EnvelopePoint::frequency_hz)
        .def_readonly("mach", &EnvelopePoint::mach);
    m.def("flutter_envelope", [](const AeroelasticModel& a, const std::vector<double>& h, double lo,
                                 double hi, const SearchOptions& o, py::object cb) {
        const Progress p = progress_from(cb);
        py::gil_scoped_release nogil;
        return flutter_envelope(a, h, lo, hi, o, p);
    }, py::arg("model"), py::arg("altitudes"), py::arg("speed_lo"), py::arg("speed_hi"),
       py::arg("options") = SearchOptions{}, py::arg("progress") = py::none());

    py::class_<MatchPoint>(m, "MatchPoint")
        .def_readonly("mach", &MatchPoint::mach)
        .def_readonly("altitude", &MatchPoint::altitude)
        .def_readonly("speed", &MatchPoint::speed)
        .def_readonly("density", &MatchPoint::density)
        .def_readonly("q", &MatchPoint::q)
        .def_readonly("frequency_hz", &MatchPoint::frequency_hz)
        .def_readonly("mode", &MatchPoint::mode)
        .def_readonly("method", &MatchPoint::method)
        .def_readonly("iterations", &MatchPoint::iterations)
        .def_readonly("history", &MatchPoint::history);
    py::class_<MatchOptions>(m, "MatchOptions")
        .def(py::init<>())
        .def_readwrite("altitude_lo", &MatchOptions::altitude_lo)
        .def_readwrite("altitude_hi", &MatchOptions::altitude_hi)
        .def_readwrite("tolerance", &MatchOptions::tolerance)
        .def_readwrite("relative_tolerance", &MatchOptions::relative_tolerance)
        .def_readwrite("relaxation", &MatchOptions::relaxation)
        .def_readwrite("max_iterations", &MatchOptions::max_iterations)
        .def_readwrite("scan_points", &MatchOptions::scan_points)
        .def_readwrite("search", &MatchOptions::search);
    m.def("match_point_iterative", &match_point_iterative, py::arg("model"),
          py::arg("altitude_start"), py::arg("options") = MatchOptions{}, release());
    m.def("match_point_direct", &match_point_direct, py::arg("model"),
          py::arg("options") = MatchOptions{}, release());
    m.def("flutter_q", &flutter_q, py::arg("model"), py::arg("speed"), py::arg("q_hi"),
          py::arg("options") = SearchOptions{}, release());

    py::class_<PkRoot>(m, "PkRoot")
        .def_readonly("p", &PkRoot::p)
        .def_readonly("frequency_hz", &PkRoot::frequency_hz)
        .def_readonly("damping_ratio", &PkRoot::damping_ratio);
    m.def("pk_roots", &pk_roots, py::arg("model"), py::arg("speed"), py::arg("density"));
    m.def("pk_flutter", &pk_flutter, py::arg("model"), py::arg("vary_speed"), py::arg("fixed"),
          py::arg("start"), py::arg("lo"), py::arg("hi"), py::arg("options") = SearchOptions{},
          release());
    m.def("k_flutter", &k_flutter, py::arg("model"), py::arg("vary_speed"), py::arg("fixed"),
          py::arg("start"), py::arg("lo"), py::arg("hi"), py::arg("options") = SearchOptions{},
          release());

    m.def("freeplay_keq", &freeplay_keq, py::arg("amplitude"), py::arg("delta"), py::arg("k"));
    m.def("freeplay_amplitude", &freeplay_amplitude, py::arg("k_eq"), py::arg("delta"), py::arg("k"));
    py::class_<KeqScan>(m, "KeqScan")
        .def_readonly("k_eq", &KeqScan::k_eq)
        .def_readonly("max_real_part", &KeqScan::max_real_part)
        .def_readonly("damping_ratio", &KeqScan::damping_ratio)
        .def_readonly("frequency_hz", &KeqScan::frequency_hz)
        .def_readonly("labels", &KeqScan::labels);
    py::class_<LcoCrossing>(m, "LcoCrossing")
        .def_readonly("k_eq", &LcoCrossing::k_eq)
        .def_readonly("frequency_hz", &LcoCrossing::frequency_hz)
        .def_readonly("stable", &LcoCrossing::stable);
    py::class_<LcoSolution>(m, "LcoSolution")
        .def_readonly("k_eq", &LcoSolution::k_eq)
        .def_readonly("frequency_hz", &LcoSolution::frequency_hz)
        .def_readonly("amplitude", &LcoSolution::amplitude)
        .def_readonly("pitch_amplitude", &LcoSolution::pitch_amplitude)
        .def_readonly("stable", &LcoSolution::stable);
    py::class_<DescribingFunctionLco>(m, "DescribingFunctionLco")
        .def(py::init<const AeroelasticModel&, double, double>(), py::arg("model"),
             py::arg("speed"), py::arg("q"))
        .def("scan", &DescribingFunctionLco::scan, py::arg("points"), release())
        .def("crossings", &DescribingFunctionLco::crossings, py::arg("scan_points") = 200,
             py::arg("tol") = 1e-10, release())
        .def("solve", &DescribingFunctionLco::solve, py::arg("delta"),
             py::arg("scan_points") = 200, release());
}
