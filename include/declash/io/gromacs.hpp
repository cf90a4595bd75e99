// GROMACS output (src/io/gromacs.cpp): a force field's residue topologies (.rtp) read at run time
// from a GROMACS installation, lipid molecule types generated from them as pdb2gmx generates
// them (angles, proper dihedrals and 1-4 pairs from the bond graph, per the rtp's
// [ bondedtypes ]), a structure's atoms matched to an rtp residue by its bond graph (so any atom
// naming maps onto the force field's), the .gro coordinate file and the .top that lists the
// molecules in the .gro's order. No force-field data lives in declash: it is read from the
// installation (default /usr/share/gromacs/top).
#pragma once

#include <array>
#include <cstdint>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include "declash/io/chunked_output.hpp"

namespace declash {

// The rtp's [ bondedtypes ]: function types and generation rules (pdb2gmx's meaning).
struct RtpBondedTypes {
    int bond = 1, angle = 1, dihedral = 1, improper = 1;
    int all_dihedrals = 0; // 1: every proper dihedral of the bond graph is kept
    int nrexcl = 3;
    int hh14 = 1;          // 1: 1-4 pairs between two hydrogens too
    int remove_dih = 0;    // 1: drop a proper dihedral on the same bond as an improper
};

struct RtpAtom {
    std::string name, type;
    double charge = 0;
    int charge_group = 0;
};

// One residue of an .rtp: atoms in the order the topology numbers them, bonds and impropers by
// atom index. Only single-residue molecules are supported (no -/+ neighbour references).
struct RtpResidue {
    std::string name;
    std::vector<RtpAtom> atoms;
    std::vector<std::array<uint32_t, 2>> bonds;
    std::vector<std::array<uint32_t, 4>> impropers;
    std::vector<std::string> elements; // per atom, from its type's mass (atomtypes.atp)
};

struct RtpFile {
    RtpBondedTypes types;
    std::map<std::string, RtpResidue> residues;
};

// Reads an .rtp file; elements of the atoms from `masses` (atomtypes.atp: type -> mass). Throws
// std::runtime_error naming the file and line on text it cannot read, or a residue that
// references a neighbouring residue's atoms or has [ angles ] / [ dihedrals ] of its own.
RtpFile read_rtp(const std::string& path, const std::map<std::string, double>& masses);
// atomtypes.atp: type -> mass.
std::map<std::string, double> read_atomtype_masses(const std::string& path);
// The element of a mass (H C N O P S and the usual ions); "" when none is within 0.1 u.
std::string element_of_mass(double mass);

// What pdb2gmx would generate for a residue as one molecule.
struct MoleculeTypeCounts {
    size_t atoms = 0, bonds = 0, pairs = 0, angles = 0, dihedrals = 0, impropers = 0;
    double charge = 0;
};
// The [ moleculetype ] text of a residue (named after it), and its counts.
std::string format_moleculetype(const RtpResidue& residue, const RtpBondedTypes& types,
                                MoleculeTypeCounts* counts = nullptr);

// Matches a structure's atoms (elements and bonds: bonds[i] the atoms bonded to i) to an rtp
// residue: returns, per rtp atom in its order, the structure's atom index. Throws
// std::runtime_error (starting with `what`) when the atom counts, elements or bond graphs differ,
// or when two atoms the graph cannot tell apart have different types or charges in the rtp.
std::vector<uint32_t> match_to_rtp(const RtpResidue& residue, const std::vector<std::string>& elements,
                                   const std::vector<std::vector<uint32_t>>& bonds,
                                   const std::string& what);

// The GROMACS top directory: `given` if not empty, else $GMXLIB, else $GMXDATA/top, else
// /usr/share/gromacs/top. Not checked here.
std::string gromacs_top_dir(const std::string& given);

// One kind of molecule as GROMACS sees it: its [ moleculetype ] name, residue name, atom names
// in topology order, and per topology atom the structure file's atom index.
struct GromacsSpecies {
    std::string moleculetype, residue;
    std::vector<std::string> names;
    std::vector<uint32_t> order;
};

// The .gro: a title, the atom count, per atom "%5d%-5s%5s%5d%8.3f%8.3f%8.3f" (residue numbers
// 1.. one per molecule and atom numbers 1.., both modulo 100,000 as GROMACS writes them;
// coordinates in nm), then the box line. Per molecule m, species_of[m] gives its species; its
// atoms' coordinates (Å, per atom in molecule order from atom_offset[m]) are written in the
// species' order. Chunked as the other writers.
void write_gro(TextSink& out, const std::vector<GromacsSpecies>& species,
               const std::vector<uint32_t>& species_of, const std::vector<uint32_t>& atom_offset,
               const double* x, const double* y, const double* z, const double box[3],
               const std::string& title, const WriteSettings& settings = {});
void write_gro(std::FILE* out, const std::vector<GromacsSpecies>& species,
               const std::vector<uint32_t>& species_of, const std::vector<uint32_t>& atom_offset,
               const double* x, const double* y, const double* z, const double box[3],
               const std::string& title, const WriteSettings& settings = {});

// The .top: a title comment, #include "FF.ff/forcefield.itp", the given [ moleculetype ] texts,
// #include "FF.ff/INCLUDE" for each include (water, ions), [ system ] and [ molecules ]: one
// line per run of consecutive molecules of one moleculetype, in the .gro's order.
std::string format_top(const std::string& forcefield, const std::vector<std::string>& moleculetypes,
                       const std::vector<std::string>& includes, const std::vector<GromacsSpecies>& species,
                       const std::vector<uint32_t>& species_of, const std::string& title);

// Rounds a coordinate (Å) to the 0.001 nm a .gro holds.
double round_to_gro(double v);
// The solver's clearance above the tolerance for that rounding: a distance moves at most
// 2 * sqrt(3) * 0.005 = 0.0173 Å.
constexpr double gro_rounding_clearance = 0.02; // Å

} // namespace declash
