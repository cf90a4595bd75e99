// Inside the io layer only (it includes gemmi, so it is not a public header): the checked
// structure reader that read_atom_table, read_molecule_types and pack's mmCIF structure files
// share (src/io/structure_read.cpp).
#pragma once

#include <string>
#include <vector>

#include <gemmi/model.hpp>

namespace declash {

// Reads a PDB or mmCIF file (plain or gzip; the format from the content) with gemmi, refusing
// (std::runtime_error) what cannot be read with a message naming the file, and noting (in
// `notes`) what was inferred: elements from atom names (unless infer_elements is false: then an
// unknown element stays X, as the file has it), a PDB file that ends without END.
gemmi::Structure read_structure_checked(const std::string& path,
                                        std::vector<std::string>* notes = nullptr,
                                        bool infer_elements = true);

} // namespace declash
