// The reports' "iteration_log": per solver step the colliding molecules, those out of place, the active atoms and
// the step's milliseconds, collected by the runs layer through the progress callback (vesicle,
// resolve, pack, bilayer), so the CLI's --report and the Python module's report dicts hold the
// same log.
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include <nlohmann/json.hpp>

#include "declash/engine/solver.hpp"

namespace declash {

// One entry per step that moved molecules, then one final entry: the measurement of the final
// coordinates (the step that found the scene at rest, or the measure-only step run_until_rest
// and run_pack take after the cap, a stall or a stop). Entries are numbered 1, 2, ... in the
// JSON: a run of N iterations logs N + 1 entries, the last numbered N + 1. Runs that solve again
// (pack's --remove-unresolved) append their steps; only the last run's final entry is kept, so
// the count stays the report's iterations + 1. 24 bytes per entry.
class IterationLog {
public:
    struct Entry {
        uint32_t colliding = 0;    // colliding molecules the step measured (before its move)
        uint32_t out_of_place = 0; // molecules it found outside a leeway or region (StepStatus)
        float ms = 0;              // the step's wall milliseconds (its stage profile's total)
        uint64_t active_atoms = 0; // StepStatus::active_atoms (0 where the solver does not fill it)
    };
    using Callback = std::function<void(const StepStatus&, double seconds)>;

    // A progress callback for a run of `solver`: it records each step (its status and the
    // solver's last_profile().total()), then calls `progress` (may be empty). `solver` must
    // outlive the callback.
    Callback recorder(const StepSolver& solver, Callback progress);
    // One step: a resting status becomes the final entry, any other is appended to the steps
    // (and drops a final entry left by an earlier run).
    void record(const StepStatus& status, double ms);
    // After the run: a run that did not end at rest took a measure-only step (not passed to the
    // progress callback): it becomes the final entry, with solver.last_profile()'s time.
    void finish(const StepSolver& solver, const RunResult& run);

    const std::vector<Entry>& steps() const { return steps_; }
    bool has_final() const { return has_final_; }
    const Entry& final_entry() const { return final_; }
    // [{"iteration": 1, "colliding": ..., "out_of_place": ..., "active_atoms": ..., "ms": ...}, ...]
    nlohmann::json json() const;

    // The quiet steps: those (final entry left out) in which at most 1 % of the `molecules`
    // collided, split into full steps (active_atoms == atoms) and active-set steps, with the
    // median ms of each: what the issue-19 goal compares (an active-set step at most 5 % of a
    // full one). A median is 0 where a kind has no quiet step.
    struct QuietSteps {
        uint32_t full_steps = 0, active_set_steps = 0;
        double full_median_ms = 0, active_set_median_ms = 0;
    };
    QuietSteps quiet_steps(uint64_t atoms, uint64_t molecules) const;
    // {"full_steps", "full_median_ms", "active_set_steps", "active_set_median_ms"}
    static nlohmann::json quiet_json(const QuietSteps& q);

private:
    std::vector<Entry> steps_;
    Entry final_;
    bool has_final_ = false;
};

} // namespace declash
