// Assemblies: rigid-body grouping of a structure's atoms and their per-element radii.
#include "declash/assembly.hpp"

#include <map>

namespace declash {

const char* to_string(RigidUnit unit) {
    switch (unit) {
    case RigidUnit::residue: return "residue";
    case RigidUnit::chain: return "chain";
    }
    return "?";
}

bool parse_rigid_unit(const std::string& text, RigidUnit& out) {
    if (text == "residue") { out = RigidUnit::residue; return true; }
    if (text == "chain") { out = RigidUnit::chain; return true; }
    return false;
}

std::vector<uint32_t> residue_bodies(const std::vector<ResidueLabel>& residues, RigidUnit unit) {
    std::vector<uint32_t> body(residues.size());
    std::map<std::string, uint32_t> chain_index;
    for (size_t r = 0; r < residues.size(); ++r) {
        if (unit == RigidUnit::residue) {
            body[r] = uint32_t(r);
        } else {
            const auto [it, added] = chain_index.emplace(residues[r].chain, uint32_t(chain_index.size()));
            body[r] = it->second;
        }
    }
    return body;
}

std::vector<uint32_t> atom_bodies(const AtomTable& table, RigidUnit unit) {
    const std::vector<uint32_t> of_residue = residue_bodies(table.residues, unit);
    std::vector<uint32_t> body(table.residue.size());
    for (size_t i = 0; i < body.size(); ++i) body[i] = of_residue[table.residue[i]];
    return body;
}

std::vector<float> vdw_radii(const std::vector<std::string>& elements, float scale) {
    std::vector<float> r(elements.size());
    std::map<std::string, float> cache; // a few distinct elements, many atoms
    for (size_t i = 0; i < elements.size(); ++i) {
        auto it = cache.find(elements[i]);
        if (it == cache.end()) it = cache.emplace(elements[i], vdw_radius(elements[i])).first;
        r[i] = it->second * scale;
    }
    return r;
}

} // namespace declash
