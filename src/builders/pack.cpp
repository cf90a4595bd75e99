// The scene of a Packmol input and the solver settings of a pack run (see builders/pack.hpp).
//
// Placement: structures that share the same whole-molecule regions are placed together on one
// jittered cubic lattice over the region's bounding box, spaced so that the region holds about
// as many lattice points as molecules, points near fixed molecules left out. This starts the
// solver far closer to a packing than uniform random centres (which overlap everywhere at liquid
// density). Orientations are uniform random (Shoemake), or drawn inside constrain_rotation's
// bounds with Packmol's own Euler convention (engine/orientation_bounds.hpp), and the solver keeps
// them there. A molecule with rules on some of its atoms (a lipid's head and tail planes or
// spheres) starts in the pose of least penalty of those atoms among a few dozen orientations,
// each moved by its atoms' mean correction (PackPlacementSettings), so it starts near where the
// rules want it. When those rules hold it along an axis (a head rule and a tail rule on one
// sphere centre or one plane normal: ConstraintSet::axis), its group starts as a layer instead:
// upright along the axis with a random spin, on a golden-angle spiral over the sphere or a
// hexagonal lattice over the plane, at the height its rules want; leaflets along one axis start
// at the ends of their spans away from each other (layer_sides). Everything is driven by one
// seeded Random, so the scene does not depend on the thread count.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
#include <limits>
#include <map>
#include <numeric>
#include <tuple>
#include <unordered_set>

#include <fmt/format.h>
#include <glm/geometric.hpp>
#include <glm/gtc/quaternion.hpp>
#include <glm/mat3x3.hpp>

#include "declash/engine/clash_check.hpp"
#include "declash/builders/pack.hpp"
#include "declash/engine/elements.hpp"
#include "declash/engine/random.hpp"
#include "declash/builders/solution.hpp"
#include "declash/builders/torsion_conformers.hpp"
#include "declash/builders/vesicle.hpp"
#include "declash/engine/unit_cell.hpp"

