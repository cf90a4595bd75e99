// declash-view: the solver on a worker thread. The worker steps the Solver and after every step
// publishes a snapshot (molecule poses, per-molecule state, profile, status) under a mutex; the
// render thread copies the newest one and never touches the scene while the worker runs.
// Edits (settings, scene) happen with the worker stopped at a step boundary: stop(), change,
// then a new SolverWorker (a Solver's settings are fixed at construction).
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "declash/engine/scene.hpp"
#include "declash/engine/settings.hpp"
#include "declash/engine/solver.hpp"

namespace declash::view {

// Colour state of one molecule (the legend of the view).
enum class MoleculeState : uint8_t {
    at_rest = 0,      // no contact, within both leeways
    out_of_place = 1, // no contact, outside a leeway
    colliding = 2,    // at least one atom in contact with another molecule
};

struct SceneSnapshot {
    uint64_t version = 0;            // 0 = nothing published yet; grows with every publish
    std::vector<Vec3> positions;     // per molecule, Å
    std::vector<Quat> orientations;  // per molecule, body -> world
    std::vector<uint32_t> types;     // per molecule (pose trials may switch conformers)
    std::vector<MoleculeState> state;// per molecule, as measured on these poses when resting
    StepStatus status;               // of the last measurement
    StageProfile profile;            // ms per stage of the last step
    double step_ms = 0;              // wall time of the last step, ms
    uint32_t iterations = 0;         // steps that moved molecules
    bool resting = false;            // the scene is at rest: the solver has stopped stepping
    bool capped = false;             // the iteration cap was reached without rest
    // Grid of the last step (for the grid overlay) and, when requested, the atoms' world
    // positions in cell-sorted order (debug view).
    float grid_origin[3] = {0, 0, 0};
    int64_t grid_dims[3] = {0, 0, 0};
    float grid_cell_edge[3] = {0, 0, 0}; // Å per axis (cells are longer in y and z than in x)
    std::vector<Vec3> sorted_atoms;
};

class SolverWorker {
public:
    // The scene must outlive the worker and must not be touched by anyone else while it runs.
    SolverWorker(Scene& scene, const SolverSettings& settings);
    ~SolverWorker(); // stop()
    SolverWorker(const SolverWorker&) = delete;
    SolverWorker& operator=(const SolverWorker&) = delete;

    // Starts the thread: it first measures the current poses (publishing the initial state),
    // then steps until rest or the iteration cap unless paused.
    void start(bool paused = false);
    // Finishes the step in progress, joins the thread. The scene is then the caller's again.
    void stop();
    bool running() const { return thread_.joinable(); }

    void set_paused(bool paused);
    bool paused() const;
    void request_step();                // one step even while paused
    void set_collect_sorted_atoms(bool on); // fill SceneSnapshot::sorted_atoms (costs a copy)

    // Copies the newest snapshot into out when it is newer than out.version; true if it was.
    bool take_latest(SceneSnapshot& out) const;
    // Blocks until a snapshot with version > seen exists or the worker stopped; false if stopped.
    bool wait_newer(uint64_t seen) const;
    // The same, giving up after `timeout`; true when a newer snapshot exists.
    bool wait_newer_for(uint64_t seen, std::chrono::milliseconds timeout) const;

    const Solver& solver() const { return *solver_; } // only while stopped
    const SolverSettings& settings() const { return solver_->settings(); }

private:
    void run();
    void publish(const StepStatus& status, double step_ms, bool resting, bool capped);

    Scene& scene_;
    std::unique_ptr<Solver> solver_;
    std::thread thread_;

    mutable std::mutex control_mutex_;
    std::condition_variable control_cv_;
    bool quit_ = false, paused_ = false, finished_ = false, collect_sorted_ = false;
    int steps_requested_ = 0;

    mutable std::mutex snapshot_mutex_;
    mutable std::condition_variable snapshot_cv_;
    SceneSnapshot latest_;
    bool thread_done_ = false;
};

} // namespace declash::view
