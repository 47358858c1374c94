// FMI 2.0 co-simulation interface of the simulator (docs/fmu.md), over the C API.
//
// One binary serves every exported FMU: `asecli export-fmu` writes the model description
// (from what asecli_fmu_describe reports) and the resources; this library reads them at
// fmi2Instantiate:
//   resources/model.toml      the model file;
//   resources/options.toml    the simulator options of the export (loop, sensor, ...)
//                             without the parameter keys;
//   resources/K.json          the controller (closed loop);
//   resources/fmu.toml        guid, number of inputs, controller = true|false and the
//                             [start] values of the parameters.
// Value references (fmu_layout.hpp): the parameters of kParameters, kIntegratorRef,
// inputs kInputBase + i, outputs kOutputBase + j in the simulator's order.
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#define TOML_HEADER_ONLY 1
#define TOML_EXCEPTIONS 1
#include <toml++/toml.h>

#include "ase/ase.h"
#include "ase/atmosphere.hpp"
#include "ase/errors.hpp"
#include "ase/sim/simulation.hpp"
#include "fmi2Functions.h"
#include "fmu_layout.hpp"

namespace {

using namespace ase::fmu;

struct SimDeleter {
    void operator()(ase_sim* s) const { ase_sim_free(s); }
};
using SimPtr = std::unique_ptr<ase_sim, SimDeleter>;

enum class Phase { Instantiated, Initialization, Stepping, Terminated, Error };

struct Instance {
    std::string name;
    fmi2CallbackFunctions callbacks{};
    bool logging = false;
    std::string resources;   // folder, no trailing slash
    std::string base_options;  // resources/options.toml
    bool has_controller = false;
    Phase phase = Phase::Instantiated;
    double start[kParameterCount] = {}, parameters[kParameterCount] = {};
    int integrator_start = kIntegratorCvode, integrator = kIntegratorCvode;
    std::vector<double> inputs;   // held values (before the simulator exists, the starts)
    std::size_t n_outputs = 0;
    SimPtr sim;
    double start_time = 0;
};

// An FMU state: the simulator's blob (it holds the inputs too; `inputs` mirrors them
// for fmi2GetReal).
struct State {
    std::vector<unsigned char> blob;
    std::vector<double> inputs;
};

void log(const Instance* c, fmi2Status status, const char* category, const char* fmt, ...) {
    if (!c || !c->callbacks.logger) return;
    if (status == fmi2OK && !c->logging) return;
    char buf[2048];
    va_list ap;
    va_start(ap, fmt);
    std::vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    // The logger formats its message argument: pass ours through "%s".
    c->callbacks.logger(c->callbacks.componentEnvironment, c->name.c_str(), status, category,
                        "%s", buf);
}

// A failed C API call: the message to the logger, the instance into the error state.
fmi2Status failed(Instance* c, const char* where) {
    log(c, fmi2Error, "logStatusError", "%s: %s", where, ase_last_error());
    c->phase = Phase::Error;
    return fmi2Error;
}

fmi2Status refuse(Instance* c, const char* fmt, const char* arg = "") {
    log(c, fmi2Error, "logStatusError", fmt, arg);
    return fmi2Error;
}

// file:///a/b%20c -> /a/b c (RFC 8089 local paths, as FMPy and other importers pass them).
std::string path_of_uri(const char* uri) {
    std::string s(uri ? uri : "");
    if (s.rfind("file://", 0) == 0) {
        s = s.substr(7);
        if (s.rfind("localhost/", 0) == 0) s = s.substr(9);
    } else if (s.rfind("file:", 0) == 0) {
        s = s.substr(5);
    }
    std::string out;
    for (std::size_t i = 0; i < s.size(); ++i) {
        if (s[i] == '%' && i + 2 < s.size()) {
            out += static_cast<char>(std::stoi(s.substr(i + 1, 2), nullptr, 16));
            i += 2;
        } else {
            out += s[i];
        }
    }
    while (out.size() > 1 && out.back() == '/') out.pop_back();
    return out;
}

bool read_file(const std::string& path, std::string& text) {
    std::ifstream in(path, std::ios::binary);
    if (!in) return false;
    std::ostringstream ss;
    ss << in.rdbuf();
    text = ss.str();
    return true;
}

// TOML basic string of a path.
std::string quoted(const std::string& s) {
    std::string out = "\"";
    for (char ch : s) {
        if (ch == '"' || ch == '\\') out += '\\';
        out += ch;
    }
    return out + "\"";
}

std::string number(double x) {
    char buf[40];
    std::snprintf(buf, sizeof buf, "%.17g", x);
    return buf;
}

// The fault slots as an inline array of the options ("faults = [{...}]": the base options
// may hold tables); kind code 0 = an empty slot.
std::string faults_text(const double* p) {
    static const char* const value_key[] = {nullptr, nullptr, "period", nullptr, "bias_deg",
                                            "rms_deg", nullptr, nullptr, "factor", nullptr};
    std::string list;
    for (int s = 0; s < kFaultSlots; ++s) {
        const double* f = p + kFault1Kind + kFaultStride * s;
        const double code = f[0];
        if (code == 0) continue;
        if (!(code >= 1 && code <= 9 && code == std::floor(code)))
            throw ase::InvalidInput(std::string(kParameters[kFault1Kind + kFaultStride * s].name) +
                                    " = " + number(code) + ": must be an integer 0..9");
        const auto kind = static_cast<ase::sim::Fault::Kind>(static_cast<int>(code) - 1);
        list += std::string(list.empty() ? "" : ", ") + "{ kind = \"" + ase::sim::to_string(kind) +
                "\", start = " + number(f[1]);
        if (f[2] != 0) list += ", end = " + number(f[2]);
        if (const char* key = value_key[static_cast<int>(code)])
            list += std::string(", ") + key + " = " + number(f[3]);
        else if (f[3] != 0)
            throw ase::InvalidInput(std::string(kParameters[kFault1Value + kFaultStride * s].name) +
                                    " = " + number(f[3]) + ": " + ase::sim::to_string(kind) +
                                    " takes no value (0)");
        list += " }";
    }
    return list.empty() ? "" : "faults = [" + list + "]\n";
}

// The options text of the parameters: (speed, q) as given, else from the ISA at
// (altitude, mach): speed <= 0 -> mach · a(altitude), q < 0 -> ρ(altitude) U² / 2.
std::string options_text(const Instance& c) {
    const double* p = c.parameters;
    double speed = p[kSpeed], q = p[kQ];
    if (!(speed > 0) || q < 0) {
        const ase::AtmosphereState atm = ase::isa(p[kAltitude]);  // throws InvalidInput
        if (!(speed > 0)) speed = p[kMach] * atm.speed_of_sound;
        if (q < 0) q = 0.5 * atm.density * speed * speed;
    }
    std::string t;
    t += "speed = " + number(speed) + "\n";
    t += "q = " + number(q) + "\n";
    t += "freeplay_deg = " + number(p[kFreeplayDeg]) + "\n";
    t += "restitution = " + number(p[kRestitution]) + "\n";
    // Travel stops (0 = none) as an inline table: the base options may hold tables.
    if (p[kFinStopDeg] != 0 || p[kShaftStopDeg] != 0) {
        t += "stops = { stiffness = " + number(p[kStopStiffness]) +
             ", restitution = " + number(p[kStopRestitution]);
        if (p[kFinStopDeg] != 0) t += ", fin_deg = " + number(p[kFinStopDeg]);
        if (p[kShaftStopDeg] != 0) t += ", shaft_deg = " + number(p[kShaftStopDeg]);
        t += " }\n";
    }
    t += std::string("integrator = ") +
         (c.integrator == kIntegratorExact ? "\"exact\"" : "\"cvode\"") + "\n";
    if (c.has_controller) t += "controller = " + quoted(c.resources + "/" + kControllerFile) + "\n";
    t += faults_text(p);
    return t + c.base_options;
}

Instance* as_instance(fmi2Component c) { return static_cast<Instance*>(c); }

// The simulator of the current parameters (exit of initialization mode).
fmi2Status build(Instance* c) {
    std::string text;
    try {
        text = options_text(*c);
    } catch (const std::exception& e) {
        log(c, fmi2Error, "logStatusError", "parameters: %s", e.what());
        c->phase = Phase::Error;
        return fmi2Error;
    }
    ase_sim* raw = nullptr;
    const std::string model = c->resources + "/" + kModelFile;
    if (ase_sim_create(model.c_str(), text.c_str(), &raw) != ASE_OK)
        return failed(c, "ase_sim_create");
    c->sim.reset(raw);
    size_t n_in = 0;
    if (ase_sim_input_count(raw, &n_in) != ASE_OK ||
        ase_sim_output_count(raw, &c->n_outputs) != ASE_OK)
        return failed(c, "ase_sim_input_count");
    if (n_in != c->inputs.size())
        return refuse(c, "the simulator has a different number of inputs than the FMU%s");
    for (std::size_t i = 0; i < n_in; ++i)
        if (ase_sim_set_input(raw, i, c->inputs[i]) != ASE_OK) return failed(c, "set input");
    if (c->start_time != 0 && ase_sim_set_time(raw, c->start_time) != ASE_OK)
        return failed(c, "startTime");
    return fmi2OK;
}

bool in_phase(Instance* c, std::initializer_list<Phase> ok, const char* fn) {
    if (!c) return false;
    for (Phase p : ok)
        if (c->phase == p) return true;
    log(c, fmi2Error, "logStatusError", "%s is not allowed in the current state", fn);
    return false;
}

}  // namespace