namespace declash {

Quat packmol_fixed_rotation(double a, double b, double g) {
    // Packmol's eulerfixed: columns v1, v2, v3 of the matrix, world = sum_k coor_k * v_k.
    const double c1 = std::cos(a), s1 = std::sin(a), c2 = std::cos(b), s2 = std::sin(b),
                 c3 = std::cos(g), s3 = std::sin(g);
    const glm::dmat3 m(glm::dvec3(c2 * c3, c1 * s3 + c3 * s1 * s2, s1 * s3 - c1 * c3 * s2),
                       glm::dvec3(-c2 * s3, c1 * c3 - s1 * s2 * s3, c1 * s2 * s3 + c3 * s1),
                       glm::dvec3(s2, -c2 * s1, c1 * c2));
    return Quat(glm::normalize(glm::quat_cast(m)));
}

namespace {

// A type whose rules on listed atoms have an axis (find_rule_axis: a lipid's head and tail rules)
// takes it as its up, with its extents measured along it; the set keeps the axis.
void take_rule_axis(MoleculeType& t, ConstraintSet& set) {
    std::vector<Vec3> body;
    body.reserve(t.atoms.size());
    for (const BodyAtom& b : t.atoms) body.push_back(b.position);
    Vec3 up(0.0f);
    set.axis = find_rule_axis(set, body, up);
    if (set.axis.kind != RuleAxis::Kind::none) measure_pack_type(t, up);
}

struct Box {
    Vec3 lo{-std::numeric_limits<float>::max()}, hi{std::numeric_limits<float>::max()};
    bool bounded = false;
    void intersect(Vec3 l, Vec3 h) {
        lo = glm::max(lo, l);
        hi = glm::min(hi, h);
        bounded = true;
    }
    double volume() const {
        const Vec3 d = glm::max(hi - lo, Vec3(0.0f));
        return double(d.x) * d.y * d.z;
    }
};

bool satisfies(const std::vector<const Constraint*>& cs, Vec3 p) {
    for (const Constraint* c : cs)
        if (c->correction(p, 0.0f) != Vec3(0.0f)) return false;
    return true;
}

// Packed cell key for a spatial hash.
uint64_t cell_key(int64_t i, int64_t j, int64_t k) {
    return (uint64_t(i + (1 << 20)) << 42) | (uint64_t(j + (1 << 20)) << 21) | uint64_t(k + (1 << 20));
}

// A lower bound of the volume (Å^3) of the union of balls of radius r around the atoms: voxels
// that lie wholly inside some ball. Molecules whose atoms keep `2 r` from every atom of every
// other molecule have disjoint unions, so the sum of these bounds is volume that must fit.
double union_volume_lower_bound(const MoleculeType& t, double r) {
    Vec3 lo(std::numeric_limits<float>::max()), hi(-std::numeric_limits<float>::max());
    for (const BodyAtom& a : t.atoms) {
        lo = glm::min(lo, a.position);
        hi = glm::max(hi, a.position);
    }
    lo -= Vec3(float(r));
    hi += Vec3(float(r));
    const Vec3 ext = hi - lo;
    double h = r / 8;
    while (double(ext.x / h + 1) * (ext.y / h + 1) * (ext.z / h + 1) > 2e7) h *= 1.25;
    const int64_t n[3] = {int64_t(ext.x / h) + 1, int64_t(ext.y / h) + 1, int64_t(ext.z / h) + 1};
    std::vector<uint8_t> inside(size_t(n[0] * n[1] * n[2]), 0);
    const double reach = r - h * std::sqrt(3.0) / 2; // the voxel centre this close: wholly inside
    if (reach <= 0) return 0.0;
    for (const BodyAtom& a : t.atoms) {
        const Vec3 c = (a.position - lo) / float(h);
        const int64_t rr = int64_t(std::ceil(reach / h)) + 1;
        for (int64_t k = std::max<int64_t>(0, int64_t(c.z) - rr); k < std::min<int64_t>(n[2], int64_t(c.z) + rr + 1); ++k)
            for (int64_t j = std::max<int64_t>(0, int64_t(c.y) - rr); j < std::min<int64_t>(n[1], int64_t(c.y) + rr + 1); ++j)
                for (int64_t i = std::max<int64_t>(0, int64_t(c.x) - rr); i < std::min<int64_t>(n[0], int64_t(c.x) + rr + 1); ++i) {
                    const double dx = (i + 0.5 - c.x) * h, dy = (j + 0.5 - c.y) * h, dz = (k + 0.5 - c.z) * h;
                    if (dx * dx + dy * dy + dz * dz <= reach * reach) inside[size_t(i + n[0] * (j + n[1] * k))] = 1;
                }
    }
    size_t count = 0;
    for (uint8_t v : inside) count += v;
    return double(count) * h * h * h;
}

// An upper bound of the volume the balls of radius r around points of the region can fill:
// the smallest of the regions on every atom, each grown by r (boxes and cylinders by their
// grown bounding box, spheres and ellipsoids by a grown bounding sphere or box).
double grown_region_volume(const std::vector<const Constraint*>& whole, double r) {
    double v = std::numeric_limits<double>::infinity();
    for (const Constraint* c : whole) {
        Vec3 lo, hi;
        if (!c->bounds(lo, hi)) continue;
        const Vec3 e = hi - lo;
        double grown = (e.x + 2 * r) * (e.y + 2 * r) * (e.z + 2 * r);
        if (c->shape == ConstraintShape::sphere) grown = 4.0 / 3.0 * pi * std::pow(c->p[3] + r, 3);
        v = std::min(v, grown);
    }
    return v;
}

// ---- one molecule type per structure ----
// Appends a type and a constraint set per structure to the scene; returns each file's centroid.
std::vector<Vec3> add_types(const PackInput& input, const std::vector<PackStructureFile>& files, PackScene& pack) {
    Scene& scene = pack.scene;
    const double half_tol = input.tolerance / 2;
    const size_t ns = input.structures.size();
    std::vector<Vec3> centroid(ns);
    for (size_t s = 0; s < ns; ++s) {
        const PackStructureFile& f = files[s];
        const PackStructure& st = input.structures[s];
        MoleculeType t;
        t.name = f.residue_name.empty() ? "MOL" : f.residue_name;
        t.source = f.path;
        glm::dvec3 c(0.0);
        for (size_t a = 0; a < f.x.size(); ++a) c += glm::dvec3(f.x[a], f.y[a], f.z[a]);
        c /= double(f.x.size());
        centroid[s] = Vec3(c);
        const float radius = float(st.radius > 0 ? st.radius : half_tol);
        if (st.radius > 0 && std::abs(st.radius - half_tol) > 1e-9) pack.uniform_radius = false;
        for (size_t a = 0; a < f.x.size(); ++a) {
            BodyAtom b;
            b.position = Vec3(glm::dvec3(f.x[a], f.y[a], f.z[a]) - c);
            b.name = f.names[a];
            b.element = f.elements[a];
            b.radius = radius;
            t.atoms.push_back(std::move(b));
        }
        measure_pack_type(t);
        for (size_t c = 0; c < st.constraints.size(); ++c)
            if (st.constraints[c].constraint.shape == ConstraintShape::surface && !st.constraints[c].constraint.surface)
                throw PackInputError(c < st.constraint_lines.size() ? st.constraint_lines[c] : st.line,
                                     "the surface's mesh was not read (load_pack_surfaces, surface_read.hpp)");
        for (const auto& e : st.constraints)
            for (uint32_t a : e.atoms)
                if (a >= f.x.size())
                    throw PackInputError(st.line, fmt::format("'atoms' names atom {}, but '{}' has {} atoms",
                                                              a + 1, st.path, f.x.size()));
        scene.types.push_back(std::move(t));
        ConstraintSet set;
        for (const auto& e : st.constraints) set.entries.push_back(e);
        if (input.periodic && input.cell.triclinic && !st.fixed && st.inside_periodic_box) {
            // A non-orthogonal cell: every free atom inside the cell, as the box below.
            Constraint cell;
            cell.shape = ConstraintShape::cell;
            for (int k = 0; k < 3; ++k) cell.p[k] = input.pbc_lo[k];
            const double (*h)[3] = input.cell.h;
            const double rows[6] = {h[0][0], h[1][0], h[1][1], h[2][0], h[2][1], h[2][2]};
            for (int k = 0; k < 6; ++k) cell.p[3 + k] = rows[k];
            set.entries.push_back({cell, {}});
        } else if (input.periodic && !st.fixed && st.inside_periodic_box) {
            // Packmol adds the periodic box as an inside-box constraint of every free atom.
            Constraint box;
            box.shape = ConstraintShape::box;
            for (int k = 0; k < 3; ++k) {
                box.p[k] = input.pbc_lo[k];
                box.p[3 + k] = input.pbc_hi[k];
            }
            set.entries.push_back({box, {}});
        }
        set.orientation_bounds = pack_orientation_bounds(st);
        take_rule_axis(scene.types.back(), set);
        scene.type_constraints.push_back(std::move(set));
    }
    return centroid;
}

// ---- the torsion conformers of flexible structures ----
// For each structure with rotatable bonds, its library (the file's conformer is the structure's
// own type) as types appended to the scene, each with the structure's constraints and one
// conformer_group, so the solver's pose trials swap among them.
void add_conformer_types(const PackInput& input, const std::vector<PackStructureFile>& files, uint64_t seed, PackScene& pack) {
    Scene& scene = pack.scene;
    const size_t ns = input.structures.size();
    pack.conformer_types.assign(ns, {});
    for (size_t s = 0; s < ns; ++s) {
        const PackStructure& st = input.structures[s];
        if (st.rotatable.empty()) continue;
        const PackStructureFile& f = files[s];
        std::vector<glm::dvec3> atoms(f.x.size());
        for (size_t a = 0; a < atoms.size(); ++a) atoms[a] = glm::dvec3(f.x[a], f.y[a], f.z[a]);
        bool listed = false;
        for (const auto& c : f.conect) listed = listed || !c.empty();
        const bool from_conect = listed && st.bond_distance <= 0;
        const std::vector<AtomBond> bonds = from_conect ? bonds_from_lists(f.conect)
                                                        : bonds_from_distances(atoms, f.elements, st.bond_distance);
        std::vector<AtomBond> rotatable;
        for (const auto& [a, b] : st.rotatable) rotatable.push_back({a, b});
        TorsionLibrarySettings ts;
        ts.conformers = st.conformers;
        ts.seed = seed ^ (0x9e3779b97f4a7c15ull * (s + 1));
        TorsionLibrary lib;
        try {
            lib = build_torsion_library(atoms, f.elements, bonds, rotatable, ts);
        } catch (const std::invalid_argument& e) {
            throw PackInputError(st.rotatable_line, fmt::format("'{}': {}", st.path, e.what()));
        }
        pack.notes.push_back(fmt::format(
            "'{}': {} torsion conformers about {} rotatable bonds ({} bonds from {}; {} turns undone for an internal contact in {} drawn)",
            st.path, lib.conformers.size(), rotatable.size(), bonds.size(),
            from_conect ? "CONECT" : st.bond_distance > 0 ? fmt::format("distances under {:g} Å", st.bond_distance) : "covalent radii",
            lib.rejected, lib.draws));
        if (lib.conformers.size() < 2) continue;
        scene.type_constraints[s].conformer_group = int32_t(s);
        pack.conformer_types[s].push_back(uint32_t(s));
        for (size_t k = 1; k < lib.conformers.size(); ++k) {
            MoleculeType t = scene.types[s];
            glm::dvec3 c(0.0);
            for (const glm::dvec3& p : lib.conformers[k]) c += p;
            c /= double(lib.conformers[k].size());
            for (size_t a = 0; a < t.atoms.size(); ++a) t.atoms[a].position = Vec3(lib.conformers[k][a] - c);
            measure_pack_type(t);
            ConstraintSet set = scene.type_constraints[s];
            take_rule_axis(t, set);
            pack.conformer_types[s].push_back(uint32_t(scene.types.size()));
            scene.types.push_back(std::move(t));
            scene.type_constraints.push_back(std::move(set));
        }
    }
}

// ---- molecules in output order; fixed ones posed ----
// Appends every molecule; returns the world positions of the fixed molecules' atoms.
std::vector<Vec3> add_molecules(const PackInput& input, const std::vector<Vec3>& centroid, PackScene& pack) {
    Scene& scene = pack.scene;
    uint64_t total = 0;
    for (const PackStructure& st : input.structures) total += st.number;
    if (total > 2000000000ull) throw PackInputError(0, "more than 2e9 molecules");
    scene.molecules.reserve(total);
    scene.fixed.reserve(total);
    std::vector<Vec3> fixed_atoms;
    for (size_t s = 0; s < input.structures.size(); ++s) {
        const PackStructure& st = input.structures[s];
        for (uint64_t c = 0; c < st.number; ++c) {
            Molecule m;
            m.type = uint32_t(s);
            if (st.fixed) {
                const double* f = st.fixed_pose;
                m.orientation = packmol_fixed_rotation(f[3], f[4], f[5]);
                const Vec3 xcm{float(f[0]), float(f[1]), float(f[2])};
                // Without `center`, Packmol rotates the file's own coordinates about the origin.
                m.position = st.center ? xcm : xcm + glm::mat3_cast(m.orientation) * centroid[s];
                const glm::mat3 r = glm::mat3_cast(m.orientation);
                for (const BodyAtom& b : scene.types[s].atoms) {
                    const Vec3 w = world_point(r, m.position, b.position);
                    if (input.periodic && input.cell.triclinic) {
                        const double q[3] = {w.x, w.y, w.z};
                        double f[3];
                        to_fractional(input.cell, q, f);
                        for (int k = 0; k < 3; ++k)
                            if (!(f[k] >= -1e-6 && f[k] <= 1.0 + 1e-6))
                                throw PackInputError(st.line, fmt::format(
                                    "the fixed molecule '{}' is outside the periodic cell: an atom at ({:.3f}, {:.3f}, {:.3f}) has the fractional coordinate {:.4f} along {}",
                                    st.path, w.x, w.y, w.z, f[k], "abc"[k]));
                    } else if (input.periodic)
                        for (int k = 0; k < 3; ++k)
                            if (w[k] < input.pbc_lo[k] || w[k] > input.pbc_hi[k])
                                throw PackInputError(st.line, fmt::format(
                                    "the fixed molecule '{}' is outside the periodic box: an atom has {} = {:.3f}, not in [{:g}, {:g}]",
                                    st.path, "xyz"[k], w[k], input.pbc_lo[k], input.pbc_hi[k]));
                    fixed_atoms.push_back(w);
                }
            }
            scene.molecules.push_back(m);
            scene.fixed.push_back(st.fixed ? 1 : 0);
            pack.structure_of.push_back(uint32_t(s));
            pack.copy_of.push_back(uint32_t(c));
        }
    }
    return fixed_atoms;
}

// ---- the region of every free structure, grouped by identical regions ----
// The structures placed here, grouped by the text of their constraints, in the order each
// region first appears.
std::vector<std::vector<size_t>> region_groups(const PackInput& input, const Scene& scene,
                                               const std::vector<std::vector<PackRestartPose>>& start_poses) {
    std::map<std::string, std::vector<size_t>> groups; // region text -> structures
    std::vector<std::string> order;
    for (size_t s = 0; s < input.structures.size(); ++s) {
        if (input.structures[s].fixed || !input.structures[s].place) continue;
        if (s < start_poses.size() && !start_poses[s].empty()) continue; // posed from a restart file
        std::string key;
        for (const auto& e : scene.type_constraints[s].entries) {
            key += e.constraint.describe();
            for (uint32_t a : e.atoms) key += fmt::format(",{}", a);
            key += ";";
        }
        if (!groups.count(key)) order.push_back(key);
        groups[key].push_back(s);
    }
    std::vector<std::vector<size_t>> out;
    for (const std::string& key : order) out.push_back(groups[key]);
    return out;
}

// Bounding box of everything bounded in the input (regions and fixed atoms), for regions
// bounded by nothing (planes); false when nothing is bounded.
bool bound_everything(const Scene& scene, const std::vector<Vec3>& fixed_atoms, Box& everything) {
    bool any_bounded = false;
    for (size_t s = 0; s < scene.type_constraints.size(); ++s)
        for (const auto& e : scene.type_constraints[s].entries) {
            Vec3 lo, hi;
            if (e.constraint.bounds(lo, hi)) {
                if (!any_bounded) { everything.lo = lo; everything.hi = hi; }
                everything.lo = glm::min(everything.lo, lo);
                everything.hi = glm::max(everything.hi, hi);
                any_bounded = true;
            }
        }
    for (const Vec3& w : fixed_atoms) {
        if (!any_bounded) { everything.lo = everything.hi = w; any_bounded = true; }
        everything.lo = glm::min(everything.lo, w);
        everything.hi = glm::max(everything.hi, w);
    }
    return any_bounded;
}

// Constraint c on atoms up to `lever` from the centre, relaxed by that distance: a necessary
// condition on the centre; false when it binds nothing or is not relaxed (ellipsoids, cylinders).
bool relax_for_centre(Constraint& c, double lever) {
    const double r = lever;
    bool usable = true;
    switch (c.shape) {
    case ConstraintShape::sphere:
        c.p[3] += c.outside ? -r : r;
        usable = c.p[3] > 0; // outside a sphere of radius <= 0 binds nothing
        break;
    case ConstraintShape::plane: {
        const double n = std::sqrt(c.p[0] * c.p[0] + c.p[1] * c.p[1] + c.p[2] * c.p[2]);
        c.p[3] += c.outside ? r * n : -r * n;
        break;
    }
    case ConstraintShape::box:
        for (int k = 0; k < 3; ++k) {
            c.p[k] += c.outside ? r : -r;
            c.p[3 + k] += c.outside ? -r : r;
            if (!(c.p[3 + k] > c.p[k])) usable = false;
        }
        break;
    case ConstraintShape::cube:
        for (int k = 0; k < 3; ++k) c.p[k] += c.outside ? r : -r;
        c.p[3] += c.outside ? -2 * r : 2 * r;
        usable = c.p[3] > 0;
        break;
    case ConstraintShape::surface:
        // The signed distance changes by at most the distance moved.
        c.p[0] += c.outside ? -r : r;
        break;
    default:
        usable = false; // ellipsoids and cylinders: not relaxed, not used for the centre
    }
    return usable;
}

// The interval [lo, hi] of a molecule's centre coordinate along its rules' axis (its distance
// from the spheres' centre, or its height along the planes' normal) where every listed atom of
// type t, stood upright along the axis, meets its rule; lo > hi when none does. Atoms off the
// axis are taken at their height along it (on a sphere they lie a little farther out).
void upright_span(const MoleculeType& t, const ConstraintSet& set, double& lo, double& hi) {
    lo = -std::numeric_limits<double>::infinity();
    hi = std::numeric_limits<double>::infinity();
    for (const auto& e : set.entries) {
        if (e.atoms.empty()) continue;
        double level = 0; // the rule's bound on the atom's coordinate
        const bool lower = set.axis.bound(e.constraint, level);
        for (uint32_t a : e.atoms) {
            const double h = glm::dot(t.atoms[a].position, t.up);
            if (lower) lo = std::max(lo, level - h);
            else hi = std::min(hi, level - h);
        }
    }
}

// Where in its upright span a layer starts (layer_sides).
enum class LayerSide { middle, low, high };

// The centre's coordinate along the axis for type t: the middle of its upright span, or `gap`
// inside its low or high end (a leaflet starts against the rule that faces the other one); with
// one end finite, `gap` beyond it.
double upright_coordinate(const MoleculeType& t, const ConstraintSet& set, LayerSide side, double gap) {
    double lo, hi;
    upright_span(t, set, lo, hi);
    if (std::isfinite(lo) && std::isfinite(hi)) {
        if (side == LayerSide::low && lo + gap <= hi) return lo + gap;
        if (side == LayerSide::high && hi - gap >= lo) return hi - gap;
        return 0.5 * (lo + hi);
    }
    return std::isfinite(lo) ? lo + gap : hi - gap;
}

// Where each group starts in its upright span. Groups along one axis (the leaflets of a vesicle
// or of a bilayer, whose tail rules overlap in a band) start apart: each at the end of its span
// away from the others' middles, so that their tails meet instead of interleaving. A group alone
// on its axis starts in the middle.
std::vector<LayerSide> layer_sides(const PackInput& input, const Scene& scene, const std::vector<std::vector<size_t>>& groups) {
    std::vector<LayerSide> sides(groups.size(), LayerSide::middle);
    std::vector<double> middle(groups.size(), 0.0);
    for (size_t g = 0; g < groups.size(); ++g) {
        double weight = 0;
        for (size_t s : groups[g]) {
            middle[g] += upright_coordinate(scene.types[s], scene.type_constraints[s], LayerSide::middle, input.tolerance / 4) *
                         double(input.structures[s].number);
            weight += double(input.structures[s].number);
        }
        middle[g] /= std::max(weight, 1.0);
    }
    for (size_t g = 0; g < groups.size(); ++g) {
        const RuleAxis& a = scene.type_constraints[groups[g][0]].axis;
        if (a.kind == RuleAxis::Kind::none) continue;
        double others = 0;
        uint32_t n = 0;
        for (size_t h = 0; h < groups.size(); ++h) {
            const float along = a.alignment(scene.type_constraints[groups[h][0]].axis);
            if (h == g || along == 0.0f) continue;
            others += along > 0.0f ? middle[h] : -middle[h]; // along a's normal
            ++n;
        }
        if (n > 0) sides[g] = middle[g] > others / n ? LayerSide::high : LayerSide::low;
    }
    return sides;
}

// Places the molecules of one group of structures that share a region: a jittered lattice of
// centres over the region's bounding box, then orientations.
class GroupPlacer {
public:
    GroupPlacer(const PackInput& input, PackScene& pack, const std::vector<size_t>& members, Random& rng,
                const PackPlacementSettings& placement_settings, LayerSide side)
        : input(input), pack(pack), scene(pack.scene), members(members), s0(members[0]),
          st0(input.structures[s0]), rng(rng), placement_settings(placement_settings), side(side) {
        for (size_t s : members) {
            reach = std::max(reach, scene.types[s].bounding_radius);
            count += input.structures[s].number;
            atoms += input.structures[s].number * scene.types[s].atoms.size();
        }
    }

