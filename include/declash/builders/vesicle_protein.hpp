// Membrane proteins across a vesicle's bilayer (declash vesicle --protein;
// src/builders/vesicle_protein.cpp).
//
// Each --protein FILE[:COUNT] is read as `declash bilayer --protein` reads it (membrane_protein.hpp:
// a PDB in the OPM/PPM convention, z along the membrane normal, the file's z = 0 at the
// mid-plane). The copies of all proteins go to points of the mid-plane sphere chosen one after
// the other by farthest-point sampling (of 256 uniform candidates per copy, the one farthest, in
// mid-plane chords less both lateral radii, from the copies before; the first a uniform point),
// all drawn from the seed; each copy is turned so that the file's z axis is the outward normal
// there, spun about it by a random angle, with the point (centroid x, centroid y, 0) of the
// file on the sphere. The lipids it displaces follow the bilayer's footprint rule in the
// tangent plane at that point: the copy's atoms in the outer leaflet's slab (0 to the outer head
// atoms' median height above the mid-plane + 4 Å) and the inner one's, as discs of
// footprint_radius(contact distance), holes filled, grown by half a lipid's width (√apl / 2);
// a lipid of a leaflet whose centroid, in that copy's frame, is on the copy's side of the
// centre and inside the grown footprint of its leaflet is removed. Each protein is one rigid
// type (its atoms about their centroid, its residues and chains kept for the writer) that keeps
// the orientation it was placed with (ConstraintSet::fixed_orientation) and is otherwise free.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "declash/builders/membrane_protein.hpp"
#include "declash/engine/scene.hpp"
#include "declash/io/mmcif_write.hpp"

namespace declash {

struct VesicleProteinCopy {
    Vec3 normal{0.0f, 0.0f, 1.0f};  // unit, outward: where on the mid-plane sphere it sits
    float spin = 0;                 // radians about the normal
    Quat orientation{1, 0, 0, 0};   // body -> world (the file's z onto the normal, then the spin)
    Vec3 position{0.0f};            // world position of the type's centroid
    uint64_t displaced = 0;         // lipids removed for it (filled by insert_vesicle_proteins)
};

struct VesicleProtein {
    MembraneProtein spec;
    MembraneProteinFile read;
    std::vector<VesicleProteinCopy> copies;
};

struct VesicleProteinPlan {
    double radius = 0; // Å, the mid-plane
    std::vector<VesicleProtein> proteins;
};

// Parses and reads every spec and places the copies on the sphere of `radius` about the origin.
// Throws, naming the problem, std::invalid_argument for a bad spec (parse_membrane_protein; @X,Y
// is refused: a vesicle has no box coordinates), a protein whose lateral radius exceeds half the
// mid-plane radius or that reaches the centre, copies that do not fit side by side (mid-plane
// chords less both lateral radii under `tolerance`); std::runtime_error for a file
// read_membrane_protein refuses.
VesicleProteinPlan plan_vesicle_proteins(const std::vector<std::string>& specs, double radius, double tolerance,
                                         uint64_t seed);

// Inserts the planned copies into a built vesicle (lipids only, about scene.centre): removes the
// displaced lipids (molecule order kept), appends one type per protein and one molecule per
// copy, and sets scene.type_constraints (the lipid types' conformer groups by residue name, as the
// solver pairs conformers without constraints; fixed_orientation for the proteins). Fills each
// copy's `displaced`. Returns per type what the writer needs (write_scene_mmcif's residues and
// bonds; empty for the lipids). Throws std::runtime_error when the proteins displace every
// lipid of a leaflet.
struct VesicleProteinTypes {
    SceneResidues residues;                                   // the protein types' residues and chains
    std::vector<std::vector<std::pair<uint32_t, uint32_t>>> bonds; // their files' CONECT bonds (e.g.
                                                              // disulfides, which readers do not infer)
};
VesicleProteinTypes insert_vesicle_proteins(Scene& scene, VesicleProteinPlan& plan, double area_per_lipid,
                                            float atom_radius, double tolerance);

} // namespace declash
