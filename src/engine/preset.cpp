#include "declash/engine/preset.hpp"

#include <charconv>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>

#include <nlohmann/json.hpp>

namespace declash {

using nlohmann::json;

namespace {
constexpr const char* format_name = "declash-preset";
constexpr int format_version = 1;

[[noreturn]] void fail(const std::string& message) { throw std::runtime_error(message); }

// Reads obj[key] into value when present, with a type check.
template <class T>
void read_field(const json& obj, const char* key, T& value, const std::string& where) {
    auto it = obj.find(key);
    if (it == obj.end()) return;
    if constexpr (std::is_floating_point_v<T>) {
        if (!it->is_number()) fail(where + key + " must be a number");
        value = it->get<T>();
    } else {
        // Integers: checked against the field's range before narrowing (no silent wrap).
        const bool fits = it->is_number_unsigned()
                              ? it->get<uint64_t>() <= uint64_t(std::numeric_limits<T>::max())
                              : it->is_number_integer() && it->get<int64_t>() >= 0 &&
                                    uint64_t(it->get<int64_t>()) <= uint64_t(std::numeric_limits<T>::max());
        if (!fits)
            fail(where + key + " must be an integer between 0 and " +
                 std::to_string(std::numeric_limits<T>::max()));
        value = it->is_number_unsigned() ? T(it->get<uint64_t>()) : T(it->get<int64_t>());
    }
}

void reject_unknown(const json& obj, std::initializer_list<const char*> known,
                    const std::string& where) {
    for (auto it = obj.begin(); it != obj.end(); ++it) {
        bool ok = false;
        for (const char* k : known) ok = ok || it.key() == k;
        if (!ok) fail("unknown preset key " + where + it.key());
    }
}

// The sub-object j[name] when present (an object with only the `known` keys), else null.
const json* section(const json& j, const char* name, std::initializer_list<const char*> known) {
    if (!j.contains(name)) return nullptr;
    const json& o = j[name];
    if (!o.is_object()) fail(std::string(name) + " must be an object");
    reject_unknown(o, known, std::string(name) + ".");
    return &o;
}
} // namespace

namespace {
// A float as the shortest decimal that reads back to it (0.05f -> 0.05, not 0.0500000007).
double tidy(float value) {
    char buffer[32];
    const auto result = std::to_chars(buffer, buffer + sizeof buffer, value);
    return std::strtod(std::string(buffer, result.ptr).c_str(), nullptr);
}
} // namespace

std::string preset_to_json(const SolverSettings& s) {
    json j;
    j["format"] = format_name;
    j["version"] = format_version;
    j["force_model"] = to_string(s.force_model);
    j["contact_distance"] = tidy(s.contact_distance);
    j["cell_size"] = tidy(s.cell_size);
    j["leeway_position"] = tidy(s.leeway_position);
    j["leeway_angle"] = tidy(s.leeway_angle);
    j["max_iterations"] = s.max_iterations;
    j["seed"] = s.seed;
    j["threads"] = s.threads;
    j["active_set_fraction"] = tidy(s.active_set_fraction);
    j["active_set_rebuild_ratio"] = tidy(s.active_set_rebuild_ratio);
    j["sparse_cells_per_atom"] = tidy(s.sparse_cells_per_atom);
    j["thesis"] = {{"k_force", tidy(s.thesis.k_force)},
                   {"k_torque", tidy(s.thesis.k_torque)},
                   {"k_spring", tidy(s.thesis.k_spring)},
                   {"k_spring_torque", tidy(s.thesis.k_spring_torque)}};
    j["overlap"] = {{"translation_gain", tidy(s.overlap.translation_gain)},
                    {"rotation_gain", tidy(s.overlap.rotation_gain)},
                    {"max_step", tidy(s.overlap.max_step)},
                    {"skin", tidy(s.overlap.skin)},
                    {"centre_push", tidy(s.overlap.centre_push)},
                    {"spring_rate", tidy(s.overlap.spring_rate)},
                    {"spring_angle_rate", tidy(s.overlap.spring_angle_rate)},
                    {"trial_interval", s.overlap.trial_interval},
                    {"trials", s.overlap.trials},
                    {"trial_stall_ratio", tidy(s.overlap.trial_stall_ratio)},
                    {"small_molecule_atoms", s.overlap.small_molecule_atoms},
                    {"small_trial_stall_ratio", tidy(s.overlap.small_trial_stall_ratio)},
                    {"jam_iterations", s.overlap.jam_iterations},
                    {"jam_shift", tidy(s.overlap.jam_shift)},
                    {"rule_tilt", tidy(s.overlap.rule_tilt)}};
    j["radii"] = {{"mode", to_string(s.radii.mode)},
                  {"scale", tidy(s.radii.scale)},
                  {"tolerance", tidy(s.radii.tolerance)}};
    j["anchor"] = {{"rate", tidy(s.anchor.rate)}, {"angle_rate", tidy(s.anchor.angle_rate)}};
    return j.dump(2) + "\n";
}

SolverSettings preset_from_json(const std::string& text, const SolverSettings& base) {
    json j;
    try {
        j = json::parse(text);
    } catch (const json::parse_error& e) {
        fail(std::string("not valid JSON: ") + e.what());
    }
    if (!j.is_object()) fail("a preset must be a JSON object");
    SolverSettings s = base;
    try {
        reject_unknown(j, {"format", "version", "force_model", "contact_distance", "cell_size",
                           "leeway_position", "leeway_angle", "max_iterations", "seed", "threads", "active_set_fraction", "active_set_rebuild_ratio", "sparse_cells_per_atom",
                           "thesis", "overlap", "radii", "anchor"}, "");
        if (j.contains("format") && j["format"] != format_name)
            fail("\"format\" must be \"" + std::string(format_name) + "\"");
        if (j.contains("version") && j["version"] != format_version)
            fail("unsupported preset version " + j["version"].dump());
        if (j.contains("force_model")) {
            if (!j["force_model"].is_string() ||
                !parse_force_model(j["force_model"].get<std::string>(), s.force_model))
                fail("force_model must be \"overlap\" or \"thesis\"");
        }
        read_field(j, "contact_distance", s.contact_distance, "");
        read_field(j, "cell_size", s.cell_size, "");
        read_field(j, "leeway_position", s.leeway_position, "");
        read_field(j, "leeway_angle", s.leeway_angle, "");
        read_field(j, "max_iterations", s.max_iterations, "");
        read_field(j, "seed", s.seed, "");
        read_field(j, "threads", s.threads, "");
        read_field(j, "active_set_fraction", s.active_set_fraction, "");
        read_field(j, "active_set_rebuild_ratio", s.active_set_rebuild_ratio, "");
        read_field(j, "sparse_cells_per_atom", s.sparse_cells_per_atom, "");
        if (const json* p = section(j, "thesis", {"k_force", "k_torque", "k_spring", "k_spring_torque"})) {
            const json& t = *p;
            read_field(t, "k_force", s.thesis.k_force, "thesis.");
            read_field(t, "k_torque", s.thesis.k_torque, "thesis.");
            read_field(t, "k_spring", s.thesis.k_spring, "thesis.");
            read_field(t, "k_spring_torque", s.thesis.k_spring_torque, "thesis.");
        }
        if (const json* p = section(j, "overlap", {"translation_gain", "rotation_gain", "max_step", "skin", "centre_push",
                                                   "spring_rate", "spring_angle_rate", "trial_interval", "trials", "trial_stall_ratio", "small_molecule_atoms",
                                                   "small_trial_stall_ratio", "jam_iterations", "jam_shift", "rule_tilt"})) {
            const json& o = *p;
            read_field(o, "translation_gain", s.overlap.translation_gain, "overlap.");
            read_field(o, "rotation_gain", s.overlap.rotation_gain, "overlap.");
            read_field(o, "max_step", s.overlap.max_step, "overlap.");
            read_field(o, "skin", s.overlap.skin, "overlap.");
            read_field(o, "centre_push", s.overlap.centre_push, "overlap.");
            read_field(o, "spring_rate", s.overlap.spring_rate, "overlap.");
            read_field(o, "spring_angle_rate", s.overlap.spring_angle_rate, "overlap.");
            read_field(o, "trial_interval", s.overlap.trial_interval, "overlap.");
            read_field(o, "trial_stall_ratio", s.overlap.trial_stall_ratio, "overlap.");
            read_field(o, "small_molecule_atoms", s.overlap.small_molecule_atoms, "overlap.");
            read_field(o, "small_trial_stall_ratio", s.overlap.small_trial_stall_ratio, "overlap.");
            read_field(o, "jam_iterations", s.overlap.jam_iterations, "overlap.");
            read_field(o, "jam_shift", s.overlap.jam_shift, "overlap.");
            read_field(o, "rule_tilt", s.overlap.rule_tilt, "overlap.");
            read_field(o, "trials", s.overlap.trials, "overlap.");
        }
        if (const json* p = section(j, "radii", {"mode", "scale", "tolerance"})) {
            const json& r = *p;
            if (r.contains("mode") &&
                (!r["mode"].is_string() || !parse_radius_mode(r["mode"].get<std::string>(), s.radii.mode)))
                fail("radii.mode must be \"uniform\", \"vdw\" or \"atom\"");
            read_field(r, "scale", s.radii.scale, "radii.");
            read_field(r, "tolerance", s.radii.tolerance, "radii.");
        }
        if (const json* p = section(j, "anchor", {"rate", "angle_rate"})) {
            const json& a = *p;
            read_field(a, "rate", s.anchor.rate, "anchor.");
            read_field(a, "angle_rate", s.anchor.angle_rate, "anchor.");
        }
    } catch (const json::exception& e) {
        fail(std::string("bad preset value: ") + e.what());
    }
    try {
        validate(s);
    } catch (const std::invalid_argument& e) {
        fail(e.what());
    }
    return s;
}

SolverSettings load_preset(const std::string& path, const SolverSettings& base) {
    std::ifstream in(path);
    if (!in) fail(path + ": cannot open preset");
    std::stringstream buffer;
    buffer << in.rdbuf();
    try {
        return preset_from_json(buffer.str(), base);
    } catch (const std::runtime_error& e) {
        fail(path + ": " + e.what());
    }
}

} // namespace declash