    void place(const std::vector<Vec3>& fixed_atoms, const Box& everything, bool any_bounded) {
        bound_region(everything, any_bounded);
        const double volume = feasible_volume();
        check_room();
        std::vector<Vec3> points;
        bool bounded = false; // constrain_rotation: orientations drawn inside the bounds instead
        for (size_t s : members) bounded = bounded || scene.type_constraints[s].orientation_bounds.any();
        layer = placement_settings.layers && !bounded && axis().kind != RuleAxis::Kind::none && layer_points(fixed_atoms, points);
        if (!layer) points = lattice_points(fixed_atoms, volume);
        if (points.size() < count) add_random_points(points);
        take_points(points);
        pose_molecules(points);
    }

private:
    // The centre's rules and the box that bounds it.
    void bound_region(const Box& everything, bool any_bounded) {
        // Constraints on some atoms, relaxed by how far those atoms can be from the centre: a
        // necessary condition on the centre, so that molecules start near where they must end
        // (a leaflet's lipids on its shell, not anywhere inside the vesicle).
        for (const auto& e : scene.type_constraints[s0].entries) {
            if (e.atoms.empty()) continue;
            float lever = 0;
            for (size_t s : members)
                for (uint32_t a : e.atoms)
                    if (a < scene.types[s].atoms.size()) lever = std::max(lever, glm::length(scene.types[s].atoms[a].position));
            Constraint c = e.constraint;
            if (!relax_for_centre(c, lever)) continue;
            relaxed_store.push_back(c);
            centre_rules.push_back(&relaxed_store.back());
        }
        for (const auto& e : scene.type_constraints[s0].entries) {
            Vec3 lo, hi;
            if (e.atoms.empty()) {
                whole.push_back(&e.constraint);
                centre_rules.push_back(&e.constraint);
            }
            if (e.constraint.bounds(lo, hi)) {
                if (e.atoms.empty()) box.intersect(lo, hi);
                else box.intersect(lo - Vec3(reach), hi + Vec3(reach));
            }
        }
        if (!box.bounded) {
            if (!any_bounded)
                throw PackInputError(st0.line, "this structure's region is unbounded (only planes or 'outside' regions) and nothing else in the input bounds it: add an 'inside box' or 'pbc'");
            box.intersect(everything.lo - Vec3(reach), everything.hi + Vec3(reach));
            pack.notes.push_back(fmt::format("structure '{}' (line {}): its region is unbounded; molecules start in the box of the other regions", st0.path, st0.line));
        }
        for (int k = 0; k < 3; ++k)
            if (!(box.hi[k] > box.lo[k]))
                throw PackInputError(st0.line, "the region of this structure is empty (its constraints do not overlap)");
    }

