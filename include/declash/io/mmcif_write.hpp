// Scenes as mmCIF text, through gemmi (in src/io/mmcif_write.cpp; no header here includes
// gemmi). OutputBatch::add_scene_mmcif (output_files.hpp) writes the same text into a batch.
#pragma once

#include <cstddef>
#include <string>

#include "declash/engine/scene.hpp"

namespace declash {

// The mmCIF text add_scene_mmcif writes. Its _atom_site rows are formatted straight into the
// text (`fast`, the default), or by gemmi's document writer (`gemmi`: the same bytes, about
// twice the time and far more memory; kept as the reference the fast rows are tested against).
enum class MmcifRows { fast, gemmi };
// The name of the index-th chain of a written scene (9,999 residues a chain): A..Z, a..z, then
// two letters, three, ...; never a digit, so chain name + residue number is a unique subchain id.
std::string mmcif_chain_name(size_t index);

std::string scene_mmcif_text(const Scene& scene, const std::string& title, const float* x,
                             const float* y, const float* z, MmcifRows rows = MmcifRows::fast);

// The scene in its world coordinates as one mmCIF file (replaces an existing file).
void write_scene_mmcif(const Scene& scene, const std::string& path, const std::string& title);

} // namespace declash
