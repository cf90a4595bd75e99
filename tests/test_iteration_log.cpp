// IterationLog (runs/iteration_log.hpp): one entry per moving step and one final entry, the
// count the report's iterations + 1, whether the run rests, hits the cap, or solves again.
#include "declash/runs/iteration_log.hpp"
#include "test_util.hpp"

namespace declash::test {
namespace {

StepStatus status(uint32_t iteration, uint32_t colliding, bool resting = false) {
    StepStatus s;
    s.iteration = iteration;
    s.colliding_molecules = colliding;
    s.out_of_place = colliding / 2;
    s.active_atoms = 100 + iteration;
    s.resting = resting;
    return s;
}

TEST(IterationLog, StepsThenTheRestingStepNumberedFromOne) {
    IterationLog log;
    log.record(status(1, 30), 2.5);
    log.record(status(2, 12), 2.0);
    log.record(status(2, 0, /*resting=*/true), 1.5); // the resting step does not advance
    ASSERT_EQ(log.steps().size(), 2u);
    ASSERT_TRUE(log.has_final());
    const nlohmann::json j = log.json();
    ASSERT_EQ(j.size(), 3u);
    for (size_t i = 0; i < j.size(); ++i) EXPECT_EQ(j[i]["iteration"], i + 1);
    EXPECT_EQ(j[0]["colliding"], 30);
    EXPECT_EQ(j[0]["out_of_place"], 15);
    EXPECT_EQ(j[0]["active_atoms"], 101);
    EXPECT_DOUBLE_EQ(j[0]["ms"].get<double>(), 2.5);
    EXPECT_EQ(j[2]["colliding"], 0);
}

TEST(IterationLog, AnotherRunDropsTheEarlierFinalEntry) {
    IterationLog log;
    log.record(status(1, 5), 1.0);
    log.record(status(1, 0, true), 1.0);
    log.record(status(1, 3), 1.0); // a new solver: its iterations start again at 1
    EXPECT_FALSE(log.has_final());
    log.record(status(2, 0, true), 1.0);
    const nlohmann::json j = log.json();
    ASSERT_EQ(j.size(), 3u); // 2 moving steps + the last run's final entry
    EXPECT_EQ(j[1]["colliding"], 3);
    EXPECT_EQ(j[2]["iteration"], 3);
}

TEST(IterationLog, RunToTheCapLogsTheMeasureOnlyStep) {
    DECLASH_REQUIRE_POPC();
    Scene scene = small_vesicle(300, 65, 7);
    SolverSettings s;
    s.max_iterations = 5;
    Solver solver(scene, s);
    IterationLog log;
    const RunResult run = run_until_rest(solver, log.recorder(solver, {}));
    log.finish(solver, run);
    ASSERT_FALSE(run.converged);
    EXPECT_EQ(log.steps().size(), run.iterations);
    ASSERT_TRUE(log.has_final());
    EXPECT_EQ(log.final_entry().colliding, run.final_status.colliding_molecules);
    EXPECT_EQ(log.json().size(), run.iterations + 1);
    for (const IterationLog::Entry& e : log.steps()) EXPECT_GT(e.ms, 0.0f);
}

TEST(IterationLog, RunToRestEndsWithTheRestingStep) {
    DECLASH_REQUIRE_POPC();
    Scene scene = small_vesicle(200, 130, 3); // sparse: rests in a few iterations
    Solver solver(scene, SolverSettings{});
    IterationLog log;
    uint32_t calls = 0;
    const RunResult run =
        run_until_rest(solver, log.recorder(solver, [&](const StepStatus&, double) { ++calls; }));
    log.finish(solver, run);
    ASSERT_TRUE(run.converged);
    EXPECT_EQ(calls, run.iterations + 1); // the progress callback still sees every step
    EXPECT_EQ(log.steps().size(), run.iterations);
    EXPECT_EQ(log.final_entry().colliding, 0u);
    EXPECT_EQ(log.json().size(), run.iterations + 1);
}

} // namespace
} // namespace declash::test
