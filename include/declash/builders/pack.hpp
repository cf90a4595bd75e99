// declash pack, the scene: the molecules of a parsed Packmol input placed in their regions, and
// the solver settings of a pack run. The input language and structure files are in
// io/pack_input.hpp, Packmol's success test in builders/pack_check.hpp, the run loop and
// --remove-unresolved in runs/pack_solve.hpp.
//
//   build_pack_scene   PackInput + files -> a Scene of rigid molecules with region constraints,
//                      placed in their regions (random, on a jittered lattice), fixed molecules
//                      posed with Packmol's Euler convention; infeasible inputs are refused
//
// Molecules are in Packmol's output order: structures in input order, copies in order, atoms in
// file order. Units: Å, degrees in the input.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "declash/engine/settings.hpp"
#include "declash/io/pack_input.hpp"

namespace declash {

// A rigid type's reach from its body-frame atoms (centred at their centroid): the bounding
// radius and, along its up axis `up` (unit; z unless its rules give it an axis), the extents and
// the head height (pack's types, and the waters and ions other builders add).
void measure_pack_type(MoleculeType& t, Vec3 up = Vec3(0, 0, 1));

// Builds the molecules, poses the fixed ones and places the free ones inside their regions.
// Throws PackInputError for inputs that are infeasible before any work (molecules more than the
// region holds, a fixed molecule outside the periodic box, an unbounded region, ...).
//
// start_poses (optional, per structure): the poses of a structure's molecules read from a restart
// file (one per copy); an empty entry: placed as usual.
//
// Molecules whose constraints name some of their atoms (a lipid's head and tail rules) start in
// the orientation that best satisfies those rules: see PackPlacementSettings.
struct PackPlacementSettings {
    // Uniform random orientations drawn after the first, and then random turns about the best
    // so far, their angles shrinking geometrically from first_turn_degrees to last_turn_degrees;
    // the best is the one of least Packmol penalty of the named atoms, and the search stops at
    // the first that satisfies every rule. 0 and 0: the first uniform random orientation.
    int orientation_draws = 31;
    int orientation_turns = 32;
    double first_turn_degrees = 30; // degrees
    double last_turn_degrees = 2;   // degrees
    // Molecules whose atom rules hold them along an axis (ConstraintSet::axis: a lipid's head and
    // tail rules on one sphere centre or one plane normal) start as a layer, upright along it at
    // the height the rules want, with a random spin: on a golden-angle spiral over the sphere
    // spread by sphere_spread_iterations rounds of repulsion, or on a hexagonal lattice over the
    // plane. A 3D lattice cut by a thin shell starts them at uneven density. false: the 3D lattice.
    bool layers = true;
    int sphere_spread_iterations = 30;
};
PackScene build_pack_scene(const PackInput& input, const std::vector<PackStructureFile>& files,
                           uint64_t seed, const std::vector<std::vector<PackRestartPose>>& start_poses = {},
                           const PackPlacementSettings& placement = {});

// PackScene::atom_radius of a scene: each atom's BodyAtom::radius, per atom in molecule order.
std::vector<float> atom_radii_in_molecule_order(const Scene& scene);

// Concentrations (`molarity M`, not a Packmol keyword): each such structure's count is
// round(M * N_A * V / 1e27) with V its region's free volume in Å^3: the volume where every atom of
// the molecule may go (its rules on all its atoms, and the periodic box), measured on a grid of
// at most 2^24 points, less the volume of the fixed molecules' atoms inside it (mass /
// solute_density, as `declash bilayer` counts its water). Then the net charge of everything
// (each molecule's `charge`, else solution.hpp's molecule_charge) is neutralised by adding
// counter-ions to the first `molarity` structure of the opposite charge. Nothing changes without
// `molarity`. Returns one note per count decided; throws PackInputError when a region is
// unbounded or its free volume holds no molecule.
std::vector<std::string> resolve_pack_concentrations(PackInput& input, const std::vector<PackStructureFile>& files);

// The poses of the free molecules as Packmol's restart_to writes them: every free molecule in
// scene order (structure < 0) or those of one structure; each rotation's Euler angles taken
// within its constrain_rotation bounds.
std::vector<PackRestartPose> pack_restart_poses(const PackScene& pack, int64_t structure);

// Packmol's rotation matrix for `fixed` (its eulerfixed: counter-clockwise about x by a, y by b,
// z by g), as a quaternion (body -> world).
Quat packmol_fixed_rotation(double a, double b, double g);

// constrain_rotation's bounds of a structure (degrees in the input, radians here), in Packmol's
// free-molecule Euler angles (engine/orientation_bounds.hpp).
OrientationBounds pack_orientation_bounds(const PackStructure& st);

// The solver settings of a pack run: the overlap model, the contact distance = tolerance plus
// a clearance for the 0.001 Å rounding of the written file (or per-atom radii when `radius`
// is used), free orientations in pose trials.
constexpr double pack_rounding_clearance = 0.004; // Å
SolverSettings pack_solver_settings(const PackInput& input, const PackScene& pack, uint64_t seed,
                                    int threads);

} // namespace declash