extern "C" {

const char* fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char* fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t, const fmi2String[]) {
    if (!c) return fmi2Error;
    as_instance(c)->logging = on;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                              fmi2String resource_location, const fmi2CallbackFunctions* cb,
                              fmi2Boolean, fmi2Boolean logging_on) {
    try {
        auto c = std::make_unique<Instance>();
        c->name = name ? name : "";
        if (cb) c->callbacks = *cb;
        c->logging = logging_on;
        if (type != fmi2CoSimulation) {
            log(c.get(), fmi2Error, "logStatusError", "only co-simulation is implemented");
            return nullptr;
        }
        c->resources = path_of_uri(resource_location);
        const std::string fmu_file = c->resources + "/" + kFmuFile;
        if (!read_file(c->resources + "/" + kOptionsFile, c->base_options)) {
            log(c.get(), fmi2Error, "logStatusError", "cannot read %s/%s", c->resources.c_str(),
                kOptionsFile);
            return nullptr;
        }
        // fmu.toml: the export's facts the binary needs before the parameters are set.
        try {
            const toml::table t = toml::parse_file(fmu_file);
            const std::string want = t["guid"].value_or(std::string());
            if (!guid || want != guid) {
                log(c.get(), fmi2Error, "logStatusError",
                    "GUID %s does not match the resources' %s", guid ? guid : "(null)",
                    want.c_str());
                return nullptr;
            }
            const auto n_in = t["inputs"].value<std::int64_t>();
            if (!n_in || *n_in < 0) throw std::runtime_error("inputs = N missing");
            c->inputs.assign(static_cast<std::size_t>(*n_in), 0.0);
            c->has_controller = t["controller"].value_or(false);
            for (int i = 0; i < kParameterCount; ++i) {
                const auto v = t["start"][kParameters[i].name].value<double>();
                if (!v)
                    throw std::runtime_error(std::string("[start] ") + kParameters[i].name +
                                             " missing");
                c->start[i] = *v;
            }
            const auto integ = t["start"]["integrator"].value<std::int64_t>();
            if (!integ || (*integ != kIntegratorCvode && *integ != kIntegratorExact))
                throw std::runtime_error("[start] integrator must be 1 or 2");
            c->integrator_start = static_cast<int>(*integ);
        } catch (const std::exception& e) {
            log(c.get(), fmi2Error, "logStatusError", "%s: %s", fmu_file.c_str(), e.what());
            return nullptr;
        }
        std::copy(std::begin(c->start), std::end(c->start), std::begin(c->parameters));
        c->integrator = c->integrator_start;
        return c.release();
    } catch (...) {
        return nullptr;
    }
}

