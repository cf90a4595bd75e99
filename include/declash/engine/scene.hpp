// Scene data model: rigid molecule types (body-frame atoms) and their placed instances.
//
// A MoleculeType is defined once (its atoms relative to its own centre, the centroid of its
// atoms) and shared by every instance. An instance is a type index, a world position of that
// centre and a unit quaternion; world atom = position + rotate(orientation, body atom). This is
// the thesis's instancing model (section 4.1): the solver moves instances, never atoms.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <glm/gtc/quaternion.hpp>
#include <glm/mat3x3.hpp>
#include <glm/vec3.hpp>

#include "declash/engine/constraints.hpp"

namespace declash {

using Vec3 = glm::vec3;
using Quat = glm::quat;

// One atom of a molecule type, in the body frame (Å, relative to the type's centroid).
struct BodyAtom {
    Vec3 position{0.0f};
    std::string name;     // original atom name, written back unchanged
    std::string element;  // element symbol as read (e.g. "C", "H", "P")
    float radius = 1.0f;  // Å; the thesis model uses one radius for all atoms
};

// A rigid molecule: body-frame atoms plus the axis that points from its tail to its head.
struct MoleculeType {
    std::string name;             // residue name written to the output (e.g. "POP")
    std::vector<BodyAtom> atoms;  // body frame: centroid at the origin
    Vec3 up{0.0f, 1.0f, 0.0f};    // unit vector, body frame, tail -> head
    float extent_below = 0.0f;    // Å from the centroid to the tail end, measured along -up (>= 0)
    float extent_above = 0.0f;    // Å from the centroid to the head end, measured along +up (>= 0)
    float head_height = 0.0f;     // Å from the tail end to the head atom along up (the surface
                                  // where the area per lipid of a membrane is measured)
    float bounding_radius = 0.0f; // Å, largest |body atom|
    std::string source;           // where it came from (file and residue), for reports
};

// Which leaflet spring (Alg. 4.5) acts on a molecule.
enum class Leaflet : int8_t {
    none = 0,   // no spring: the molecule is free
    outer = 1,  // head points away from the centre
    inner = -1, // head points toward the centre
};

// The input pose of a molecule that the anchor spring (springs.hpp) pulls it back toward.
struct Anchor {
    Vec3 position{0.0f};                      // Å
    Quat orientation{1.0f, 0.0f, 0.0f, 0.0f}; // unit, body -> world
};

// One placed molecule. 40 bytes; hot data of the solver.
struct Molecule {
    uint32_t type = 0;               // index into Scene::types
    Leaflet leaflet = Leaflet::none; // target orientation of the spring
    Vec3 position{0.0f};             // Å, world position of the type's centroid
    Quat orientation{1.0f, 0.0f, 0.0f, 0.0f}; // unit, body -> world
    float target_radius = 0.0f;      // Å, distance from the scene centre the spring pulls to
};

// An orthorhombic periodic box (Packmol's `pbc`): space repeats with period hi - lo on every
// axis. Two atoms are compared at their minimum image: d = r_i - r_j - L * round((r_i - r_j) / L)
// per axis. Molecule positions are never wrapped by the solver (a molecule's atoms stay a rigid
// copy in one piece; writers and checkers apply the minimum image). Enabled when hi > lo on
// every axis; every edge must be at least twice the largest contact distance (the solver refuses
// smaller boxes, where an atom could touch two images of the same atom).
//
// Non-orthogonal cells (triclinic == true; triclinic_cell() in engine/unit_cell.hpp builds them
// from a b c alpha beta gamma): the lattice vectors are the rows of h, lower-triangular as in
// GROMACS (a along x, b in the xy plane) and reduced (|b_x|, |c_x| <= a_x / 2, |c_y| <= b_y / 2).
// lo is the cell's origin (fractional 0) and hi = lo + (a_x, b_y, c_z): the "brick", an
// orthorhombic fundamental domain of the same lattice that the grid tiles (length() is its
// edges, never a period of the lattice on its own). Pairs are at the minimum image d - h^T n
// over integer n; the largest contact distance must not exceed half the smallest perpendicular
// width of the cell (min_width()), so that at most one image is in reach.
struct PeriodicBox {
    Vec3 lo{0.0f}, hi{0.0f}; // Å, corners (triclinic: origin and the brick's far corner)
    bool triclinic = false;
    double h[3][3] = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}}; // Å, rows a, b, c (triclinic only)
    bool enabled() const { return hi.x > lo.x && hi.y > lo.y && hi.z > lo.z; }
    Vec3 length() const { return hi - lo; }
};

struct Scene {
    std::vector<MoleculeType> types;
    std::vector<Molecule> molecules;
    Vec3 centre{0.0f}; // Å, centre of the spheres the leaflet springs refer to
    // Zero: leaflets are spheres about `centre` (vesicles). A unit vector: leaflets are planes
    // normal to it, a molecule's target radius its signed height above `centre` (bilayers).
    Vec3 leaflet_normal{0.0f};
    // Optional per-molecule arrays, empty when unused (kept out of the 40-byte Molecule):
    std::vector<Anchor> anchors; // declash resolve: the pose the anchor spring pulls back to
    std::vector<uint8_t> fixed;  // 1 = never moves (still pushes the others)
    PeriodicBox periodic;        // disabled by default: open space
    // Per type (empty, or one per type): the regions its atoms must stay in (constraints.hpp);
    // the solver turns violations into pushes like contacts.
    std::vector<ConstraintSet> type_constraints;

    size_t atom_count() const;
};

constexpr double pi = 3.14159265358979323846;

// +1 for the outer leaflet, -1 for the inner one, 0 for none: the sign of the head direction
// relative to the radial direction.
inline float leaflet_sign(Leaflet leaflet) { return float(int(leaflet)); }

// Some unit vector perpendicular to the unit vector v (the same one every time for a given v).
Vec3 any_perpendicular(Vec3 v);

// World position of a body-frame point of a molecule: position + rotate(orientation, body).
// The one place this transform is written (the solver and the writers call it).
inline Vec3 world_point(const glm::mat3& rotation, Vec3 position, Vec3 body) {
    return Vec3(rotation[0][0] * body.x + rotation[1][0] * body.y + rotation[2][0] * body.z + position.x,
                rotation[0][1] * body.x + rotation[1][1] * body.y + rotation[2][1] * body.z + position.y,
                rotation[0][2] * body.x + rotation[1][2] * body.y + rotation[2][2] * body.z + position.z);
}

// World coordinates of every atom, in molecule order.
void world_coordinates(const Scene& scene, std::vector<float>& x, std::vector<float>& y,
                       std::vector<float>& z);

// Shortest rotation taking unit vector `from` onto unit vector `to` (any half turn when opposite).
Quat rotation_between(Vec3 from, Vec3 to);

class Random;
// A rotation drawn uniformly from all rotations (Shoemake's quaternion; three draws of rng).
Quat uniform_rotation(Random& rng);

// Reorders the molecules along a Morton (Z-order) curve of their positions, so molecules close in
// the list are close in space and the contact pass, which walks molecules in list order, reads
// neighbouring atoms from cache. Stable and deterministic. Throws std::invalid_argument when the
// scene has anchors or fixed flags (they would have to be permuted too).
void sort_molecules_spatially(Scene& scene);

// First atom index of every molecule in the flat, molecule-ordered atom arrays
// (size molecules+1; the atoms of molecule m are [offsets[m], offsets[m+1])).
std::vector<uint32_t> atom_offsets(const Scene& scene);

} // namespace declash
