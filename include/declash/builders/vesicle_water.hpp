// Water and ions for a resolved vesicle (declash vesicle --water): the lumen and a shell of
// water outside, in a cubic periodic box (src/builders/vesicle_water.cpp).
//
// The box is centred on the vesicle, its edge twice the farthest lipid atom's distance plus the
// shell thickness. Water is tiled from an equilibrated box (builders/water_box.hpp) clear of the
// lipid atoms, inside the inner head atoms' sphere less `gap` (the lumen) and outside the outer
// head atoms' sphere plus `gap` (as the bilayer's water starts 2 Å beyond its phosphate planes;
// a leaflet's head sphere is the median of its lipids' head radii). Na+ and Cl- take the places
// of random waters: salt x waters / 55.51 pairs. The lipids' charge is not counted: the built-in
// lipids are zwitterions, and a note says so for a lipid file. The waters and ions become types
// of their own (HOH, SOD, CLA; a lumen and an outer type of each, held inside or outside its
// sphere), the lipids are fixed, and the scene gets the periodic box.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "declash/engine/scene.hpp"

namespace declash {

struct VesicleWaterRequest {
    double thickness = 0;   // Å of water beyond the farthest lipid atom; 0: no water
    double salt = 0.15;     // mol/L of NaCl
    std::string water_file; // an equilibrated water box (PDB); empty: OpenMM's tip3p.pdb
    double gap = 2.0;       // Å between a leaflet's head sphere and its water
    double net_charge = 0;  // e of the solutes (the inserted proteins): counter-ions neutralise it
};

struct VesicleWater {
    double box = 0;                       // Å, the cube's edge
    double lumen_radius = 0;              // Å: lumen water inside this sphere (0: no lumen)
    double shell_radius = 0;              // Å: outer water outside this one
    uint64_t lumen_waters = 0, outer_waters = 0, sodium = 0, chloride = 0;
    uint64_t near_lipids = 0, near_copies = 0; // tiled waters left out (water_box.hpp)
    double box_density = 0;               // g/cm³ of the tiled box
    std::vector<std::string> notes;
};

// Refuses a request before any work: std::invalid_argument for a thickness outside 3-1000 Å or
// salt outside 0-5 mol/L, std::runtime_error for a water file that is unreadable or not an
// equilibrated box (the file is read).
void check_vesicle_water_request(const VesicleWaterRequest& request);

// Adds them to `scene`, whose lipids sit at their resolved poses (every molecule so far has a
// leaflet). atom_radius: the BodyAtom radius of the new atoms (the lipids'); tolerance: the
// contact distance (Å). Throws std::runtime_error for an unreadable water file or a box too
// large; std::invalid_argument for bad numbers (thickness < 3 Å or > 1000, salt outside 0-5).
VesicleWater add_vesicle_water(Scene& scene, const VesicleWaterRequest& request, float atom_radius,
                               double tolerance, bool builtin_lipids, uint64_t seed);

} // namespace declash
