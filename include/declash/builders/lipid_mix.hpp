// Lipid mixes for membranes: parsing "--lipid POPC:0.7,DOPC:0.2,POPE:0.1" (names of Debian's
// python3-simtk lipid patches, or FILE[:RESNAME] paths, each with a fraction) and reading every
// species' conformers.
#pragma once

#include <string>
#include <vector>

#include "declash/io/structure_io.hpp"
#include "declash/builders/vesicle.hpp"

namespace declash {

// Directory of the lipid patches of Debian's python3-simtk (OpenMM's app data).
extern const char* const builtin_lipid_directory;
// Names that resolve to a patch in that directory (NAME.pdb): POPC DPPC DOPC POPE DMPC DLPC DLPE.
const std::vector<std::string>& builtin_lipid_names();

struct LipidMixSettings {
    // Fractions may miss 1 by this much (e.g. 0.33,0.33,0.33) and are then normalised, with a
    // note; a larger miss is an error.
    double fraction_sum_tolerance = 0.01;
};

// One species as the user named it.
struct LipidSpeciesSpec {
    std::string label;           // residue name to write; empty: decided when read (see below)
    MoleculeSelection selection; // file and residue name in the file
    double fraction = 1.0;
    bool builtin = false;        // named by one of builtin_lipid_names()
};

// Parses a comma-separated list of ITEM[:FRACTION]; ITEM is a built-in name (its file is
// selected, whatever residue name the file uses: POPE.pdb says POP, as POPC.pdb does) or
// FILE[:RESNAME]. A single item may omit its fraction (1); in a list every item needs one.
// A trailing ":NUMBER" is always a fraction, so a residue named by digits is written
// FILE:RESNAME:FRACTION. Throws std::invalid_argument naming the bad item. Notes receive the
// normalisation of fractions that missed 1 by less than the tolerance.
std::vector<LipidSpeciesSpec> parse_lipid_mix(const std::string& spec,
                                              std::vector<std::string>* notes = nullptr,
                                              const LipidMixSettings& settings = {});

// Reads every species' conformers (`head_atom` and `atom_radius` go into each selection).
// Residue names written: a built-in species writes its name (POPC, POPE, ...); a file species
// writes its residue name, or its file's name in capitals (without extensions) when another
// species already writes that residue name. Two species that would still write the same name
// (the same file and residue listed twice) are an error.
std::vector<LipidSpecies> read_lipid_mix(const std::vector<LipidSpeciesSpec>& specs,
                                         const std::string& head_atom, float atom_radius,
                                         std::vector<std::string>* notes = nullptr);

} // namespace declash
