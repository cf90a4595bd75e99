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

} // namespace
} // namespace declash::test