    // A uniform random point of the box.
    Vec3 random_point() {
        return box.lo + (box.hi - box.lo) * Vec3(float(rng.uniform()), float(rng.uniform()), float(rng.uniform()));
    }

    // Feasible volume of the box, by 4096 samples.
    double feasible_volume() {
        uint32_t inside = 0;
        const uint32_t samples = 4096;
        for (uint32_t i = 0; i < samples; ++i) {
            const Vec3 p = random_point();
            inside += satisfies(centre_rules, p);
        }
        if (inside == 0)
            throw PackInputError(st0.line, "the region of this structure is empty (no point satisfies all its constraints)");
        return box.volume() * inside / samples;
    }

    // Molecules whose atoms keep `tolerance` apart have disjoint unions of balls of radius
    // tolerance / 2 around their atoms, and those unions lie in the region grown by that
    // radius: more union volume than that is infeasible for certain.
    void check_room() const {
        const double half_tol = input.tolerance / 2;
        double needed = 0;
        for (size_t s : members)
            needed += double(input.structures[s].number) * union_volume_lower_bound(scene.types[s], half_tol);
        double room = grown_region_volume(whole, half_tol);
        if (input.periodic) // a triclinic cell's brick has the cell's volume
            room = std::min(room, (input.pbc_hi[0] - input.pbc_lo[0]) * (input.pbc_hi[1] - input.pbc_lo[1]) *
                                      (input.pbc_hi[2] - input.pbc_lo[2]));
        if (std::isfinite(room) && needed > room)
            throw PackInputError(st0.line, fmt::format(
                "infeasible: {} molecules ({} atoms) need at least {:.0f} Å^3 at tolerance {:g} Å, but their region holds at most {:.0f} Å^3",
                count, atoms, needed, input.tolerance, room));
    }

