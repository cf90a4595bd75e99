#include "declash/scene.hpp"

#include <cmath>

#include <glm/geometric.hpp>

namespace declash {

size_t Scene::atom_count() const {
    size_t n = 0;
    for (const Molecule& m : molecules) n += types[m.type].atoms.size();
    return n;
}

Quat rotation_between(Vec3 from, Vec3 to) {
    const float c = glm::dot(from, to);
    if (c < -0.999999f) {
        const Vec3 other = std::fabs(from.x) < 0.9f ? Vec3(1, 0, 0) : Vec3(0, 1, 0);
        return glm::angleAxis(3.14159265358979f, glm::normalize(glm::cross(from, other)));
    }
    const Vec3 axis = glm::cross(from, to);
    return glm::normalize(Quat(1.0f + c, axis.x, axis.y, axis.z));
}

std::vector<uint32_t> atom_offsets(const Scene& scene) {
    std::vector<uint32_t> offsets(scene.molecules.size() + 1, 0);
    for (size_t m = 0; m < scene.molecules.size(); ++m)
        offsets[m + 1] = offsets[m] + uint32_t(scene.types[scene.molecules[m].type].atoms.size());
    return offsets;
}

} // namespace declash
