// Writers of `declash pack` results in Packmol's formats: PDB as Packmol writes it (its records
// kept from the structure files, chains, residue numbers per `resnumbers`, CRYST1, CONECT,
// hexadecimal serials past 99,999 atoms) and plain xyz. Coordinates are given per atom in
// molecule order and written with 3 decimals (PDB) or 6 (xyz) exactly as passed: the caller
// rounds first (round_to_pdb) so that the file it re-checks is the file written.
#pragma once

#include <cstdio>
#include <string>
#include <vector>

#include "declash/io/chunked_output.hpp"
#include "declash/io/pack_input.hpp"

namespace declash {

// Rounds a coordinate to the 0.001 Å a PDB file holds (the written text is then exact).
double round_to_pdb(double v);

// Streams the PDB to `out`, formatted in chunks of settings.chunk_atoms atoms by settings.threads
// threads (memory: a chunk's text per thread). Throws std::runtime_error when a coordinate does
// not fit PDB's 8 columns (|x| >= 10000 or x <= -1000) or a write fails.
// Each writer writes to a TextSink (a FILE*, or a file several processes share) and, the same,
// to a FILE*.
void write_pack_pdb(TextSink& out, const PackInput& input, const PackScene& pack,
                    const std::vector<PackStructureFile>& files, const double* x, const double* y,
                    const double* z, const std::string& title, const WriteSettings& settings = {});
void write_pack_pdb(std::FILE* out, const PackInput& input, const PackScene& pack,
                    const std::vector<PackStructureFile>& files, const double* x, const double* y,
                    const double* z, const std::string& title, const WriteSettings& settings = {});

// Streams a PDB laid out for molecular dynamics engines (declash bilayer): CRYST1 from the
// periodic box; chains that change with the segment of the molecule's structure and every 9,999
// residues, with TER between them; one residue per molecule numbered 1.. in its chain, except
// multi-residue molecules (proteins), which keep their file's chains and residue numbers; the
// original atom names, residue names and elements; serials decimal up to 99,999, then
// hexadecimal (as OpenMM writes and reads them); CONECT from the structure files. Throws
// std::runtime_error past 1,048,575 atoms or for a coordinate PDB cannot hold. Chunked as
// write_pack_pdb.
void write_md_pdb(TextSink& out, const PackInput& input, const PackScene& pack,
                  const std::vector<PackStructureFile>& files,
                  const std::vector<uint32_t>& segment_of_structure, const double* x,
                  const double* y, const double* z, const std::string& title,
                  const WriteSettings& settings = {});
void write_md_pdb(std::FILE* out, const PackInput& input, const PackScene& pack,
                  const std::vector<PackStructureFile>& files,
                  const std::vector<uint32_t>& segment_of_structure, const double* x,
                  const double* y, const double* z, const std::string& title,
                  const WriteSettings& settings = {});

// Streams a plain xyz file: the atom count, a title, then "  El  x y z" per atom (fmt's
// "  {:<3}  {:14.6f}  {:14.6f}  {:14.6f}", put_fixed6_w14). Chunked as write_pack_pdb.
void write_pack_xyz(TextSink& out, const PackScene& pack, const std::vector<PackStructureFile>& files,
                    const double* x, const double* y, const double* z, const std::string& title,
                    const WriteSettings& settings = {});
void write_pack_xyz(std::FILE* out, const PackScene& pack, const std::vector<PackStructureFile>& files,
                    const double* x, const double* y, const double* z, const std::string& title,
                    const WriteSettings& settings = {});

// Packmol's labels of a molecule (its output.f90), the same for every format written: the
// 0-based serial of its first atom, its copy number within its structure (imol, 1-based), its
// number among all molecules (iimol), its structure's residue counter (irescount, for
// resnumbers 2) and its chain letter ('#': a fixed structure without `chain` keeps its file's
// chain, atom by atom). In molecule order.
struct PackmolLabel {
    long serial0, imol, iimol, irescount;
    char chain;
};
std::vector<PackmolLabel> packmol_labels(const PackInput& input, const PackScene& pack,
                                         const std::vector<PackStructureFile>& files);
// Per structure, its `resnumbers` (given, else default_resnumbers).
std::vector<int> packmol_resnumbers(const PackInput& input, const std::vector<PackStructureFile>& files);
// Packmol's residue number for an atom of molecule `label` whose file residue number is
// `file_residue`, under `resnumbers` 0..3 (wrapping at 9,999 as Packmol's i4 does).
long packmol_residue_number(int resnumbers, const PackStructure& structure,
                            const PackStructureFile& file, const PackmolLabel& label, long file_residue);

// Streams mmCIF: the atoms labelled as the PDB writer labels them
// (packmol_labels: chains, residue numbers per resnumbers), each residue of the structure files
// its own subchain (label_asym_id) of a non-polymer entity per residue name, the files' atom
// names, elements, alternate locations, insertion codes, occupancies and B factors, label_seq_id
// and auth_seq_id the residue number, and the structure files' bonds (CONECT, or an mmCIF's
// covalent _struct_conn; none under ignore_conect or `connect no`) as _struct_conn rows of
// conn_type_id covale, partners by label_asym_id, label_seq_id and atom name (as OpenMM's
// PDBxFile reads them). Coordinates as given (floats of the rounded values), by gemmi's format.
// Chunked as write_pack_pdb.
void write_pack_mmcif(TextSink& out, const PackInput& input, const PackScene& pack,
                      const std::vector<PackStructureFile>& files, const float* x, const float* y,
                      const float* z, const std::string& title, const WriteSettings& settings = {});
void write_pack_mmcif(std::FILE* out, const PackInput& input, const PackScene& pack,
                      const std::vector<PackStructureFile>& files, const float* x, const float* y,
                      const float* z, const std::string& title, const WriteSettings& settings = {});

// Packmol's chain letter for a 1-based chain counter: A..Z, 1..9, 0, then '#'.
char packmol_chain_letter(int counter);

// Packmol's residue number rule when `resnumbers` is not given: 0 for a file with one residue,
// 1 otherwise.
int default_resnumbers(const PackStructureFile& file);

} // namespace declash