    // Lattice spacing for about `count` points in the region; shrink until enough (at most
    // 40 tries). Points near fixed atoms (and, under pbc, their images) are left out.
    std::vector<Vec3> lattice_points(const std::vector<Vec3>& fixed_atoms, double volume) {
        // Fixed atoms to keep clear of.
        const double clear = reach + input.tolerance;
        spacing = std::cbrt(volume / double(count));
        std::vector<Vec3> points;
        for (int attempt = 0; attempt < 40; ++attempt) {
            points.clear();
            std::unordered_set<uint64_t> blocked;
            const double cell = std::max({spacing, clear / 3, 1e-3}); // at most 7^3 cells per fixed atom
            if (!fixed_atoms.empty()) block_fixed(fixed_atoms, clear, cell, blocked);
            const Vec3 offset = Vec3(float(rng.uniform()), float(rng.uniform()), float(rng.uniform())) * float(spacing);
            const Vec3 extent = box.hi - box.lo;
            const int64_t n[3] = {int64_t(extent.x / spacing) + 1, int64_t(extent.y / spacing) + 1, int64_t(extent.z / spacing) + 1};
            if (double(n[0]) * n[1] * n[2] > 4e8)
                throw PackInputError(st0.line, "the region of this structure is too large for its number of molecules");
            // The point's offsets along each axis, each a rounded product of its own (computed
            // ahead of the loop, so that a compiler cannot fuse them into the sum below: the
            // starting points stay bit for bit as they were).
            const float step = float(spacing);
            std::vector<float> along_x(static_cast<size_t>(n[0]));
            for (int64_t i = 0; i < n[0]; ++i) along_x[size_t(i)] = float(i) * step;
            for (int64_t k = 0; k < n[2]; ++k) {
                const float along_z = float(k) * step;
                for (int64_t j = 0; j < n[1]; ++j) {
                    const float along_y = float(j) * step;
                    for (int64_t i = 0; i < n[0]; ++i) {
                        const Vec3 p = box.lo + offset + Vec3(along_x[size_t(i)], along_y, along_z);
                        if (p.x > box.hi.x || p.y > box.hi.y || p.z > box.hi.z) continue;
                        if (!satisfies(centre_rules, p)) continue;
                        if (!blocked.empty()) {
                            const uint64_t key2 = cell_key(int64_t(std::floor((p.x - box.lo.x) / cell)),
                                                           int64_t(std::floor((p.y - box.lo.y) / cell)),
                                                           int64_t(std::floor((p.z - box.lo.z) / cell)));
                            if (blocked.count(key2)) continue;
                        }
                        points.push_back(p);
                    }
                }
            }
            if (points.size() >= count) break;
            spacing *= 0.93;
        }
        return points;
    }

    // The rules' axis of the group (its structures share their rules).
    const RuleAxis& axis() const { return scene.type_constraints[s0].axis; }

    // The group's centres as a layer along its axis (PackPlacementSettings::layers): false when
    // the layer does not fit its region (a point outside the centre's rules, a fixed atom within
    // reach of the layer, too few points), and the 3D lattice places the group instead. Sets
    // start_level, which does not depend on a molecule's spin.
    bool layer_points(const std::vector<Vec3>& fixed_atoms, std::vector<Vec3>& points) {
        double level = 0;
        for (size_t s : members) {
            start_level[s] = upright_coordinate(scene.types[s], scene.type_constraints[s], side, input.tolerance / 4);
            level += start_level[s] * double(input.structures[s].number);
        }
        level /= double(count);
        const RuleAxis& ax = axis();
        const double clear = reach + input.tolerance;
        for (const Vec3& w : fixed_atoms) {
            const double coordinate = ax.kind == RuleAxis::Kind::radial ? glm::length(w - ax.centre) : glm::dot(w, ax.normal);
            if (std::abs(coordinate - level) < clear) return false;
        }
        points.clear();
        if (ax.kind == RuleAxis::Kind::radial) {
            if (!(level > 0)) return false;
            std::vector<Vec3> directions = spiral_on_sphere(count, uniform_rotation(rng));
            spread_on_sphere(directions, placement_settings.sphere_spread_iterations, 1);
            for (const Vec3& u : directions) points.push_back(ax.centre + u * float(level));
            spacing = std::sqrt(4 * pi * level * level / double(count));
        } else if (!plane_lattice(level, points)) {
            return false;
        }
        for (const Vec3& p : points)
            if (!satisfies(centre_rules, p)) return false;
        return points.size() >= count;
    }

    // A hexagonal lattice of at least `count` points over the group's box in the plane at height
    // `level` along the axis's normal, whole rows and columns across the box (so that a periodic
    // box tiles without a seam); the points inside the centre's rules. False when the box is not
    // bounded across the normal.
    bool plane_lattice(double level, std::vector<Vec3>& points) {
        const Vec3 n = axis().normal;
        const Vec3 e1 = any_perpendicular(n), e2 = glm::cross(n, e1);
        double lo[2] = {std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity()};
        double hi[2] = {-lo[0], -lo[1]};
        for (int corner = 0; corner < 8; ++corner) {
            const Vec3 c((corner & 1) ? box.hi.x : box.lo.x, (corner & 2) ? box.hi.y : box.lo.y, (corner & 4) ? box.hi.z : box.lo.z);
            lo[0] = std::min(lo[0], double(glm::dot(c, e1))); hi[0] = std::max(hi[0], double(glm::dot(c, e1)));
            lo[1] = std::min(lo[1], double(glm::dot(c, e2))); hi[1] = std::max(hi[1], double(glm::dot(c, e2)));
        }
        const double width = hi[0] - lo[0], height = hi[1] - lo[1];
        if (!(width > 0 && height > 0) || width * height > 1e12) return false;
        double a = std::sqrt(2 * width * height / (std::sqrt(3.0) * double(count)));
        const Vec3 base = n * float(level);
        for (int attempt = 0; attempt < 40; ++attempt, a *= 0.97) {
            const int64_t columns = std::max<int64_t>(1, std::llround(width / a));
            const int64_t rows = std::max<int64_t>(1, std::llround(height / (a * std::sqrt(3.0) / 2)));
            if (double(columns) * double(rows) > 4e8) return false;
            const double du = width / double(columns), dv = height / double(rows);
            const double off_u = rng.uniform() * du, off_v = rng.uniform() * dv;
            points.clear();
            for (int64_t j = 0; j < rows; ++j)
                for (int64_t i = 0; i < columns; ++i) {
                    const double u = lo[0] + off_u + (double(i) + 0.5 * double(j & 1)) * du;
                    const double v = lo[1] + off_v + double(j) * dv;
                    const Vec3 p = base + e1 * float(u >= hi[0] ? u - width : u) + e2 * float(v >= hi[1] ? v - height : v);
                    if (satisfies(centre_rules, p)) points.push_back(p);
                }
            spacing = a;
            if (points.size() >= count) return true;
        }
        return false;
    }

    // The cells (of size `cell` from the box's corner) within `clear` of a fixed atom.
    void block_fixed(const std::vector<Vec3>& fixed_atoms, double clear, double cell,
                     std::unordered_set<uint64_t>& blocked) const {
        const int r = int(std::ceil(clear / cell));
        // Under pbc, the fixed atoms' periodic images that reach the region block too.
        std::vector<Vec3> images;
        if (input.periodic) {
            const Vec3 period(float(input.pbc_hi[0] - input.pbc_lo[0]), float(input.pbc_hi[1] - input.pbc_lo[1]),
                              float(input.pbc_hi[2] - input.pbc_lo[2]));
            const Vec3 near_lo = box.lo - Vec3(float(clear)), near_hi = box.hi + Vec3(float(clear));
            double h[3][3];
            cell_vectors(input.periodic && input.cell.triclinic ? input.cell : PeriodicBox{}, h);
            for (const Vec3& w : fixed_atoms)
                for (int a = -1; a <= 1; ++a)
                    for (int b = -1; b <= 1; ++b)
                        for (int c = -1; c <= 1; ++c) {
                            if (a == 0 && b == 0 && c == 0) continue;
                            const Vec3 p = input.cell.triclinic
                                ? w + Vec3(float(a * h[0][0] + b * h[1][0] + c * h[2][0]),
                                           float(b * h[1][1] + c * h[2][1]), float(c * h[2][2]))
                                : w + Vec3(float(a), float(b), float(c)) * period;
                            if (glm::all(glm::greaterThanEqual(p, near_lo)) && glm::all(glm::lessThanEqual(p, near_hi))) images.push_back(p);
                        }
        }
        auto block = [&](const Vec3& w) {
            const int64_t i = int64_t(std::floor((w.x - box.lo.x) / cell)), j = int64_t(std::floor((w.y - box.lo.y) / cell)),
                          k = int64_t(std::floor((w.z - box.lo.z) / cell));
            if (std::abs(i) > (1 << 19) || std::abs(j) > (1 << 19) || std::abs(k) > (1 << 19)) return;
            for (int a = -r; a <= r; ++a)
                for (int b = -r; b <= r; ++b)
                    for (int c = -r; c <= r; ++c) blocked.insert(cell_key(i + a, j + b, k + c));
        };
        for (const Vec3& w : fixed_atoms) block(w);
        for (const Vec3& w : images) block(w);
    }

