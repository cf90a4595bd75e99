// The stage table shared by the CPU and GPU backends (pipeline.hpp): one name per StageProfile
// slot, each stage once in the run order, and the profile printed and reported under its names.
#include <gtest/gtest.h>

#include <set>
#include <string>

#include "declash/pipeline.hpp"
#include "declash/runs.hpp"
#include "declash/solver.hpp"

namespace declash {
namespace {

TEST(Pipeline, OneTableNamesEverySlotOnce) {
    std::set<std::string> names;
    for (int s = 0; s < pipeline_stage_count; ++s) {
        EXPECT_EQ(int(pipeline_stages[s].stage), s);
        EXPECT_STREQ(StageProfile::stage_name(s), pipeline_stages[s].name);
        names.insert(pipeline_stages[s].name);
    }
    EXPECT_EQ(names.size(), size_t(pipeline_stage_count));
    std::set<int> order;
    for (Stage s : pipeline_order) order.insert(int(s));
    EXPECT_EQ(order.size(), size_t(pipeline_stage_count)); // every stage once
    // A value put in each stage's slot comes out under that stage's name, in the report too.
    StageProfile p;
    for (int s = 0; s < pipeline_stage_count; ++s) p.slot(Stage(s)) = 1.0 + s;
    const nlohmann::json j = profile_json(p, 1.0);
    for (int s = 0; s < pipeline_stage_count; ++s) {
        EXPECT_EQ(p.stage(s), 1.0 + s);
        EXPECT_EQ(j.at(pipeline_stages[s].name).get<double>(), 1.0 + s);
    }
    EXPECT_FALSE(pipeline_stages[int(Stage::pose_trials)].on_gpu);
}

} // namespace
} // namespace declash
