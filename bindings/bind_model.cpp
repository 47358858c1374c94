#include <pybind11/complex.h>
#include <pybind11/eigen.h>
#include <pybind11/stl.h>

#include "ase/aero.hpp"
#include "ase/aeroelastic.hpp"
#include "ase/atmosphere.hpp"
#include "ase/errors.hpp"
#include "ase/model.hpp"
#include "ase/model_schema.hpp"
#include "ase/supersonic.hpp"
#include "ase/theodorsen.hpp"
#include "bindings.hpp"

namespace py = pybind11;
using namespace ase;

void asepy::bind_model(py::module_& m) {
    py::class_<Structure>(m, "Structure")
        .def(py::init<>())
        .def_readwrite("a", &Structure::a)
        .def_readwrite("b", &Structure::b)
        .def_readwrite("span", &Structure::span)
        .def_readwrite("mass", &Structure::mass)
        .def_readwrite("plunge_mass", &Structure::plunge_mass)
        .def_readwrite("I_alpha", &Structure::I_alpha)
        .def_readwrite("k_h", &Structure::k_h)
        .def_readwrite("k_alpha", &Structure::k_alpha)
        .def_readwrite("c_h", &Structure::c_h)
        .def_readwrite("c_alpha", &Structure::c_alpha)
        .def_readwrite("x_cg", &Structure::x_cg);
    py::class_<Actuator>(m, "Actuator")
        .def(py::init<>())
        .def_readwrite("k_T", &Actuator::k_T)
        .def_readwrite("T_cont", &Actuator::T_cont)
        .def_readwrite("T_peak", &Actuator::T_peak)
        .def_readwrite("J_m", &Actuator::J_m)
        .def_readwrite("c_m", &Actuator::c_m)
        .def_readwrite("N", &Actuator::N);
    py::class_<Sensor>(m, "Sensor")
        .def(py::init<>())
        .def_readwrite("bits", &Sensor::bits)
        .def_property_readonly("resolution", &Sensor::resolution);
    py::class_<FlightPoint>(m, "FlightPoint")
        .def(py::init<>())
        .def_readwrite("by_altitude", &FlightPoint::by_altitude)
        .def_readwrite("altitude", &FlightPoint::altitude)
        .def_readwrite("mach", &FlightPoint::mach)
        .def_readwrite("speed", &FlightPoint::speed)
        .def_readwrite("density", &FlightPoint::density)
        .def_property_readonly("resolved_speed", &FlightPoint::resolved_speed)
        .def_property_readonly("resolved_density", &FlightPoint::resolved_density)
        .def_property_readonly("dynamic_pressure", &FlightPoint::dynamic_pressure);
    py::class_<AeroOptions>(m, "AeroOptions")
        .def(py::init<>())
        .def_readwrite("indicial", &AeroOptions::indicial)
        .def_readwrite("fit", &AeroOptions::fit)
        .def_readwrite("fit_terms", &AeroOptions::fit_terms)
        .def_readwrite("fit_mach_min", &AeroOptions::fit_mach_min)
        .def_readwrite("fit_mach_max", &AeroOptions::fit_mach_max)
        .def_readwrite("corrected_m4", &AeroOptions::corrected_m4)
        .def_readwrite("data_dir", &AeroOptions::data_dir)
        .def_readwrite("finite_span", &AeroOptions::finite_span)
        .def_readwrite("aspect_ratio", &AeroOptions::aspect_ratio)
        .def_readwrite("reduction", &AeroOptions::reduction)
        .def_readwrite("lags", &AeroOptions::lags)
        .def_readwrite("k_max", &AeroOptions::k_max)
        .def_readwrite("lag_roots", &AeroOptions::lag_roots);
    py::class_<ExponentialSum>(m, "ExponentialSum")
        .def(py::init<>())
        .def_readwrite("b0", &ExponentialSum::b0)
        .def_readwrite("b", &ExponentialSum::b)
        .def_readwrite("beta", &ExponentialSum::beta)
        .def("__call__", &ExponentialSum::operator(), py::arg("s"))
        .def("transfer", &ExponentialSum::transfer, py::arg("p_bar"))
        .def_property_readonly("initial_value", &ExponentialSum::initial_value);
    py::class_<IndicialSet>(m, "IndicialSet")
        .def_readonly("mach", &IndicialSet::mach)
        .def_readonly("source", &IndicialSet::source)
        .def_readonly("c", &IndicialSet::c)
        .def_readonly("cM", &IndicialSet::cM)
        .def_readonly("cq", &IndicialSet::cq)
        .def_readonly("cMq", &IndicialSet::cMq);
    py::enum_<IndicialFunction>(m, "IndicialFunction")
        .value("c", IndicialFunction::c)
        .value("cM", IndicialFunction::cM)
        .value("cq", IndicialFunction::cq)
        .value("cMq", IndicialFunction::cMq);
    py::class_<SupersonicIndicial>(m, "SupersonicIndicial")
        .def_readonly("mach", &SupersonicIndicial::mach)
        .def_readonly("a", &SupersonicIndicial::a)
        .def("value", &SupersonicIndicial::value, py::arg("function"), py::arg("s"))
        .def("initial_value", &SupersonicIndicial::initial_value, py::arg("function"))
        .def("final_value", &SupersonicIndicial::final_value, py::arg("function"))
        .def("pitch_damping", &SupersonicIndicial::pitch_damping);
    m.def("supersonic_indicial", &supersonic_indicial, py::arg("mach"), py::arg("a"));
    m.def("indicial_pitch_damping", py::overload_cast<const IndicialSet&>(&pitch_damping),
          py::arg("set"));
    py::class_<FitReport>(m, "FitReport")
        .def_readonly("terms", &FitReport::terms)
        .def_readonly("time_residual", &FitReport::time_residual)
        .def_readonly("frequency_error", &FitReport::frequency_error)
        .def_readonly("lag_error", &FitReport::lag_error)
        .def_readonly("initial_error", &FitReport::initial_error);
    py::class_<MachRangeExponents, std::shared_ptr<MachRangeExponents>>(m, "MachRangeExponents")
        .def_readonly("mach_min", &MachRangeExponents::mach_min)
        .def_readonly("mach_max", &MachRangeExponents::mach_max)
        .def_readonly("a", &MachRangeExponents::a)
        .def_readonly("machs", &MachRangeExponents::machs)
        .def_readonly("beta", &MachRangeExponents::beta)
        .def_readonly("frequency_weight", &MachRangeExponents::frequency_weight)
        .def_readonly("worst", &MachRangeExponents::worst);
    py::class_<SupersonicFit>(m, "SupersonicFit")
        .def_readonly("set", &SupersonicFit::set)
        .def("report", &SupersonicFit::report, py::arg("function"));
    // max_terms 0: terms (SupersonicFitOptions: more terms are tried up to max_terms).
    auto fit_options = [](int terms, int max_terms) {
        SupersonicFitOptions o;
        o.terms = terms;
        o.max_terms = max_terms > 0 ? max_terms : terms;
        return o;
    };
    m.def(
        "supersonic_indicial_fit",
        [fit_options](double mach, double a, int terms, int max_terms) {
            return supersonic_indicial_fit(mach, a, fit_options(terms, max_terms));
        },
        py::arg("mach"), py::arg("a"), py::arg("terms") = 3, py::arg("max_terms") = 0,
        py::call_guard<py::gil_scoped_release>());
    m.def(
        "supersonic_range_exponents",
        [fit_options](double mach_min, double mach_max, double a, int terms, int max_terms) {
            return std::make_shared<MachRangeExponents>(supersonic_range_exponents(
                mach_min, mach_max, a, fit_options(terms, max_terms)));
        },
        py::arg("mach_min"), py::arg("mach_max"), py::arg("a"), py::arg("terms") = 3,
        py::arg("max_terms") = 0, py::call_guard<py::gil_scoped_release>());
    m.def("supersonic_range_fit", &supersonic_range_fit, py::arg("mach"), py::arg("exponents"),
          py::call_guard<py::gil_scoped_release>());
    py::class_<AeroSelection>(m, "AeroSelection")
        .def_property_readonly("regime", [](const AeroSelection& a) { return to_string(a.regime); })
        .def_readonly("mach", &AeroSelection::mach)
        .def_readonly("source", &AeroSelection::source)
        .def_readonly("realisation", &AeroSelection::realisation)
        .def_readonly("terms", &AeroSelection::terms)
        .def_readonly("state_space", &AeroSelection::state_space)
        .def_readonly("exact", &AeroSelection::exact)
        .def_readonly("supersonic", &AeroSelection::supersonic)
        .def_property_readonly("range_exponents",
                               [](const AeroSelection& a) {
                                   return std::const_pointer_cast<MachRangeExponents>(
                                       a.range_exponents);
                               })
        .def_readonly("residuals", &AeroSelection::residuals)
        .def_readonly("warnings", &AeroSelection::warnings)
        .def_property_readonly("description", &AeroSelection::description);
    py::class_<ConvertedInput>(m, "ConvertedInput")
        .def_readonly("key", &ConvertedInput::key)
        .def_readonly("value", &ConvertedInput::value)
        .def_readonly("unit", &ConvertedInput::unit)
        .def_readonly("source_key", &ConvertedInput::from)
        .def_readonly("input", &ConvertedInput::input)
        .def_readonly("input_unit", &ConvertedInput::input_unit);
    py::class_<SchemaTable>(m, "SchemaTable")
        .def_readonly("name", &SchemaTable::name)
        .def_readonly("required", &SchemaTable::required)
        .def_readonly("description", &SchemaTable::description);
    py::class_<SchemaKey>(m, "SchemaKey")
        .def_readonly("table", &SchemaKey::table)
        .def_readonly("key", &SchemaKey::key)
        .def_readonly("type", &SchemaKey::type)
        .def_readonly("unit", &SchemaKey::unit)
        .def_readonly("range", &SchemaKey::range)
        .def_readonly("requirement", &SchemaKey::requirement)
        .def_readonly("description", &SchemaKey::description);
    py::class_<ModelSchema>(m, "ModelSchema")
        .def_readonly("tables", &ModelSchema::tables)
        .def_readonly("keys", &ModelSchema::keys);
    m.def("model_schema", &model_schema, py::return_value_policy::reference);
    m.def("closest_match", &closest_match, py::arg("word"), py::arg("candidates"));
    py::class_<BeamModel>(m, "BeamModel")
        .def_property_readonly("root", [](const BeamModel& b) {
            return b.beam.root == BeamRoot::Pivot ? "pivot" : "clamped";
        })
        .def_property_readonly("span", [](const BeamModel& b) { return b.beam.span; })
        .def_property_readonly("elements", [](const BeamModel& b) { return b.beam.elements; })
        .def_readonly("modes", &BeamModel::modes)
        .def_readonly("strips", &BeamModel::strips)
        .def_readonly("damping_ratio", &BeamModel::damping_ratio);
    py::class_<ModalFile>(m, "ModalFile",
                          "A mode file's content (docs/beam.md: Modal files), SI, rad/s, shapes "
                          "at unit generalised mass.")
        .def_readonly("path", &ModalFile::path)
        .def_property_readonly("root", [](const ModalFile& f) {
            return f.root == BeamRoot::Pivot ? "pivot" : "clamped";
        })
        .def_readwrite("frequency", &ModalFile::frequency)
        .def_readwrite("damping_ratio", &ModalFile::damping_ratio)
        .def_property_readonly("strips", [](const ModalFile& f) {
            // Columns y, width, chord, elastic_axis: one row per strip.
            Eigen::MatrixXd out(static_cast<Eigen::Index>(f.strips.size()), 4);
            for (std::size_t j = 0; j < f.strips.size(); ++j)
                out.row(static_cast<Eigen::Index>(j)) << f.strips[j].y, f.strips[j].width,
                    f.strips[j].chord, f.strips[j].elastic_axis;
            return out;
        })
        .def_readonly("plunge", &ModalFile::plunge)
        .def_readonly("pitch", &ModalFile::pitch)
        .def_readonly("root_pitch", &ModalFile::root_pitch)
        .def_readonly("k_shaft", &ModalFile::k_shaft)
        .def_readonly("shaft_inertia", &ModalFile::shaft_inertia);
    m.def("read_modal_file", &read_modal_file, py::arg("path"));
    m.def("modal_file_of", &modal_file_of, py::arg("model"));
    m.attr("MODAL_FILE_VERSION") = kModalFileVersion;
    py::class_<ModelData>(m, "ModelData")
        .def(py::init<>())
        .def(py::init<const ModelData&>(), py::arg("other"))
        .def_readwrite("name", &ModelData::name)
        .def_readwrite("source", &ModelData::source)
        .def_property(
            "regime", [](const ModelData& d) { return to_string(d.regime); },
            [](ModelData& d, const std::string& s) { d.regime = regime_from_string(s); })
        .def_readwrite("structure", &ModelData::structure)
        // Writable, as the frequencies and damping of ModalFile: a copy of the data with
        // changed modes is a model rebuilt with them (robust flutter's perturbed model).
        .def_readwrite("beam", &ModelData::beam)
        .def_readwrite("modal", &ModelData::modal)
        .def_readwrite("actuator", &ModelData::actuator)
        .def_readwrite("sensor", &ModelData::sensor)
        .def_readwrite("flight", &ModelData::flight)
        .def_readwrite("aero", &ModelData::aero)
        .def_readwrite("has_actuator", &ModelData::has_actuator)
        .def_readonly("converted", &ModelData::converted)
        .def("validate", &ModelData::validate);
    m.def("load_model_data", &load_model, py::arg("path"));
    m.def("parse_model_data", &parse_model, py::arg("text"), py::arg("source") = "<string>");

    py::class_<StateSpace>(m, "StateSpace")
        .def(py::init([](Eigen::MatrixXd A, Eigen::MatrixXd B, Eigen::MatrixXd C,
                         Eigen::MatrixXd D, std::vector<std::string> states,
                         std::vector<std::string> inputs, std::vector<std::string> outputs) {
                 StateSpace s{std::move(A), std::move(B), std::move(C), std::move(D),
                              std::move(states), std::move(inputs), std::move(outputs)};
                 s.check();
                 return s;
             }),
             py::arg("A"), py::arg("B"), py::arg("C"), py::arg("D"), py::arg("states"),
             py::arg("inputs"), py::arg("outputs"))
        .def_readonly("A", &StateSpace::A)
        .def_readonly("B", &StateSpace::B)
        .def_readonly("C", &StateSpace::C)
        .def_readonly("D", &StateSpace::D)
        .def_readonly("states", &StateSpace::states)
        .def_readonly("inputs", &StateSpace::inputs)
        .def_readonly("outputs", &StateSpace::outputs)
        .def("frequency_response", &StateSpace::frequency_response, py::arg("omega"));
    py::class_<DqLft>(m, "DqLft")
        .def_readonly("P", &DqLft::P)
        .def_readonly("speed", &DqLft::speed)
        .def_readonly("q0", &DqLft::q0)
        .def_readonly("channels", &DqLft::channels)
        .def("closed_a", &DqLft::closed_a, py::arg("delta_q"))
        .def("close", &DqLft::close, py::arg("delta_q"));
    py::class_<AeroelasticModel>(m, "AeroelasticModel")
        .def(py::init<ModelData>(), py::arg("data"), py::call_guard<py::gil_scoped_release>())
        .def("with_pitch_stiffness", &AeroelasticModel::with_pitch_stiffness,
             py::arg("k_alpha"))
        .def_property_readonly("mach", &AeroelasticModel::mach)
        .def_property_readonly("aero_selection", &AeroelasticModel::aero_selection)
        .def("exact_force", &AeroelasticModel::exact_force, py::arg("speed"), py::arg("omega"))
        .def_property_readonly("data", &AeroelasticModel::data)
        .def_property_readonly("typical_section", &AeroelasticModel::typical_section)
        .def_property_readonly("has_shaft", &AeroelasticModel::has_shaft)
        .def_property_readonly("n_dof", &AeroelasticModel::n_dof)
        .def_property_readonly("n_strips", &AeroelasticModel::n_strips)
        .def("dof_names", &AeroelasticModel::dof_names)
        .def("natural_frequencies", &AeroelasticModel::natural_frequencies)
        .def("strips", [](const AeroelasticModel& a) {
            // Each strip of a modal model: midpoint y [m], section a, b, width [m] and the
            // modes' plunge and pitch there (2 x n); empty for the typical section.
            py::list out;
            if (const AeroelasticModel::Modal* m = a.modal())
                for (const AeroelasticModel::Strip& s : m->strips)
                    out.append(py::dict(py::arg("y") = s.y, py::arg("a") = s.section.a,
                                        py::arg("b") = s.section.b,
                                        py::arg("width") = s.section.span,
                                        py::arg("lift_slope_factor") =
                                            s.section.lift_slope_factor,
                                        py::arg("phi") = Eigen::MatrixXd(s.phi)));
            return out;
        })
        .def("finite_span", [](const AeroelasticModel& a) -> py::object {
            // aero.finite_span of a modal model (docs/beam.md), None when off.
            const AeroelasticModel::Modal* m = a.modal();
            if (!m || a.data().aero.finite_span == "none") return py::none();
            return py::dict(py::arg("correction") = a.data().aero.finite_span,
                            py::arg("aspect_ratio") = m->finite_span_aspect_ratio,
                            py::arg("lift_slope_factor") = m->lift_slope_factor);
        })
        .def("mass", &AeroelasticModel::mass)
        .def("damping", &AeroelasticModel::damping)
        .def("stiffness", &AeroelasticModel::stiffness)
        .def("state_space", &AeroelasticModel::state_space, py::arg("speed"), py::arg("density"))
        .def("dq_lft", &AeroelasticModel::dq_lft, py::arg("speed"), py::arg("q0"))
        .def("aero_transfer", [](const AeroelasticModel& a, double U, std::complex<double> s) {
            return a.aero(U).transfer(s);
        }, py::arg("speed"), py::arg("s"))
        .def("aero_reduction", [](const AeroelasticModel& a) -> py::object {
            // The [aero] reduction's fit (docs/beam.md), None when off: its form, lag roots
            // (in p̄ = s b / U), reference semichord [m], fit range, error and where it peaks,
            // the lag states before and after, and the fit evaluated at p̄.
            const AeroelasticModel::Reduction* r = a.reduction();
            if (!r) return py::none();
            return py::dict(py::arg("form") = to_string(r->fit.form),
                            py::arg("lag_roots") = r->fit.beta,
                            py::arg("semichord") = r->fit.semichord,
                            py::arg("k_max") = r->k_max, py::arg("fit_error") = r->error,
                            py::arg("fit_error_k") = r->error_k,
                            py::arg("lag_states") = r->fit.n_states(),
                            py::arg("unreduced_lag_states") = r->unreduced_lags);
        })
        .def("aero_reduction_transfer", [](const AeroelasticModel& a, std::complex<double> p) {
            const AeroelasticModel::Reduction* r = a.reduction();
            if (!r) throw ase::InvalidInput("the model has no [aero] reduction");
            return r->fit.transfer(p);
        }, py::arg("p_bar"));
    m.def("theodorsen_force", &theodorsen_force, py::arg("structure"), py::arg("speed"),
          py::arg("omega"));

    py::class_<AtmosphereState>(m, "AtmosphereState")
        .def_readonly("altitude", &AtmosphereState::altitude)
        .def_readonly("temperature", &AtmosphereState::temperature)
        .def_readonly("pressure", &AtmosphereState::pressure)
        .def_readonly("density", &AtmosphereState::density)
        .def_readonly("speed_of_sound", &AtmosphereState::speed_of_sound);
    m.def("isa", &isa, py::arg("altitude"));
    m.def("altitude_from_density", &altitude_from_density, py::arg("density"));
    m.def("altitude_from_pressure", &altitude_from_pressure, py::arg("pressure"));
    m.def("altitude_from_q_mach", &altitude_from_q_mach, py::arg("q"), py::arg("mach"));
    m.attr("ISA_MIN_ALTITUDE") = kIsaMinAltitude;
    m.attr("ISA_MAX_ALTITUDE") = kIsaMaxAltitude;

    m.def("theodorsen", &theodorsen, py::arg("k"));
    m.def("theodorsen_jones", &theodorsen_jones, py::arg("p_bar"));
}