void fmi2FreeInstance(fmi2Component c) { delete as_instance(c); }

fmi2Status fmi2SetupExperiment(fmi2Component comp, fmi2Boolean, fmi2Real, fmi2Real start,
                               fmi2Boolean, fmi2Real) {
    Instance* c = as_instance(comp);
    if (!in_phase(c, {Phase::Instantiated}, "fmi2SetupExperiment")) return fmi2Error;
    c->start_time = start;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component comp) {
    Instance* c = as_instance(comp);
    if (!in_phase(c, {Phase::Instantiated}, "fmi2EnterInitializationMode")) return fmi2Error;
    c->phase = Phase::Initialization;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component comp) {
    Instance* c = as_instance(comp);
    if (!in_phase(c, {Phase::Initialization}, "fmi2ExitInitializationMode")) return fmi2Error;
    const fmi2Status s = build(c);
    if (s == fmi2OK) c->phase = Phase::Stepping;
    return s;
}

fmi2Status fmi2Terminate(fmi2Component comp) {
    Instance* c = as_instance(comp);
    if (!in_phase(c, {Phase::Stepping}, "fmi2Terminate")) return fmi2Error;
    c->phase = Phase::Terminated;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component comp) {
    Instance* c = as_instance(comp);
    if (!c) return fmi2Error;
    c->sim.reset();
    c->phase = Phase::Instantiated;
    std::copy(std::begin(c->start), std::end(c->start), std::begin(c->parameters));
    c->integrator = c->integrator_start;
    std::fill(c->inputs.begin(), c->inputs.end(), 0.0);
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    Instance* c = as_instance(comp);
    if (!c) return fmi2Error;
    for (size_t k = 0; k < n; ++k) {
        const fmi2ValueReference r = vr[k];
        if (r < kParameterCount) {
            v[k] = c->parameters[r];
        } else if (r >= kInputBase && r < kInputBase + c->inputs.size()) {
            v[k] = c->inputs[r - kInputBase];
        } else if (r >= kOutputBase && r < kOutputBase + (c->sim ? c->n_outputs : kMaxOutputs)) {
            if (!c->sim) {
                v[k] = 0.0;  // before initialization the outputs are at rest
                continue;
            }
            if (ase_sim_get_output(c->sim.get(), r - kOutputBase, &v[k]) != ASE_OK)
                return failed(c, "fmi2GetReal");
        } else {
            log(c, fmi2Error, "logStatusError",
                "fmi2GetReal: no Real variable with value reference %u", r);
            return fmi2Error;
        }
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t n,
                       const fmi2Real v[]) {
    Instance* c = as_instance(comp);
    if (!c) return fmi2Error;
    for (size_t k = 0; k < n; ++k) {
        const fmi2ValueReference r = vr[k];
        if (r < kParameterCount) {
            if (c->phase != Phase::Instantiated && c->phase != Phase::Initialization) {
                log(c, fmi2Error, "logStatusError", "parameter %s is fixed after initialization",
                    kParameters[r].name);
                return fmi2Error;
            }
            c->parameters[r] = v[k];
        } else if (r >= kInputBase && r < kInputBase + c->inputs.size()) {
            const std::size_t i = r - kInputBase;
            if (c->sim && ase_sim_set_input(c->sim.get(), i, v[k]) != ASE_OK)
                return failed(c, "fmi2SetReal");
            c->inputs[i] = v[k];
        } else {
            log(c, fmi2Error, "logStatusError",
                "fmi2SetReal: no settable Real with value reference %u", r);
            return fmi2Error;
        }
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t n,
                          fmi2Integer v[]) {
    Instance* c = as_instance(comp);
    if (!c) return fmi2Error;
    for (size_t k = 0; k < n; ++k) {
        if (vr[k] != kIntegratorRef) return refuse(c, "fmi2GetInteger: unknown value reference%s");
        v[k] = c->integrator;
    }
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component comp, const fmi2ValueReference vr[], size_t n,
                          const fmi2Integer v[]) {
    Instance* c = as_instance(comp);
    if (!c) return fmi2Error;
    for (size_t k = 0; k < n; ++k) {
        if (vr[k] != kIntegratorRef) return refuse(c, "fmi2SetInteger: unknown value reference%s");
        if (c->phase != Phase::Instantiated && c->phase != Phase::Initialization)
            return refuse(c, "integrator is fixed after initialization%s");
        if (v[k] != kIntegratorCvode && v[k] != kIntegratorExact)
            return refuse(c, "integrator: must be 1 (cvode) or 2 (exact)%s");
        c->integrator = v[k];
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference[], size_t n, fmi2Boolean[]) {
    return n == 0 ? fmi2OK : refuse(as_instance(c), "the FMU has no Boolean variables%s");
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference[], size_t n,
                          const fmi2Boolean[]) {
    return n == 0 ? fmi2OK : refuse(as_instance(c), "the FMU has no Boolean variables%s");
}
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference[], size_t n, fmi2String[]) {
    return n == 0 ? fmi2OK : refuse(as_instance(c), "the FMU has no String variables%s");
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference[], size_t n,
                         const fmi2String[]) {
    return n == 0 ? fmi2OK : refuse(as_instance(c), "the FMU has no String variables%s");
}

// --- FMU state (ase_sim_get_state / ase_sim_set_state) --------------------------------
fmi2Status fmi2GetFMUstate(fmi2Component comp, fmi2FMUstate* state) {
    Instance* c = as_instance(comp);
    if (!in_phase(c, {Phase::Stepping, Phase::Terminated}, "fmi2GetFMUstate") || !state)
        return fmi2Error;
    size_t size = 0;
    if (ase_sim_get_state(c->sim.get(), nullptr, 0, &size) != ASE_OK)
        return failed(c, "fmi2GetFMUstate");
    State* s = *state ? static_cast<State*>(*state) : nullptr;
    std::unique_ptr<State> fresh;
    if (!s) {
        fresh = std::make_unique<State>();
        s = fresh.get();
    }
    s->blob.resize(size);
    if (ase_sim_get_state(c->sim.get(), s->blob.data(), size, &size) != ASE_OK)
        return failed(c, "fmi2GetFMUstate");
    s->inputs = c->inputs;
    if (fresh) *state = fresh.release();
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component comp, fmi2FMUstate state) {
    Instance* c = as_instance(comp);
    // FMI 2.0: after an fmi2Error a stored state may be restored to go on.
    if (!in_phase(c, {Phase::Stepping, Phase::Terminated, Phase::Error}, "fmi2SetFMUstate") ||
        !state || !c->sim)
        return fmi2Error;
    const State* s = static_cast<const State*>(state);
    if (ase_sim_set_state(c->sim.get(), s->blob.data(), s->blob.size()) != ASE_OK)
        return failed(c, "fmi2SetFMUstate");
    if (s->inputs.size() == c->inputs.size()) c->inputs = s->inputs;
    c->phase = Phase::Stepping;
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component, fmi2FMUstate* state) {
    if (state) {
        delete static_cast<State*>(*state);
        *state = nullptr;
    }
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t* size) {
    if (!c || !state || !size) return fmi2Error;
    *size = static_cast<const State*>(state)->blob.size();
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte out[], size_t size) {
    if (!c || !state) return fmi2Error;
    const State* s = static_cast<const State*>(state);
    if (size < s->blob.size())
        return refuse(as_instance(c), "fmi2SerializeFMUstate: buffer too small%s");
    std::memcpy(out, s->blob.data(), s->blob.size());
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte in[], size_t size,
                                   fmi2FMUstate* state) {
    if (!c || !state) return fmi2Error;
    try {
        auto s = std::make_unique<State>();
        s->blob.assign(reinterpret_cast<const unsigned char*>(in),
                       reinterpret_cast<const unsigned char*>(in) + size);
        fmi2FreeFMUstate(c, state);
        *state = s.release();
        return fmi2OK;
    } catch (...) {
        return fmi2Error;
    }
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference[], size_t,
                                        const fmi2ValueReference[], size_t, const fmi2Real[],
                                        fmi2Real[]) {
    return refuse(as_instance(c), "directional derivatives are not provided%s");
}

// --- co-simulation ------------------------------------------------------------------
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference[], size_t,
                                       const fmi2Integer[], const fmi2Real[]) {
    return refuse(as_instance(c), "inputs are held (canInterpolateInputs = false)%s");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference[], size_t,
                                        const fmi2Integer[], fmi2Real[]) {
    return refuse(as_instance(c), "output derivatives are not provided%s");
}

fmi2Status fmi2DoStep(fmi2Component comp, fmi2Real t, fmi2Real h, fmi2Boolean) {
    Instance* c = as_instance(comp);
    if (!in_phase(c, {Phase::Stepping}, "fmi2DoStep")) return fmi2Error;
    double now = 0;
    ase_sim_time(c->sim.get(), &now);
    // The master's communication point is a sum of steps: allow its rounding.
    if (std::abs(t - now) > 1e-9 * std::max(1.0, std::abs(now))) {
        log(c, fmi2Error, "logStatusError",
            "fmi2DoStep at t = %.17g but the FMU is at %.17g (use fmi2SetFMUstate to go back)",
            t, now);
        return fmi2Error;
    }
    if (!(h > 0)) {
        log(c, fmi2Error, "logStatusError", "fmi2DoStep: step size %g must be > 0", h);
        return fmi2Error;
    }
    if (ase_sim_advance(c->sim.get(), t + h) != ASE_OK) return failed(c, "fmi2DoStep");
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    return refuse(as_instance(c), "fmi2DoStep runs synchronously; nothing to cancel%s");
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind, fmi2Status*) {
    return refuse(as_instance(c), "fmi2DoStep never returns fmi2Pending%s");
}
fmi2Status fmi2GetRealStatus(fmi2Component comp, const fmi2StatusKind kind, fmi2Real* value) {
    Instance* c = as_instance(comp);
    if (!c || !value) return fmi2Error;
    if (kind != fmi2LastSuccessfulTime)
        return refuse(c, "fmi2GetRealStatus: only fmi2LastSuccessfulTime%s");
    if (!c->sim) return refuse(c, "fmi2GetRealStatus before initialization%s");
    ase_sim_time(c->sim.get(), value);
    return fmi2OK;
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind, fmi2Integer*) {
    return refuse(as_instance(c), "no integer status%s");
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind, fmi2Boolean*) {
    return refuse(as_instance(c), "no boolean status%s");
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind, fmi2String*) {
    return refuse(as_instance(c), "no string status%s");
}

}  // extern "C"

