// declash-view: the solver's worker thread and its snapshots (see solver_worker.hpp).
#include "solver_worker.hpp"

#include <chrono>

namespace declash::view {

SolverWorker::SolverWorker(Scene& scene, const SolverSettings& settings)
    : scene_(scene), solver_(std::make_unique<Solver>(scene, settings)) {}

SolverWorker::~SolverWorker() { stop(); }

void SolverWorker::start(bool paused) {
    if (thread_.joinable()) return;
    {
        std::lock_guard<std::mutex> lock(control_mutex_);
        quit_ = false;
        paused_ = paused;
        steps_requested_ = 0;
    }
    {
        std::lock_guard<std::mutex> lock(snapshot_mutex_);
        thread_done_ = false;
    }
    thread_ = std::thread([this] { run(); });
}

void SolverWorker::stop() {
    if (!thread_.joinable()) return;
    {
        std::lock_guard<std::mutex> lock(control_mutex_);
        quit_ = true;
    }
    control_cv_.notify_all();
    thread_.join();
}

void SolverWorker::set_paused(bool paused) {
    {
        std::lock_guard<std::mutex> lock(control_mutex_);
        paused_ = paused;
    }
    control_cv_.notify_all();
}

bool SolverWorker::paused() const {
    std::lock_guard<std::mutex> lock(control_mutex_);
    return paused_;
}

void SolverWorker::request_step() {
    {
        std::lock_guard<std::mutex> lock(control_mutex_);
        ++steps_requested_;
    }
    control_cv_.notify_all();
}

void SolverWorker::set_collect_sorted_atoms(bool on) {
    std::lock_guard<std::mutex> lock(control_mutex_);
    collect_sorted_ = on;
}

bool SolverWorker::take_latest(SceneSnapshot& out) const {
    std::lock_guard<std::mutex> lock(snapshot_mutex_);
    if (latest_.version <= out.version) return false;
    out = latest_;
    return true;
}

bool SolverWorker::wait_newer(uint64_t seen) const {
    std::unique_lock<std::mutex> lock(snapshot_mutex_);
    snapshot_cv_.wait(lock, [&] { return latest_.version > seen || thread_done_; });
    return latest_.version > seen;
}

bool SolverWorker::wait_newer_for(uint64_t seen, std::chrono::milliseconds timeout) const {
    std::unique_lock<std::mutex> lock(snapshot_mutex_);
    snapshot_cv_.wait_for(lock, timeout, [&] { return latest_.version > seen || thread_done_; });
    return latest_.version > seen;
}

void SolverWorker::run() {
    using clock = std::chrono::steady_clock;
    auto ms_since = [](clock::time_point t) {
        return std::chrono::duration<double, std::milli>(clock::now() - t).count();
    };
    const uint32_t cap = solver_->settings().max_iterations;
    // Measure the poses as they are (no move, no iteration), then let the first real step
    // evaluate everything, as a fresh solver's first step does.
    auto t = clock::now();
    StepStatus status = solver_->step(/*move=*/false);
    solver_->invalidate();
    bool finished = status.resting || solver_->iterations() >= cap;
    publish(status, ms_since(t), status.resting, !status.resting && finished);
    {
        std::lock_guard<std::mutex> lock(control_mutex_);
        finished_ = finished;
    }
    for (;;) {
        {
            std::unique_lock<std::mutex> lock(control_mutex_);
            control_cv_.wait(lock, [&] {
                return quit_ || (!paused_ && !finished_) || steps_requested_ > 0;
            });
            if (quit_) break;
            if (steps_requested_ > 0) --steps_requested_;
        }
        t = clock::now();
        status = solver_->step();
        const bool capped = !status.resting && solver_->iterations() >= cap;
        // As run_until_rest: the last step moved molecules after measuring them, so measure
        // the final coordinates once more.
        if (capped) status = solver_->step(/*move=*/false);
        publish(status, ms_since(t), status.resting, capped);
        std::lock_guard<std::mutex> lock(control_mutex_);
        finished_ = status.resting || capped;
    }
    std::lock_guard<std::mutex> lock(snapshot_mutex_);
    thread_done_ = true;
    snapshot_cv_.notify_all();
}

void SolverWorker::publish(const StepStatus& status, double step_ms, bool resting, bool capped) {
    bool collect_sorted;
    {
        std::lock_guard<std::mutex> lock(control_mutex_);
        collect_sorted = collect_sorted_;
    }
    // Built outside the lock: the scene belongs to this thread while it runs.
    SceneSnapshot next;
    const size_t n = scene_.molecules.size();
    next.positions.resize(n);
    next.orientations.resize(n);
    next.state.resize(n);
    next.types.resize(n);
    const std::vector<uint8_t>& colliding = solver_->colliding();
    const std::vector<uint8_t>& out_of_place = solver_->out_of_place();
    for (size_t m = 0; m < n; ++m) {
        next.positions[m] = scene_.molecules[m].position;
        next.orientations[m] = scene_.molecules[m].orientation;
        next.types[m] = scene_.molecules[m].type;
        next.state[m] = colliding[m]      ? MoleculeState::colliding
                        : out_of_place[m] ? MoleculeState::out_of_place
                                          : MoleculeState::at_rest;
    }
    next.status = status;
    next.profile = solver_->last_profile();
    next.step_ms = step_ms;
    next.iterations = solver_->iterations();
    next.resting = resting;
    next.capped = capped;
    const CellGrid& grid = solver_->grid();
    for (int a = 0; a < 3; ++a) {
        next.grid_origin[a] = grid.origin[a];
        next.grid_dims[a] = grid.dims[a];
    }
    next.grid_cell_edge[0] = grid.cell_size;
    next.grid_cell_edge[1] = next.grid_cell_edge[2] = grid.cell_size_yz;
    if (collect_sorted) { // the grid holds the positions in cell order
        next.sorted_atoms.resize(grid.x.size());
        for (size_t s = 0; s < grid.x.size(); ++s)
            next.sorted_atoms[s] = Vec3(grid.x[s], grid.y[s], grid.z[s]);
    }
    std::lock_guard<std::mutex> lock(snapshot_mutex_);
    next.version = latest_.version + 1;
    latest_ = std::move(next);
    snapshot_cv_.notify_all();
}

} // namespace declash::view
