// Contact detection and per-atom reaction forces (thesis Alg. 4.4), by grid or brute force.
//
// Both passes share one force law per model (HOOMD-style evaluator), so they differ only in how
// candidate pairs are found. Pairs of atoms with the same body id (same molecule) are skipped.
// With ContactInput::periodic every pair is taken at its minimum image (the grid pass through a
// periodic grid's ghost images, the brute force by the PeriodicBox formula).
#pragma once

#include <cstddef>
#include <cstdint>

#include "declash/engine/cell_grid.hpp"
#include "declash/engine/scene.hpp"
#include "declash/engine/settings.hpp"

namespace declash {

// Per-atom result of the contact pass (recorded only on request: tests, debugging views).
struct AtomContact {
    float force[3];  // Å (thesis: force scaled by k_force; overlap: summed half-overlap pushes)
    float torque[3]; // about the molecule's centre (thesis: scaled by k_torque)
    uint32_t contacts; // atoms of other molecules closer than the contact distance
    float overlap2;    // Å^2, sum over those contacts of (contact distance - d)^2
};

// Per-molecule sums over its atoms that have contacts, in atom order (so they do not depend on
// the thread count): what the per-molecule stage needs, without storing anything per atom.
struct MoleculeContact {
    double force[3] = {0, 0, 0};
    double torque[3] = {0, 0, 0};
    double lever2 = 0;     // Å^2, sum of |atom - centre|^2 over touching atoms
    double overlap2 = 0;   // Å^2, sum of the atoms' overlap2
    uint32_t touching = 0; // atoms with at least one contact
    uint64_t contacts = 0; // directed atom-atom contacts
};

// The molecules of a contact pass.
struct ContactInput {
    const Vec3* centres;        // per molecule: world position of its centre
    const uint32_t* first_atom; // per molecule + 1: atom ranges
    size_t molecules;
    // Brute force (and the grid pass in a periodic box): positions and molecule of every atom,
    // in atom order, never wrapped.
    const float* x = nullptr;
    const float* y = nullptr;
    const float* z = nullptr;
    const uint32_t* body = nullptr;
    // Optional per-atom radii (Å, already scaled; atom order): a pair is in contact when
    // d < r_i + r_j - settings.radii.tolerance. Null: the uniform contact_distance (the thesis).
    const float* radius = nullptr;
    float max_radius = 0.0f; // Å, the largest of radius[] (set with radius)
    // Optional periodic box (not owned; null or disabled: open space). Every pair is taken at its
    // minimum image: the force law sees dx = x_i - image of x_j, and the centre direction of
    // the overlap law is taken between molecule i and the same image of molecule j. The grid
    // pass then needs a periodic grid (grid_set_periodic_box) and x, y, z above.
    const PeriodicBox* periodic = nullptr;
};

// Largest contact distance any pair of `in` can have: the grid's cell size must be at least
// this (the contact_distance when in.radius is null, else 2 * max radius - tolerance).
float max_contact_distance(const ContactInput& in, const SolverSettings& settings);

// The molecules a pass evaluates (the results of the others are left as they are).
struct MoleculeSubset {
    const uint32_t* molecules;  // molecule indices, ascending
    size_t count;
    // Optional: for every contact with a molecule m that has evaluated[m] == 0, touched[m] is
    // set to 1 (so the caller can evaluate it next). Both null = not tracked.
    const uint8_t* evaluated = nullptr;
    uint8_t* touched = nullptr;
};

// Where a pass writes: per-molecule sums (required) and per-atom results (optional, atom order).
struct ContactOutput {
    MoleculeContact* molecules;
    AtomContact* atoms = nullptr;
};

// Grid pass over the atoms of `subset`; `grid` must have been built from the current positions
// with atom ids = atom indices and body ids = molecule indices.
void contacts_grid(const CellGrid& grid, const ContactInput& in, const MoleculeSubset& subset,
                   const SolverSettings& settings, const ContactOutput& out, int threads);

// The two grids of an active-set step (solver.cpp): `resting`, built at the last full rebuild,
// whose entries of the molecules that moved since are removed (grid_remove_atom), and `active`,
// those molecules' atoms at their current positions, built this step from input elements whose
// atoms are active_atom[element] (so active slot j holds atom active_atom[active.sorted_atom[j]]).
// Both periodic or both open, body ids = molecule indices, cell sizes at least the search
// distance.
struct ActiveSetGrids {
    const CellGrid* resting;
    const CellGrid* active;
    const uint32_t* active_atom;
};

// Grid pass over the atoms of `subset` against both grids: every candidate is found once, in one
// of them, so the contacts are those of a full grid pass, and so are the sums, bit for bit (an
// atom's terms are summed in fixed point: the order of the candidates does not matter). Needs the atoms' current real positions and molecules
// in atom order (in.x, in.y, in.z, in.body) for every atom.
void contacts_active_set(const ActiveSetGrids& grids, const ContactInput& in,
                         const MoleculeSubset& subset, const SolverSettings& settings,
                         const ContactOutput& out, int threads);

// Brute-force O(N^2) reference pass over all molecules with the same force law.
void contacts_brute_force(const ContactInput& in, const SolverSettings& settings,
                          const ContactOutput& out, int threads);

} // namespace declash
