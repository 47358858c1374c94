#include "sim_options_toml.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <set>
#include <sstream>
#include <utility>
#include <vector>

#include "toml_document.hpp"

#include "ase/errors.hpp"
#include "ase/model.hpp"
#include "ase/model_schema.hpp"
#include "ase/sim/controller_file.hpp"

namespace ase::capi {
namespace {

constexpr double kDeg = M_PI / 180.0;

// The options schema: table ("" = top level) -> keys. Declared once; the reader refuses
// any key not listed and names the closest one.
const std::vector<std::pair<std::string, std::vector<std::string>>>& schema() {
    static const std::vector<std::pair<std::string, std::vector<std::string>>> s = {
        {"",
         {"loop", "integrator", "speed", "q", "output_rate", "freeplay_deg", "restitution",
          "saturate", "controller", "controller_form", "sensor", "cvode", "limiter",
          "recording", "stops", "faults"}},
        {"stops", {"fin_deg", "shaft_deg", "stiffness", "restitution"}},
        // [[faults]]: one table per fault; the value key is the one of its kind.
        {"faults", {"kind", "start", "end", "period", "bias_deg", "rms_deg", "factor"}},
        {"sensor", {"quantise", "noise_lsb", "resolution_deg", "seed", "hold_time"}},
        {"cvode", {"rtol", "atol", "max_steps", "max_step"}},
        {"limiter", {"max_amplitude_deg", "max_rate_deg_s"}},
        {"recording", {"kind", "n"}},
    };
    return s;
}

const std::vector<std::string>& keys_of(const std::string& table) {
    for (const auto& [name, keys] : schema())
        if (name == table) return keys;
    throw std::logic_error("options schema has no table " + table);
}

// Typed reads of one table with the model files' error style: "<source>: [table] key ...".
class Reader {
public:
    // `label`: the table as messages name it (default "[table]").
    Reader(const toml::table* t, std::string source, std::string table, std::string label = "")
        : t_(t), source_(std::move(source)), table_(std::move(table)),
          label_(label.empty() ? (table_.empty() ? "" : "[" + table_ + "]") : std::move(label)) {
        if (!t_) return;
        const auto& known = keys_of(table_);
        for (const auto& [k, v] : *t_) {
            const std::string key(k.str());
            if (std::find(known.begin(), known.end(), key) != known.end()) continue;
            const std::string near = closest_match(key, known);
            std::string all;
            for (const auto& x : known) all += (all.empty() ? "" : ", ") + x;
            fail("unknown key '" + key + "'" +
                 (near.empty() ? " (known keys: " + all + ")" : " (did you mean '" + near + "'?)"));
        }
    }
    bool has(const std::string& key) const { return t_ && t_->contains(key); }