    // Too few lattice points (a tiny or thin region): uniform random points instead.
    void add_random_points(std::vector<Vec3>& points) {
        pack.notes.push_back(fmt::format("structure '{}' (line {}): its region is small for {} molecules; they start at random points", st0.path, st0.line, count));
        while (points.size() < count) {
            const Vec3 p = random_point();
            if (satisfies(centre_rules, p) || points.size() % 1000000 == 999999) points.push_back(p);
        }
    }

    // Random subset in random order (Fisher-Yates with the portable generator). Which point
    // goes to which structure stays random (a mixture stays mixed), but each structure's
    // molecules take their points in Morton (Z-curve) order: molecules close in the list are
    // then close in space, so the solver's passes over molecules read their neighbours from
    // cache (a random order made every stage several times slower).
    void take_points(std::vector<Vec3>& points) {
        for (size_t i = 0; i < count; ++i) std::swap(points[i], points[i + rng.below(points.size() - i)]);
        auto morton = [&](Vec3 p) {
            uint64_t key = 0;
            const Vec3 f = (p - box.lo) / float(spacing);
            const uint64_t c[3] = {uint64_t(std::clamp(f.x, 0.0f, 2097151.0f)), uint64_t(std::clamp(f.y, 0.0f, 2097151.0f)),
                                   uint64_t(std::clamp(f.z, 0.0f, 2097151.0f))};
            for (int bit = 20; bit >= 0; --bit)
                for (int a = 0; a < 3; ++a) key = key << 1 | ((c[a] >> bit) & 1);
            return key;
        };
        size_t begin = 0;
        for (size_t s : members) {
            const size_t end = begin + input.structures[s].number;
            std::vector<std::pair<uint64_t, Vec3>> keyed(end - begin);
            for (size_t i = begin; i < end; ++i) keyed[i - begin] = {morton(points[i]), points[i]};
            std::sort(keyed.begin(), keyed.end(), [](const auto& a, const auto& b) {
                return std::tie(a.first, a.second.x, a.second.y, a.second.z) < std::tie(b.first, b.second.x, b.second.y, b.second.z);
            });
            for (size_t i = begin; i < end; ++i) points[i] = keyed[i - begin].second;
            begin = end;
        }
    }

    // Each molecule of the group at its point, jittered, and a random orientation (uniform, or
    // within constrain_rotation's bounds).
    void pose_molecules(const std::vector<Vec3>& points) {
        size_t next = 0;
        const float jitter = float(input.structures[s0].jitter * spacing);
        for (size_t mi = 0; mi < scene.molecules.size(); ++mi) {
            const uint32_t s = pack.structure_of[mi];
            if (std::find(members.begin(), members.end(), s) == members.end()) continue;
            Molecule& m = scene.molecules[mi];
            const PackStructure& st = input.structures[s];
            Vec3 p = points[next++];
            if (layer) {
                // Upright along the rules' axis, any spin, at the height its rules want.
                const MoleculeType& type = scene.types[s];
                const RuleAxis& ax = axis();
                const Vec3 up = ax.world_up(p);
                m.orientation = glm::normalize(glm::angleAxis(float(2 * pi * rng.uniform()), up) * rotation_between(type.up, up));
                const float level = float(start_level.at(s));
                m.position = ax.kind == RuleAxis::Kind::radial ? ax.centre + up * level : p + ax.normal * (level - glm::dot(p, ax.normal));
                const StartPose pose = best_start_pose(s, m.position, m.orientation);
                m.position = pose.position;
                m.orientation = pose.orientation;
                continue;
            }
            const Vec3 j = Vec3(float(rng.uniform()), float(rng.uniform()), float(rng.uniform())) - Vec3(0.5f);
            if (satisfies(centre_rules, p + j * (2 * jitter))) p += j * (2 * jitter);
            m.position = p;
            if (const OrientationBounds bounds = pack_orientation_bounds(st); bounds.any()) {
                // Packmol's order of draws: the angle about x, then y, then z.
                const double u_teta = rng.uniform(), u_beta = rng.uniform(), u_gama = rng.uniform();
                m.orientation = random_bounded_orientation(bounds, u_beta, u_gama, u_teta);
            } else {
                m.orientation = uniform_rotation(rng);
                if (has_atom_rules(s)) {
                    const StartPose pose = best_start_pose(s, m.position, m.orientation);
                    m.position = pose.position;
                    m.orientation = pose.orientation;
                }
            }
        }
    }

    // Whether some constraint of structure s applies to listed atoms only (a lipid's head and
    // tail rules): its molecules then start in the orientation that best satisfies them.
    bool has_atom_rules(uint32_t s) const {
        for (const auto& e : scene.type_constraints[s].entries)
            if (!e.atoms.empty()) return true;
        return false;
    }

    // A start pose of a molecule: its centre and orientation.
    struct StartPose {
        Vec3 position;
        Quat orientation;
        double penalty = 0; // of the listed-atom rules, at this pose
    };

    // The molecule of structure s at `position` turned by `orientation`, moved by the mean of
    // the corrections its listed atoms need (one step, as the solver's region pushes), with
    // Packmol's penalty of those atoms there: 0 when each is where its rule wants it.
    StartPose settled_pose(uint32_t s, Vec3 position, Quat orientation) const {
        const glm::mat3 turn = glm::mat3_cast(orientation);
        const std::vector<BodyAtom>& atoms = scene.types[s].atoms;
        const auto& entries = scene.type_constraints[s].entries;
        Vec3 shift(0.0f);
        uint32_t named = 0;
        for (const auto& e : entries)
            for (uint32_t a : e.atoms) {
                if (a >= atoms.size()) continue;
                shift += e.constraint.correction(position + turn * atoms[a].position, 0.0f);
                ++named;
            }
        StartPose pose{position + (named ? shift / float(named) : Vec3(0.0f)), orientation, 0.0};
        for (const auto& e : entries)
            for (uint32_t a : e.atoms) {
                if (a >= atoms.size()) continue;
                const Vec3 w = pose.position + turn * atoms[a].position;
                const double x[3] = {w.x, w.y, w.z};
                pose.penalty += e.constraint.penalty(x);
            }
        return pose;
    }

