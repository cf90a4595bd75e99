// Packmol's input language and its structure files, and the packing they describe (PackScene:
// the data the writer, the checker and the builder share).
//
//   parse_pack_input    the .inp text -> PackInput (every keyword of Packmol's parser is known;
//                       an unknown one or a malformed line is a PackInputError with its line)
//   read_pack_structure a structure file (PDB, mmCIF or xyz; plain or gzip) -> PackStructureFile
//                       (PDB records kept verbatim for the writer, CONECT as Packmol stores it)
#pragma once

#include <cstdint>
#include <stdexcept>
#include <limits>
#include <string>
#include <vector>

#include "declash/engine/constraints.hpp"
#include "declash/engine/scene.hpp"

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
    uint64_t number = 1;        // copies (with `molarity`: set by resolve_pack_concentrations)
    bool number_given = false;  // `number` is in the block
    // `molarity M` (not Packmol's): mol/L in the free volume of the structure's region; the count
    // follows from it (and counter-ions are added), see resolve_pack_concentrations. 0: not given.
    double molarity = 0;
    int molarity_line = 0;
    // `charge Q` (not Packmol's): net charge of one molecule in e; NaN: from the file
    double charge = std::numeric_limits<double>::quiet_NaN();
    bool fixed = false;         // `fixed x y z a b g`
    double fixed_pose[6] = {0, 0, 0, 0, 0, 0}; // Å and radians (the input gives radians)
    bool center = false;        // `center` / `centerofmass`: the file's centroid goes to x y z
    std::vector<ConstraintSet::Entry> constraints; // atoms: 0-based indices in the file
    std::vector<int> constraint_lines;             // input line of each constraint
    // Per constraint: the mesh file of `inside|outside surface FILE` as written (empty for other
    // shapes); load_pack_surfaces (surface_read.hpp) reads it into the constraint's `surface`.
    std::vector<std::string> constraint_files;
    int resnumbers = -1;        // 0..3 as Packmol; -1: not given (Packmol's default rule)
    char chain = '#';           // '#': not given
    bool changechains = false;
    std::string segid;
    bool connect = true;        // `connect no` drops its CONECT records
    double radius = -1;         // Å, every atom's radius; < 0: tolerance / 2
    std::string restart_from, restart_to; // `restart_from FILE` / `restart_to FILE` (empty: none)
    int restart_from_line = 0, restart_to_line = 0;
    // Flexible molecules (Packmol.jl's `rotatable I J`, 1-based atoms of the file, stored 0-based):
    // the bonds the molecule turns about; declash packs a library of torsion conformers of them
    // (builders/torsion_conformers.hpp) and swaps among them. `bond_distance D` (Packmol.jl's):
    // bonds are atom pairs closer than D Å when the file has no CONECT records (0: covalent
    // radii). `conformers N` (declash's): the library's size, the file's own conformer included.
    std::vector<std::pair<uint32_t, uint32_t>> rotatable;
    int rotatable_line = 0;
    double bond_distance = 0;
    uint32_t conformers = 100;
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
    std::string filetype = "pdb"; // pdb, xyz (tinker) or mmcif
    bool filetype_given = false;  // `filetype` is in the input (else pdb, Packmol's default)
    bool periodic = false;      // `pbc` or `unitcell`
    double pbc_lo[3] = {0, 0, 0}, pbc_hi[3] = {0, 0, 0}; // triclinic: the cell's brick
    // A non-orthogonal cell (`unitcell a b c alpha beta gamma`, `pbc dodecahedron D`,
    // `pbc octahedron D`; centred at the origin, as Packmol.jl's unitcell): cell.triclinic is
    // then true and cell is the scene's periodic box (unit_cell.hpp); cell_keyword the words.
    PeriodicBox cell;
    std::string cell_keyword;
    bool avoid_overlap = true;
    bool add_box_sides = false;
    double add_box_sides_fix = 0.0; // Å added to each side
    bool add_amber_ter = false, amber_ter_preserve = false;
    bool hexadecimal_indices = false;
    bool ignore_conect = false, non_standard_conect = false;
    int64_t nloop = -1, maxit = -1; // Packmol's optimiser budget; -1: not given
    bool check = false;         // `check`: write the starting point without solving
    // `writeout N` / `writebad`: every N solver iterations the try so far is written to
    // OUTPUT_FORCED when it is a new best (writebad: always); 0: never (writebad alone: 10)
    int64_t writeout = 0;
    bool writebad = false;
    // `restart_from FILE` / `restart_to FILE` for the whole system (every free molecule, in
    // input order); empty: none
    std::string restart_from, restart_to;
    int restart_from_line = 0, restart_to_line = 0;
    std::vector<PackStructure> structures;
    std::vector<std::string> notes; // one line per keyword accepted but mapped or ignored
};

// Parses Packmol's input text (comments start with #; keywords are case-insensitive).
PackInput parse_pack_input(const std::string& text);

// The format a structure file is read in: by its extension (.pdb/.ent, .cif/.mmcif, .xyz, each
// also with .gz), else by `filetype` ("pdb", "mmcif" or "xyz"), as Packmol reads every file as
// its filetype.
std::string pack_structure_format(const std::string& path, const std::string& filetype);

