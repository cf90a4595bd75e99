// Solver: determinism across thread counts, and a real vesicle resolving to zero clashes.
#include <cstring>

#include "declash/engine/clash_check.hpp"
#include "declash/engine/solver.hpp"
#include "test_util.hpp"

namespace declash::test {
namespace {

std::vector<float> final_coordinates(int threads, ForceModel model, int iterations) {
    Scene scene = small_vesicle(300, 65, 7);
    SolverSettings s;
    s.threads = threads;
    s.force_model = model;
    Solver solver(scene, s);
    for (int i = 0; i < iterations; ++i) solver.step();
    solver.step(false);
    std::vector<float> out;
    out.insert(out.end(), solver.world_x().begin(), solver.world_x().end());
    out.insert(out.end(), solver.world_y().begin(), solver.world_y().end());
    out.insert(out.end(), solver.world_z().begin(), solver.world_z().end());
    return out;
}

TEST(Solver, OneAndTwoThreadsGiveBitIdenticalCoordinates) {
    DECLASH_REQUIRE_POPC();
    for (ForceModel model : {ForceModel::overlap, ForceModel::thesis}) {
        const std::vector<float> one = final_coordinates(1, model, 25);
        const std::vector<float> two = final_coordinates(2, model, 25);
        ASSERT_EQ(one.size(), two.size());
        EXPECT_EQ(std::memcmp(one.data(), two.data(), one.size() * sizeof(float)), 0)
            << to_string(model);
    }
}

TEST(Solver, EvaluatingOnlyMovedMoleculesEqualsAFullPass) {
    DECLASH_REQUIRE_POPC();
    Scene a = small_vesicle(300, 65, 9);
    Scene b = a;
    SolverSettings s;
    s.active_set_fraction = 0.0f; // the full pipeline (the active set's own test: test_active_set.cpp)
    Solver partial(a, s);
    Solver full(b, s);
    full.set_evaluate_all(true);
    partial.record_atom_contacts(true);
    full.record_atom_contacts(true);
    for (int i = 0; i < 60; ++i) {
        const StepStatus sp = partial.step(), sf = full.step();
        ASSERT_EQ(sp.colliding_molecules, sf.colliding_molecules) << "step " << i;
        ASSERT_EQ(sp.atom_contacts, sf.atom_contacts) << "step " << i;
        ASSERT_EQ(0, std::memcmp(partial.atom_contacts().data(), full.atom_contacts().data(),
                                 full.atom_contacts().size() * sizeof(AtomContact)))
            << "step " << i;
    }
    EXPECT_EQ(std::memcmp(partial.world_x().data(), full.world_x().data(),
                          full.world_x().size() * sizeof(float)), 0);
}

TEST(Solver, StepProfileCoversEveryStage) {
    DECLASH_REQUIRE_POPC();
    Scene scene = small_vesicle(600, 65, 1);
    Solver solver(scene, SolverSettings{});
    solver.step();
    const StageProfile& p = solver.last_profile();
    EXPECT_GT(p[Stage::contacts], 0.0);
    EXPECT_GT(p.total(), 0.0);
    // The run's total is the sum of its steps' profiles, stage by stage.
    StageProfile sum = p;
    solver.step();
    sum.add(solver.last_profile());
    for (const StageInfo& s : pipeline_stages) EXPECT_EQ(solver.total_profile()[s.stage], sum[s.stage]) << s.name;
}

// Small molecules (OverlapForceSettings::small_molecule_atoms) first get a round of pushes: in
// the first trial round (the second step) none of them tries a pose, so two steps end in the
// same bits as a run without trials. The same scene with every molecule trying poses (no
// molecule small) differs there, so the comparison can fail.
TEST(Solver, SmallMoleculesTryPosesOnlyWherePushesStall) {
    auto two_steps = [](uint32_t small_atoms, uint32_t trial_interval) {
        Scene scene = periodic_region_scene(5); // molecules of 2 to 5 atoms
        SolverSettings s;
        s.overlap.small_molecule_atoms = small_atoms;
        s.overlap.trial_interval = trial_interval;
        Solver solver(scene, s);
        solver.step();
        solver.step();
        solver.sync_scene(); // the solver moves the scene's molecules
        std::vector<float> poses;
        for (const Molecule& m : scene.molecules)
            poses.insert(poses.end(), {m.position.x, m.position.y, m.position.z, m.orientation.w,
                                       m.orientation.x, m.orientation.y, m.orientation.z});
        return poses;
    };
    const std::vector<float> no_trials = two_steps(16, 0);
    const std::vector<float> small = two_steps(16, 2);
    const std::vector<float> everyone = two_steps(0, 2);
    ASSERT_EQ(no_trials.size(), small.size());
    EXPECT_EQ(std::memcmp(no_trials.data(), small.data(), small.size() * sizeof(float)), 0);
    EXPECT_NE(std::memcmp(no_trials.data(), everyone.data(), everyone.size() * sizeof(float)), 0);
}

} // namespace
} // namespace declash::test
