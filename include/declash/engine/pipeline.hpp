// The stages of one solver iteration (thesis Figure 4.1), described once for both backends: the
// CPU Solver (solver.cpp) and the OpenGL compute GpuSolver (src/gpu/) time their work into the
// same StageProfile slots, print them under these names, and the GPU backend dispatches its
// kernels stage by stage in this order of profile slots. A stage that a backend does not run
// keeps 0 ms (the GPU backend has no pose_trials, see ARCHITECTURE.md "GPU backend").
#pragma once

#include <chrono>

namespace declash {

enum class Stage : int {
    transform,   // body-frame atoms -> world positions (and each atom's cell)
    cell_assign, // bounding box, grid size
    cell_count,  // atoms per cell
    prefix_sum,  // exclusive prefix sum over cells
    scatter,     // counting-sort scatter into cell order
    contacts,    // neighbour scan, force law per atom, per-molecule segmented sums
    accumulate,  // per molecule: springs, the step to take, status
    integrate,   // position += step; orientation = quat(rotation) * orientation
    pose_trials, // overlap model: new spins / conformers for jammed molecules (CPU only)
};

struct StageInfo {
    Stage stage;
    const char* name;        // profile name (printed by --profile, keys of the report's stage_ms)
    const char* description; // what the stage does, on either backend
    bool on_gpu;             // whether the GPU backend runs it
};

inline constexpr int pipeline_stage_count = 9;

// Indexed by int(Stage): the profile order of StageProfile::stage().
inline constexpr StageInfo pipeline_stages[pipeline_stage_count] = {
    {Stage::transform, "transform", "body-frame atoms to world positions, cell of each atom", true},
    {Stage::cell_assign, "cell_assign", "bounding box of the molecules, cell size and grid dimensions", true},
    {Stage::cell_count, "cell_count", "atoms per cell (integer counts)", true},
    {Stage::prefix_sum, "prefix_sum", "exclusive prefix sum of the counts over cells", true},
    {Stage::scatter, "scatter", "stable counting-sort scatter into cell order", true},
    {Stage::contacts, "contacts", "2 x 2 rows of 3 cells per atom, force law, per-molecule sums in atom order", true},
    {Stage::accumulate, "accumulate", "leaflet springs, the step of each molecule, status", true},
    {Stage::integrate, "integrate", "position += step, orientation = quat(turn) * orientation", true},
    {Stage::pose_trials, "pose_trials", "new poses for colliding molecules (overlap model)", false},
};

// The order the stages run in within one step, on both backends (Solver::step in solver.cpp;
// GpuSolver::step walks this array and dispatches each stage's kernels).
inline constexpr Stage pipeline_order[pipeline_stage_count] = {
    Stage::cell_assign, Stage::transform,  Stage::cell_count,  Stage::prefix_sum, Stage::scatter,
    Stage::contacts,    Stage::accumulate, Stage::pose_trials, Stage::integrate,
};

// Compile-time check that the table is indexed by its own stage.
constexpr bool pipeline_table_in_order() {
    for (int s = 0; s < pipeline_stage_count; ++s)
        if (int(pipeline_stages[s].stage) != s) return false;
    return true;
}
static_assert(pipeline_table_in_order(), "pipeline_stages must be indexed by Stage");

// Compile-time check that pipeline_order runs every stage exactly once.
constexpr bool pipeline_order_complete() {
    for (int s = 0; s < pipeline_stage_count; ++s) {
        int times = 0;
        for (Stage o : pipeline_order) times += int(o) == s;
        if (times != 1) return false;
    }
    return true;
}
static_assert(pipeline_order_complete(), "pipeline_order must run every stage once");

inline constexpr const char* stage_name(Stage s) { return pipeline_stages[int(s)].name; }

// Times consecutive stages: lap() is the milliseconds since construction or the previous lap.
class StageTimer {
public:
    StageTimer() : last_(std::chrono::steady_clock::now()) {}
    double lap() {
        const auto now = std::chrono::steady_clock::now();
        const double ms = std::chrono::duration<double, std::milli>(now - last_).count();
        last_ = now;
        return ms;
    }

private:
    std::chrono::steady_clock::time_point last_;
};

} // namespace declash
