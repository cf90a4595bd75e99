// Assemblies of rigid bodies read from a structure file: how atoms group into bodies (each
// residue or each chain), the per-atom radii of a radius mode, selections of fixed residues, and
// the Scene of rigid bodies with anchors that `declash resolve` solves. Used by `declash check`
// and `declash resolve`.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "declash/engine/scene.hpp"
#include "declash/engine/settings.hpp"
#include "declash/io/structure_edit.hpp"
#include "declash/io/structure_io.hpp"

namespace declash {

// What one rigid body is.
enum class RigidUnit {
    residue, // every residue (of every chain) is a body
    chain,   // every chain is a body; chains are told apart by name (auth_asym_id in mmCIF), so
             // a chain's ligands and waters that carry its name belong to it
};

const char* to_string(RigidUnit unit);
bool parse_rigid_unit(const std::string& text, RigidUnit& out);

// Body id of every residue of the table: the residue's own index, or the index of its chain
// name in order of first appearance. Body ids are 0..bodies-1.
std::vector<uint32_t> residue_bodies(const std::vector<ResidueLabel>& residues, RigidUnit unit);

// Body id of every atom of the table.
std::vector<uint32_t> atom_bodies(const AtomTable& table, RigidUnit unit);

// Per-atom radii (Å): the van der Waals radius of each element times `scale`.
std::vector<float> vdw_radii(const std::vector<std::string>& elements, float scale);

// Residues named by a selection: comma-separated items, each "A" (every residue of chain A),
// "A/12" (residue 12 of chain A; with an insertion code "A/12B") or "A/10-20" (residues 10 to 20
// of chain A, insertion codes included). Returns one flag per residue. Throws
// std::runtime_error for a malformed item or one that names nothing in the structure.
std::vector<uint8_t> select_residues(const std::vector<ResidueLabel>& residues,
                                     const std::string& selection);

// The rigid bodies of a structure as a solver scene. Coordinates are shifted by `origin` (the
// centre of the atoms' bounding box) so that floats keep their precision far from 0.
struct AssemblyScene {
    Scene scene;                         // one MoleculeType per body; anchors = input poses
    std::vector<uint32_t> body_of_residue;
    std::vector<uint32_t> body_of_atom;  // per table atom
    std::vector<uint8_t> fixed;          // per body (also scene.fixed)
    double origin[3] = {0, 0, 0};        // Å
    std::vector<double> centroid;        // 3 per body: input centroid (Å, unshifted)
    std::vector<uint32_t> first_residue, last_residue; // per body, indices into residues
    std::vector<uint32_t> atoms;         // per body
};

// Builds the bodies: body b's type holds its atoms relative to their centroid, its molecule sits
// at the centroid with the identity orientation, its anchor is that pose. fixed_residues (one
// flag per residue, or empty) fixes every body that contains a flagged residue.
AssemblyScene build_assembly_scene(const AtomTable& table, const double* x, const double* y,
                                   const double* z, RigidUnit unit,
                                   const std::vector<uint8_t>& fixed_residues);

// The motion of every body from its anchor pose to its current pose (identity when it did not
// move, and always for fixed bodies).
std::vector<RigidMotion> body_motions(const AssemblyScene& assembly);

// Per-atom floats relative to the assembly's origin (for clash checks with full precision).
void shifted_coordinates(const AssemblyScene& assembly, const std::vector<double>& x,
                         const std::vector<double>& y, const std::vector<double>& z,
                         std::vector<float>& fx, std::vector<float>& fy, std::vector<float>& fz);

} // namespace declash
