// Assemblies: rigid-body grouping of a structure's atoms and their per-element radii.
#include "declash/builders/assembly.hpp"

#include "declash/engine/enum_names.hpp"

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <map>
#include <stdexcept>

#include <glm/geometric.hpp>
#include <glm/gtc/quaternion.hpp>

namespace declash {

namespace {
constexpr EnumNames<RigidUnit, 2> rigid_unit_names = {{RigidUnit::residue, "residue"},
                                                      {RigidUnit::chain, "chain"}};
} // namespace

const char* to_string(RigidUnit unit) { return enum_name(rigid_unit_names, unit); }
bool parse_rigid_unit(const std::string& text, RigidUnit& out) {
    return parse_enum_name(rigid_unit_names, text, out);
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

// ---- selections, scenes of rigid bodies, motions ----------------------------------------------

namespace declash {

namespace {
[[noreturn]] void fail(const std::string& message) { throw std::runtime_error(message); }

// Leading integer of a sequence id ("12", "12B", "-3") and whether it has one.
bool seq_number(const std::string& seqid, long& out) {
    char* end = nullptr;
    out = std::strtol(seqid.c_str(), &end, 10);
    return end != seqid.c_str();
}

std::string trim(const std::string& s) {
    const size_t a = s.find_first_not_of(" \t");
    if (a == std::string::npos) return {};
    return s.substr(a, s.find_last_not_of(" \t") - a + 1);
}
} // namespace

std::vector<uint8_t> select_residues(const std::vector<ResidueLabel>& residues,
                                     const std::string& selection) {
    std::vector<uint8_t> flag(residues.size(), 0);
    size_t start = 0;
    while (start <= selection.size()) {
        size_t comma = selection.find(',', start);
        if (comma == std::string::npos) comma = selection.size();
        const std::string item = trim(selection.substr(start, comma - start));
        start = comma + 1;
        if (item.empty()) fail("--fixed: empty item in '" + selection + "'");
        const size_t slash = item.find('/');
        const std::string chain = item.substr(0, slash);
        if (chain.empty()) fail("--fixed: item '" + item + "' names no chain (write CHAIN or CHAIN/NUMBER)");
        std::string from, to;
        bool range = false;
        if (slash != std::string::npos) {
            const std::string rest = item.substr(slash + 1);
            const size_t dash = rest.find('-', 1); // a leading '-' is a negative number
            range = dash != std::string::npos;
            from = range ? rest.substr(0, dash) : rest;
            to = range ? rest.substr(dash + 1) : rest;
            long dummy;
            if (from.empty() || !seq_number(from, dummy) || (range && (to.empty() || !seq_number(to, dummy))))
                fail("--fixed: item '" + item + "' is not CHAIN, CHAIN/NUMBER or CHAIN/FROM-TO");
        }
        long lo = 0, hi = 0;
        if (range) {
            seq_number(from, lo);
            seq_number(to, hi);
            if (hi < lo) fail("--fixed: range '" + item + "' ends before it starts");
        }
        size_t matched = 0;
        for (size_t r = 0; r < residues.size(); ++r) {
            if (residues[r].chain != chain) continue;
            bool hit = slash == std::string::npos;
            if (!hit && range) {
                long n;
                hit = seq_number(residues[r].seqid, n) && n >= lo && n <= hi;
            } else if (!hit) {
                hit = residues[r].seqid == from;
            }
            if (hit) { flag[r] = 1; ++matched; }
        }
        if (matched == 0) fail("--fixed: '" + item + "' matches no residue of the structure");
    }
    return flag;
}

AssemblyScene build_assembly_scene(const AtomTable& table, const double* x, const double* y,
                                   const double* z, RigidUnit unit,
                                   const std::vector<uint8_t>& fixed_residues) {
    AssemblyScene a;
    const size_t n = table.x.size();
    a.body_of_residue = residue_bodies(table.residues, unit);
    uint32_t bodies = 0;
    for (uint32_t b : a.body_of_residue) bodies = std::max(bodies, b + 1);
    a.body_of_atom.resize(n);
    for (size_t i = 0; i < n; ++i) a.body_of_atom[i] = a.body_of_residue[table.residue[i]];
    // Bounding-box centre as the origin of the solver's coordinates.
    double lo[3] = {x[0], y[0], z[0]}, hi[3] = {x[0], y[0], z[0]};
    for (size_t i = 0; i < n; ++i) {
        const double p[3] = {x[i], y[i], z[i]};
        for (int k = 0; k < 3; ++k) { lo[k] = std::min(lo[k], p[k]); hi[k] = std::max(hi[k], p[k]); }
    }
    for (int k = 0; k < 3; ++k) a.origin[k] = 0.5 * (lo[k] + hi[k]);
    a.centroid.assign(3 * size_t(bodies), 0.0);
    a.atoms.assign(bodies, 0);
    a.first_residue.assign(bodies, UINT32_MAX);
    a.last_residue.assign(bodies, 0);
    for (size_t i = 0; i < n; ++i) {
        const uint32_t b = a.body_of_atom[i];
        a.centroid[3 * b] += x[i];
        a.centroid[3 * b + 1] += y[i];
        a.centroid[3 * b + 2] += z[i];
        ++a.atoms[b];
    }
    for (uint32_t r = 0; r < a.body_of_residue.size(); ++r) {
        const uint32_t b = a.body_of_residue[r];
        a.first_residue[b] = std::min(a.first_residue[b], r);
        a.last_residue[b] = std::max(a.last_residue[b], r);
    }
    a.fixed.assign(bodies, 0);
    if (!fixed_residues.empty())
        for (size_t r = 0; r < fixed_residues.size(); ++r)
            if (fixed_residues[r]) a.fixed[a.body_of_residue[r]] = 1;
    Scene& scene = a.scene;
    scene.types.resize(bodies);
    for (uint32_t b = 0; b < bodies; ++b) {
        if (a.atoms[b] == 0) fail("a rigid body without atoms (residue " + table.residues[a.first_residue[b]].name + ")");
        for (int k = 0; k < 3; ++k) a.centroid[3 * b + k] /= double(a.atoms[b]);
        const ResidueLabel& first = table.residues[a.first_residue[b]];
        scene.types[b].name = first.name;
        scene.types[b].source = first.chain + "/" + first.seqid;
    }
    for (size_t i = 0; i < n; ++i) {
        const uint32_t b = a.body_of_atom[i];
        MoleculeType& t = scene.types[b];
        BodyAtom atom;
        atom.position = Vec3(float(x[i] - a.centroid[3 * b]), float(y[i] - a.centroid[3 * b + 1]),
                             float(z[i] - a.centroid[3 * b + 2]));
        atom.name = table.atom_name[i];
        atom.element = table.element[i];
        t.bounding_radius = std::max(t.bounding_radius, glm::length(atom.position));
        t.atoms.push_back(std::move(atom));
    }
    scene.molecules.resize(bodies);
    scene.anchors.resize(bodies);
    for (uint32_t b = 0; b < bodies; ++b) {
        Molecule& m = scene.molecules[b];
        m.type = b;
        m.position = Vec3(float(a.centroid[3 * b] - a.origin[0]), float(a.centroid[3 * b + 1] - a.origin[1]),
                          float(a.centroid[3 * b + 2] - a.origin[2]));
        scene.anchors[b] = {m.position, m.orientation};
    }
    scene.fixed = a.fixed;
    return a;
}

std::vector<RigidMotion> body_motions(const AssemblyScene& a) {
    const size_t bodies = a.scene.molecules.size();
    std::vector<RigidMotion> motions(bodies);
    for (size_t b = 0; b < bodies; ++b) {
        const Molecule& m = a.scene.molecules[b];
        const Anchor& anchor = a.scene.anchors[b];
        RigidMotion& mo = motions[b];
        if (a.fixed[b] || (m.position == anchor.position && m.orientation == anchor.orientation))
            continue;
        mo.identity = false;
        // Rotation relative to the anchor (the identity for these scenes), in double.
        const glm::dquat q = glm::normalize(glm::dquat(m.orientation) *
                                            glm::conjugate(glm::dquat(anchor.orientation)));
        const glm::dmat3 r = glm::mat3_cast(q); // column-major: r[column][row]
        for (int i = 0; i < 3; ++i)
            for (int j = 0; j < 3; ++j) mo.rotation[i][j] = r[j][i];
        for (int k = 0; k < 3; ++k) {
            mo.from[k] = a.centroid[3 * b + k];
            mo.to[k] = a.centroid[3 * b + k] + (double(m.position[k]) - double(anchor.position[k]));
        }
    }
    return motions;
}

void shifted_coordinates(const AssemblyScene& a, const std::vector<double>& x,
                         const std::vector<double>& y, const std::vector<double>& z,
                         std::vector<float>& fx, std::vector<float>& fy, std::vector<float>& fz) {
    fx.resize(x.size());
    fy.resize(x.size());
    fz.resize(x.size());
    for (size_t i = 0; i < x.size(); ++i) {
        fx[i] = float(x[i] - a.origin[0]);
        fy[i] = float(y[i] - a.origin[1]);
        fz[i] = float(z[i] - a.origin[2]);
    }
}

} // namespace declash