// --- for the exporter -----------------------------------------------------------------
// JSON of the variables an FMU of this binary has for the model file and options text:
// {"parameters": [{"name", "vr", "unit", "description"}], "integrator_vr",
//  "integrator_items": {"cvode": 1, "exact": 2}, "inputs": [{"name", "vr"}],
//  "outputs": [{"name", "vr"}]}. Builds the simulator, so every option is checked as the
// FMU will check it. Returns 0 and writes the JSON (NUL-terminated) to buf when it fits
// (*needed = its size with the NUL); 1 with the message in buf on bad input.
extern "C" FMI2_Export int asecli_fmu_describe(const char* model_path, const char* options_text,
                                               char* buf, size_t capacity, size_t* needed) {
    std::string out;
    int rc = 0;
    try {
        ase_sim* raw = nullptr;
        if (ase_sim_create(model_path, options_text, &raw) != ASE_OK) {
            out = ase_last_error();
            rc = 1;
        } else {
            const SimPtr sim(raw);
            auto names = [&](bool inputs, unsigned base) {
                size_t n = 0;
                (inputs ? ase_sim_input_count : ase_sim_output_count)(raw, &n);
                std::string s = "[";
                for (size_t i = 0; i < n; ++i) {
                    const char* name = nullptr;
                    (inputs ? ase_sim_input_name : ase_sim_output_name)(raw, i, &name);
                    s += std::string(i ? ", " : "") + "{\"name\": \"" + name +
                         "\", \"vr\": " + std::to_string(base + i) + "}";
                }
                return s + "]";
            };
            out = "{\"parameters\": [";
            for (int i = 0; i < kParameterCount; ++i)
                out += std::string(i ? ", " : "") + "{\"name\": \"" + kParameters[i].name +
                       "\", \"vr\": " + std::to_string(i) + ", \"unit\": \"" + kParameters[i].unit +
                       "\", \"description\": \"" + kParameters[i].description + "\"}";
            out += "], \"integrator_vr\": " + std::to_string(kIntegratorRef) +
                   ", \"integrator_items\": {\"cvode\": " + std::to_string(kIntegratorCvode) +
                   ", \"exact\": " + std::to_string(kIntegratorExact) + "}, \"inputs\": " +
                   names(true, kInputBase) + ", \"outputs\": " + names(false, kOutputBase) + "}";
        }
    } catch (...) {
        out = "internal error";
        rc = 1;
    }
    if (needed) *needed = out.size() + 1;
    if (buf && capacity > out.size()) std::memcpy(buf, out.c_str(), out.size() + 1);
    return rc;
}
