// Leaflet springs (thesis Alg. 4.5): per molecule, a force toward its target radius and a torque
// toward its target orientation, active only outside the leeways epsilon1 (Å) and epsilon2 (deg).
#pragma once

#include "declash/engine/scene.hpp"
#include "declash/engine/settings.hpp"

namespace declash {

// How far a molecule is from its place in its leaflet.
struct LeafletError {
    float radial = 0.0f;     // Å, distance from the centre minus the target radius
    Vec3 radial_dir{0.0f};   // unit vector from the scene centre to the molecule
    float angle = 0.0f;      // rad, between the molecule's up axis and its target direction
    Vec3 axis{0.0f};         // unit rotation axis that turns the up axis toward the target
};

// Spherical leaflets (vesicles) when `plane_normal` is zero: the radial direction points from
// the centre to the molecule and the radius is their distance. Planar leaflets (bilayers) when it
// is a unit vector: the radial direction is the normal and the "radius" the signed height
// (position - centre) . normal, so an inner (lower) leaflet has a negative target radius.
LeafletError leaflet_error(const Molecule& molecule, const MoleculeType& type, Vec3 centre,
                           Vec3 plane_normal = Vec3(0.0f));

// True when the molecule is within both leeways (molecules without a leaflet always are).
bool within_leeway(const Molecule& molecule, const LeafletError& error,
                   const SolverSettings& settings);

struct SpringResult {
    Vec3 force{0.0f};  // Å per step (added to the position by the integrator)
    Vec3 torque{0.0f}; // rotation vector, rad per step (axis * angle)
};

// Thesis Alg. 4.5: force = -+p * k_spring (p relative to the centre: magnitude grows with the
// radius, not with the error); torque = axis * angle * k_spring_torque.
SpringResult thesis_spring(const Molecule& molecule, const LeafletError& error, Vec3 centre,
                           const SolverSettings& settings);

// Overlap model: corrects a fraction of the radial error and of the tilt per step.
SpringResult overlap_spring(const Molecule& molecule, const LeafletError& error,
                            const SolverSettings& settings);

// ---- Anchor springs (declash resolve) ------------------------------------------------------
// A molecule with an anchor is pulled back toward the anchor's pose, only for the part of its
// displacement beyond leeway_position (Å) and of its rotation beyond leeway_angle (degrees),
// at the rates of SolverSettings::anchor. The solver applies it to colliding molecules only,
// capped at half of their contact push (Solver::add_anchor_spring). Anchored molecules count as
// in place wherever they are (resolving the clashes comes first; the report gives the
// displacements).

// How far a molecule is from its anchor pose.
struct AnchorError {
    Vec3 offset{0.0f};   // Å, position - anchor position
    float distance = 0;  // Å, |offset|
    float angle = 0;     // rad, [0, pi]: rotation from the current orientation to the anchor's
    Vec3 axis{0.0f};     // unit world axis of that rotation (any unit vector when angle = 0)
};

AnchorError anchor_error(const Molecule& molecule, const Anchor& anchor);

SpringResult anchor_spring(const Molecule& molecule, const Anchor& anchor,
                           const SolverSettings& settings);

} // namespace declash
