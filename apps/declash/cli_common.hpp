// Helpers shared by the declash subcommands: exit codes, progress, number formatting.
#pragma once

#include <chrono>
#include <string>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <memory>
#include <vector>

#include "declash/assembly.hpp"
#include "declash/clash_check.hpp"
#include "declash/solver.hpp"

namespace declash::cli {

// Exit codes of every subcommand.
enum ExitCode : int {
    exit_ok = 0,        // done: converged / clash-free
    exit_not_clean = 1, // done, but clashes remain (or the iteration cap was reached)
    exit_error = 2,     // bad input or failure: nothing was written
};

// Prints solver progress: an updating line on a terminal, a line every few seconds in a log.
class Progress {
public:
    explicit Progress(bool quiet);
    void update(const StepStatus& status, double seconds, size_t molecules);
    void finish();

private:
    bool quiet_, terminal_;
    double last_print_ = -1e9;
    bool printed_line_ = false;
};

// Stage profile as {"transform": ms, ...} divided by `divisor` (e.g. iterations).
nlohmann::json profile_json(const StageProfile& profile, double divisor);
std::string profile_table(const StageProfile& profile, double divisor);

// The clash rule options shared by `check` and `resolve`: --radii, --radius-scale, --tolerance
// (uniform: the clash distance, default 2.0 Å; vdw: the overlap allowed, default 0.4 Å), --rigid.
struct ClashRuleOptions {
    std::string radii;        // "uniform" or "vdw"
    double radius_scale = 1.0;
    double tolerance = 0.0;
    bool tolerance_given = false;
    std::string rigid = "residue";
};
void add_clash_rule_options(CLI::App* app, const std::shared_ptr<ClashRuleOptions>& options);

// The parsed rule with the per-atom radii of `elements` (vdw). criterion() points into radius.
struct ClashRule {
    RadiusMode mode = RadiusMode::uniform;
    RigidUnit unit = RigidUnit::residue;
    double tolerance = 2.0; // Å, as described above
    std::vector<float> radius;
    ClashCriterion criterion() const;
    const char* bodies() const { return unit == RigidUnit::chain ? "chains" : "residues"; }
};
// Throws std::runtime_error for a tolerance out of range (vdw: 0 to 2 Å; uniform: more than 0,
// at most uniform_max Å).
ClashRule make_clash_rule(const ClashRuleOptions& options, const std::vector<std::string>& elements,
                          double uniform_max);

// A subcommand: registers its options on `app` and returns the exit code when run.
struct Subcommand {
    CLI::App* app;
    std::function<int()> run;
};
Subcommand add_vesicle_command(CLI::App& parent);
Subcommand add_check_command(CLI::App& parent);
Subcommand add_bench_command(CLI::App& parent);
Subcommand add_resolve_command(CLI::App& parent);
Subcommand add_pack_command(CLI::App& parent);

} // namespace declash::cli