    // The settled pose of least penalty among `start`, uniform random orientations, then random
    // turns about the best so far by shrinking angles; stops at the first that satisfies every
    // rule. Only the placement's Random is drawn, so the scene stays deterministic.
    StartPose best_start_pose(uint32_t s, Vec3 position, Quat start) {
        StartPose best = settled_pose(s, position, start);
        const PackPlacementSettings& set = placement_settings;
        for (int t = 0; t < set.orientation_draws && best.penalty > 0; ++t) {
            const StartPose p = settled_pose(s, position, uniform_rotation(rng));
            if (p.penalty < best.penalty) best = p;
        }
        for (int t = 0; t < set.orientation_turns && best.penalty > 0; ++t) {
            const double angle = set.first_turn_degrees * pi / 180 *
                                 std::pow(set.last_turn_degrees / set.first_turn_degrees,
                                          double(t) / std::max(1, set.orientation_turns - 1));
            const Quat turn = glm::angleAxis(float(angle), random_axis());
            const StartPose p = settled_pose(s, position, glm::normalize(turn * best.orientation));
            if (p.penalty < best.penalty) best = p;
        }
        return best;
    }

    // A uniform random unit vector.
    Vec3 random_axis() {
        const double z = 2 * rng.uniform() - 1, phi = 2 * pi * rng.uniform();
        const double r = std::sqrt(std::max(0.0, 1 - z * z));
        return Vec3(float(r * std::cos(phi)), float(r * std::sin(phi)), float(z));
    }

