// The C API (include/ase/ase.h) over ase::sim::Simulator. Every entry point runs its body
// through `guarded`, which turns the engine's typed exceptions into status codes and the
// calling thread's message, so no exception crosses the C boundary.
#include "ase/ase.h"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <exception>
#include <mutex>
#include <new>
#include <string>
#include <vector>

#include "ase/aeroelastic.hpp"
#include "ase/errors.hpp"
#include "ase/model.hpp"
#include "ase/sim/simulation.hpp"
#include "sim_options_toml.hpp"

// One handle: the model and options outlive the Simulator built on them (it keeps
// references), and the lock serialises calls on the handle.
struct ase_sim {
    ase_sim(const std::string& model_path, const std::string& options_text)
        : model(ase::load_model(model_path)),
          options(ase::capi::parse_sim_options(options_text, "options")),
          sim(model, options),
          inputs(sim.input_names()),
          outputs(sim.output_names()) {}

    ase::AeroelasticModel model;
    ase::sim::SimOptions options;
    ase::sim::Simulator sim;
    std::vector<std::string> inputs, outputs;
    std::mutex mutex;
};

namespace {

thread_local std::string last_error;

void set_error(const char* what) noexcept {
    try {
        last_error = what;
    } catch (...) {
        last_error.clear();  // out of memory: an empty message, the code still tells
    }
}

template <class F>
ase_status guarded(F&& body) noexcept {
    try {
        body();
        return ASE_OK;
    } catch (const ase::InvalidInput& e) {
        set_error(e.what());
        return ASE_INVALID_INPUT;
    } catch (const ase::NumericalError& e) {
        set_error(e.what());
        return ASE_NUMERICAL_ERROR;
    } catch (const std::bad_alloc&) {
        set_error("internal error: out of memory");
        return ASE_INTERNAL_ERROR;
    } catch (const std::exception& e) {
        try {
            set_error(("internal error: " + std::string(e.what())).c_str());
        } catch (...) {
            set_error("internal error");
        }
        return ASE_INTERNAL_ERROR;
    } catch (...) {
        set_error("internal error: unknown exception");
        return ASE_INTERNAL_ERROR;
    }
}

void require_arg(const void* p, const char* what) {
    if (!p) throw ase::InvalidInput(std::string(what) + " is NULL");
}

// The handle, locked, for the body; throws for NULL.
template <class Sim, class F>
void with(Sim* sim, F&& body) {
    require_arg(sim, "sim");
    std::lock_guard<std::mutex> lock(const_cast<ase_sim*>(sim)->mutex);
    body(*const_cast<ase_sim*>(sim));
}

std::size_t index_of(const std::vector<std::string>& names, const char* name, const char* what) {
    require_arg(name, "name");
    for (std::size_t i = 0; i < names.size(); ++i)
        if (names[i] == name) return i;
    std::string all;
    for (const auto& n : names) all += (all.empty() ? "" : ", ") + n;
    throw ase::InvalidInput(std::string("unknown ") + what + " '" + name + "' (" + what +
                            "s: " + all + ")");
}

const char* name_at(const std::vector<std::string>& names, std::size_t index, const char* what) {
    if (index >= names.size())
        throw ase::InvalidInput(std::string(what) + " index " + std::to_string(index) +
                                " out of range (" + std::to_string(names.size()) + " " + what +
                                "s)");
    return names[index].c_str();
}

}  // namespace

