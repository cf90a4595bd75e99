// declash-view --backend gpu: the GpuSolver stepped on the render thread, in the window's own
// OpenGL context, one step per frame. Its snapshots carry the status, profile and counters
// only: the poses stay in the solver's storage buffers, which the renderer reads directly
// (Renderer::update_instances_from_solver), so nothing per molecule is read back per frame.
// The step sequence is SolverWorker's (measure, then step until rest or the cap, then measure
// the final poses once more), so an export at rest is the file `declash vesicle --backend gpu`
// writes for the same scene and settings.
#pragma once

#include <chrono>
#include <memory>
#include <string>
#include <vector>

#include "declash/gpu/gpu_backend.hpp"
#include "declash/engine/scene.hpp"
#include "solver_worker.hpp"

namespace declash::view {

class GpuDriver {
public:
    // Needs the window's OpenGL 4.5 context current; throws gpu::GpuUnavailable or
    // std::invalid_argument (settings the GPU backend does not run).
    GpuDriver(Scene& scene, const SolverSettings& settings);

    // One step (the first call measures the initial poses) unless paused or finished; fills the
    // status fields of `out` and gives it a new version. False when nothing was done.
    bool advance(SceneSnapshot& out);
    void set_paused(bool paused) { paused_ = paused; }
    void request_step() { ++steps_requested_; }
    gpu::GpuSolver& solver() { return *solver_; }
    const SolverSettings& settings() const { return solver_->settings(); }
    const std::vector<uint32_t>& types() const { return types_; }

private:
    std::unique_ptr<gpu::GpuSolver> solver_;
    std::vector<uint32_t> types_;
    uint64_t version_ = 0;
    bool measured_ = false, finished_ = false, paused_ = false;
    int steps_requested_ = 0;
};

} // namespace declash::view
