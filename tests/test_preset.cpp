// Presets: JSON round trip, strict keys, range checks.
#include "declash/engine/preset.hpp"
#include "test_util.hpp"

namespace declash::test {
namespace {

TEST(Preset, RoundTripKeepsEveryValue) {
    SolverSettings s;
    s.force_model = ForceModel::thesis;
    s.contact_distance = 2.5f;
    s.cell_size = 3.0f;
    s.leeway_position = 1.5f;
    s.leeway_angle = 12.0f;
    s.max_iterations = 77;
    s.seed = 123456789012345ull;
    s.thesis.k_force = 3.5f;
    s.thesis.k_torque = 0.002f;
    s.overlap.max_step = 0.25f;
    s.overlap.trial_interval = 9;
    s.radii.mode = RadiusMode::vdw;
    s.radii.scale = 0.9f;
    s.radii.tolerance = 0.25f;
    s.anchor.rate = 0.05f;
    s.anchor.angle_rate = 0.03f;
    const SolverSettings r = preset_from_json(preset_to_json(s));
    EXPECT_EQ(preset_to_json(r), preset_to_json(s));
    EXPECT_EQ(r.seed, s.seed);
    SolverSettings big;
    big.seed = 18446744073709551615ull; // the largest seed reads back too
    EXPECT_EQ(preset_from_json(preset_to_json(big)).seed, big.seed);
    EXPECT_EQ(r.force_model, ForceModel::thesis);
    EXPECT_FLOAT_EQ(r.thesis.k_torque, 0.002f);
    EXPECT_EQ(r.radii.mode, RadiusMode::vdw);
    EXPECT_FLOAT_EQ(r.radii.tolerance, 0.25f);
    EXPECT_FLOAT_EQ(r.anchor.angle_rate, 0.03f);
}

TEST(Preset, MissingKeysKeepTheBase) {
    const SolverSettings r = preset_from_json(R"({"leeway_angle": 10})");
    EXPECT_FLOAT_EQ(r.leeway_angle, 10.0f);
    EXPECT_FLOAT_EQ(r.contact_distance, SolverSettings{}.contact_distance);
}

TEST(Preset, UnknownKeysBadTypesAndRangesAreErrors) {
    EXPECT_THROW(preset_from_json(R"({"leeway_angel": 10})"), std::runtime_error);
    EXPECT_THROW(preset_from_json(R"({"thesis": {"k_force": 11}})"), std::runtime_error);
    EXPECT_THROW(preset_from_json(R"({"thesis": {"k_torque": 0.5}})"), std::runtime_error);
    EXPECT_THROW(preset_from_json(R"({"contact_distance": "two"})"), std::runtime_error);
    EXPECT_THROW(preset_from_json(R"({"max_iterations": -3})"), std::runtime_error);
    EXPECT_THROW(preset_from_json(R"({"force_model": "magic"})"), std::runtime_error);
    EXPECT_THROW(preset_from_json("[1, 2]"), std::runtime_error);
    EXPECT_THROW(preset_from_json("{ not json"), std::runtime_error);
    EXPECT_THROW(preset_from_json(R"({"cell_size": 1.0})"), std::runtime_error); // < contact
    // Integers that do not fit their field are refused, not wrapped.
    EXPECT_THROW(preset_from_json(R"({"max_iterations": 4294967296})"), std::runtime_error);
    EXPECT_THROW(preset_from_json(R"({"overlap": {"trials": 4294967297}})"), std::runtime_error);
    EXPECT_THROW(preset_from_json(R"({"threads": 4294967297})"), std::runtime_error);
    EXPECT_THROW(preset_from_json(R"({"seed": 1.5})"), std::runtime_error);
    EXPECT_THROW(preset_from_json(R"({"radii": {"mode": "big"}})"), std::runtime_error);
    EXPECT_THROW(preset_from_json(R"({"radii": {"scale": 0}})"), std::runtime_error);
    EXPECT_THROW(preset_from_json(R"({"radii": {"radius": 1}})"), std::runtime_error);
    EXPECT_THROW(preset_from_json(R"({"anchor": {"rate": 2}})"), std::runtime_error);
}

} // namespace
} // namespace declash::test
