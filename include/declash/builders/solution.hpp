// Solutions: the net charge of a molecule read from a structure file, and how many molecules a
// concentration asks for in a volume. Shared by `declash pack` (`molarity`, `charge`) and
// `declash bilayer` (its ions and counter-ions); docs/pack.md gives the convention.
#pragma once

#include <cstdint>
#include <string>

#include "declash/io/pack_input.hpp"

namespace declash {

constexpr double avogadro = 6.02214076e23;        // 1/mol
constexpr double cubic_angstrom_per_litre = 1e27; // Å^3 in 1 L
// Å^3 per (g/mol) at 1 g/cm^3: 1e24 / N_A.
constexpr double cubic_angstrom_per_dalton = 1e24 / avogadro;
// Density of solute atoms (lipid head groups, proteins), for the volume they take from a solvent
// (mass / density): 1.35 g/cm^3, the density of proteins (partial specific volume 0.74 cm^3/g)
// and close to that of phosphatidylcholine head groups (Kucerka et al. 2008: 331 A^3 for the
// 268 g/mol of choline, phosphate, glycerol and carbonyls: 1.34 g/cm^3).
constexpr double solute_density = 1.35; // g/cm^3

// Sum of a file's formal charges (PDB columns 79-80, mmCIF pdbx_formal_charge); false when no
// atom gives one.
bool formal_charge(const PackStructureFile& f, double& charge);

// Net charge of a protein at pH 7 from its residue names: ASP, GLU -1; LYS, ARG +1; histidine
// neutral; the termini of each chain cancel.
double residue_charge(const PackStructureFile& f);

// A protein's net charge: its formal charges if it has any, else residue_charge; `note` says
// which, for the command's notes (`path` names the file).
double protein_net_charge(const PackStructureFile& f, const std::string& path, std::string& note);

// The usual charge of a one-atom ion by its element symbol or its usual atom or residue name
// (Li Na K Rb Cs, SOD POT CES LIT: +1; Mg Ca Sr Ba Zn Mn Fe Co Ni Cu Cd, CAL: +2; F Cl Br I, CLA
// IOD: -1); 0 for any other name.
int monatomic_ion_charge(const std::string& name);

// Net charge of one molecule of a file and where it came from: the formal charges if any atom
// gives one; else, for a one-atom file, the usual ion charge of its element, atom name or residue
// name (in that order); else the residue names
// at pH 7 (0 for anything without charged amino acids).
struct MoleculeCharge {
    double charge = 0; // e
    std::string source; // "formal charges", "the ion's element or name", "residue names at pH 7"
};
MoleculeCharge molecule_charge(const PackStructureFile& f);

// Molecules at `molarity` mol/L in `volume` Å^3: round(M * N_A * V / 1e27).
uint64_t molecules_at_molarity(double molarity, double volume);

} // namespace declash
