// Assemblies of rigid bodies read from a structure file: how atoms group into bodies (each
// residue or each chain) and the per-atom radii of a radius mode. Used by `declash check` and
// `declash resolve`.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "declash/settings.hpp"
#include "declash/structure_io.hpp"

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

} // namespace declash
