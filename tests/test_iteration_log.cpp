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

// quiet_steps: only the steps with at most 1 % of the molecules colliding count, split by
// whether the step binned every atom (full) or fewer (active set); the final entry never counts.
TEST(IterationLog, QuietStepsSplitFullAndActiveSetStepsByTheirMedians) {
    const uint64_t atoms = 5000, molecules = 1000; // 1 %: at most 10 colliding
    auto step = [&](uint32_t colliding, uint64_t active_atoms) {
        StepStatus s;
        s.colliding_molecules = colliding;
        s.active_atoms = active_atoms;
        return s;
    };
    IterationLog log;
    log.record(step(500, atoms), 40.0);  // not quiet
    log.record(step(11, atoms), 30.0);   // not quiet (1.1 %)
    log.record(step(10, atoms), 9.0);    // quiet, full
    log.record(step(8, 600), 1.0);       // quiet, active set
    log.record(step(5, atoms), 11.0);    // quiet, full
    log.record(step(3, 700), 3.0);       // quiet, active set
    log.record(step(2, 800), 2.0);       // quiet, active set
    log.record(step(0, 800), 99.0);      // quiet, active set (nothing collides, something still out of place)
    log.record(StepStatus{.iteration = 8, .resting = true}, 50.0); // the final entry: never counted
    const IterationLog::QuietSteps q = log.quiet_steps(atoms, molecules);
    EXPECT_EQ(q.full_steps, 2u);
    EXPECT_DOUBLE_EQ(q.full_median_ms, 10.0); // (9 + 11) / 2
    EXPECT_EQ(q.active_set_steps, 4u);        // 1, 3, 2 and the zero-colliding moving step
    EXPECT_DOUBLE_EQ(q.active_set_median_ms, 2.5); // median of 1, 2, 3, 99
    const nlohmann::json j = IterationLog::quiet_json(q);
    EXPECT_EQ(j["full_steps"], 2);
    EXPECT_EQ(j["active_set_median_ms"], 2.5);
    EXPECT_EQ(IterationLog{}.quiet_steps(atoms, molecules).full_steps, 0u);
}

} // namespace
} // namespace declash::test
