#pragma once
#include <pybind11/pybind11.h>

#include <functional>

#include "ase/flutter.hpp"

namespace asepy {
void bind_model(pybind11::module_& m);
void bind_flutter(pybind11::module_& m);
void bind_ase(pybind11::module_& m);
void bind_loops(pybind11::module_& m);
void bind_sim(pybind11::module_& m);

// A Python progress callable as an engine Progress that re-acquires the GIL.
inline ase::Progress progress_from(const pybind11::object& cb) {
    if (cb.is_none()) return {};
    return [cb](int done, int total) {
        pybind11::gil_scoped_acquire gil;
        cb(done, total);
    };
}
}  // namespace asepy
