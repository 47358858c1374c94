#include "ase/sim/controller_file.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "ase/errors.hpp"

namespace ase::sim {
namespace {

using nlohmann::json;

constexpr const char* kFormat = "asecli-controller";
constexpr int kVersion = 1;

// A JSON document with the file name, for messages that name file and key.
class Reader {
public:
    explicit Reader(std::string path) : path_(std::move(path)) {}

    [[noreturn]] void fail(const std::string& what) const { throw InvalidInput(path_ + ": " + what); }

    const json& get(const json& obj, const std::string& key, const std::string& where = "") const {
        if (!obj.is_object() || !obj.contains(key)) fail("missing key " + where + key);
        return obj.at(key);
    }

    std::string string(const json& obj, const std::string& key, const std::string& where = "") const {
        const json& v = get(obj, key, where);
        if (!v.is_string()) fail(where + key + " must be a string");
        return v.get<std::string>();
    }

    double number(const json& obj, const std::string& key, const std::string& where = "") const {
        const json& v = get(obj, key, where);
        if (!v.is_number() || !std::isfinite(v.get<double>()))
            fail(where + key + " must be a finite number");
        return v.get<double>();
    }

    // A list of {"name": ..., "unit": ...} (unit optional, as the Python reader allows).
    std::vector<ControllerSignal> signals(const json& data, const std::string& key) const {
        const json& list = get(data, key);
        if (!list.is_array()) fail(key + " must be a list of {name, unit}");
        std::vector<ControllerSignal> out;
        for (const json& s : list) {
            ControllerSignal sig{string(s, "name", key + "[]."), ""};
            if (s.contains("unit")) sig.unit = string(s, "unit", key + "[].");
            for (const ControllerSignal& o : out)
                if (o.name == sig.name) fail(key + ": signal name '" + sig.name + "' repeats");
            out.push_back(std::move(sig));
        }
        return out;
    }

