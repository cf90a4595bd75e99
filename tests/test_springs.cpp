// Leaflet springs pull a displaced or tilted molecule toward its target, for both models.
#include <cmath>

#include <glm/geometric.hpp>
#include <glm/gtc/quaternion.hpp>

#include "declash/engine/springs.hpp"
#include "test_util.hpp"

namespace declash::test {
namespace {

MoleculeType rod() {
    MoleculeType t;
    t.name = "ROD";
    for (int k = -5; k <= 5; ++k) t.atoms.push_back({Vec3(0, float(k), 0), "C", "C", 1.0f});
    t.up = Vec3(0, 1, 0);
    t.extent_below = t.extent_above = 5;
    t.bounding_radius = 5;
    return t;
}

SolverSettings settings_for(ForceModel model) {
    SolverSettings s;
    s.force_model = model;
    s.leeway_position = 1.0f;
    s.leeway_angle = 5.0f;
    s.thesis.k_spring = 0.01f;
    s.thesis.k_spring_torque = 0.5f;
    return s;
}

float apply_turn(Molecule& m, const MoleculeType& t, Vec3 w) {
    const float a = glm::length(w);
    if (a > 0) m.orientation = glm::normalize(glm::angleAxis(a, w / a) * m.orientation);
    return leaflet_error(m, t, Vec3(0)).angle;
}

SpringResult spring(const Molecule& m, const LeafletError& e, const SolverSettings& s) {
    return s.force_model == ForceModel::thesis ? thesis_spring(m, e, Vec3(0), s)
                                               : overlap_spring(m, e, s);
}

TEST(Springs, PositionSpringPullsTowardTheTargetRadius) {
    const MoleculeType t = rod();
    for (ForceModel model : {ForceModel::thesis, ForceModel::overlap}) {
        const SolverSettings s = settings_for(model);
        for (float offset : {-4.0f, 4.0f}) {
            Molecule m;
            m.leaflet = Leaflet::outer;
            m.target_radius = 50;
            const Vec3 dir = glm::normalize(Vec3(1, 2, -0.5f));
            m.position = dir * (50 + offset);
            m.orientation = rotation_between(t.up, dir);
            const LeafletError e = leaflet_error(m, t, Vec3(0));
            EXPECT_NEAR(e.radial, offset, 1e-4);
            EXPECT_FALSE(within_leeway(m, e, s));
            const SpringResult r = spring(m, e, s);
            const float after = std::fabs(glm::length(m.position + r.force) - 50.0f);
            EXPECT_LT(after, std::fabs(offset)) << to_string(model);
        }
    }
}

TEST(Springs, NoSpringInsideTheLeeway) {
    const MoleculeType t = rod();
    const SolverSettings s = settings_for(ForceModel::overlap);
    Molecule m;
    m.leaflet = Leaflet::inner;
    m.target_radius = 30;
    m.position = Vec3(0, 0, 30.5f);
    m.orientation = rotation_between(t.up, Vec3(0, 0, -1));
    const LeafletError e = leaflet_error(m, t, Vec3(0));
    EXPECT_TRUE(within_leeway(m, e, s));
    const SpringResult r = overlap_spring(m, e, s);
    EXPECT_EQ(glm::length(r.force), 0.0f);
    EXPECT_EQ(glm::length(r.torque), 0.0f);
}

TEST(Springs, TorqueSpringTurnsTheUpAxisTowardTheTarget) {
    const MoleculeType t = rod();
    for (ForceModel model : {ForceModel::thesis, ForceModel::overlap}) {
        const SolverSettings s = settings_for(model);
        for (Leaflet leaflet : {Leaflet::outer, Leaflet::inner}) {
            for (float tilt_deg : {20.0f, 90.0f, 170.0f}) {
                Molecule m;
                m.leaflet = leaflet;
                m.target_radius = 40;
                m.position = Vec3(0, 0, 40);
                const Vec3 target = leaflet == Leaflet::outer ? Vec3(0, 0, 1) : Vec3(0, 0, -1);
                const Quat aligned = rotation_between(t.up, target);
                m.orientation = glm::angleAxis(glm::radians(tilt_deg), Vec3(1, 0, 0)) * aligned;
                const LeafletError e = leaflet_error(m, t, Vec3(0));
                EXPECT_NEAR(glm::degrees(e.angle), tilt_deg, 0.05);
                const SpringResult r = spring(m, e, s);
                const float after = apply_turn(m, t, r.torque);
                EXPECT_LT(after, e.angle - 1e-3f) << to_string(model) << " tilt " << tilt_deg;
            }
        }
    }
}

} // namespace
} // namespace declash::test
