// Constraint measures. penalty() follows Packmol's per-atom penalties term for term (its
// comprest.f90; scale = 1, scale2 = 0.01), including their quirks (the outside-box penalty picks
// the face by comparing with half the edge length; the outside-ellipsoid term has no scale2),
// because Packmol's success test is defined on them. correction() is declash's own: the
// shortest move into the allowed region (radial for spheres and ellipsoids), `margin` deep.
// Surfaces (not Packmol's shape: Packmol.jl's) take the squared distance beyond the offset level
// as their penalty, like the box's; both measures first ask the mesh's grid for a range of the
// signed distance and skip the exact query when the range alone decides (most atoms).
#include "declash/engine/constraints.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>
#include <glm/geometric.hpp>

#include "declash/engine/surface_mesh.hpp"

namespace declash {

namespace {
constexpr double scale = 1.0, scale2 = 0.01;

double sq(double v) { return v * v; }

// Packmol's outside-box penalty: the sum of the distances to the chosen faces while inside.
double outside_box_penalty(const double x[3], const double lo[3], const double hi[3]) {
    for (int k = 0; k < 3; ++k)
        if (!(x[k] > lo[k] && x[k] < hi[k])) return 0.0;
    double f = 0.0;
    for (int k = 0; k < 3; ++k) {
        const double half = (hi[k] - lo[k]) / 2;
        f += x[k] <= half ? x[k] - lo[k] : hi[k] - x[k];
    }
    return scale * f;
}

// A cell constraint's fractional coordinates of x and the widths between its opposite faces
// (p as in constraints.hpp: origin, then ax bx by cx cy cz).
void cell_fractional(const double* p, const double x[3], double s[3]) {
    s[2] = (x[2] - p[2]) / p[8];
    s[1] = (x[1] - p[1] - s[2] * p[7]) / p[5];
    s[0] = (x[0] - p[0] - s[1] * p[4] - s[2] * p[6]) / p[3];
}
void cell_widths(const double* p, double w[3]) {
    const double a[3] = {p[3], 0, 0}, b[3] = {p[4], p[5], 0}, c[3] = {p[6], p[7], p[8]};
    const double* v[3] = {a, b, c};
    const double volume = p[3] * p[5] * p[8];
    for (int k = 0; k < 3; ++k) {
        const double* u = v[(k + 1) % 3];
        const double* t = v[(k + 2) % 3];
        const double x = u[1] * t[2] - u[2] * t[1], y = u[2] * t[0] - u[0] * t[2], z = u[0] * t[1] - u[1] * t[0];
        w[k] = volume / std::sqrt(x * x + y * y + z * z);
    }
}

Vec3 unit_or_x(Vec3 v) {
    const float l = glm::length(v);
    return l > 1e-12f ? v / l : Vec3(1, 0, 0);
}
} // namespace

double Constraint::penalty(const double x[3]) const {
    switch (shape) {
    case ConstraintShape::box:
    case ConstraintShape::cube: {
        double lo[3], hi[3];
        for (int k = 0; k < 3; ++k) {
            lo[k] = p[k];
            hi[k] = shape == ConstraintShape::box ? p[3 + k] : p[k] + p[3];
        }
        if (outside) return outside_box_penalty(x, lo, hi);
        double f = 0.0;
        for (int k = 0; k < 3; ++k) f += sq(std::min(x[k] - lo[k], 0.0)) + sq(std::max(x[k] - hi[k], 0.0));
        return scale * f;
    }
    case ConstraintShape::sphere: {
        const double w = sq(x[0] - p[0]) + sq(x[1] - p[1]) + sq(x[2] - p[2]) - sq(p[3]);
        const double a = outside ? std::min(w, 0.0) : std::max(w, 0.0);
        return scale2 * a * a;
    }
    case ConstraintShape::ellipsoid: {
        const double w = sq(x[0] - p[0]) / sq(p[3]) + sq(x[1] - p[1]) / sq(p[4]) +
                         sq(x[2] - p[2]) / sq(p[5]) - sq(p[6]);
        return outside ? sq(std::min(w, 0.0)) : scale2 * sq(std::max(w, 0.0));
    }
    case ConstraintShape::cylinder: {
        const double a[3] = {x[0] - p[0], x[1] - p[1], x[2] - p[2]};
        const double w = p[3] * a[0] + p[4] * a[1] + p[5] * a[2]; // p[3..5] is a unit vector
        const double d = sq(a[0] - p[3] * w) + sq(a[1] - p[4] * w) + sq(a[2] - p[5] * w);
        if (outside)
            return scale2 * sq(std::min(-w, 0.0)) * sq(std::min(w - p[7], 0.0)) *
                   sq(std::min(d - sq(p[6]), 0.0));
        return scale2 * (sq(std::max(-w, 0.0)) + sq(std::max(w - p[7], 0.0)) +
                         sq(std::max(d - sq(p[6]), 0.0)));
    }
    case ConstraintShape::plane: {
        const double w = p[0] * x[0] + p[1] * x[1] + p[2] * x[2] - p[3];
        return scale * sq(outside ? std::max(w, 0.0) : std::min(w, 0.0));
    }
    case ConstraintShape::cell: {
        // The inside-box penalty's analogue: the squared distance beyond each pair of faces.
        double s[3], w[3];
        cell_fractional(p, x, s);
        cell_widths(p, w);
        double f = 0.0;
        for (int k = 0; k < 3; ++k) f += sq(w[k] * (std::min(s[k], 0.0) + std::max(s[k] - 1.0, 0.0)));
        return scale * f;
    }
    case ConstraintShape::surface: {
        if (!surface) return 0.0;
        double lo, hi;
        surface->distance_range(x, lo, hi);
        if (outside ? lo >= p[0] : hi <= p[0]) return 0.0;
        const double h = surface->signed_distance(x) - p[0];
        return scale * sq(outside ? std::min(h, 0.0) : std::max(h, 0.0));
    }
    }
    return 0.0;
}

Vec3 Constraint::correction(Vec3 x, float m) const {
    const Vec3 zero(0.0f);
    switch (shape) {
    case ConstraintShape::box:
    case ConstraintShape::cube: {
        Vec3 lo, hi;
        for (int k = 0; k < 3; ++k) {
            lo[k] = float(p[k]);
            hi[k] = float(shape == ConstraintShape::box ? p[3 + k] : p[k] + p[3]);
        }
        if (!outside) {
            Vec3 target = x;
            for (int k = 0; k < 3; ++k) {
                const float a = lo[k] + m, b = hi[k] - m;
                target[k] = a <= b ? std::clamp(x[k], a, b) : 0.5f * (lo[k] + hi[k]);
            }
            return target - x;
        }
        // Outside: leave through the nearest face when within `m` of the box.
        float best = 1e30f;
        Vec3 move = zero;
        for (int k = 0; k < 3; ++k) {
            if (!(x[k] > lo[k] - m && x[k] < hi[k] + m)) return zero;
        }
        for (int k = 0; k < 3; ++k) {
            const float down = x[k] - (lo[k] - m), up = (hi[k] + m) - x[k];
            if (down < best) { best = down; move = zero; move[k] = -down; }
            if (up < best) { best = up; move = zero; move[k] = up; }
        }
        return move;
    }
    case ConstraintShape::sphere: {
        const Vec3 c{float(p[0]), float(p[1]), float(p[2])};
        const float r = float(p[3]);
        const Vec3 d = x - c;
        const float l = glm::length(d);
        if (!outside) {
            const float target = std::max(0.0f, r - m);
            return l > target ? c + unit_or_x(d) * target - x : zero;
        }
        const float target = r + m;
        return l < target ? c + unit_or_x(d) * target - x : zero;
    }
    case ConstraintShape::ellipsoid: {
        // Radial in the ellipsoid's scaled frame: s = |(x - c) / axes|, the region is s <= d.
        const Vec3 c{float(p[0]), float(p[1]), float(p[2])};
        const Vec3 axes{float(p[3]), float(p[4]), float(p[5])};
        const float dd = float(p[6]);
        const Vec3 u = (x - c) / axes;
        const float s = glm::length(u);
        const float depth = m / std::max(1e-6f, std::min({axes.x, axes.y, axes.z}));
        if (!outside) {
            const float target = std::max(0.0f, dd - depth);
            return s > target ? c + unit_or_x(u) * target * axes - x : zero;
        }
        const float target = dd + depth;
        return s < target ? c + unit_or_x(u) * target * axes - x : zero;
    }
    case ConstraintShape::cylinder: {
        const Vec3 a{float(p[0]), float(p[1]), float(p[2])};
        const Vec3 v{float(p[3]), float(p[4]), float(p[5])};
        const float radius = float(p[6]), length = float(p[7]);
        const Vec3 rel = x - a;
        const float w = glm::dot(v, rel);
        const Vec3 radial = rel - v * w;
        const float rl = glm::length(radial);
        if (!outside) {
            Vec3 move = zero;
            const float w0 = m, w1 = length - m;
            const float wt = w0 <= w1 ? std::clamp(w, w0, w1) : 0.5f * length;
            move += v * (wt - w);
            const float rt = std::max(0.0f, radius - m);
            if (rl > rt) move += unit_or_x(radial) * (rt - rl);
            return move;
        }
        if (w < -m || w > length + m || rl > radius + m) return zero;
        const float down = w + m, up = length + m - w, out = radius + m - rl;
        if (down <= up && down <= out) return -v * down;
        if (up <= out) return v * up;
        return unit_or_x(radial) * out;
    }
    case ConstraintShape::plane: {
        const Vec3 n{float(p[0]), float(p[1]), float(p[2])};
        const float nl = glm::length(n);
        if (!(nl > 0.0f)) return zero;
        const float s = (glm::dot(n, x) - float(p[3])) / nl; // signed distance
        if (!outside) return s < m ? n / nl * (m - s) : zero;
        return s > -m ? -n / nl * (s + m) : zero;
    }
    case ConstraintShape::cell: {
        // Along the cell's vectors to the clamped fractional point, `m` deep from each face: not
        // the shortest move in a skewed cell, but exact in one step and zero when x is that deep.
        const double xd[3] = {x.x, x.y, x.z};
        double s[3], w[3], t[3];
        cell_fractional(p, xd, s);
        cell_widths(p, w);
        bool inside = true;
        for (int k = 0; k < 3; ++k) {
            const double a = double(m) / w[k], b = 1.0 - a;
            t[k] = a <= b ? std::clamp(s[k], a, b) : 0.5;
            inside = inside && t[k] == s[k];
        }
        if (inside) return zero;
        const double d[3] = {t[0] - s[0], t[1] - s[1], t[2] - s[2]};
        return Vec3(float(d[0] * p[3] + d[1] * p[4] + d[2] * p[6]), float(d[1] * p[5] + d[2] * p[7]),
                    float(d[2] * p[8]));
    }
    case ConstraintShape::surface: {
        // Along the direction of steepest change of the signed distance h (through the nearest
        // point of the mesh) to the level offset -+ m: exact in one step where that direction
        // does not change on the way (everywhere short of the surface's medial axis).
        if (!surface) return zero;
        const double xd[3] = {x.x, x.y, x.z};
        const double target = outside ? p[0] + m : p[0] - m;
        double lo, hi;
        surface->distance_range(xd, lo, hi);
        if (outside ? lo >= target : hi <= target) return zero;
        double direction[3];
        const double h = surface->signed_distance(xd, nullptr, direction);
        if (outside ? h >= target : h <= target) return zero;
        const double along = target - h;
        return Vec3(float(direction[0] * along), float(direction[1] * along), float(direction[2] * along));
    }
    }
    return zero;
}

bool Constraint::bounds(Vec3& lo, Vec3& hi) const {
    if (outside) return false;
    switch (shape) {
    case ConstraintShape::box:
        lo = Vec3(float(p[0]), float(p[1]), float(p[2]));
        hi = Vec3(float(p[3]), float(p[4]), float(p[5]));
        return true;
    case ConstraintShape::cube:
        lo = Vec3(float(p[0]), float(p[1]), float(p[2]));
        hi = lo + Vec3(float(p[3]));
        return true;
    case ConstraintShape::sphere:
        lo = Vec3(float(p[0] - p[3]), float(p[1] - p[3]), float(p[2] - p[3]));
        hi = Vec3(float(p[0] + p[3]), float(p[1] + p[3]), float(p[2] + p[3]));
        return true;
    case ConstraintShape::ellipsoid:
        for (int k = 0; k < 3; ++k) {
            lo[k] = float(p[k] - std::abs(p[3 + k] * p[6]));
            hi[k] = float(p[k] + std::abs(p[3 + k] * p[6]));
        }
        return true;
    case ConstraintShape::cylinder:
        for (int k = 0; k < 3; ++k) {
            const double e0 = p[k], e1 = p[k] + p[3 + k] * p[7];
            // The disc of radius r around the axis extends r * sqrt(1 - v_k^2) along axis k.
            const double r = p[6] * std::sqrt(std::max(0.0, 1.0 - p[3 + k] * p[3 + k]));
            lo[k] = float(std::min(e0, e1) - r);
            hi[k] = float(std::max(e0, e1) + r);
        }
        return true;
    case ConstraintShape::plane:
        return false;
    case ConstraintShape::cell:
        lo = hi = Vec3(float(p[0]), float(p[1]), float(p[2]));
        for (int corner = 1; corner < 8; ++corner) {
            const double f[3] = {double(corner & 1), double((corner >> 1) & 1), double((corner >> 2) & 1)};
            const Vec3 q(float(p[0] + f[0] * p[3] + f[1] * p[4] + f[2] * p[6]),
                         float(p[1] + f[1] * p[5] + f[2] * p[7]), float(p[2] + f[2] * p[8]));
            lo = glm::min(lo, q);
            hi = glm::max(hi, q);
        }
        return true;
    case ConstraintShape::surface: {
        // h <= offset is within |offset| of the vertices' box: outside it when offset > 0 (h is at
        // most the distance to the box), inside it when offset < 0 (a point deeper than d lies
        // farther than d from each face of the box, which the surface touches).
        if (!surface) return false;
        const glm::dvec3 a = surface->box_lo() - glm::dvec3(p[0]), b = surface->box_hi() + glm::dvec3(p[0]);
        lo = Vec3(float(a.x), float(a.y), float(a.z));
        hi = Vec3(float(b.x), float(b.y), float(b.z));
        return true;
    }
    }
    return false;
}

double Constraint::volume() const {
    if (outside) return -1.0;
    switch (shape) {
    case ConstraintShape::box:
        return std::max(0.0, p[3] - p[0]) * std::max(0.0, p[4] - p[1]) * std::max(0.0, p[5] - p[2]);
    case ConstraintShape::cube: return std::pow(std::max(0.0, p[3]), 3);
    case ConstraintShape::sphere: return 4.0 / 3.0 * M_PI * std::pow(p[3], 3);
    case ConstraintShape::ellipsoid:
        return 4.0 / 3.0 * M_PI * std::abs(p[3] * p[4] * p[5]) * std::pow(std::abs(p[6]), 3);
    case ConstraintShape::cylinder: return M_PI * p[6] * p[6] * p[7];
    case ConstraintShape::plane: return -1.0;
    case ConstraintShape::cell: return std::abs(p[3] * p[5] * p[8]);
    case ConstraintShape::surface: return surface && p[0] == 0.0 ? surface->volume() : -1.0;
    }
    return -1.0;
}

std::string Constraint::describe() const {
    static const char* names[] = {"box", "cube", "sphere", "ellipsoid", "cylinder", "plane", "cell", "surface"};
    static const int counts[] = {6, 4, 4, 7, 8, 4, 9, 1};
    const int s = int(shape);
    if (shape == ConstraintShape::surface) // the file as the input names it, then the offset
        return fmt::format("{} surface {}{}", outside ? "outside" : "inside", surface ? surface->name() : "(no mesh)",
                           p[0] != 0.0 ? fmt::format(" {:g}", p[0]) : "");
    std::string text = shape == ConstraintShape::plane ? (outside ? "below plane" : "over plane")
                                                       : std::string(outside ? "outside " : "inside ") + names[s];
    for (int k = 0; k < counts[s]; ++k) text += fmt::format(" {:g}", p[k]);
    return text;
}

Vec3 RuleAxis::world_up(Vec3 position) const {
    if (kind == Kind::normal) return normal;
    const Vec3 d = position - centre;
    const float length = glm::length(d);
    return length > 0.0f ? d / length : Vec3(0.0f, 0.0f, 1.0f);
}

float RuleAxis::alignment(const RuleAxis& other) const {
    if (kind == Kind::none || other.kind != kind) return 0.0f;
    if (kind == Kind::radial) return glm::length(other.centre - centre) <= 1e-3f ? 1.0f : 0.0f;
    const float along = glm::dot(normal, other.normal);
    return std::abs(along) >= 0.9999f ? (along > 0.0f ? 1.0f : -1.0f) : 0.0f;
}

bool RuleAxis::bound(const Constraint& c, double& level) const {
    if (c.shape == ConstraintShape::sphere) {
        level = c.p[3];
        return c.outside;
    }
    // A plane a.x >= d ('over') or a.x <= d, with a = +-|a| n.
    const double length = std::sqrt(c.p[0] * c.p[0] + c.p[1] * c.p[1] + c.p[2] * c.p[2]);
    const double along = (c.p[0] * normal.x + c.p[1] * normal.y + c.p[2] * normal.z) / length;
    level = c.p[3] / length * (along > 0 ? 1 : -1);
    return (c.outside == false) == (along > 0);
}

RuleAxis axis_of(const Constraint& c) {
    RuleAxis axis;
    if (c.shape == ConstraintShape::sphere) {
        axis.kind = RuleAxis::Kind::radial;
        axis.centre = Vec3(float(c.p[0]), float(c.p[1]), float(c.p[2]));
    } else if (c.shape == ConstraintShape::plane) {
        const Vec3 n(float(c.p[0]), float(c.p[1]), float(c.p[2]));
        if (!(glm::length(n) > 0.0f)) return axis;
        axis.kind = RuleAxis::Kind::normal;
        axis.normal = glm::normalize(n);
    }
    return axis;
}

RuleAxis find_rule_axis(const ConstraintSet& set, const std::vector<Vec3>& body, Vec3& body_up) {
    RuleAxis axis;
    Vec3 outward(0.0f), inward(0.0f);
    uint32_t outward_count = 0, inward_count = 0;
    for (const ConstraintSet::Entry& e : set.entries) {
        if (e.atoms.empty()) continue;
        const RuleAxis own = axis_of(e.constraint);
        if (own.kind == RuleAxis::Kind::none) return {};
        if (axis.kind == RuleAxis::Kind::none) axis = own;
        if (axis.alignment(own) == 0.0f) return {};
        double level = 0;
        const bool out = axis.bound(e.constraint, level); // the rule wants its atoms outward
        for (uint32_t a : e.atoms) {
            if (a >= body.size()) return {};
            if (out) { outward += body[a]; ++outward_count; }
            else { inward += body[a]; ++inward_count; }
        }
    }
    if (outward_count == 0 || inward_count == 0) return {};
    const Vec3 d = outward / float(outward_count) - inward / float(inward_count);
    if (!(glm::length(d) >= 1.0f)) return {};
    body_up = glm::normalize(d);
    return axis;
}

} // namespace declash
