// declash pack: Packmol's input language, its structure files, the scene it describes, and
// Packmol's success test.
//
//   parse_pack_input   the .inp text -> PackInput (every keyword of Packmol's parser is known;
//                      an unknown one or a malformed line is a PackInputError with its line)
//   read_pack_structure a structure file (PDB or xyz) -> PackStructureFile (records kept
//                      verbatim for the writer, CONECT as Packmol stores it)
//   build_pack_scene   PackInput + files -> a Scene of rigid molecules with region constraints,
//                      placed in their regions (random, on a jittered lattice), fixed molecules
//                      posed with Packmol's Euler convention; infeasible inputs are refused
//   check_packing      Packmol's success test on given coordinates (e.g. as written, rounded)
//
// Molecules are in Packmol's output order: structures in input order, copies in order, atoms in
// file order. Units: Å, degrees in the input.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "declash/constraints.hpp"
#include "declash/scene.hpp"
#include "declash/solver.hpp"

namespace declash {

// An error in the input, with the 1-based line it is on (0: not tied to a line).
class PackInputError : public std::runtime_error {
public:
    PackInputError(int line, const std::string& message);
    int line;
};

// One `structure ... end structure` block.
struct PackStructure {
    int line = 0;               // line of `structure`
    std::string path;           // as written in the input
    uint64_t number = 1;        // copies
    bool fixed = false;         // `fixed x y z a b g`
    double fixed_pose[6] = {0, 0, 0, 0, 0, 0}; // Å and radians (the input gives radians)
    bool center = false;        // `center` / `centerofmass`: the file's centroid goes to x y z
    std::vector<ConstraintSet::Entry> constraints; // atoms: 0-based indices in the file
    std::vector<int> constraint_lines;             // input line of each constraint
    int resnumbers = -1;        // 0..3 as Packmol; -1: not given (Packmol's default rule)
    char chain = '#';           // '#': not given
    bool changechains = false;
    std::string segid;
    bool connect = true;        // `connect no` drops its CONECT records
    double radius = -1;         // Å, every atom's radius; < 0: tolerance / 2
    bool rotation_constrained[3] = {false, false, false}; // x, y, z
    double rotation_bounds[3][2] = {{0, 0}, {0, 0}, {0, 0}}; // degrees: centre, half width
    // Not Packmol keywords (the parser never sets them); for builders that generate inputs:
    bool place = true;               // false: build_pack_scene leaves these molecules at the
                                     // origin, and the caller poses them before solving
    bool inside_periodic_box = true; // false: under pbc, no inside-box constraint on every atom
                                     // (the molecules may straddle the periodic boundary)
    double jitter = 0.1;             // random offset of each start point, in lattice spacings
                                     // (larger: fewer layers left in a liquid, more to resolve)
};

struct PackInput {
    double tolerance = 2.0;     // Å, minimum distance between atoms of different molecules
    double precision = 0.01;    // Packmol's success threshold (Å^2 and penalty units)
    uint64_t seed = 1234567;    // Packmol's default seed
    bool seed_from_clock = false; // `seed -1`
    std::string output;         // `output`
    std::string filetype = "pdb"; // pdb, xyz (tinker) or mmcif (declash's extension)
    bool periodic = false;      // `pbc`
    double pbc_lo[3] = {0, 0, 0}, pbc_hi[3] = {0, 0, 0};
    bool avoid_overlap = true;
    bool add_box_sides = false;
    double add_box_sides_fix = 0.0; // Å added to each side
    bool add_amber_ter = false, amber_ter_preserve = false;
    bool hexadecimal_indices = false;
    bool ignore_conect = false, non_standard_conect = false;
    int64_t nloop = -1, maxit = -1; // Packmol's optimiser budget; -1: not given
    std::vector<PackStructure> structures;
    std::vector<std::string> notes; // one line per keyword accepted but mapped or ignored
};

// Parses Packmol's input text (comments start with #; keywords are case-insensitive).
PackInput parse_pack_input(const std::string& text);

// A structure file, as Packmol reads it.
struct PackStructureFile {
    std::string path;                 // resolved path
    std::vector<std::string> records; // PDB: each ATOM/HETATM line padded to 80 columns
    std::vector<std::string> elements;// element symbols (PDB columns 77-78, else from the name)
    std::vector<std::string> names;   // atom names (xyz: the element)
    std::vector<double> x, y, z;      // Å, as in the file
    std::vector<std::vector<uint32_t>> conect; // per atom: bonded atoms (0-based), in record order
    std::vector<std::string> ter_after; // per atom: "TER" when a TER record follows (amber_ter_preserve)
    std::string residue_name;         // of the first atom
    int first_residue = 1, last_residue = 1; // PDB residue numbers of the first and last atom
    bool pdb = true;
};

// Reads a PDB (ATOM/HETATM columns 31-54) or xyz file. Throws PackInputError(line) with the
// structure's input line for a missing, empty, truncated or non-finite file.
PackStructureFile read_pack_structure(const std::string& path, const std::string& filetype,
                                      int input_line, bool read_conect, bool non_standard_conect);

// Where a path in the input is looked for: as given (relative to the working directory, as
// Packmol does), then relative to the input file's folder. Empty when neither exists.
std::string resolve_pack_path(const std::string& path, const std::string& input_dir);

// The scene of a parsed input.
struct PackScene {
    Scene scene;                       // one type per structure; fixed flags; constraints
    std::vector<uint32_t> structure_of;// per molecule: its structure index
    std::vector<uint32_t> copy_of;     // per molecule: 0-based copy number within its structure
    std::vector<float> atom_radius;    // per atom in molecule order (Å)
    bool uniform_radius = true;        // every radius is tolerance / 2
    std::vector<std::string> notes;
};

// Builds the molecules, poses the fixed ones and places the free ones inside their regions.
// Throws PackInputError for inputs that are infeasible before any work (molecules more than the
// region holds, a fixed molecule outside the periodic box, an unbounded region, ...).
PackScene build_pack_scene(const PackInput& input, const std::vector<PackStructureFile>& files,
                           uint64_t seed);

// Packmol's rotation matrix for `fixed` (its eulerfixed: counter-clockwise about x by a, y by b,
// z by g), as a quaternion (body -> world).
Quat packmol_fixed_rotation(double a, double b, double g);

// The solver settings of a pack run: the overlap model, the contact distance = tolerance plus
// a clearance for the 0.001 Å rounding of the written file (or per-atom radii when `radius`
// is used), free orientations in pose trials.
constexpr double pack_rounding_clearance = 0.004; // Å
SolverSettings pack_solver_settings(const PackInput& input, const PackScene& pack, uint64_t seed,
                                    int threads);

// Runs the solver until the packing rests, the iteration cap, or no progress: the count of
// molecules in clash or out of their regions has not reached a new low for `stall_iterations`.
struct PackRunResult {
    RunResult run;
    bool stalled = false;      // stopped for lack of progress
    uint32_t best_unresolved = 0; // lowest count of colliding + out-of-region molecules seen
};
PackRunResult run_pack(Solver& solver, uint32_t stall_iterations,
                       const std::function<void(const StepStatus&, double seconds)>& progress);

// Packmol's success test on per-atom coordinates in molecule order.
struct PackViolation {
    std::string what;  // "distance" or "constraint"
    uint32_t molecule_a = 0, atom_a = 0; // 0-based molecule index and atom within it
    uint32_t molecule_b = 0, atom_b = 0; // distance only
    double value = 0;  // distance (Å) or penalty
    std::string constraint; // constraint only: its text
};
struct PackCheck {
    bool passed = false;
    uint64_t distance_violations = 0;   // pairs with tol^2 - d^2 >= precision (minimum image)
    uint64_t constraint_violations = 0; // atoms with penalty >= precision
    double min_distance = -1;           // Å, closest pair of different molecules (-1: none near)
    double max_distance_measure = 0;    // max(tol^2 - d^2, 0) over pairs
    double max_penalty = 0;             // largest per-atom penalty
    std::vector<PackViolation> worst;   // a few of the worst, distances first
};
PackCheck check_packing(const PackInput& input, const PackScene& pack, const float* x,
                        const float* y, const float* z, int threads);

// Molecules in violation: per molecule, the pairs (too close to another molecule) and atoms
// (outside a region) it takes part in, by Packmol's measures, from all violating pairs.
struct PackUnresolved {
    std::vector<uint32_t> score; // per molecule: violating pairs + atoms outside
    std::vector<std::pair<uint32_t, uint32_t>> pairs; // violating molecule pairs (with repeats)
    std::vector<uint64_t> per_structure; // molecules with a violation, per structure
};
PackUnresolved find_unresolved(const PackInput& input, const PackScene& pack, const float* x,
                               const float* y, const float* z, int threads);

// Removes the molecules with gone[m] != 0 from pack (and from the per-atom x, y, z if given).
void remove_molecules(PackScene& pack, const std::vector<uint8_t>& gone, std::vector<float>* x = nullptr,
                      std::vector<float>* y = nullptr, std::vector<float>* z = nullptr);

// --remove-unresolved: removes free molecules, the most violating first, until no violation is
// left (fixed molecules are never removed). Returns the removed molecules' indices (ascending,
// in the scene as it was); pack and x, y, z (per atom) lose them.
std::vector<uint32_t> remove_unresolved(const PackInput& input, PackScene& pack,
                                        std::vector<float>& x, std::vector<float>& y,
                                        std::vector<float>& z, int threads);

} // namespace declash