    double number(const std::string& key, double fallback) const {
        const toml::node* n = get(key);
        if (!n) return fallback;
        if (n->is_floating_point() || n->is_integer()) return *n->value<double>();
        fail(key + " must be a number");
    }
    std::int64_t integer(const std::string& key, std::int64_t fallback) const {
        const toml::node* n = get(key);
        if (!n) return fallback;
        if (n->is_integer()) return *n->value<std::int64_t>();
        fail(key + " must be an integer");
    }
    bool boolean(const std::string& key, bool fallback) const {
        const toml::node* n = get(key);
        if (!n) return fallback;
        if (n->is_boolean()) return *n->value<bool>();
        fail(key + " must be true or false");
    }
    std::string text(const std::string& key, const std::string& fallback) const {
        const toml::node* n = get(key);
        if (!n) return fallback;
        if (n->is_string()) return *n->value<std::string>();
        fail(key + " must be a string");
    }
    // One of `choices`; the message lists them.
    std::string choice(const std::string& key, const std::vector<std::string>& choices,
                       const std::string& fallback) const {
        const std::string v = text(key, fallback);
        for (const auto& c : choices)
            if (v == c) return v;
        std::string all;
        for (const auto& c : choices) all += (all.empty() ? "'" : ", '") + c + "'";
        fail(key + " = '" + v + "': must be one of " + all);
    }
    // A sub-table (nullptr when absent).
    const toml::table* table(const std::string& key) const {
        const toml::node* n = get(key);
        if (!n) return nullptr;
        if (const toml::table* t = n->as_table()) return t;
        fail(key + " must be a table");
    }
    // Range check with the key named.
    void require(bool ok, const std::string& key, double value, const std::string& range) const {
        try {
            ase::require(ok, key, value, range);
        } catch (const InvalidInput& e) {
            fail(e.what());
        }
    }
    [[noreturn]] void fail(const std::string& what) const {
        throw InvalidInput(source_ + ": " + (label_.empty() ? "" : label_ + " ") + what);
    }

private:
    const toml::node* get(const std::string& key) const { return t_ ? t_->get(key) : nullptr; }
    const toml::table* t_;
    std::string source_, table_, label_;
};

// The [[faults]] tables (docs/c-api.md; docs/simulation.md: Faults): kind, start [s],
// end [s] (absent = permanent) and the value key of the kind, angles in degrees.
void read_faults(const toml::table& root, const Reader& top, const std::string& source,
                 sim::SimOptions& o) {
    const toml::node* node = root.get("faults");
    if (!node) return;
    const toml::array* list = node->as_array();
    if (!list) top.fail("faults must be an array of tables ([[faults]])");
    using K = sim::Fault::Kind;
    for (std::size_t i = 0; i < list->size(); ++i) {
        const std::string label = "[[faults]] #" + std::to_string(i + 1);
        const toml::table* t = list->get(i)->as_table();
        if (!t) top.fail(label + " must be a table");
        const Reader r(t, source, "faults", label);
        if (!r.has("kind")) r.fail("needs kind");
        sim::Fault f;
        try {
            f.kind = sim::fault_kind(r.text("kind", ""));
        } catch (const InvalidInput& e) {
            r.fail(e.what());
        }
        if (!r.has("start")) r.fail("needs start [s]");
        f.start = r.number("start", 0.0);
        r.require(std::isfinite(f.start) && f.start >= 0, "start [s]", f.start, ">= 0");
        f.end = r.number("end", INFINITY);
        r.require(!std::isnan(f.end) && f.end > f.start, "end [s]", f.end,
                  "> start (absent = permanent)");
        const char* key = f.kind == K::SensorHold         ? "period"
                          : f.kind == K::SensorBias       ? "bias_deg"
                          : f.kind == K::SensorNoiseBurst ? "rms_deg"
                          : f.kind == K::TorqueConstant   ? "factor"
                                                          : nullptr;
        for (const char* k : {"period", "bias_deg", "rms_deg", "factor"})
            if (r.has(k) && (!key || std::string(k) != key))
                r.fail(std::string(k) + " is not a parameter of " + to_string(f.kind) +
                       (key ? std::string(" (it takes ") + key + ")" : " (it takes none)"));
        if (key) {
            if (!r.has(key)) r.fail(to_string(f.kind) + " needs " + key);
            const double v = r.number(key, 0.0);
            const bool deg = f.kind == K::SensorBias || f.kind == K::SensorNoiseBurst;
            r.require(std::isfinite(v) && (f.kind == K::SensorBias || v >= 0) &&
                          (f.kind != K::SensorHold || v > 0),
                      key, v,
                      f.kind == K::SensorBias ? "finite" : f.kind == K::SensorHold ? "> 0" : ">= 0");
            f.value = deg ? v * kDeg : v;
        }
        if (!f.is_sensor() && o.loop == sim::Loop::Aeroelastic)
            r.fail(to_string(f.kind) + ": loop = 'aeroelastic' grounds the shaft (no actuator); "
                   "actuator faults need loop = 'plant' or 'closed'");
        o.faults.push_back(f);
    }
}

sim::Loop loop_of(const std::string& s) {
    if (s == "plant") return sim::Loop::Plant;
    if (s == "closed") return sim::Loop::ClosedLoop;
    return sim::Loop::Aeroelastic;
}

}  // namespace

sim::SimOptions parse_sim_options(const std::string& text, const std::string& source) {
    toml::table root = ase::detail::parse_toml_document(text, source);
    sim::SimOptions o;
    // A harness reads the outputs itself: no history unless asked for.
    o.recording.kind = sim::Recording::Kind::None;
    const Reader top(&root, source, "");
    o.loop = loop_of(top.choice("loop", {"aeroelastic", "plant", "closed"}, "aeroelastic"));
    o.integrator = top.choice("integrator", {"cvode", "exact"}, "cvode") == "exact"
                       ? sim::Integrator::Exact
                       : sim::Integrator::Cvode;
    o.speed = top.number("speed", 0.0);
    top.require(std::isfinite(o.speed) && o.speed >= 0, "speed [m/s]", o.speed,
                ">= 0 (0 = the model's flight point)");
    o.q = top.number("q", o.q);
    top.require(std::isnan(o.q) || (std::isfinite(o.q) && o.q >= 0), "q [Pa]", o.q,
                ">= 0 (absent = the flight point's)");
    o.output_rate = top.number("output_rate", o.output_rate);
    top.require(std::isfinite(o.output_rate) && o.output_rate > 0, "output_rate [Hz]",
                o.output_rate, "> 0");
    const double fp = top.number("freeplay_deg", 0.0);
    top.require(std::isfinite(fp) && fp >= 0, "freeplay_deg", fp, ">= 0");
    o.freeplay.delta = fp * kDeg;
    o.freeplay.restitution = top.number("restitution", o.freeplay.restitution);
    top.require(std::isfinite(o.freeplay.restitution) && o.freeplay.restitution > 0 &&
                    o.freeplay.restitution <= 1,
                "restitution", o.freeplay.restitution, "in (0, 1]");
    o.saturate = top.boolean("saturate", o.saturate);

    const bool closed = o.loop == sim::Loop::ClosedLoop;
    if (closed != top.has("controller"))
        top.fail(closed ? "loop = 'closed' needs controller = \"K.json\""
                        : "controller is given but loop is not 'closed'");
    const std::string form =
        top.choice("controller_form", {"discrete", "continuous"}, "discrete");
    if (closed) {
        o.has_controller = true;
        try {
            o.controller = sim::load_controller(top.text("controller", ""),
                                                form == "continuous"
                                                    ? sim::ControllerForm::Continuous
                                                    : sim::ControllerForm::Discrete);
        } catch (const InvalidInput& e) {
            top.fail(std::string("controller: ") + e.what());
        }
    }

    const Reader se(top.table("sensor"), source, "sensor");
    o.sensor.quantise = se.boolean("quantise", o.sensor.quantise);
    o.sensor.noise_lsb = se.number("noise_lsb", o.sensor.noise_lsb);
    se.require(std::isfinite(o.sensor.noise_lsb) && o.sensor.noise_lsb >= 0, "noise_lsb",
               o.sensor.noise_lsb, ">= 0");
    const double res = se.number("resolution_deg", 0.0);
    se.require(std::isfinite(res) && res >= 0, "resolution_deg", res,
               ">= 0 (0 = the model's 360°/2^bits)");
    o.sensor.resolution = res * kDeg;
    const std::int64_t seed = se.integer("seed", 1);
    se.require(seed >= 0, "seed", static_cast<double>(seed), ">= 0");
    o.sensor.seed = static_cast<std::uint64_t>(seed);
    o.sensor.hold_time = se.number("hold_time", o.sensor.hold_time);
    se.require(std::isfinite(o.sensor.hold_time) && o.sensor.hold_time >= 0, "hold_time [s]",
               o.sensor.hold_time, ">= 0 (0 = the output interval)");

    const Reader cv(top.table("cvode"), source, "cvode");
    o.cvode.rtol = cv.number("rtol", o.cvode.rtol);
    cv.require(std::isfinite(o.cvode.rtol) && o.cvode.rtol > 0 && o.cvode.rtol < 1, "rtol",
               o.cvode.rtol, "in (0, 1)");
    o.cvode.atol = cv.number("atol", o.cvode.atol);
    cv.require(std::isfinite(o.cvode.atol) && o.cvode.atol > 0, "atol", o.cvode.atol, "> 0");
    const std::int64_t steps = cv.integer("max_steps", o.cvode.max_steps);
    cv.require(steps > 0, "max_steps", static_cast<double>(steps), "> 0");
    o.cvode.max_steps = static_cast<long>(steps);
    o.cvode.max_step = cv.number("max_step", o.cvode.max_step);
    cv.require(std::isfinite(o.cvode.max_step) && o.cvode.max_step >= 0, "max_step [s]",
               o.cvode.max_step, ">= 0 (0 = unlimited)");

    const Reader li(top.table("limiter"), source, "limiter");
    const double amax = li.number("max_amplitude_deg", INFINITY);
    li.require(!std::isnan(amax) && amax > 0, "max_amplitude_deg", amax, "> 0");
    o.limiter.max_amplitude = amax * kDeg;
    const double rmax = li.number("max_rate_deg_s", INFINITY);
    li.require(!std::isnan(rmax) && rmax > 0, "max_rate_deg_s", rmax, "> 0");
    o.limiter.max_rate = rmax * kDeg;

    // Travel stops (docs/simulation.md: Travel stops): absent = none; one stiffness and
    // restitution for both.
    const Reader st(top.table("stops"), source, "stops");
    const double stiffness = st.number("stiffness", 0.0);
    st.require(std::isfinite(stiffness) && stiffness >= 0, "stiffness [N m/rad]", stiffness,
               ">= 0 (0 = 100 k_alpha)");
    const double eps = st.number("restitution", 1.0);
    st.require(std::isfinite(eps) && eps > 0 && eps <= 1, "restitution", eps, "in (0, 1]");
    for (const auto& [key, stop] : {std::pair<const char*, sim::TravelStop*>{"fin_deg", &o.stops.fin},
                                    {"shaft_deg", &o.stops.shaft}}) {
        const double deg = st.number(key, INFINITY);
        st.require(!std::isnan(deg) && deg > 0, key, deg, "> 0 (absent = no stop)");
        stop->limit = deg * kDeg;
        stop->stiffness = stiffness;
        stop->restitution = eps;
    }
    if (o.stops.shaft.enabled() && o.loop == sim::Loop::Aeroelastic)
        st.fail("shaft_deg: loop = 'aeroelastic' grounds the shaft (theta = 0); a shaft stop "
                "needs loop = 'plant' or 'closed'");

    const Reader re(top.table("recording"), source, "recording");
    const std::string kind = re.choice("kind", {"none", "every_nth", "ring", "full"}, "none");
    o.recording.kind = kind == "every_nth" ? sim::Recording::Kind::EveryNth
                       : kind == "ring"    ? sim::Recording::Kind::Ring
                       : kind == "full"    ? sim::Recording::Kind::Full
                                           : sim::Recording::Kind::None;
    const std::int64_t n = re.integer("n", 1);
    re.require(n >= 1, "n", static_cast<double>(n), ">= 1");
    o.recording.n = static_cast<std::size_t>(n);

    read_faults(root, top, source, o);
    o.validate();
    return o;
}

}  // namespace ase::capi