// A structure file, as Packmol reads it.
struct PackStructureFile {
    std::string path;                 // resolved path
    std::string format = "pdb";       // "pdb", "mmcif" or "xyz"
    std::vector<std::string> records; // PDB: each ATOM/HETATM line padded to 80 columns (mmCIF:
                                      // made from its atoms; xyz: none)
    std::vector<std::string> elements;// element symbols (PDB columns 77-78, else from the name)
    std::vector<std::string> element_symbols; // as gemmi reads each record (columns 77-78, else
                                      // its inference from the name; X when unknown): mmCIF's
    std::vector<std::string> names;   // atom names (xyz: the element)
    std::vector<double> x, y, z;      // Å, as in the file
    std::vector<std::vector<uint32_t>> conect; // per atom: bonded atoms (0-based), in record order
                                      // (mmCIF: from its covalent _struct_conn rows)
    std::vector<std::string> ter_after; // per atom: "TER" when a TER record follows (amber_ter_preserve)
    // Per atom, what the mmCIF writer labels it with (PDB: from the record's columns; xyz: MOL 1):
    std::vector<std::string> residue_names; // PDB columns 18-21 trimmed; mmCIF label_comp_id
    std::vector<int> residue_numbers; // PDB columns 23-26 (1 when unreadable); mmCIF auth_seq_id
    std::vector<std::string> chains;  // PDB column 22 trimmed; mmCIF auth_asym_id
    std::vector<char> altlocs;        // PDB column 17; '\0': none
    std::vector<char> insertion_codes;// PDB column 27; ' ': none
    std::vector<uint8_t> hetatm;      // 1: HETATM (xyz: every atom)
    std::vector<float> occupancy, b_factor; // PDB columns 55-60, 61-66 (1 and 0 when blank)
    std::vector<signed char> charges; // PDB columns 79-80 ("2+", "1-"); 0: none
    double cell[3] = {0, 0, 0};       // Å, the a, b and c edges of the file's cell (PDB: a CRYST1
                                      // record before the first atom; 0 when there is none or it
                                      // does not parse)
    bool cell_orthogonal = false;     // the cell's angles are all 90 degrees
    std::string residue_name;         // of the first atom
    int first_residue = 1, last_residue = 1; // PDB residue numbers of the first and last atom
    bool pdb = true;                  // records are there (PDB or mmCIF): a PDB can be written
    std::vector<std::string> notes;   // what reading inferred (mmCIF: elements from names, ...)
};

// Reads a PDB (ATOM/HETATM columns 31-54), mmCIF (through gemmi: the first model, every atom
// of it) or xyz file, plain or gzip, in the format pack_structure_format gives. Throws
// PackInputError(line) with the structure's input line for a missing, empty, truncated,
// malformed or non-finite file.
PackStructureFile read_pack_structure(const std::string& path, const std::string& filetype,
                                      int input_line, bool read_conect, bool non_standard_conect);

// The residues of a PDB structure file, each as a file of its own (records, names, coordinates
// and the CONECT bonds inside the residue). A residue is a run of records with the same columns
// 18-27 (name, chain, number, insertion code).
std::vector<PackStructureFile> split_residues(const PackStructureFile& f);

// The mmCIF part of read_pack_structure (src/io/pack_structure_mmcif.cpp, where gemmi is).
PackStructureFile read_pack_mmcif(const std::string& path, int input_line, bool read_conect);

// The element gemmi reads for each PDB record (gemmi's PDB reader on the records); empty when
// gemmi cannot read them one atom per record.
std::vector<std::string> gemmi_pdb_elements(const std::vector<std::string>& records);

// The text of a structure file, decompressed when it is gzip (a PackInputError(input_line) when it
// cannot be read).
std::string read_pack_structure_text(const std::string& path, int input_line);

// Where a path in the input is looked for: as given (relative to the working directory, as
// Packmol does), then relative to the input file's folder. Empty when neither exists.
std::string resolve_pack_path(const std::string& path, const std::string& input_dir);

// One molecule of a Packmol restart file: the centre of its atoms (Å, unit masses) and the
// Euler angles of its rotation (radians; engine/orientation_bounds.hpp), world = centre +
// R(beta, gama, teta) * (file atom - file centroid). Packmol writes one line per free molecule,
// `6(tr1,es23.16)`: x y z beta gama teta (src/output.f90), and reads them list-directed.
struct PackRestartPose {
    double centre[3] = {0, 0, 0};
    double beta = 0, gama = 0, teta = 0;
};

// Reads a restart file that must hold `molecules` poses: one line of 6 numbers each (blank lines
// skipped; Fortran's 1.0D+00 exponents read). Throws PackInputError(input_line) naming the file's
// line for a missing file, a line that is not 6 finite numbers, or a count other than `molecules`.
std::vector<PackRestartPose> read_pack_restart(const std::string& path, size_t molecules, int input_line);

// The text of a restart file, byte for byte as Packmol's `6(tr1,es23.16)` writes it.
std::string format_pack_restart(const std::vector<PackRestartPose>& poses);

// The scene of a parsed input.
struct PackScene {
    Scene scene;                       // one type per structure (then the extra conformers of
                                       // flexible ones); fixed flags; constraints
    std::vector<uint32_t> structure_of;// per molecule: its structure index
    std::vector<uint32_t> copy_of;     // per molecule: 0-based copy number within its structure
    std::vector<float> atom_radius;    // per atom in molecule order (Å)
    bool uniform_radius = true;        // every radius is tolerance / 2
    float radius_floor = 0;            // Å, per-atom radii: a pair also fails closer than this
                                       // (d < max(r_i + r_j, radius_floor); 0: none)
    std::vector<std::string> notes;
    // Flexible structures (`rotatable`): per structure, its conformers' types (the file's own
    // first, type index = structure index; empty for a rigid structure). The extra conformers'
    // types follow the structures' in scene.types, with the structure's constraints.
    std::vector<std::vector<uint32_t>> conformer_types;
};

} // namespace declash
