// Scenes as mmCIF (src/io/mmcif_write.cpp; no header here includes gemmi), streamed to a FILE*
// and formatted in parallel chunks (chunked_output.hpp). OutputBatch::add_scene_mmcif
// (output_files.hpp) writes the same text into a batch.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>
#include <utility>
#include <vector>

#include "declash/engine/scene.hpp"
#include "declash/io/chunked_output.hpp"

namespace declash {

// Who writes the text of scene_mmcif_text: the streamed writer (`fast`, what every output is),
// or gemmi's document writer from a gemmi::Structure of the whole scene (`gemmi`: the same bytes,
// several times the time and memory; the reference the streamed writer is tested against).
enum class MmcifRows { fast, gemmi };
// The name of the index-th chain of a written scene (9,999 residues a chain): A..Z, a..z, then
// two letters, three, ...; never a digit, so chain name + residue number is a unique subchain id.
std::string mmcif_chain_name(size_t index);

// The head of the _struct_conn loop both mmCIF writers (scene and pack) put before their rows.
inline constexpr const char* struct_conn_loop_header =
    "\nloop_\n_struct_conn.id\n_struct_conn.conn_type_id\n_struct_conn.ptnr1_label_asym_id"
    "\n_struct_conn.ptnr1_label_comp_id\n_struct_conn.ptnr1_label_seq_id\n_struct_conn.ptnr1_label_atom_id"
    "\n_struct_conn.pdbx_ptnr1_label_alt_id\n_struct_conn.ptnr1_symmetry\n_struct_conn.ptnr2_label_asym_id"
    "\n_struct_conn.ptnr2_label_comp_id\n_struct_conn.ptnr2_label_seq_id\n_struct_conn.ptnr2_label_atom_id"
    "\n_struct_conn.pdbx_ptnr2_label_alt_id\n_struct_conn.ptnr2_symmetry\n";

// The header of declash's mmCIF files, by gemmi's document writer (entry, one non-polymer entity
// per residue name with ids "1", "2", ..., struct title, chem_comp, atom_type of the elements,
// the cell and symmetry P 1 of a periodic box), with a _struct_asym loop whose rows the caller
// streams between `before` and `after` when there are 2 or more subchains (with one: its row is
// in `before`, `after` is empty; with none: no rows).
struct MmcifHeader {
    std::string title;
    bool periodic = false;
    double box[3] = {0, 0, 0};              // the periodic box's edges (Å; a cell's a, b, c)
    double angles[3] = {90, 90, 90};        // the cell's alpha, beta, gamma (degrees)
    std::vector<std::string> entity_names;  // residue name of each entity, in entity order
    std::vector<std::string> elements;      // element symbols used (any order)
    size_t subchains = 0;
    std::string sole_subchain, sole_subchain_entity; // the row when there is one subchain
};
void mmcif_header_text(const MmcifHeader& header, std::string& before, std::string& after);

// A CIF value as gemmi's writer quotes it (gemmi::cif::quote).
std::string mmcif_quote(const std::string& value);
// The _atom_site.type_symbol gemmi writes for an element symbol (upper case; X when unknown).
std::string mmcif_element_symbol(const std::string& symbol);

// A molecule type written as several residues (a protein), in atom order: where each starts
// (first_atom[0] = 0, ascending), its name, and whether a chain of its own file starts there.
// A molecule of such a type starts a chain of its own, each of its file's chains too, and the
// molecules after it start another (residues numbered from 1 in each chain; every residue is
// a subchain, chain name + number, of the entity of its name).
struct TypeResidues {
    std::vector<uint32_t> first_atom;
    std::vector<std::string> name;
    std::vector<uint8_t> new_chain;
    bool empty() const { return first_atom.empty(); }
};
// Per type (a shorter list or an empty entry: one residue of the type's name per molecule).
using SceneResidues = std::vector<TypeResidues>;

// Streams the scene as mmCIF to `out`: one residue per molecule (chains of at most 9999
// residues), one entity per residue name, the original atom names and elements, and exactly the
// given world coordinates (per atom in molecule order). The header (entry, entity, chem_comp,
// struct, atom_type, the cell of a periodic box) is gemmi's; the _struct_asym and _atom_site rows
// are formatted in chunks of settings.chunk_atoms by settings.threads threads. Memory: the
// header, a few bytes per molecule type's atom, and one chunk of text per thread. Throws
// std::runtime_error when a write fails.
// With `bonds` (per molecule type: pairs of its atoms, 0-based), a _struct_conn loop follows
// with a covale row per bond of every molecule, partners by label_asym_id (the subchain),
// label_comp_id, label_seq_id (the residue number, as auth_seq_id) and atom name, as OpenMM's
// PDBxFile reads them; without bonds or with none the text is as before.
// With `residues`, the types it splits are written as their residues (TypeResidues); without
// it, or where it splits no type a molecule uses, the text is as before.
void write_scene_mmcif(std::FILE* out, const Scene& scene, const std::string& title,
                       const float* x, const float* y, const float* z,
                       const WriteSettings& settings = {},
                       const std::vector<std::vector<std::pair<uint32_t, uint32_t>>>* bonds = nullptr,
                       const SceneResidues* residues = nullptr);
// The same text into a sink (chunked_output.hpp): every table through sink.chunks.
void write_scene_mmcif(TextSink& sink, const Scene& scene, const std::string& title,
                       const float* x, const float* y, const float* z,
                       const WriteSettings& settings = {},
                       const std::vector<std::vector<std::pair<uint32_t, uint32_t>>>* bonds = nullptr,
                       const SceneResidues* residues = nullptr);

// The same text in memory.
std::string scene_mmcif_text(const Scene& scene, const std::string& title, const float* x,
                             const float* y, const float* z, MmcifRows rows = MmcifRows::fast,
                             const WriteSettings& settings = {},
                             const std::vector<std::vector<std::pair<uint32_t, uint32_t>>>* bonds = nullptr,
                             const SceneResidues* residues = nullptr);

// The scene in its world coordinates as one mmCIF file (replaces an existing file).
void write_scene_mmcif(const Scene& scene, const std::string& path, const std::string& title);

} // namespace declash
