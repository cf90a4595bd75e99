// Helpers shared by the declash subcommands: exit codes, progress, number formatting.
#pragma once

#include <chrono>
#include <string>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <memory>
#include <stdexcept>
#include <vector>

#include "declash/builders/assembly.hpp"
#include "declash/engine/clash_check.hpp"
#include "declash/runs/runs.hpp"
#include "declash/engine/solver.hpp"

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
// `options` must outlive the parse (it is a field of the command's options, held by its app).
void add_clash_rule_options(CLI::App* app, ClashRuleOptions& options);

// ---- --backend cpu|gpu (cli_backend.cpp) --------------------------------------------------
// The chosen backend cannot run (no device, driver or GPU build): main prints "declash: what()"
// and exits 2.
struct BackendUnavailable : std::runtime_error {
    using std::runtime_error::runtime_error;
};
void add_backend_option(CLI::App* app, std::string& backend);
// For "gpu": the headless OpenGL context, current on this thread while the result lives (prints
// the renderer unless quiet); null for "cpu". Throws BackendUnavailable.
std::shared_ptr<void> open_backend(const std::string& backend, bool quiet);
// The settings the backend runs (gpu: pose trials off, with a note).
SolverSettings backend_settings(const std::string& backend, const SolverSettings& settings,
                                std::vector<std::string>* notes);
// A solver of the backend (open_backend first for "gpu").
std::unique_ptr<StepSolver> make_step_solver(const std::string& backend, Scene& scene,
                                             const SolverSettings& settings);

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
