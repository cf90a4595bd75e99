// Planar periodic bilayers (declash bilayer): two leaflets of rigid lipids with the membrane
// normal along z and the mid-plane at z = 0, water and ions above and below, proteins inserted.
//
// A bilayer is built as a generated Packmol-style input (pack.hpp), so that one constraint
// model, one solver run and one success test serve `pack` and `bilayer`:
//   - each lipid conformer of each leaflet is a structure; its lipids are held by planar leaflet
//     springs (Scene::leaflet_normal = z; the vesicle's springs with the sphere flattened): the
//     centroid within `leeway` Å of its height with the head atom on the phosphate plane, the
//     axis within `leeway_angle` of the normal; conformers of one species may swap in pose trials;
//   - water and ions are structures inside the two slabs |z| >= water_from of the box, so that
//     nothing of them enters the hydrophobic core;
//   - a protein is a structure placed from its file (z along the normal, the mid-plane at the
//     file's z = 0: the OPM/PPM convention), fixed or a free rigid body that keeps its orientation.
// The box is periodic on every axis (pbc); lipids may straddle its x and y boundaries.
// Units: Å, degrees, mol/L, g/cm^3.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "declash/builders/membrane_protein.hpp"
#include "declash/builders/pack.hpp"
#include "declash/builders/solution.hpp"
#include "declash/builders/water_box.hpp"

