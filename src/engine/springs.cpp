// Leaflet springs. Sign convention (checked by tests/test_springs.cpp): a rotation vector w
// turns a world vector v by |w| about w/|w| (right hand), so the axis that turns the current up
// axis toward the target is cross(current, target). The thesis prints cross(target, current);
// with this integrator that would turn molecules away from their target.
#include "declash/engine/springs.hpp"

#include <algorithm>
#include <cmath>

#include <glm/geometric.hpp>

namespace declash {

namespace {
constexpr float degrees_per_radian = 57.29577951308232f;

} // namespace

LeafletError leaflet_error(const Molecule& m, const MoleculeType& type, Vec3 centre, Vec3 plane_normal) {
    LeafletError e;
    if (m.leaflet == Leaflet::none) return e;
    const Vec3 p = m.position - centre;
    if (plane_normal != Vec3(0.0f)) {
        e.radial = glm::dot(p, plane_normal) - m.target_radius;
        e.radial_dir = plane_normal;
    } else {
        const float dist = glm::length(p);
        e.radial = dist - m.target_radius;
        e.radial_dir = dist > 1e-6f ? p / dist : Vec3(0, 0, 1);
    }
    const Vec3 target = e.radial_dir * leaflet_sign(m.leaflet);
    const Vec3 current = glm::normalize(m.orientation * type.up);
    const float cosine = std::clamp(glm::dot(current, target), -1.0f, 1.0f);
    e.angle = std::acos(cosine);
    const Vec3 axis = glm::cross(current, target);
    const float len = glm::length(axis);
    e.axis = len > 1e-7f ? axis / len : any_perpendicular(current);
    return e;
}

bool within_leeway(const Molecule& m, const LeafletError& e, const SolverSettings& s) {
    if (m.leaflet == Leaflet::none) return true;
    return std::fabs(e.radial) <= s.leeway_position &&
           e.angle * degrees_per_radian <= s.leeway_angle;
}

SpringResult thesis_spring(const Molecule& m, const LeafletError& e, Vec3 centre,
                           const SolverSettings& s) {
    SpringResult r;
    if (m.leaflet == Leaflet::none) return r;
    const Vec3 p = m.position - centre;
    if (e.radial > s.leeway_position) r.force = -p * s.thesis.k_spring;
    else if (e.radial < -s.leeway_position) r.force = p * s.thesis.k_spring;
    if (e.angle * degrees_per_radian > s.leeway_angle)
        r.torque = e.axis * (e.angle * s.thesis.k_spring_torque);
    return r;
}

SpringResult overlap_spring(const Molecule& m, const LeafletError& e, const SolverSettings& s) {
    SpringResult r;
    if (m.leaflet == Leaflet::none) return r;
    if (std::fabs(e.radial) > s.leeway_position)
        r.force = -e.radial_dir * (e.radial * s.overlap.spring_rate);
    if (e.angle * degrees_per_radian > s.leeway_angle)
        r.torque = e.axis * (e.angle * s.overlap.spring_angle_rate);
    return r;
}

// ---- Anchor springs --------------------------------------------------------------------------

AnchorError anchor_error(const Molecule& m, const Anchor& anchor) {
    AnchorError e;
    e.offset = m.position - anchor.position;
    e.distance = glm::length(e.offset);
    // World-frame rotation that takes the current orientation to the anchor's (shortest way).
    Quat q = anchor.orientation * glm::conjugate(m.orientation);
    if (q.w < 0.0f) q = -q;
    const Vec3 v(q.x, q.y, q.z);
    const float s = glm::length(v);
    e.angle = 2.0f * std::atan2(s, q.w);
    e.axis = s > 1e-9f ? v / s : Vec3(1, 0, 0);
    return e;
}

SpringResult anchor_spring(const Molecule& m, const Anchor& anchor, const SolverSettings& s) {
    SpringResult r;
    const AnchorError e = anchor_error(m, anchor);
    if (e.distance > s.leeway_position)
        r.force = -e.offset * ((e.distance - s.leeway_position) / e.distance * s.anchor.rate);
    const float leeway = s.leeway_angle / degrees_per_radian;
    if (e.angle > leeway) r.torque = e.axis * ((e.angle - leeway) * s.anchor.angle_rate);
    return r;
}

} // namespace declash
