#include <pybind11/pybind11.h>

#include "ase/errors.hpp"
#include "ase_fingerprint.hpp"
#include "bindings.hpp"

namespace py = pybind11;

PYBIND11_MODULE(_core, m) {
    m.doc() = "C++ aeroelastic engine of asecli (models, flutter searches, LCO).";
    m.attr("__version__") = ASE_VERSION;
    m.attr("engine_sources_digest") = ASE_ENGINE_SOURCES_DIGEST;
    m.attr("engine_build_options") = ASE_ENGINE_BUILD_OPTIONS;
    py::register_exception<ase::InvalidInput>(m, "InvalidInput", PyExc_ValueError);
    py::register_exception<ase::NumericalError>(m, "NumericalError", PyExc_RuntimeError);
    asepy::bind_model(m);
    asepy::bind_flutter(m);
    asepy::bind_ase(m);
    asepy::bind_loops(m);
    asepy::bind_sim(m);
}