extern "C" {

const char* ase_last_error(void) { return last_error.c_str(); }

const char* ase_version(void) { return ASE_VERSION; }

ase_status ase_sim_create(const char* model_path, const char* options_toml, ase_sim** out) {
    return guarded([&] {
        require_arg(out, "out");
        require_arg(model_path, "model_path");
        *out = new ase_sim(model_path, options_toml ? options_toml : "");
    });
}

void ase_sim_free(ase_sim* sim) { delete sim; }

ase_status ase_sim_input_count(const ase_sim* sim, size_t* count) {
    return guarded([&] {
        require_arg(count, "count");
        with(sim, [&](ase_sim& s) { *count = s.inputs.size(); });
    });
}

ase_status ase_sim_output_count(const ase_sim* sim, size_t* count) {
    return guarded([&] {
        require_arg(count, "count");
        with(sim, [&](ase_sim& s) { *count = s.outputs.size(); });
    });
}

ase_status ase_sim_input_name(const ase_sim* sim, size_t index, const char** name) {
    return guarded([&] {
        require_arg(name, "name");
        with(sim, [&](ase_sim& s) { *name = name_at(s.inputs, index, "input"); });
    });
}

ase_status ase_sim_output_name(const ase_sim* sim, size_t index, const char** name) {
    return guarded([&] {
        require_arg(name, "name");
        with(sim, [&](ase_sim& s) { *name = name_at(s.outputs, index, "output"); });
    });
}

ase_status ase_sim_input_index(const ase_sim* sim, const char* name, size_t* index) {
    return guarded([&] {
        require_arg(index, "index");
        with(sim, [&](ase_sim& s) { *index = index_of(s.inputs, name, "input"); });
    });
}

ase_status ase_sim_output_index(const ase_sim* sim, const char* name, size_t* index) {
    return guarded([&] {
        require_arg(index, "index");
        with(sim, [&](ase_sim& s) { *index = index_of(s.outputs, name, "output"); });
    });
}

ase_status ase_sim_set_input(ase_sim* sim, size_t index, double value) {
    return guarded([&] { with(sim, [&](ase_sim& s) { s.sim.set_input(index, value); }); });
}

ase_status ase_sim_advance(ase_sim* sim, double t) {
    return guarded([&] {
        with(sim, [&](ase_sim& s) {
            ase::require(std::isfinite(t), "t [s]", t, "finite");
            s.sim.advance_to(t);
        });
    });
}

ase_status ase_sim_time(const ase_sim* sim, double* t) {
    return guarded([&] {
        require_arg(t, "t");
        with(sim, [&](ase_sim& s) { *t = s.sim.time(); });
    });
}

ase_status ase_sim_set_time(ase_sim* sim, double t) {
    return guarded([&] { with(sim, [&](ase_sim& s) { s.sim.set_time(t); }); });
}

ase_status ase_sim_get_output(const ase_sim* sim, size_t index, double* value) {
    return guarded([&] {
        require_arg(value, "value");
        with(sim, [&](ase_sim& s) { *value = s.sim.output(index); });
    });
}

ase_status ase_sim_get_outputs(const ase_sim* sim, double* out, size_t count) {
    return guarded([&] {
        require_arg(out, "out");
        with(sim, [&](ase_sim& s) {
            if (count != s.outputs.size())
                throw ase::InvalidInput("count = " + std::to_string(count) + ": must be " +
                                        std::to_string(s.outputs.size()) + " (the outputs)");
            s.sim.read_outputs(out, count);
        });
    });
}

ase_status ase_sim_set_flight(ase_sim* sim, double speed, double density, double mach) {
    return guarded([&] { with(sim, [&](ase_sim& s) { s.sim.set_flight(speed, density, mach); }); });
}

ase_status ase_sim_get_state(const ase_sim* sim, void* buffer, size_t capacity, size_t* size) {
    return guarded([&] {
        require_arg(size, "size");
        with(sim, [&](ase_sim& s) {
            const std::vector<std::uint8_t> blob = s.sim.save_state();
            *size = blob.size();
            if (!buffer) return;
            if (capacity < blob.size())
                throw ase::InvalidInput("state buffer of " + std::to_string(capacity) +
                                        " bytes: the state needs " + std::to_string(blob.size()));
            std::memcpy(buffer, blob.data(), blob.size());
        });
    });
}

ase_status ase_sim_set_state(ase_sim* sim, const void* buffer, size_t size) {
    return guarded([&] {
        require_arg(buffer, "buffer");
        with(sim, [&](ase_sim& s) {
            const auto* p = static_cast<const std::uint8_t*>(buffer);
            s.sim.restore_state(std::vector<std::uint8_t>(p, p + size));
        });
    });
}

ase_status ase_sim_reset(ase_sim* sim) {
    return guarded([&] { with(sim, [&](ase_sim& s) { s.sim.reset(); }); });
}

}  // extern "C"