    const PackInput& input;
    PackScene& pack;
    Scene& scene;
    const std::vector<size_t>& members;
    const size_t s0;          // the first structure: the group's region is its
    const PackStructure& st0;
    Random& rng;
    const PackPlacementSettings& placement_settings;
    const LayerSide side;     // where in their upright span its molecules start, as a layer
    float reach = 0;          // largest molecule radius in the group
    uint64_t count = 0, atoms = 0;
    Box box;
    std::vector<const Constraint*> whole; // constraints on every atom: the centre obeys them too
    std::deque<Constraint> relaxed_store; // the relaxed constraints centre_rules points to
    std::vector<const Constraint*> centre_rules;
    double spacing = 0;       // Å, the lattice's
    bool layer = false;       // the group starts as a layer along its rules' axis
    std::map<size_t, double> start_level; // a layer's structure -> its centres' coordinate along the axis
};

// Volume (Å^3) of the points that satisfy every constraint, on a grid of cells of edge h over
// their common bounding box (h doubled from 0.25 Å until at most 2^24 cells); false when no
// constraint is bounded.
bool region_volume(const std::vector<const Constraint*>& whole, double& volume) {
    Box region;
    for (const Constraint* c : whole) {
        Vec3 lo, hi;
        if (c->bounds(lo, hi)) region.intersect(lo, hi);
    }
    if (!region.bounded) return false;
    const glm::dvec3 lo(region.lo), ext = glm::max(glm::dvec3(region.hi) - lo, glm::dvec3(0.0));
    double h = 0.25;
    auto cells = [&](double e) { return std::max<int64_t>(1, int64_t(std::ceil(e / h))); };
    while (double(cells(ext.x)) * double(cells(ext.y)) * double(cells(ext.z)) > double(1 << 24)) h *= 2;
    const int64_t n[3] = {cells(ext.x), cells(ext.y), cells(ext.z)};
    const double step[3] = {ext.x / double(n[0]), ext.y / double(n[1]), ext.z / double(n[2])};
    int64_t inside = 0;
#pragma omp parallel for reduction(+ : inside) schedule(static)
    for (int64_t k = 0; k < n[2]; ++k)
        for (int64_t j = 0; j < n[1]; ++j)
            for (int64_t i = 0; i < n[0]; ++i) {
                const Vec3 p(float(lo.x + (double(i) + 0.5) * step[0]), float(lo.y + (double(j) + 0.5) * step[1]),
                             float(lo.z + (double(k) + 0.5) * step[2]));
                if (satisfies(whole, p)) ++inside;
            }
    volume = double(inside) * step[0] * step[1] * step[2];
    return true;
}

} // namespace

void measure_pack_type(MoleculeType& t, Vec3 up) {
    t.up = up;
    t.bounding_radius = t.extent_below = t.extent_above = 0;
    for (const BodyAtom& b : t.atoms) {
        t.bounding_radius = std::max(t.bounding_radius, glm::length(b.position));
        t.extent_below = std::max(t.extent_below, -glm::dot(b.position, up));
        t.extent_above = std::max(t.extent_above, glm::dot(b.position, up));
    }
    t.head_height = t.extent_below + t.extent_above;
}

std::vector<std::string> resolve_pack_concentrations(PackInput& input, const std::vector<PackStructureFile>& files) {
    std::vector<std::string> notes;
    const size_t ns = input.structures.size();
    if (files.size() != ns) throw std::invalid_argument("resolve_pack_concentrations: one structure file per structure");
    bool any = false;
    for (const PackStructure& st : input.structures) any = any || st.molarity > 0;
    if (!any) return notes;
    // The regions as build_pack_scene makes them (the periodic box included), and the fixed atoms.
    PackScene probe;
    const std::vector<Vec3> centroid = add_types(input, files, probe);
    const std::vector<Vec3> fixed_atoms = add_molecules(input, centroid, probe);
    std::vector<double> fixed_mass;
    for (size_t mi = 0; mi < probe.scene.molecules.size(); ++mi)
        if (probe.scene.fixed[mi])
            for (const BodyAtom& b : probe.scene.types[probe.scene.molecules[mi].type].atoms) fixed_mass.push_back(element_mass(b.element));
    std::vector<double> charge(ns);
    for (size_t s = 0; s < ns; ++s) {
        const PackStructure& st = input.structures[s];
        if (std::isfinite(st.charge)) {
            charge[s] = st.charge;
        } else {
            const MoleculeCharge q = molecule_charge(files[s]);
            charge[s] = q.charge;
            if (q.charge != 0 || st.molarity > 0)
                notes.push_back(fmt::format("'{}': charge {:+g} e per molecule, from {} (give 'charge Q' to set it)", st.path, q.charge, q.source));
        }
    }
    for (size_t s = 0; s < ns; ++s) {
        PackStructure& st = input.structures[s];
        if (!(st.molarity > 0)) continue;
        std::vector<const Constraint*> whole;
        for (const auto& e : probe.scene.type_constraints[s].entries)
            if (e.atoms.empty()) whole.push_back(&e.constraint);
        double volume = 0;
        if (!region_volume(whole, volume))
            throw PackInputError(st.molarity_line, "'molarity' needs a bounded region for the whole molecule (inside box, sphere, ... or pbc) to measure its volume");
        double solute = 0;
        for (size_t a = 0; a < fixed_atoms.size(); ++a)
            if (satisfies(whole, fixed_atoms[a])) solute += fixed_mass[a] / solute_density * cubic_angstrom_per_dalton;
        const double free_volume = volume - solute;
        const uint64_t n = molecules_at_molarity(st.molarity, std::max(0.0, free_volume));
        if (n == 0)
            throw PackInputError(st.molarity_line, fmt::format("'molarity {:g}' asks for no molecule in the region's free volume of {:.0f} Å³ "
                                                               "(region {:.0f} Å³ less {:.0f} Å³ of fixed molecules)", st.molarity, free_volume, volume, solute));
        st.number = n;
        notes.push_back(fmt::format("'{}': molarity {:g} mol/L in a free volume of {:.0f} Å³ (region {:.0f} Å³ less {:.0f} Å³ of fixed molecules' atoms at {:g} g/cm³): {} molecules",
                                    st.path, st.molarity, free_volume, volume, solute, solute_density, n));
    }
    double net = 0;
    for (size_t s = 0; s < ns; ++s) net += charge[s] * double(input.structures[s].number);
    if (std::abs(net) > 1e-6) {
        size_t counter = ns;
        for (size_t s = 0; s < ns && counter == ns; ++s)
            if (input.structures[s].molarity > 0 && charge[s] * net < 0) counter = s;
        if (counter == ns) {
            notes.push_back(fmt::format("the net charge {:+g} e is not neutralised: no 'molarity' structure has a charge of the opposite sign", net));
        } else {
            PackStructure& st = input.structures[counter];
            const double exact = std::abs(net / charge[counter]);
            const uint64_t k = uint64_t(std::llround(std::floor(exact + 1e-6)));
            st.number += k;
            const double left = net + double(k) * charge[counter];
            notes.push_back(fmt::format("'{}': {} more as counter-ions for the net charge {:+g} e ({} molecules in all){}", st.path, k, net, st.number,
                                        std::abs(left) > 1e-6 ? fmt::format("; {:+g} e is left, not a whole number of these ions", left) : ""));
        }
    }
    return notes;
}

OrientationBounds pack_orientation_bounds(const PackStructure& st) {
    OrientationBounds b;
    for (int k = 0; k < 3; ++k) {
        b.bounded[k] = st.rotation_constrained[k];
        b.centre[k] = st.rotation_bounds[k][0] * pi / 180;
        b.half_width[k] = st.rotation_bounds[k][1] * pi / 180;
    }
    return b;
}

PackScene build_pack_scene(const PackInput& input, const std::vector<PackStructureFile>& files,
                           uint64_t seed, const std::vector<std::vector<PackRestartPose>>& start_poses,
                           const PackPlacementSettings& placement) {
    if (files.size() != input.structures.size())
        throw std::invalid_argument("build_pack_scene: one structure file per structure");
    PackScene pack;
    Scene& scene = pack.scene;
    const std::vector<Vec3> centroid = add_types(input, files, pack);
    add_conformer_types(input, files, seed, pack);
    if (input.periodic && input.cell.triclinic) {
        scene.periodic = input.cell;
    } else if (input.periodic) {
        scene.periodic.lo = Vec3(float(input.pbc_lo[0]), float(input.pbc_lo[1]), float(input.pbc_lo[2]));
        scene.periodic.hi = Vec3(float(input.pbc_hi[0]), float(input.pbc_hi[1]), float(input.pbc_hi[2]));
    }
    const std::vector<Vec3> fixed_atoms = add_molecules(input, centroid, pack);
    Random rng(seed);
    // Molecules posed from restart files (Packmol's restart_from): centre and Euler angles.
    for (size_t mi = 0; mi < scene.molecules.size(); ++mi) {
        const uint32_t s = pack.structure_of[mi];
        if (s >= start_poses.size() || start_poses[s].empty()) continue;
        if (start_poses[s].size() != input.structures[s].number)
            throw std::invalid_argument("build_pack_scene: one start pose per molecule of a restarted structure");
        const PackRestartPose& p = start_poses[s][pack.copy_of[mi]];
        Molecule& m = scene.molecules[mi];
        m.position = Vec3(float(p.centre[0]), float(p.centre[1]), float(p.centre[2]));
        // Angles outside constrain_rotation's bounds are clamped into them, as Packmol's
        // optimiser does with its starting point.
        m.orientation = euler_rotation(clamp_to_bounds({p.beta, p.gama, p.teta}, pack_orientation_bounds(input.structures[s])));
    }
    const std::vector<std::vector<size_t>> groups = region_groups(input, scene, start_poses);
    Box everything;
    const bool any_bounded = bound_everything(scene, fixed_atoms, everything);
    const std::vector<LayerSide> sides = layer_sides(input, scene, groups);
    for (size_t g = 0; g < groups.size(); ++g)
        GroupPlacer(input, pack, groups[g], rng, placement, sides[g]).place(fixed_atoms, everything, any_bounded);
    // Flexible molecules start in a random conformer of their library, about the same centre
    // (a stream of its own, so rigid inputs keep their scenes).
    Random conformer_rng(seed ^ 0x2545f4914f6cdd1dull);
    for (size_t mi = 0; mi < scene.molecules.size(); ++mi) {
        const std::vector<uint32_t>& types = pack.conformer_types[pack.structure_of[mi]];
        if (!types.empty()) scene.molecules[mi].type = types[conformer_rng.below(types.size())];
    }
    pack.atom_radius = atom_radii_in_molecule_order(scene);
    return pack;
}

std::vector<float> atom_radii_in_molecule_order(const Scene& scene) {
    std::vector<float> radius;
    radius.reserve(scene.atom_count());
    for (const Molecule& m : scene.molecules)
        for (const BodyAtom& b : scene.types[m.type].atoms) radius.push_back(b.radius);
    return radius;
}

std::vector<PackRestartPose> pack_restart_poses(const PackScene& pack, int64_t structure) {
    std::vector<PackRestartPose> poses;
    const Scene& scene = pack.scene;
    for (size_t mi = 0; mi < scene.molecules.size(); ++mi) {
        if (!scene.fixed.empty() && scene.fixed[mi]) continue;
        if (structure >= 0 && pack.structure_of[mi] != uint64_t(structure)) continue;
        const Molecule& m = scene.molecules[mi];
        const OrientationBounds& bounds = scene.type_constraints.empty() ? OrientationBounds{}
                                                                         : scene.type_constraints[m.type].orientation_bounds;
        // Of the rotation's angle triples, the one within constrain_rotation's bounds: Packmol
        // clamps its angles into them when it reads the file.
        const EulerAngles a = euler_angles(m.orientation, bounds);
        PackRestartPose p;
        for (int k = 0; k < 3; ++k) p.centre[k] = double(m.position[k]);
        p.beta = a.beta;
        p.gama = a.gama;
        p.teta = a.teta;
        poses.push_back(p);
    }
    return poses;
}

SolverSettings pack_solver_settings(const PackInput& input, const PackScene& pack, uint64_t seed,
                                    int threads) {
    SolverSettings s;
    s.force_model = ForceModel::overlap;
    s.seed = seed;
    s.threads = threads;
    s.leeway_angle = 180.0f; // pose trials tilt up to 90 degrees: orientations are free
    if (pack.uniform_radius) {
        s.contact_distance = float(input.tolerance + pack_rounding_clearance);
    } else {
        s.radii.mode = RadiusMode::atom;
        s.radii.tolerance = -float(pack_rounding_clearance);
        if (pack.radius_floor > 0) s.radii.floor = pack.radius_floor + float(pack_rounding_clearance);
        float largest = 0;
        for (float r : pack.atom_radius) largest = std::max(largest, r);
        s.contact_distance = std::max(2 * largest, pack.radius_floor) + float(pack_rounding_clearance);
    }
    s.max_iterations = 20000;
    if (input.nloop > 0 || input.maxit > 0) {
        // Packmol's budget: nloop optimisations of maxit iterations each.
        const int64_t nloop = input.nloop > 0 ? input.nloop : 200 * int64_t(input.structures.size());
        const int64_t maxit = input.maxit > 0 ? input.maxit : 20;
        s.max_iterations = uint32_t(std::clamp<int64_t>(nloop * maxit, 1, 1000000));
    }
    return s;
}

} // namespace declash
