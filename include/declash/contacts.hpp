// Contact detection and per-atom reaction forces (thesis Alg. 4.4), by grid or brute force.
//
// Both passes share one force law per model (HOOMD-style evaluator), so they differ only in how
// candidate pairs are found. Pairs of atoms with the same body id (same molecule) are skipped.
#pragma once

#include <cstddef>
#include <cstdint>

#include "declash/cell_grid.hpp"
#include "declash/scene.hpp"
#include "declash/settings.hpp"

namespace declash {

// Per-atom result of the contact pass. 32 bytes; written once per atom, in atom (molecule) order,
// so the per-molecule sum that follows is a segmented sum over contiguous atoms.
struct AtomContact {
    float force[3];  // Å (thesis: force scaled by k_force; overlap: summed half-overlap pushes)
    float torque[3]; // about the molecule's centre (thesis: scaled by k_torque)
    uint32_t contacts; // atoms of other molecules closer than the contact distance
    float overlap2;    // Å^2, sum over those contacts of (contact distance - d)^2
};

// Atom positions in molecule order plus what the force laws need about each atom's molecule.
struct ContactInput {
    const float* x;
    const float* y;
    const float* z;
    const uint32_t* body;   // molecule index of each atom
    const Vec3* centres;    // world position of each molecule's centre
    size_t atoms;
    // Optional per-atom radii (Å, already scaled; molecule order): a pair is in contact when
    // d < r_i + r_j - settings.radii.tolerance. Null: the uniform contact_distance (the thesis).
    const float* radius = nullptr;
};

// Largest contact distance any pair of `in` can have: the grid's cell size must be at least
// this (the contact_distance when in.radius is null, else 2 * max radius - tolerance).
float max_contact_distance(const ContactInput& in, const SolverSettings& settings);

// The molecules whose atoms a grid pass evaluates (atoms of the others are left as they are).
struct MoleculeSubset {
    const uint32_t* molecules;  // molecule indices, ascending
    size_t count;
    const uint32_t* first_atom; // per molecule + 1: atom ranges
    // Optional: for every contact with a molecule m that has evaluated[m] == 0, touched[m] is
    // set to 1 (so the caller can evaluate it next). Both null = not tracked.
    const uint8_t* evaluated;
    uint8_t* touched;
};

// Grid pass over the atoms of `subset`: `grid` must have been built from the same positions
// and bodies.
void contacts_grid(const CellGrid& grid, const ContactInput& in, const MoleculeSubset& subset,
                   const SolverSettings& settings, AtomContact* out, int threads);

// Brute-force O(N^2) reference pass with the same force law.
void contacts_brute_force(const ContactInput& in, const SolverSettings& settings, AtomContact* out,
                          int threads);

} // namespace declash
