// Membrane proteins across a vesicle's bilayer (vesicle_protein.hpp says what and why).
#include "declash/builders/vesicle_protein.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <stdexcept>

#include <fmt/format.h>
#include <glm/geometric.hpp>
#include <glm/gtc/quaternion.hpp>
#include <glm/mat3x3.hpp>

#include "declash/builders/pack.hpp"
#include "declash/builders/vesicle.hpp"
#include "declash/engine/random.hpp"

namespace declash {

namespace {

// A request that cannot be built (std::invalid_argument: the Python module's ValueError).
void need(bool ok, const std::string& what) {
    if (!ok) throw std::invalid_argument(what);
}

double median(std::vector<double> v) {
    if (v.empty()) return 0;
    std::nth_element(v.begin(), v.begin() + int64_t(v.size() / 2), v.end());
    return v[v.size() / 2];
}

// The residues of a protein file in atom order: a new one where the chain, number, insertion
// code or name changes; a new chain where the file's chain changes.
TypeResidues residues_of(const PackStructureFile& f) {
    TypeResidues r;
    for (size_t a = 0; a < f.x.size(); ++a) {
        const bool first = a == 0;
        const bool chain = first || f.chains[a] != f.chains[a - 1];
        if (chain || f.residue_numbers[a] != f.residue_numbers[a - 1] || f.insertion_codes[a] != f.insertion_codes[a - 1] ||
            f.residue_names[a] != f.residue_names[a - 1]) {
            r.first_atom.push_back(uint32_t(a));
            r.name.push_back(f.residue_names[a].empty() ? "UNK" : f.residue_names[a]);
            r.new_chain.push_back(chain ? 1 : 0);
        }
    }
    return r;
}

} // namespace

VesicleProteinPlan plan_vesicle_proteins(const std::vector<std::string>& specs, double radius, double tolerance,
                                         uint64_t seed) {
    VesicleProteinPlan plan;
    plan.radius = radius;
    for (const std::string& s : specs) {
        VesicleProtein p;
        p.spec = parse_membrane_protein(s);
        need(!p.spec.positioned, "--protein " + s + ": @X,Y places a protein in a planar bilayer's box; a vesicle's copies are "
                                 "spread over its sphere (give FILE[:COUNT])");
        p.read = read_membrane_protein(p.spec.path);
        const PackStructureFile& f = p.read.file;
        need(p.read.lateral_radius <= radius / 2,
             fmt::format("--protein {}: the protein is too wide for the vesicle: {:.1f} Å from its axis, more than half "
                         "the {:.1f} Å mid-plane radius (give a larger --radius or --lipids)",
                         p.spec.path, p.read.lateral_radius, radius));
        const double deepest = -*std::min_element(f.z.begin(), f.z.end());
        need(deepest < radius,
             fmt::format("--protein {}: the protein reaches {:.1f} Å below the mid-plane, past the vesicle's centre "
                         "(mid-plane radius {:.1f} Å)", p.spec.path, deepest, radius));
        p.copies.resize(p.spec.count);
        plan.proteins.push_back(std::move(p));
    }
    // Farthest-point sampling over every copy, in spec order.
    Random rng(seed ^ 0x70726f7465696eull); // a stream of its own ("protein"): the lipids' draws stay as they were
    size_t total = 0;
    for (const VesicleProtein& p : plan.proteins) total += p.copies.size();
    std::vector<Vec3> placed;
    std::vector<double> placed_radius;
    constexpr int candidates = 256;
    for (VesicleProtein& p : plan.proteins) {
        for (VesicleProteinCopy& c : p.copies) {
            Vec3 best(0.0f, 0.0f, 1.0f);
            double best_gap = -1e300;
            for (int k = 0; k < (placed.empty() ? 1 : candidates); ++k) {
                const double r1 = rng.uniform(), r2 = rng.uniform();
                const Vec3 n = sample_sphere_inversion(r1, r2);
                double gap = 1e300;
                for (size_t j = 0; j < placed.size(); ++j)
                    gap = std::min(gap, radius * double(glm::length(n - placed[j])) - p.read.lateral_radius - placed_radius[j]);
                if (gap > best_gap) {
                    best_gap = gap;
                    best = n;
                }
            }
            need(placed.empty() || best_gap >= tolerance,
                 fmt::format("--protein {}: copy {} of {} proteins in all does not fit beside the others on the {:.1f} Å "
                             "mid-plane sphere (give fewer copies or a larger vesicle)", p.spec.path, placed.size() + 1,
                             total, radius));
            c.normal = glm::normalize(best);
            c.spin = float(2 * pi * rng.uniform());
            c.orientation = glm::normalize(rotation_between(Vec3(0, 0, 1), c.normal) * glm::angleAxis(c.spin, Vec3(0, 0, 1)));
            placed.push_back(c.normal);
            placed_radius.push_back(p.read.lateral_radius);
        }
    }
    return plan;
}

VesicleProteinTypes insert_vesicle_proteins(Scene& scene, VesicleProteinPlan& plan, double area_per_lipid,
                                            float atom_radius, double tolerance) {
    const Vec3 centre = scene.centre;
    const double R = plan.radius;
    // Each leaflet's head atoms' median height from the mid-plane: the slabs whose protein atoms
    // make the footprints (as the bilayer's phosphate planes + 4 Å).
    std::vector<double> head_height[2]; // outer, inner
    for (const Molecule& m : scene.molecules) {
        const MoleculeType& t = scene.types[m.type];
        const Vec3 head = world_point(glm::mat3_cast(m.orientation), m.position, t.up * (t.head_height - t.extent_below));
        const double r = double(glm::length(head - centre));
        if (m.leaflet == Leaflet::outer) head_height[0].push_back(r - R);
        if (m.leaflet == Leaflet::inner) head_height[1].push_back(R - r);
    }
    const double upper_top = median(head_height[0]) + 4, lower_bottom = median(head_height[1]) + 4;
    const double disc = footprint_radius(tolerance), grow = 0.5 * std::sqrt(area_per_lipid);

    std::vector<uint8_t> removed(scene.molecules.size(), 0);
    for (VesicleProtein& p : plan.proteins) {
        const PackStructureFile& f = p.read.file;
        // A raster around the protein (its centroid at the middle), wide enough that nothing of
        // the grown footprint wraps.
        const double side = 2 * (p.read.lateral_radius + disc + grow + 4);
        Footprint outer(side, side), inner(side, side);
        paint_protein_footprints(f, p.read.centroid, side / 2, side / 2, 0.0, upper_top, lower_bottom, disc, outer, inner);
        const Footprint grown[2] = {outer.grown(grow), inner.grown(grow)};
        const glm::dvec3 c = p.read.centroid;
        for (VesicleProteinCopy& copy : p.copies) {
            const Vec3 origin = centre + float(R) * copy.normal; // the file's (cx, cy, 0)
            const glm::mat3 rot = glm::mat3_cast(copy.orientation);
            copy.position = origin + rot * Vec3(0.0f, 0.0f, float(c.z));
            const glm::mat3 inverse = glm::transpose(rot);
            for (size_t m = 0; m < scene.molecules.size(); ++m) {
                const Molecule& mol = scene.molecules[m];
                if (removed[m] || mol.leaflet == Leaflet::none) continue;
                if (glm::dot(mol.position - centre, copy.normal) <= 0) continue; // the far side
                const Vec3 local = inverse * (mol.position - origin);
                const double x = double(local.x) + side / 2, y = double(local.y) + side / 2;
                if (x < 0 || y < 0 || x >= side || y >= side) continue;
                if (grown[mol.leaflet == Leaflet::outer ? 0 : 1].covers(x, y)) {
                    removed[m] = 1;
                    ++copy.displaced;
                }
            }
        }
    }
    size_t kept = 0;
    uint64_t left[2] = {0, 0};
    for (size_t m = 0; m < scene.molecules.size(); ++m) {
        if (removed[m]) continue;
        if (scene.molecules[m].leaflet != Leaflet::none) ++left[scene.molecules[m].leaflet == Leaflet::outer ? 0 : 1];
        scene.molecules[kept++] = scene.molecules[m];
    }
    scene.molecules.resize(kept);
    if (left[0] == 0 || left[1] == 0)
        throw std::runtime_error("the proteins displace every lipid of a leaflet: give a larger vesicle or fewer copies");

    // The lipid types pair as the solver pairs them without constraints (the same residue
    // name); the proteins keep their orientation.
    scene.type_constraints.assign(scene.types.size(), ConstraintSet{});
    std::map<std::string, int32_t> group;
    for (size_t t = 0; t < scene.types.size(); ++t)
        scene.type_constraints[t].conformer_group = group.emplace(scene.types[t].name, int32_t(group.size())).first->second;
    VesicleProteinTypes out;
    out.residues.resize(scene.types.size());
    out.bonds.resize(scene.types.size());
    for (const VesicleProtein& p : plan.proteins) {
        const PackStructureFile& f = p.read.file;
        MoleculeType t;
        t.name = f.residue_name.empty() ? "UNK" : f.residue_name;
        t.source = p.spec.path;
        const glm::dvec3 c = p.read.centroid;
        for (size_t a = 0; a < f.x.size(); ++a) {
            BodyAtom b;
            b.position = Vec3(float(f.x[a] - c.x), float(f.y[a] - c.y), float(f.z[a] - c.z));
            b.name = f.names[a];
            b.element = f.elements[a];
            b.radius = atom_radius;
            t.atoms.push_back(b);
        }
        measure_pack_type(t);
        const uint32_t type = uint32_t(scene.types.size());
        scene.types.push_back(std::move(t));
        ConstraintSet set;
        set.fixed_orientation = true;
        scene.type_constraints.push_back(set);
        out.residues.push_back(residues_of(f));
        std::vector<std::pair<uint32_t, uint32_t>> bonds;
        for (size_t a = 0; a < f.conect.size(); ++a)
            for (const uint32_t b : f.conect[a])
                if (b > a && b < f.x.size()) bonds.emplace_back(uint32_t(a), b);
        std::sort(bonds.begin(), bonds.end());
        bonds.erase(std::unique(bonds.begin(), bonds.end()), bonds.end());
        out.bonds.push_back(std::move(bonds));
        for (const VesicleProteinCopy& copy : p.copies) {
            Molecule m;
            m.type = type;
            m.leaflet = Leaflet::none;
            m.position = copy.position;
            m.orientation = copy.orientation;
            scene.molecules.push_back(m);
        }
    }
    return out;
}

} // namespace declash
