#include "declash/engine/scene.hpp"
#include "declash/engine/random.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>

#include <glm/geometric.hpp>

namespace declash {

size_t Scene::atom_count() const {
    size_t n = 0;
    for (const Molecule& m : molecules) n += types[m.type].atoms.size();
    return n;
}

Vec3 any_perpendicular(Vec3 v) {
    const Vec3 other = std::fabs(v.x) < 0.9f ? Vec3(1, 0, 0) : Vec3(0, 1, 0);
    return glm::normalize(glm::cross(v, other));
}

Quat rotation_between(Vec3 from, Vec3 to) {
    const float c = glm::dot(from, to);
    if (c < -0.999999f) return glm::angleAxis(float(pi), any_perpendicular(from));
    const Vec3 axis = glm::cross(from, to);
    return glm::normalize(Quat(1.0f + c, axis.x, axis.y, axis.z));
}

Quat uniform_rotation(Random& rng) {
    const double u1 = rng.uniform(), u2 = 2 * pi * rng.uniform(), u3 = 2 * pi * rng.uniform();
    const double a = std::sqrt(1 - u1), b = std::sqrt(u1);
    return glm::normalize(Quat(float(b * std::cos(u3)), float(a * std::sin(u2)), float(a * std::cos(u2)),
                               float(b * std::sin(u3))));
}

namespace {
// Spreads the low 21 bits of v so that two zero bits separate each.
uint64_t spread_bits(uint64_t v) {
    v &= 0x1fffff;
    v = (v | v << 32) & 0x1f00000000ffffull;
    v = (v | v << 16) & 0x1f0000ff0000ffull;
    v = (v | v << 8) & 0x100f00f00f00f00full;
    v = (v | v << 4) & 0x10c30c30c30c30c3ull;
    v = (v | v << 2) & 0x1249249249249249ull;
    return v;
}
} // namespace

void sort_molecules_spatially(Scene& scene) {
    if (!scene.anchors.empty() || !scene.fixed.empty())
        throw std::invalid_argument("sort_molecules_spatially: the scene has per-molecule anchors or fixed flags");
    const size_t n = scene.molecules.size();
    if (n < 2) return;
    Vec3 lo = scene.molecules[0].position, hi = lo;
    for (const Molecule& m : scene.molecules) {
        lo = glm::min(lo, m.position);
        hi = glm::max(hi, m.position);
    }
    const float extent = std::max({hi.x - lo.x, hi.y - lo.y, hi.z - lo.z, 1e-3f});
    const float scale = float((1u << 21) - 1) / extent;
    std::vector<std::pair<uint64_t, uint32_t>> keys(n);
    for (size_t i = 0; i < n; ++i) {
        const Vec3 q = (scene.molecules[i].position - lo) * scale;
        keys[i] = {spread_bits(uint64_t(q.x)) | spread_bits(uint64_t(q.y)) << 1 |
                       spread_bits(uint64_t(q.z)) << 2,
                   uint32_t(i)};
    }
    std::sort(keys.begin(), keys.end());
    std::vector<Molecule> sorted(n);
    for (size_t i = 0; i < n; ++i) sorted[i] = scene.molecules[keys[i].second];
    scene.molecules = std::move(sorted);
}

std::vector<uint32_t> atom_offsets(const Scene& scene) {
    std::vector<uint32_t> offsets(scene.molecules.size() + 1, 0);
    uint64_t total = 0;
    for (size_t m = 0; m < scene.molecules.size(); ++m) {
        total += scene.types[scene.molecules[m].type].atoms.size();
        // Atom indices are 32-bit; keep headroom for the grid's vector loop.
        if (total >= (uint64_t(1) << 32) - 64)
            throw std::invalid_argument("more than 4 billion atoms: too many for 32-bit indices");
        offsets[m + 1] = uint32_t(total);
    }
    return offsets;
}

void world_coordinates(const Scene& scene, std::vector<float>& x, std::vector<float>& y,
                       std::vector<float>& z) {
    x.clear(); y.clear(); z.clear();
    for (const Molecule& m : scene.molecules) {
        const glm::mat3 r = glm::mat3_cast(m.orientation);
        for (const BodyAtom& a : scene.types[m.type].atoms) {
            const Vec3 w = world_point(r, m.position, a.position);
            x.push_back(w.x); y.push_back(w.y); z.push_back(w.z);
        }
    }
}

} // namespace declash
