#include "declash/engine/settings.hpp"

#include "declash/engine/enum_names.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace declash {

namespace {
constexpr EnumNames<ForceModel, 2> force_model_names = {{ForceModel::thesis, "thesis"},
                                                        {ForceModel::overlap, "overlap"}};
constexpr EnumNames<RadiusMode, 3> radius_mode_names = {{RadiusMode::uniform, "uniform"},
                                                        {RadiusMode::vdw, "vdw"},
                                                        {RadiusMode::atom, "atom"}};
} // namespace

const char* to_string(ForceModel model) { return enum_name(force_model_names, model); }
bool parse_force_model(const std::string& text, ForceModel& out) {
    return parse_enum_name(force_model_names, text, out);
}
const char* to_string(RadiusMode mode) { return enum_name(radius_mode_names, mode); }
bool parse_radius_mode(const std::string& text, RadiusMode& out) {
    return parse_enum_name(radius_mode_names, text, out);
}

namespace {
void check_range(const char* name, double value, double lo, double hi) {
    if (!std::isfinite(value) || value < lo || value > hi)
        throw std::invalid_argument(std::string(name) + " = " + std::to_string(value) +
                                    " is outside [" + std::to_string(lo) + ", " +
                                    std::to_string(hi) + "]");
}
} // namespace

void validate(const SolverSettings& s) {
    check_range("contact_distance", s.contact_distance, 0.1, 20.0);
    if (s.cell_size != 0.0f) check_range("cell_size", s.cell_size, s.contact_distance, 1000.0);
    check_range("leeway_position", s.leeway_position, 0.0, 1000.0);
    check_range("leeway_angle", s.leeway_angle, 0.0, 180.0);
    check_range("max_iterations", s.max_iterations, 0, 1e8);
    check_range("threads", s.threads, 0, 1024);
    check_range("active_set_fraction", s.active_set_fraction, 0.0, 1.0);
    check_range("active_set_rebuild_ratio", s.active_set_rebuild_ratio, 0.0, 1e6);
    check_range("sparse_cells_per_atom", s.sparse_cells_per_atom, 0.0, 1e9);
    check_range("thesis.k_force", s.thesis.k_force, 0.0, 10.0);
    check_range("thesis.k_torque", s.thesis.k_torque, 0.0, 0.01);
    check_range("thesis.k_spring", s.thesis.k_spring, 0.0, 0.1);
    check_range("thesis.k_spring_torque", s.thesis.k_spring_torque, 0.0, 1.0);
    check_range("overlap.translation_gain", s.overlap.translation_gain, 0.0, 1.0);
    check_range("overlap.rotation_gain", s.overlap.rotation_gain, 0.0, 1.0);
    check_range("overlap.max_step", s.overlap.max_step, 0.001, 10.0);
    check_range("overlap.skin", s.overlap.skin, 0.0, 2.0);
    check_range("overlap.centre_push", s.overlap.centre_push, 0.0, 1.0);
    check_range("overlap.spring_rate", s.overlap.spring_rate, 0.0, 1.0);
    check_range("overlap.trial_interval", s.overlap.trial_interval, 0, 1e6);
    check_range("overlap.trials", s.overlap.trials, 1, 64);
    check_range("overlap.trial_stall_ratio", s.overlap.trial_stall_ratio, 0.0, 1.0);
    check_range("overlap.small_molecule_atoms", s.overlap.small_molecule_atoms, 0, 1e6);
    check_range("overlap.small_trial_stall_ratio", s.overlap.small_trial_stall_ratio, 0.0, 1.0);
    check_range("overlap.jam_iterations", s.overlap.jam_iterations, 0, 1e6);
    check_range("overlap.jam_shift", s.overlap.jam_shift, 0.0, 100.0);
    check_range("overlap.rule_tilt", s.overlap.rule_tilt, 0.0, 90.0);
    check_range("overlap.spring_angle_rate", s.overlap.spring_angle_rate, 0.0, 1.0);
    check_range("radii.scale", s.radii.scale, 0.1, 3.0);
    check_range("radii.tolerance", s.radii.tolerance, -1.0, 2.0);
    check_range("radii.floor", s.radii.floor, 0.0, 10.0);
    check_range("anchor.rate", s.anchor.rate, 0.0, 1.0);
    check_range("anchor.angle_rate", s.anchor.angle_rate, 0.0, 1.0);
}

} // namespace declash