    // section.key as a finite rows x cols matrix (numpy's tolist(): a list of rows; a
    // matrix without rows is []).
    Eigen::MatrixXd matrix(const json& block, const std::string& section, const std::string& key,
                           Eigen::Index rows, Eigen::Index cols) const {
        const json& v = get(block, key, section + ".");
        const std::string shape = std::to_string(rows) + "x" + std::to_string(cols);
        const auto bad = [&](const std::string& why) {
            fail(section + "." + key + " must be a finite " + shape + " matrix (" + why + ")");
        };
        if (!v.is_array() || static_cast<Eigen::Index>(v.size()) != rows)
            bad(v.is_array() ? std::to_string(v.size()) + " rows" : "not a list of rows");
        Eigen::MatrixXd M(rows, cols);
        for (Eigen::Index i = 0; i < rows; ++i) {
            const json& row = v[static_cast<std::size_t>(i)];
            if (!row.is_array() || static_cast<Eigen::Index>(row.size()) != cols)
                bad("row " + std::to_string(i) + " has " +
                    (row.is_array() ? std::to_string(row.size()) + " entries" : "no list"));
            for (Eigen::Index j = 0; j < cols; ++j) {
                const json& x = row[static_cast<std::size_t>(j)];
                if (!x.is_number() || !std::isfinite(x.get<double>()))
                    bad("entry [" + std::to_string(i) + "][" + std::to_string(j) + "] is " + x.dump());
                M(i, j) = x.get<double>();
            }
        }
        return M;
    }

private:
    std::string path_;
};

json parse(const std::string& path) {
    std::ifstream in(path);
    if (!in) throw InvalidInput(path + ": no such controller file (or not readable)");
    std::ostringstream text;
    text << in.rdbuf();
    // The keys being read, by depth: a syntax error or an out-of-range number (1e999)
    // stops the parser, and the message names where it was.
    std::vector<std::string> keys;
    const json::parser_callback_t track = [&keys](int depth, json::parse_event_t event, json& parsed) {
        if (event == json::parse_event_t::key) {
            keys.resize(static_cast<std::size_t>(std::max(depth - 1, 0)));
            keys.push_back(parsed.get<std::string>());
        }
        return true;
    };
    try {
        return json::parse(text.str(), track);
    } catch (const json::exception& e) {
        std::string at;
        for (const std::string& k : keys) at += (at.empty() ? "" : ".") + k;
        throw InvalidInput(path + ": not valid JSON" + (at.empty() ? "" : " (last key read: " + at + ")") +
                           ": " + e.what());
    }
}

std::vector<std::string> engine_names(const std::vector<ControllerSignal>& signals) {
    std::vector<std::string> out;
    for (const ControllerSignal& s : signals) out.push_back(engine_signal_name(s.name));
    return out;
}

// Tustin (bilinear) discretisation in the realisation python-control's c2d (SciPy's
// cont2discrete, method "bilinear") returns, the one asecli stores: with M = I − A dt/2,
// A_d = M⁻¹ (I + A dt/2), B_d = M⁻¹ B dt, C_d = C M⁻¹, D_d = D + C B_d / 2. Used only to
// check that a file's halves agree (the stored discrete half is what runs).
Controller tustin(const Controller& K, double dt) {
    const Eigen::Index n = K.A.rows();
    const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(n, n);
    const Eigen::MatrixXd ima = I - 0.5 * dt * K.A;
    const Eigen::PartialPivLU<Eigen::MatrixXd> M(ima);
    Controller d = K;
    d.sample_time = dt;
    d.A = M.solve(I + 0.5 * dt * K.A);
    d.B = M.solve(dt * K.B);
    d.C = Eigen::PartialPivLU<Eigen::MatrixXd>(ima.transpose()).solve(K.C.transpose()).transpose();
    d.D = K.D + 0.5 * K.C * d.B;
    return d;
}

// numpy.allclose(stored, ref, rtol = 1e-8, atol = 1e-10 max(1, max|ref|)), the Python
// reader's test.
bool close(const Eigen::MatrixXd& stored, const Eigen::MatrixXd& ref) {
    const double scale = std::max(1.0, ref.size() ? ref.cwiseAbs().maxCoeff() : 0.0);
    return ((stored - ref).cwiseAbs().array() <= 1e-10 * scale + 1e-8 * ref.cwiseAbs().array()).all();
}

}  // namespace

std::string engine_signal_name(const std::string& file_name) {
    if (file_name == "theta_cmd") return "command";
    if (file_name == "u") return "current";
    return file_name;
}

ControllerFile read_controller_file(const std::string& path) {
    const Reader r(path);
    const json data = parse(path);
    if (!data.is_object()) r.fail("not an " + std::string(kFormat) + " file (not a JSON object)");
    const json& format = r.get(data, "format");
    const json& version = r.get(data, "version");
    if (format != kFormat || version != kVersion)
        r.fail("not an " + std::string(kFormat) + " file of version " + std::to_string(kVersion) +
               " (format " + format.dump() + ", version " + version.dump() + ")");

    ControllerFile f;
    f.name = r.string(data, "name");
    f.inputs = r.signals(data, "inputs");
    f.outputs = r.signals(data, "outputs");
    const json& states = r.get(data, "states");
    if (!states.is_array()) r.fail("states must be a list of names");
    for (const json& s : states) {
        if (!s.is_string()) r.fail("states must be a list of names");
        f.states.push_back(s.get<std::string>());
    }
    if (!r.get(data, "provenance").is_object()) r.fail("provenance must be a JSON object");
    const auto n = static_cast<Eigen::Index>(f.states.size());
    const auto m = static_cast<Eigen::Index>(f.inputs.size());
    const auto p = static_cast<Eigen::Index>(f.outputs.size());

    const auto halves = [&](const std::string& section, double sample_time) {
        const json& block = r.get(data, section);
        Controller K;
        K.A = r.matrix(block, section, "A", n, n);
        K.B = r.matrix(block, section, "B", n, m);
        K.C = r.matrix(block, section, "C", p, n);
        K.D = r.matrix(block, section, "D", p, m);
        K.sample_time = sample_time;
        K.inputs = engine_names(f.inputs);
        K.outputs = engine_names(f.outputs);
        return K;
    };
    f.continuous = halves("continuous", 0.0);
    const json& disc = r.get(data, "discrete");
    f.sample_rate_hz = r.number(disc, "sample_rate_hz", "discrete.");
    const double dt = r.number(disc, "dt", "discrete.");
    if (r.string(disc, "method", "discrete.") != "tustin" || !(f.sample_rate_hz > 0) ||
        std::abs(dt - 1.0 / f.sample_rate_hz) > 1e-12 * std::max(dt, 1.0 / f.sample_rate_hz))
        r.fail("discrete must be Tustin with dt = 1/sample_rate_hz (method " +
               disc.at("method").dump() + ", dt " + disc.at("dt").dump() + ", sample_rate_hz " +
               disc.at("sample_rate_hz").dump() + ")");
    f.discrete = halves("discrete", dt);

    const Controller fresh = tustin(f.continuous, dt);
    const std::pair<const char*, const Eigen::MatrixXd Controller::*> parts[] = {
        {"A", &Controller::A}, {"B", &Controller::B}, {"C", &Controller::C}, {"D", &Controller::D}};
    for (const auto& [key, member] : parts)
        if (!close(f.discrete.*member, fresh.*member))
            r.fail(std::string("discrete.") + key +
                   " is not the Tustin discretisation of continuous (file edited by hand?)");
    return f;
}

Controller load_controller(const std::string& path, ControllerForm form) {
    ControllerFile f = read_controller_file(path);
    return form == ControllerForm::Discrete ? std::move(f.discrete) : std::move(f.continuous);
}

}  // namespace ase::sim
