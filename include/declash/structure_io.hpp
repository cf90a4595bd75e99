// Reading molecules from PDB/mmCIF (plain or .gz) and writing scenes as mmCIF, through gemmi.
// gemmi is included only by src/structure_io.cpp (its headers compile slowly).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "declash/scene.hpp"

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

// One molecule type per selected residue (first model; first alternate location). The up axis
// runs from the tail point to the head atom: the tail point is the midpoint of the two terminal
// tail carbons (CHARMM/Lipid-style names C2n and C3n, largest n) when both exist, otherwise the
// centroid. Throws std::runtime_error with a message naming the file on any problem.
// `notes` receives what was chosen on the user's behalf.
std::vector<MoleculeType> read_molecule_types(const MoleculeSelection& selection,
                                              std::vector<std::string>* notes = nullptr);

// Atoms of a structure file with the residue each belongs to, for clash checks.
struct ResidueLabel {
    std::string chain, name, seqid; // seqid includes the insertion code
};
struct AtomTable {
    std::vector<float> x, y, z;
    std::vector<uint32_t> residue;     // index into residues
    std::vector<std::string> atom_name;
    std::vector<ResidueLabel> residues;
    std::vector<std::string> notes;    // choices made while reading (models, altlocs)
};
AtomTable read_atom_table(const std::string& path);

// Refuses (std::runtime_error) an output path that is a directory, in a missing or unwritable
// directory, or that exists while overwrite is false. Call before any long work.
void check_output_path(const std::string& path, bool overwrite);

// Writes the scene as mmCIF: one residue per molecule (chains of at most 9999 residues), the
// original atom names and elements. Written to a temporary file next to `path` and renamed
// into place, so a failure never leaves a partial file or touches an existing one.
void write_scene_mmcif(const Scene& scene, const std::string& path, const std::string& title);

// Writes text to path atomically in the same way (reports, presets).
void write_file_atomically(const std::string& path, const std::string& text);

} // namespace declash