namespace declash {

// (solute_density, solution.hpp, counts the water that solute atoms reaching into the water
// slabs displace.)
constexpr double water_density = 1.0;      // g/cm^3
constexpr double hydrophobic_core = 10.0;   // Å: no water within this of the mid-plane
// How far (a fraction) a leaflet's area per lipid may be from the asked one when the counts
// are given (issue 22: within 2 %).
constexpr double max_area_per_lipid_error = 0.02;

// The factor on the van der Waals radii of `--radii vdw` (docs/bilayer.md, "Radii": the
// largest OpenMM CHARMM36 force of the model as written, measured against the scale).
constexpr double default_bilayer_radius_scale = 0.85;
// The hydrogens' radius of `--radii vdw` (Å; measured the same way).
constexpr double default_bilayer_hydrogen_radius = 0.7;

struct BilayerRequest {
    std::string upper = "POPC";   // lipid mix of the upper leaflet (lipid_mix.hpp syntax)
    std::string lower;            // of the lower leaflet; empty: the same as the upper
    double size_x = 0, size_y = 0;// Å, box edges in the membrane plane; 0: from the counts
    // Lipids in both leaflets (without proteins), a square box of lipids / 2 x the area per
    // lipid: ceil(lipids / 2) in the upper leaflet, floor in the lower. 0: from the size.
    uint64_t lipids = 0;
    // Lipids of each leaflet (without proteins; both or neither, instead of size and lipids): a
    // square box of their mean x the area per lipid, each leaflet's area per lipid within
    // max_area_per_lipid_error of the asked one.
    uint64_t lipids_upper = 0, lipids_lower = 0;
    // A box that is not whole tiles of a tiled leaflet's patch: "tiles" rounds it to whole tiles
    // (as OpenMM's addMembrane does; the count is the tiles'), "asked" cuts the leaflets from the
    // tiling at its edges with room at the seams (the box as asked, up to 1.9 % fewer lipids than
    // the area's count; refused where the box is too small for its seams). The per-leaflet
    // counts always cut. docs/bilayer.md, "The box": the cut jammed in some boxes that the
    // tiles resolve, so it is not the default.
    std::string box = "tiles";
    double area_per_lipid = 65.0; // Å^2 per lipid in each leaflet, measured outside proteins
    double water = 0;             // Å of water beyond each leaflet's phosphate plane; 0: none
    double salt = 0.15;           // mol/L of NaCl in the water (with water only)
    std::string water_file;       // one water molecule's PDB; empty: OpenMM's tip3p.pdb
    std::vector<MembraneProtein> proteins; // membrane_protein.hpp
    bool fixed_proteins = false;  // proteins never move (else rigid bodies that keep their
                                  // orientation)
    double tolerance = 1.8;       // Å, minimum distance between atoms of different molecules
                                  // (see docs/bilayer.md: rigid equilibrated lipids jam at 2.0)
    // "uniform": every pair of atoms of different molecules keeps `tolerance`. "vdw": per-atom
    // radii (bilayer_atom_radius: hydrogens hydrogen_radius, other atoms radius_scale x their
    // van der Waals radius, Bondi), and a pair keeps max(r_i + r_j, tolerance). So two hydrogens
    // keep the tolerance, a pair of heavy atoms radius_scale x its van der Waals distance (from
    // 2.4 Å at 0.8), a hydrogen and a heavy atom hydrogen_radius + radius_scale x r (at least the
    // tolerance).
    std::string radii = "uniform";
    double radius_scale = default_bilayer_radius_scale; // [0.1, 3] factor on the vdW radii (vdw)
    double hydrogen_radius = default_bilayer_hydrogen_radius; // Å, [0, 2] (vdw)
    double leeway = 3.0;          // Å, a lipid's centroid from its height in the leaflet
    double leeway_angle = 25.0;   // degrees, lipid axis from the membrane normal
    double leaflet_gap = 3.0;     // Å between the leaflets' mean chain ends (lipids not from a patch)
    std::string head_atom;        // empty: P
    uint64_t seed = 1;
};

// What the molecules of a structure are.
enum class BilayerRole : uint8_t { upper_lipid, lower_lipid, water, sodium, chloride, protein };
const char* bilayer_role_name(BilayerRole role);

// The radius (Å) an atom of `element` has under `--radii vdw` (BilayerRequest::radii): a
// hydrogen (H, D) hydrogen_radius, any other element scale x vdw_radius. (The tolerance is the
// pairs' floor.)
float bilayer_atom_radius(const std::string& element, double scale, double hydrogen_radius);

struct BilayerBuild {
    PackInput input;                       // the generated input (pbc, tolerance, structures)
    std::vector<PackStructureFile> files;  // one per structure
    PackScene pack;                        // placed, ready for the solver (per-atom radii
                                           // with --radii vdw: pack.uniform_radius false)
    std::string radii = "uniform";         // the request's radii, radius_scale, hydrogen_radius
    double radius_scale = 1, hydrogen_radius = 0;
    std::vector<BilayerRole> role;         // per structure
    std::vector<std::string> species;      // per structure: lipid species label, else ""
    std::vector<uint32_t> head_atom;       // per structure: the head atom (lipids), else 0
    std::vector<uint32_t> tail_atom[2];    // per structure: the terminal carbons of the two
                                           // chains (C2n, C3n), or the head atom when absent
    double box[3] = {0, 0, 0};             // Å: x in [0, box0], y in [0, box1], z in [-box2/2, box2/2]
    double box_asked[2] = {0, 0};          // Å, the box in the plane the request asked for
                                           // (--size); 0 when lipid counts were asked instead
    // How the tiled leaflets fill the box: "whole tiles" (the box asked is a whole number of
    // tiles of the patch within 1e-3 Å, or it was rounded to whole tiles because it is too small
    // to cut: a note says so), "cut" (cut from the tiling at the box's edges with room left at
    // the seams, see bilayer.cpp), or "" (no leaflet is tiled: a lattice).
    std::string tiling;
    std::string tiled_from[2];             // per leaflet (upper, lower): the patch species it is
                                           // tiled from (choose_tiles, borrow_tiling), or "" (a lattice)
    double cut_offset[2] = {0, 0};         // Å, with "cut": where the box's corner lies in the tiling
    uint64_t cut_trimmed[2] = {0, 0};      // per leaflet, with "cut": lipids taken out at the seams
    uint64_t cut_added[2] = {0, 0};        // per leaflet, with "cut": lipids put into the largest gaps
    uint64_t cut_seam_pairs = 0;           // with "cut": atom pairs of different lipids under the
                                           // tolerance near the seams, as laid out (before the solver)
    double z_upper = 0, z_lower = 0;       // Å, the phosphate planes
    double water_from = 0;                 // Å, water and ions keep |z| >= this
    bool water_tiled = false;              // the water was tiled from an equilibrated box (its slab
                                           // has no wall at the lateral periodic boundary)
    uint64_t lipids[2] = {0, 0};           // upper, lower
    double lipid_area[2] = {0, 0};         // Å^2 of each leaflet outside proteins
    uint64_t waters = 0, sodium = 0, chloride = 0;
    double net_charge = 0;                 // e, of lipids and proteins (before ions)
    std::vector<uint64_t> displaced;       // per protein copy: lipids it displaced (both leaflets)
    std::vector<std::string> protein_names;// per protein copy: "FILE copy N"
    std::vector<std::string> notes;        // choices made, charges' sources
    // The axis cosines of the patches' own lipids, per leaflet (the measure of
    // BilayerQuality::cos_median / cos_min), when the leaflet's species include a patch.
    bool patch_cos[2] = {false, false};
    double patch_cos_median[2] = {0, 0}, patch_cos_min[2] = {0, 0};
};

// Reads the species, water and proteins and builds the scene. Throws std::runtime_error (bad
// files, impossible sizes) naming what is wrong.
BilayerBuild build_bilayer(const BilayerRequest& request);

// Model quality measured on final coordinates (per atom in molecule order).
struct BilayerQuality {
    double area_per_lipid[2] = {0, 0};     // Å^2, upper and lower: leaflet area / lipids
    double thickness = 0;                  // Å, mean head atom z of the upper minus the lower leaflet
    // Lipid axis (the mid-point of the two chain ends to the head atom) . leaflet normal; the
    // type's up axis where a species has no chain-end carbons.
    double cos_median[2] = {0, 0}, cos_min[2] = {0, 0};
    double head_offset_max = 0;            // Å, largest |head z - phosphate plane|
    // Water in each slab (|z| >= water_from, upper and lower): the mass of the waters whose
    // oxygen is there over the slab's volume less that of the lipid and protein atoms there
    // (mass / solute_density), as the build counted them.
    double water_density[2] = {0, 0};      // g/cm^3
    // Bulk water: beyond the 99.9th percentile of the lipid and protein atoms of that side up
    // to the box's z edge (no solute volume), where the packing's layers make it noisy.
    double bulk_density[2] = {0, 0};       // g/cm^3
    double bulk[2][2] = {{0, 0}, {0, 0}};  // Å, z range of each bulk slab
    uint64_t water_atoms_in_core = 0;      // water and ion atoms with |z| < hydrophobic_core
    // Lipid atoms inside a protein's footprint in their 4 Å slice of z (the protein's atoms as
    // 0.9 Å discs on a 1 Å raster, the holes they enclose filled): reported; it also counts
    // atoms in grooves of the surface, so it is not a pass condition.
    uint64_t lipid_atoms_in_protein = 0;
};
// `pack` is build.pack or the scene it became (after a solver run and any removals).
BilayerQuality measure_bilayer(const BilayerBuild& build, const PackScene& pack, const float* x,
                               const float* y, const float* z);

} // namespace declash
