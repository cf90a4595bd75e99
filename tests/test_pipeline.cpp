// The stage profile as reported: every stage of pipeline.hpp's table under its own name, with
// its own slot's value, in the report (profile_json) and the summed profile of many steps.
// (That the table is indexed by stage and pipeline_order runs each stage once is checked at
// compile time in pipeline.hpp.)
#include <gtest/gtest.h>

#include <string>

#include "declash/engine/pipeline.hpp"
#include "declash/engine/solver.hpp"
#include "declash/runs/runs.hpp"

namespace declash {
namespace {

StageProfile distinct_profile(double base) {
    StageProfile p;
    for (int s = 0; s < pipeline_stage_count; ++s) p[Stage(s)] = base + s;
    return p;
}

TEST(Pipeline, ReportNamesEveryStageWithItsSlot) {
    const StageProfile p = distinct_profile(1.0);
    const nlohmann::json j = profile_json(p, 2.0);
    EXPECT_EQ(j.size(), size_t(pipeline_stage_count) + 1); // + "total"
    double total = 0;
    for (int s = 0; s < pipeline_stage_count; ++s) {
        EXPECT_EQ(j.at(stage_name(Stage(s))).get<double>(), (1.0 + s) / 2.0) << stage_name(Stage(s));
        total += 1.0 + s;
    }
    EXPECT_EQ(j.at("total").get<double>(), total / 2.0);
}

TEST(Pipeline, ProfilesAddStageByStage) {
    StageProfile a = distinct_profile(1.0);
    a.add(distinct_profile(10.0));
    for (int s = 0; s < pipeline_stage_count; ++s) EXPECT_EQ(a[Stage(s)], 11.0 + 2 * s);
    EXPECT_EQ(a.total(), 11.0 * pipeline_stage_count + pipeline_stage_count * (pipeline_stage_count - 1));
}

} // namespace
} // namespace declash
