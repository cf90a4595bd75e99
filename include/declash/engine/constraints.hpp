// Geometric constraints on atoms: Packmol's region shapes (inside/outside box, cube, sphere,
// ellipsoid, cylinder; over/above/below a plane; inside/outside a closed triangulated surface,
// surface_mesh.hpp), each with two measures:
//  - penalty(): Packmol's own per-atom penalty (its comprest.f90 formulas, scale 1 and scale2
//    0.01), which its success test compares with `precision`. This is how a result is judged.
//  - correction(): the displacement that takes the atom to the nearest point of the allowed
//    region plus a small margin inside it (zero when it is already there). The solver sums these
//    over a molecule's atoms into a rigid-body step, exactly as it sums contact pushes, so one
//    mechanism drives both clashes and regions.
// Coordinates are Å. A ConstraintSet says which atoms of a molecule type a constraint applies to.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <glm/vec3.hpp>

#include "declash/engine/orientation_bounds.hpp"

namespace declash {

using Vec3 = glm::vec3;
class SurfaceMesh;

enum class ConstraintShape : uint8_t {
    box,       // p: xmin ymin zmin xmax ymax zmax
    cube,      // p: xmin ymin zmin side
    sphere,    // p: cx cy cz radius
    ellipsoid, // p: cx cy cz a b c d   ((x-cx)/a)^2 + ((y-cy)/b)^2 + ((z-cz)/c)^2 <= d^2
    cylinder,  // p: ax ay az vx vy vz radius length (axis from a along unit v, length l)
    plane,     // p: a b c d   the plane a x + b y + c z = d
    // p: ox oy oz ax bx by cx cy cz: a periodic cell's parallelepiped (origin, lower-triangular
    // rows a = (ax,0,0), b = (bx,by,0), c = (cx,cy,cz)); fractional coordinates in [0, 1]. Inside
    // only: what `pbc` under a non-orthogonal cell adds to every free atom (pack.cpp).
    cell,
    // p: offset. A closed triangle mesh (Constraint::surface) and h, the signed distance from it
    // (< 0 inside): inside is h <= offset, outside h >= offset (Packmol.jl's `inside surface FILE
    // [offset]`). Penalty: the squared distance beyond that level, (h - offset)^2 (scale 1).
    surface,
};

struct Constraint {
    ConstraintShape shape = ConstraintShape::box;
    // inside (box, cube, sphere, ellipsoid, cylinder) / above (plane: a·x >= d) when false;
    // outside / below (a·x <= d) when true.
    bool outside = false;
    double p[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0};
    // The mesh of a surface constraint (shared: copies of a constraint, and constraints naming
    // the same file, hold one mesh); null for every other shape.
    std::shared_ptr<const SurfaceMesh> surface;

    // Packmol's per-atom penalty at x (>= 0; 0 inside the allowed region).
    double penalty(const double x[3]) const;
    // The displacement (Å) that moves x to the allowed region, `margin` Å deep inside it where the
    // shape allows; zero when x is already at least that deep.
    Vec3 correction(Vec3 x, float margin) const;
    // A box that holds the allowed region, when the region is bounded (inside box, cube, sphere,
    // ellipsoid, cylinder, surface: its vertices' box grown by the offset). False for unbounded
    // regions (outside ..., planes).
    bool bounds(Vec3& lo, Vec3& hi) const;
    // Volume of the allowed region, when bounded (Å^3); negative when unbounded (or not known: a
    // surface with an offset).
    double volume() const;
    // Human-readable form, in the input's words ("inside sphere 0 0 0 50").
    std::string describe() const;
};

// The axis that rules on some of a molecule's atoms hold it along: a lipid whose head atoms must
// lie outside one sphere and whose tail atoms inside a smaller one of the same centre, or above
// and below parallel planes. In the world it is the rules' outward direction at the molecule:
// radial from the spheres' centre, or the planes' normal towards 'over'. In the body it is the
// type's `up` (pack sets it: from the atoms the rules want inward to those they want outward).
// Pack's placement stands such molecules along it, and pose trials spin them about it.
struct RuleAxis {
    enum class Kind : uint8_t {
        none,   // no such rules (or rules of other shapes, or of mixed ones)
        radial, // sphere rules of one centre
        normal, // plane rules of parallel normals
    };
    Kind kind = Kind::none;
    Vec3 centre{0.0f}; // radial: the spheres' centre
    Vec3 normal{0.0f}; // normal: the unit normal, towards 'over'
    // The outward unit direction at `position`.
    Vec3 world_up(Vec3 position) const;
    // +1 when `other` is the same axis (one centre; parallel normals pointing the same way), -1
    // for parallel normals pointing the other way, 0 otherwise.
    float alignment(const RuleAxis& other) const;
    // The bound rule c (a sphere or plane of this axis) sets on an atom's coordinate along the
    // axis (its distance from the centre, or its height along the normal): `level`, and true
    // when the coordinate must be at least that (outside the sphere, over the plane).
    bool bound(const Constraint& c, double& level) const;
};

struct ConstraintSet;
// The axis a single sphere or plane rule defines (radial from the centre; the unit normal towards
// 'over'); none for other shapes and for a plane without a normal.
RuleAxis axis_of(const Constraint& c);
// The rule axis of `set` for a molecule whose body atoms are `body` (centred), and its body
// direction `body_up` (unit): none unless every rule on listed atoms is a sphere of one centre or
// a plane of one normal, some atoms must lie outward (outside a sphere, over a plane) and others
// inward, and the means of the two groups are at least 1 Å apart.
RuleAxis find_rule_axis(const ConstraintSet& set, const std::vector<Vec3>& body, Vec3& body_up);

// Constraints of one molecule type: each applies to all its atoms (atoms empty) or to the listed
// atom indices (0-based, in the type's atom order).
struct ConstraintSet {
    struct Entry {
        Constraint constraint;
        std::vector<uint32_t> atoms; // empty: every atom
    };
    std::vector<Entry> entries;
    // The molecule keeps the orientation it was placed with (the solver only translates it).
    bool fixed_orientation = false;
    // Packmol's constrain_rotation: the molecule turns, but its Euler angles stay within these
    // bounds (orientation_bounds.hpp; steps and pose trials are projected back into them).
    OrientationBounds orientation_bounds;
    // Types whose sets have the same group (>= 0) and as many atoms are conformers of one
    // molecule, which pose trials may swap (declash bilayer's lipid species); -1: never swapped
    // (each of pack's structures keeps its own coordinates).
    int32_t conformer_group = -1;
    // The axis the rules on listed atoms hold the molecule along (find_rule_axis); none for a
    // set pack did not give one.
    RuleAxis axis;
    bool empty() const { return entries.empty() && !fixed_orientation && !orientation_bounds.any(); }
    // Calls visit(constraint, atom) for each constraint and each atom it applies to, in a
    // molecule of `atoms` atoms, entries in order.
    template <class Visit>
    void for_each_atom(uint32_t atoms, Visit&& visit) const {
        for (const Entry& e : entries) {
            if (e.atoms.empty())
                for (uint32_t a = 0; a < atoms; ++a) visit(e.constraint, a);
            else
                for (uint32_t a : e.atoms) visit(e.constraint, a);
        }
    }
};

} // namespace declash
