// declash-view --backend gpu: see gpu_driver.hpp.
#include "gpu_driver.hpp"

namespace declash::view {

GpuDriver::GpuDriver(Scene& scene, const SolverSettings& settings)
    : solver_(std::make_unique<gpu::GpuSolver>(scene, settings)) {
    for (const Molecule& m : scene.molecules) types_.push_back(m.type);
}

bool GpuDriver::advance(SceneSnapshot& out) {
    using clock = std::chrono::steady_clock;
    if (measured_ && (finished_ || (paused_ && steps_requested_ == 0))) return false;
    const uint32_t cap = solver_->settings().max_iterations;
    const auto t = clock::now();
    StepStatus status;
    bool capped = false;
    if (!measured_) { // as SolverWorker::run: measure the poses as they are first
        status = solver_->step(/*move=*/false);
        measured_ = true;
        capped = !status.resting && solver_->iterations() >= cap;
    } else {
        if (steps_requested_ > 0) --steps_requested_;
        status = solver_->step();
        capped = !status.resting && solver_->iterations() >= cap;
        if (capped) status = solver_->step(/*move=*/false); // the final poses, measured
    }
    finished_ = status.resting || capped;
    out.status = status;
    out.profile = solver_->last_profile();
    out.step_ms = std::chrono::duration<double, std::milli>(clock::now() - t).count();
    out.iterations = solver_->iterations();
    out.resting = status.resting;
    out.capped = capped;
    out.version = ++version_;
    return true;
}

} // namespace declash::view
