// Reading molecules and atom tables from PDB/mmCIF (plain or .gz), through gemmi (in
// src/io/structure_read.cpp; its headers compile slowly, so no header here includes them).
// Writing: output_files.hpp (files of a run, gzip) and mmcif_write.hpp (scenes as mmCIF).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "declash/engine/elements.hpp"
#include "declash/engine/scene.hpp"

namespace declash {

// The embedded default lipid source: Debian's python3-simtk POPC patch (128 conformers).
extern const char* const default_lipid_file;
extern const char* const default_lipid_residue;

struct MoleculeSelection {
    std::string path;
    std::string residue_name; // empty: the most common residue name that is not water or an ion
    std::string head_atom;    // empty: P if present, else the atom farthest from the centroid
    float atom_radius = 1.0f; // Å, radius given to every atom
};

// "FILE[:RESNAME]" -> path and residue name.
MoleculeSelection parse_molecule_spec(const std::string& spec);

// The lipid of a vesicle: `spec` as "FILE[:RESNAME]", or the default lipid file and residue when
// it is empty; every atom gets `atom_radius` (Å). Used by the viewer and the benchmarks.
MoleculeSelection lipid_selection(const std::string& spec, const std::string& head_atom,
                                  float atom_radius);

// One molecule type per selected residue (first model; first alternate location). The up axis
// runs from the tail point to the head atom: the tail point is the midpoint of the two terminal
// tail carbons (CHARMM/Lipid-style names C2n and C3n, largest n) when both exist, otherwise the
// centroid. Throws std::runtime_error with a message naming the file on any problem.
// `notes` receives what was chosen on the user's behalf.
std::vector<MoleculeType> read_molecule_types(const MoleculeSelection& selection,
                                              std::vector<std::string>* notes = nullptr);

// Number n of a CHARMM-style tail carbon name "C<chain><n>" for chain '2' or '3', else -1 (the
// terminal tail carbons are the largest n of each chain).
int tail_carbon_index(const std::string& name, char chain);

// Atoms of a structure file with the residue each belongs to, for clash checks.
struct ResidueLabel {
    std::string chain, name, seqid; // seqid includes the insertion code
};
struct AtomTable {
    // Å, relative to `origin` (the centre of the atoms' bounding box), so that floats keep
    // their precision in files placed far from 0; file coordinate = origin + x.
    std::vector<float> x, y, z;
    double origin[3] = {0, 0, 0};
    std::vector<uint32_t> residue;     // index into residues
    std::vector<std::string> atom_name;
    std::vector<std::string> element;  // element symbol as gemmi reads it ("X" when unknown)
    std::vector<ResidueLabel> residues;
    std::vector<std::string> notes;    // choices made while reading (models, altlocs)
    // The file's unit cell (CRYST1 / _cell): a b c (Å), alpha beta gamma (degrees); has_cell
    // false when the file has none (or gemmi's 1 x 1 x 1 default).
    bool has_cell = false;
    double cell[6] = {0, 0, 0, 90, 90, 90};
};
AtomTable read_atom_table(const std::string& path);

// Refuses (std::runtime_error, naming the path) an input path that does not exist, is a
// directory or is an empty file.
void check_input_file(const std::string& path);

} // namespace declash
