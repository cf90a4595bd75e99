// Helpers shared by the declash subcommands: exit codes, progress, number formatting.
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <string>
#include <utility>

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

// Prints solver progress on stderr, one line per update: the iteration, colliding molecules,
// molecules out of place (where the command has leeways or regions), active atoms (when the
// solver reports them), the seconds per iteration over the last few seconds, and the seconds
// since the run started. On a terminal the line is rewritten in place (carriage return, at
// most 5 times a second); otherwise (a log) a line is printed every 10 s of the run and once at
// the end, never one per iteration. quiet: nothing.
class Progress {
public:
    explicit Progress(bool quiet, bool out_of_place = true);
    // After every step; seconds: since the run started.
    void update(const StepStatus& status, double seconds, size_t molecules);
    // After the run: prints the last update if it was not printed, and ends the terminal line.
    void finish();

private:
    void print(const StepStatus& status, double seconds, size_t molecules);
    bool quiet_, terminal_, out_of_place_;
    uint64_t steps_ = 0;      // updates so far
    double last_print_ = 0;   // seconds of the last line printed
    bool pending_ = false;    // the last update has not been printed
    StepStatus last_;         // the last update
    double last_seconds_ = 0;
    size_t last_molecules_ = 0;
    size_t width_ = 0;        // of the terminal line printed last
    // (updates, seconds) at the lines printed over the last few seconds: the recent pace.
    std::vector<std::pair<uint64_t, double>> marks_{{0, 0.0}};
};

// Peak memory of a `declash vesicle` run per atom (build, solve, check and the streamed write
// together), for the plan's estimate: measured 113 B per atom at 10M atoms and 92.7 B at the
// 400 nm vesicle's 137.6M (peak RSS 12.76 GB since the grid's cell starts are sparse above 4
// cells per atom; 172 B with the dense ones, docs/benchmarks.md), rounded up to the larger.
constexpr double vesicle_run_bytes_per_atom = 115.0;
// The machine's physical memory in bytes (0 where it cannot be read).
uint64_t physical_memory_bytes();

// Stage profile as a table of milliseconds divided by `divisor` (profile_json is in runs.hpp).
std::string profile_table(const StageProfile& profile, double divisor);

// --radii uniform|vdw and --radius-scale (a factor on the van der Waals radii, 0.1 to 3), as
// `check`, `resolve` and `bilayer` take them; `radii_help` says what the two modes mean there.
void add_radii_options(CLI::App* app, std::string& radii, double& radius_scale, const std::string& radii_help);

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
