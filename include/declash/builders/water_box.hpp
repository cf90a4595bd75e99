// Water from an equilibrated box, tiled over a region as gmx solvate and OpenMM's addSolvent fill
// one (src/builders/water_box.cpp). The bilayer's water comes from here; the box is OpenMM's
// tip3p.pdb (895 TIP3P waters in a 30 Å cube, 0.992 g/cm³) unless the user gives another.
//
// What tile_water does, in order:
//   - the region's brick is covered by tiles of the box; each column of tiles along z is the box
//     turned by a random one of its cell's symmetries and shifted through its cell, the columns'
//     z shifts spread evenly over the cell (one per equal part, in random order), so the tiles'
//     density profiles do not repeat (a 2 Å slab of a 30 Å box holds about 60 waters, ±13 %), and
//     a column is one periodic box along z, with no seam across it;
//   - candidates: waters whose centroid lies in the brick and whose every atom passes the
//     region's test;
//   - left out: waters within the contact distance of a solute atom (uniform: the tolerance plus
//     a margin for the written file's rounding; with radii: max(r_i + r_j, tolerance) plus it),
//     then the second of two whose first atoms (the oxygens) are closer than 1 Å, nearly one on
//     the other, where tiles meet. Closer pairs at the seams are the solver's: leaving out one of
//     every pair closer than the box's own closest (2.4 Å) made the bulk 1-2 % lighter.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "declash/engine/random.hpp"
#include "declash/engine/scene.hpp"
#include "declash/io/pack_input.hpp"

namespace declash {

constexpr double water_molar_mass = 18.015; // g/mol
constexpr double water_molarity = 55.51;    // mol/L of water at 1.0 g/cm^3
// OpenMM's equilibrated TIP3P box (Debian's python3-simtk): the default water of every builder.
constexpr const char* default_water_box = "/usr/lib/python3/dist-packages/openmm/app/data/tip3p.pdb";

// The water of a file: one molecule (its first residue, 3 atoms, 18.015 g/mol), and when the
// file is an equilibrated box of them (a CRYST1 cell with right angles and more than one water,
// every residue with the first one's elements in order), each of its waters as a pose of that
// molecule (the centroid wrapped into the cell, the orientation).
struct WaterSource {
    PackStructureFile molecule;
    std::vector<std::pair<Vec3, Quat>> box; // empty: the file is one molecule, not a box
    double edge[3] = {0, 0, 0};             // Å, the box's cell
    double density = 0;                     // g/cm³ of the box
};

// Reads it. Throws std::runtime_error naming the file: missing or unreadable, a first residue
// that is not a water, a box residue unlike the first, a box density outside 0.5-1.5 g/cm³.
WaterSource read_water_source(const std::string& path);

struct WaterTiling {
    double corner[3] = {0, 0, 0};   // Å, the brick's lowest corner
    double size[3] = {0, 0, 0};     // Å, its edges (> 0)
    double periodic[3] = {0, 0, 0}; // Å, the model's periodic cell, for the distance searches
    std::function<bool(const Vec3&)> atom_in_region; // each atom of a kept water passes; null: all do
    const std::vector<double>* solute_xyz = nullptr;  // atoms to keep clear of, 3 per atom (Å)
    const std::vector<float>* solute_radius = nullptr; // per solute atom (Å); null: uniform
    std::vector<float> water_radius; // per atom of the molecule (Å), with solute_radius
    double tolerance = 2.0;          // Å, the least distance of any pair
    double margin = 0.004;           // Å added to every contact distance
};

struct TiledWater {
    std::vector<std::pair<Vec3, Quat>> poses; // centroid and orientation, in tiling order
    std::vector<Vec3> first_atoms;            // per pose: where its first atom (the oxygen) is
    uint64_t near_solute = 0;                 // left out within the contact distance of a solute atom
    uint64_t near_copies = 0;                 // left out nearly on another water at a seam
};

// Tiles `water` (a box: water.box not empty) over the request's region with rng's draws.
// Throws std::runtime_error for a region of more than 4e9 waters.
TiledWater tile_water(const WaterSource& water, const WaterTiling& request, Random& rng);

// What each tiled water becomes when ions take the places of random waters.
enum class TiledKind : uint8_t { water, sodium, chloride };

// Of `waters` tiled waters, `sodium` then `chloride` drawn at random (a partial shuffle of the
// indices with rng) become those ions, the rest stay water; one kind per tiled water, in order.
// Throws std::invalid_argument when the ions are not fewer than the waters.
std::vector<TiledKind> choose_ion_places(size_t waters, uint64_t sodium, uint64_t chloride, Random& rng);

// The ions for `waters` waters: `salt` mol/L as pairs = salt x waters / 55.51, plus counter-ions
// for the solutes' `net_charge` (e), rounded to a whole charge (a note in `notes` when it was
// not whole). Every builder with water and salt counts them so (bilayer, vesicle).
struct IonCounts {
    uint64_t pairs = 0, sodium = 0, chloride = 0;
    int64_t charge = 0; // the whole charge neutralised
};
IonCounts salt_and_counter_ions(double salt, double waters, double net_charge, std::vector<std::string>& notes);

// The atoms of a structure file about their centroid (the body frame of a rigid type).
std::vector<Vec3> body_frame(const PackStructureFile& f);

// The proper rotations that map an orthorhombic cell of these edges onto itself about its
// centre: the 24 of a cube, fewer when edges differ (axes swap only where their edges match).
std::vector<glm::mat3> cell_symmetries(const double edge[3]);

} // namespace declash
