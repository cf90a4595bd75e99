// Unit tests of declash-view's solver worker (no OpenGL): its snapshots against a plain Solver
// run on a copy of the same scene, pause / single step, and stopping mid-run.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstring>
#include <memory>

#include "../test_util.hpp"
#include "declash/engine/clash_check.hpp"
#include "declash/engine/solver.hpp"
#include "declash/runs/runs.hpp"
#include "scene_setup.hpp"
#include "solver_worker.hpp"

namespace declash::view {
namespace {

SolverSettings one_thread() {
    SolverSettings s;
    s.threads = 1;
    return s;
}

bool same_bits(const Vec3& a, const Vec3& b) { return std::memcmp(&a, &b, sizeof a) == 0; }
bool same_bits(const Quat& a, const Quat& b) { return std::memcmp(&a, &b, sizeof a) == 0; }

// A small vesicle and an identical copy for the reference run, single-threaded settings.
struct TwinScenes {
    Scene scene, reference;
    SolverSettings settings = one_thread();
    explicit TwinScenes(uint64_t seed) : scene(test::small_vesicle(224, 65, seed)), reference(scene) {}
};

// The snapshot shows exactly the poses and conformers of the scene (bit for bit).
void expect_poses_of(const SceneSnapshot& snap, const Scene& scene) {
    ASSERT_EQ(snap.positions.size(), scene.molecules.size());
    for (size_t m = 0; m < scene.molecules.size(); ++m) {
        ASSERT_TRUE(same_bits(snap.positions[m], scene.molecules[m].position)) << "molecule " << m;
        ASSERT_TRUE(same_bits(snap.orientations[m], scene.molecules[m].orientation)) << "molecule " << m;
        ASSERT_EQ(snap.types[m], scene.molecules[m].type) << "molecule " << m;
    }
}

// Waits for snapshots until the worker's solver has settled (rest or cap).
SceneSnapshot settled(SolverWorker& worker) {
    SceneSnapshot snap;
    for (;;) {
        EXPECT_TRUE(worker.wait_newer(snap.version));
        worker.take_latest(snap);
        if (snap.resting || snap.capped) return snap;
    }
}

TEST(SolverWorker, RestsWhereRunUntilRestRests) {
    DECLASH_REQUIRE_POPC();
    TwinScenes twins(5);
    auto& [scene, reference, settings] = twins;
    SolverWorker worker(scene, settings);
    worker.start();
    const SceneSnapshot snap = settled(worker);
    worker.stop();

    Solver solver(reference, settings);
    const RunResult result = run_until_rest(solver, {});
    ASSERT_TRUE(result.converged);
    EXPECT_TRUE(snap.resting);
    EXPECT_EQ(snap.iterations, result.iterations);
    expect_poses_of(snap, reference);
    for (MoleculeState s : snap.state) ASSERT_EQ(s, MoleculeState::at_rest);
    // The poses it published are the scene's own after the stop.
    expect_poses_of(snap, scene);
}

TEST(SolverWorker, PausedWorkerShowsTheInitialStateAndStepsOnRequest) {
    DECLASH_REQUIRE_POPC();
    TwinScenes twins(7);
    auto& [scene, reference, settings] = twins;
    SolverWorker worker(scene, settings);
    worker.start(/*paused=*/true);
    SceneSnapshot snap;
    ASSERT_TRUE(worker.wait_newer(0));
    ASSERT_TRUE(worker.take_latest(snap));
    EXPECT_EQ(snap.iterations, 0u);
    EXPECT_FALSE(snap.resting);

    // Colliding molecules of the initial state, by the separate pair counter of clash_check.
    std::vector<float> x, y, z;
    world_coordinates(reference, x, y, z);
    const std::vector<uint32_t> offsets = atom_offsets(reference);
    std::vector<uint32_t> body(x.size());
    for (size_t m = 0; m + 1 < offsets.size(); ++m)
        for (uint32_t a = offsets[m]; a < offsets[m + 1]; ++a) body[a] = uint32_t(m);
    const ClashReport clashes = find_clashes(x.data(), y.data(), z.data(), body.data(), x.size(),
                                             settings.contact_distance, 0, 1);
    size_t colliding = 0;
    for (MoleculeState s : snap.state) colliding += s == MoleculeState::colliding;
    ASSERT_GT(clashes.bodies_in_clash, 0u);
    EXPECT_EQ(colliding, clashes.bodies_in_clash);
    EXPECT_EQ(snap.status.colliding_molecules, clashes.bodies_in_clash);

    // Paused: nothing more is published until a single step is asked for.
    EXPECT_FALSE(worker.take_latest(snap));
    worker.request_step();
    ASSERT_TRUE(worker.wait_newer(snap.version));
    worker.take_latest(snap);
    EXPECT_EQ(snap.iterations, 1u);
    worker.stop();

    Solver solver(reference, settings);
    solver.step();
    expect_poses_of(snap, reference);
}

TEST(SolverWorker, StopsMidRunAndRestartsWithNewSettings) {
    DECLASH_REQUIRE_POPC();
    Scene scene = test::small_vesicle(224, 65, 9);
    SolverSettings settings = one_thread();
    auto worker = std::make_unique<SolverWorker>(scene, settings);
    worker->start();
    ASSERT_TRUE(worker->wait_newer(0));
    worker->stop(); // at a step boundary
    EXPECT_FALSE(worker->running());
    EXPECT_FALSE(worker->wait_newer(1u << 30)); // stopped: returns instead of blocking

    // Edit settings with the worker stopped: a new worker on the same (partly resolved) scene.
    settings.leeway_position = 4.0f;
    worker = std::make_unique<SolverWorker>(scene, settings);
    EXPECT_EQ(worker->settings().leeway_position, 4.0f);
    worker->start();
    const SceneSnapshot snap = settled(*worker);
    EXPECT_TRUE(snap.resting);
    worker.reset(); // destructor joins
}

TEST(SceneSetup, BuildsWhatDeclashVesicleBuilds) {
    DECLASH_REQUIRE_POPC();
    SceneSetup setup;
    setup.lipids = 224;
    SolverSettings settings = one_thread();
    settings.seed = 11;
    const BuiltScene built = build_scene(setup, settings);
    // The same calls by hand, as cmd_vesicle.cpp makes them.
    std::vector<MoleculeType> types = test::popc_conformers();
    VesicleRequest request;
    request.lipids = 224;
    request.leaflet_gap = settings.contact_distance;
    const VesiclePlan plan = plan_vesicle(types, request);
    const Scene expected = build_vesicle(std::move(types), plan, settings.seed, 1);
    ASSERT_EQ(built.scene.molecules.size(), expected.molecules.size());
    for (size_t m = 0; m < expected.molecules.size(); ++m) {
        ASSERT_TRUE(same_bits(built.scene.molecules[m].position, expected.molecules[m].position));
        ASSERT_EQ(built.scene.molecules[m].type, expected.molecules[m].type);
    }
    char title[128];
    std::snprintf(title, sizeof title, "declash vesicle: %zu lipids, mid-plane radius %.1f A",
                  expected.molecules.size(), plan.radius);
    EXPECT_EQ(declash::vesicle_title(built.scene, built.plan.radius, 0), title); // the title `declash vesicle` writes
}

} // namespace
} // namespace declash::view
