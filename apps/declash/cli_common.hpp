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
#include "declash/runs.hpp"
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

// Stage profile as a table of milliseconds divided by `divisor` (profile_json is in runs.hpp).
std::string profile_table(const StageProfile& profile, double divisor);

// The clash rule options shared by `check` and `resolve`: --radii, --radius-scale, --tolerance
// (uniform: the clash distance, default 2.0 Å; vdw: the overlap allowed, default 0.4 Å), --rigid.
// ClashRuleOptions, ClashRule and make_clash_rule are in the library (declash/runs.hpp).
void add_clash_rule_options(CLI::App* app, const std::shared_ptr<ClashRuleOptions>& options);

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
Subcommand add_bilayer_command(CLI::App& parent);

} // namespace declash::cli
