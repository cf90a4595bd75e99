// Reading molecules and atom tables from PDB/mmCIF files (plain or gzip) through gemmi, and
// the checks of an input path. Writing is in output_files.cpp (files, gzip) and mmcif_write.cpp.
#include "declash/io/structure_io.hpp"
#include "structure_read_gemmi.hpp"

#include <gemmi/fileutil.hpp>
#include <gemmi/gz.hpp>
#include <gemmi/mmread.hpp>
#include <gemmi/resinfo.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <stdexcept>
#include <string_view>

#include <glm/geometric.hpp>

namespace declash {

const char* const default_lipid_file = "/usr/lib/python3/dist-packages/openmm/app/data/POPC.pdb";
const char* const default_lipid_residue = "POP";

namespace fs = std::filesystem;

namespace {

[[noreturn]] void fail(const std::string& message) { throw std::runtime_error(message); }

// The element gemmi's PDB reader infers for an atom name when the element columns (77-78) are
// blank: the name is put into columns 13-16 of an ATOM record where a PDB writer puts it (a
// name of 4 characters or one starting with a digit from column 13, a shorter one from column
// 14, as PDB files write one-letter elements) and gemmi reads that record. Cached per name.
gemmi::Element element_from_atom_name(const std::string& name,
                                      std::map<std::string, gemmi::Element>& cache) {
    if (auto it = cache.find(name); it != cache.end()) return it->second;
    const bool from_column_13 = name.size() >= 4 || (!name.empty() && std::isdigit(static_cast<unsigned char>(name[0])));
    std::string field = from_column_13 ? name.substr(0, 4) : " " + name;
    field.resize(4, ' ');
    std::string record = "ATOM      1 " + field + " UNK A   1       0.000   0.000   0.000  1.00  0.00\n";
    gemmi::Element element(gemmi::El::X);
    try {
        const gemmi::Structure one = gemmi::read_pdb_from_memory(record.data(), record.size(), "name");
        element = one.models.at(0).chains.at(0).residues.at(0).atoms.at(0).element;
    } catch (const std::exception&) {
        // a name gemmi cannot place: the element stays unknown
    }
    cache.emplace(name, element);
    return element;
}

// PDB text: how many ATOM/HETATM records leave the element columns 77-78 blank, and whether
// the last record is one a complete file ends with.
struct PdbScan {
    size_t blank_elements = 0;
    bool ends_cleanly = true;
};
PdbScan scan_pdb(const char* data, size_t size) {
    PdbScan scan;
    std::string last;
    for (size_t start = 0; start < size;) {
        size_t end = start;
        while (end < size && data[end] != '\n') ++end;
        std::string_view line(data + start, end - start);
        if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
        if (line.substr(0, 6) == "ATOM  " || line.substr(0, 6) == "HETATM") {
            const std::string_view el = line.size() > 76 ? line.substr(76, 2) : std::string_view();
            if (el.find_first_not_of(' ') == std::string_view::npos) ++scan.blank_elements;
        }
        if (line.find_first_not_of(' ') != std::string_view::npos) last = std::string(line.substr(0, 6));
        start = end + 1;
    }
    while (!last.empty() && last.back() == ' ') last.pop_back();
    scan.ends_cleanly = !(last == "ATOM" || last == "HETATM" || last == "ANISOU" || last == "TER" ||
                          last == "MODEL" || last == "SIGATM" || last == "SIGUIJ");
    return scan;
}

// Adds _atom_site.type_symbol ('?' everywhere) to an mmCIF block that lacks it (gemmi requires
// the column); returns the number of rows it was added to.
size_t add_missing_type_symbol(gemmi::cif::Document& doc) {
    if (doc.blocks.empty()) return 0;
    gemmi::cif::Block& block = doc.blocks[0];
    // find_loop_item() matches lower-case tags only (gemmi 0.5.7 does not lower-case its argument).
    const gemmi::cif::Item* item = block.find_loop_item("_atom_site.cartn_x");
    if (!item || block.find_loop_item("_atom_site.type_symbol")) return 0;
    gemmi::cif::Loop& loop = const_cast<gemmi::cif::Item*>(item)->loop;
    const size_t width = loop.width(), rows = loop.length();
    std::vector<std::string> values;
    values.reserve(rows * (width + 1));
    for (size_t r = 0; r < rows; ++r) {
        for (size_t c = 0; c < width; ++c) values.push_back(std::move(loop.values[r * width + c]));
        values.emplace_back("?");
    }
    loop.tags.emplace_back("_atom_site.type_symbol");
    loop.values = std::move(values);
    return rows;
}

// gemmi reads no atoms at all from an _atom_site loop that lacks one of these columns: name them.
void require_atom_site_columns(const gemmi::cif::Document& doc, const std::string& path) {
    if (doc.blocks.empty()) return;
    const gemmi::cif::Block& block = doc.blocks[0];
    if (!block.find_loop_item("_atom_site.cartn_x")) return;
    std::string missing;
    for (const char* column : {"id", "type_symbol", "label_alt_id", "label_asym_id", "Cartn_x",
                               "Cartn_y", "Cartn_z", "occupancy", "B_iso_or_equiv", "auth_seq_id"})
        if (!block.find_loop_item(gemmi::to_lower(std::string("_atom_site.") + column)))
            missing += std::string(missing.empty() ? "" : ", ") + "_atom_site." + column;
    if (!missing.empty()) fail(path + ": the atom_site loop lacks " + missing);
}

void note(std::vector<std::string>* notes, const std::string& text) {
    if (notes) notes->push_back(text);
}

} // namespace

gemmi::Structure read_structure_checked(const std::string& path, std::vector<std::string>* notes,
                                        bool infer_elements) {
    check_input_file(path);
    gemmi::MaybeGzipped input(path);
    gemmi::CharArray text;
    try {
        text = gemmi::read_into_buffer(input);
    } catch (const std::exception& e) {
        fail(path + (input.is_compressed() ? ": cannot decompress (a truncated or damaged gzip file?): "
                                           : ": cannot read: ") + e.what());
    }
    if (text.size() == 0) fail(path + ": the file is empty" + (input.is_compressed() ? " once decompressed" : ""));
    gemmi::Structure st;
    size_t blank_elements = 0;
    try {
        const gemmi::CoorFormat format = gemmi::coor_format_from_content(text.data(), text.data() + text.size());
        if (format == gemmi::CoorFormat::Pdb) {
            const PdbScan scan = scan_pdb(text.data(), text.size());
            blank_elements = scan.blank_elements;
            if (!scan.ends_cleanly)
                note(notes, path + ": ends without an END record; if it was cut short, atoms are missing");
            st = gemmi::read_pdb_from_memory(text.data(), text.size(), path);
        } else if (format == gemmi::CoorFormat::Mmcif) {
            gemmi::cif::Document doc = gemmi::cif::read_memory(text.data(), text.size(), path.c_str());
            blank_elements = add_missing_type_symbol(doc);
            require_atom_site_columns(doc, path);
            st = gemmi::make_structure_from_doc(doc, true);
        } else {
            fail("neither PDB nor mmCIF");
        }
    } catch (const std::exception& e) {
        fail(path + ": cannot read as PDB or mmCIF: " + e.what());
    }
    if (st.models.empty()) fail(path + ": no atoms found (not a PDB or mmCIF coordinate file?)");
    // Elements gemmi left unknown (an mmCIF without or with '?' in type_symbol, an unknown
    // symbol in either format): inferred from the atom name as gemmi's PDB reader does.
    std::map<std::string, gemmi::Element> cache;
    size_t inferred = 0, unknown = 0;
    std::string example;
    for (gemmi::Model& model : st.models)
        for (gemmi::Chain& ch : model.chains)
            for (gemmi::Residue& r : ch.residues)
                for (gemmi::Atom& a : r.atoms) {
                    if (a.element != gemmi::El::X || !infer_elements) continue;
                    a.element = element_from_atom_name(a.name, cache);
                    if (a.element == gemmi::El::X) {
                        ++unknown;
                    } else {
                        if (example.empty()) example = a.name + " -> " + a.element.name();
                        ++inferred;
                    }
                }
    if (blank_elements > 0 && st.input_format == gemmi::CoorFormat::Pdb)
        note(notes, path + ": " + std::to_string(blank_elements) +
                        " atoms without an element symbol (columns 77-78 blank): inferred from "
                        "their names as gemmi does");
    if (inferred > 0)
        note(notes, path + ": " + std::to_string(inferred) +
                        " atoms with a missing or unknown element symbol: inferred from their "
                        "names as gemmi's PDB reader does (e.g. " + example + ")");
    if (unknown > 0)
        note(notes, path + ": " + std::to_string(unknown) +
                        " atoms of unknown element (not inferable from the name): van der Waals "
                        "radius 1.0 Å");
    return st;
}

namespace {

// Keeps, in every residue, the atoms without an alternate location and those of the first
// alternate location that residue uses; returns how many atoms were dropped. (gemmi's
// remove_alternative_conformations also drops atoms that merely share a name and residues that
// share a number, which MD and Packmol files often have, so it is not used.)
size_t keep_first_altloc(gemmi::Model& model) {
    size_t dropped = 0;
    for (gemmi::Chain& ch : model.chains)
        for (gemmi::Residue& r : ch.residues) {
            char first = '\0';
            for (const gemmi::Atom& a : r.atoms)
                if (a.altloc != '\0') { first = a.altloc; break; }
            if (first == '\0') continue;
            const size_t before = r.atoms.size();
            r.atoms.erase(std::remove_if(r.atoms.begin(), r.atoms.end(),
                                         [&](const gemmi::Atom& a) {
                                             return a.altloc != '\0' && a.altloc != first;
                                         }),
                          r.atoms.end());
            dropped += before - r.atoms.size();
        }
    return dropped;
}

bool is_water_or_ion(const gemmi::Residue& r) {
    if (gemmi::find_tabulated_residue(r.name).is_water()) return true;
    static const char* water_names[] = {"WAT", "TIP", "TIP3", "TIP4", "SOL", "SPC", "T3P"};
    for (const char* w : water_names)
        if (r.name == w) return true;
    return r.atoms.size() == 1; // a single-atom residue: an ion
}


std::string residue_label(const gemmi::Chain& ch, const gemmi::Residue& r) {
    return r.name + " " + ch.name + "/" + r.seqid.str();
}

MoleculeType make_type(const gemmi::Chain& ch, const gemmi::Residue& r,
                       const MoleculeSelection& sel) {
    MoleculeType t;
    t.name = r.name;
    t.source = sel.path + " " + residue_label(ch, r);
    if (r.atoms.empty()) fail(t.source + ": residue has no atoms");
    gemmi::Position centroid(0, 0, 0);
    for (const gemmi::Atom& a : r.atoms) {
        if (!std::isfinite(a.pos.x) || !std::isfinite(a.pos.y) || !std::isfinite(a.pos.z))
            fail(t.source + ": atom " + a.name + " has a non-finite coordinate");
        if (std::fabs(a.pos.x) > 1e7 || std::fabs(a.pos.y) > 1e7 || std::fabs(a.pos.z) > 1e7)
            fail(t.source + ": atom " + a.name + " lies more than 1e7 Å from the origin");
        centroid += a.pos;
    }
    centroid /= double(r.atoms.size());
    const gemmi::Atom* head = nullptr;
    const gemmi::Atom* tail2 = nullptr;
    const gemmi::Atom* tail3 = nullptr;
    int best2 = -1, best3 = -1;
    double far = -1;
    const gemmi::Atom* farthest = nullptr;
    for (const gemmi::Atom& a : r.atoms) {
        BodyAtom b;
        b.position = Vec3(float(a.pos.x - centroid.x), float(a.pos.y - centroid.y),
                          float(a.pos.z - centroid.z));
        b.name = a.name;
        b.element = a.element.name(); // "X" when neither the file nor the name tells
        b.radius = sel.atom_radius;
        t.atoms.push_back(b);
        if (!sel.head_atom.empty() ? a.name == sel.head_atom : (!head && a.name == "P")) head = &a;
        if (int n = tail_carbon_index(a.name, '2'); n > best2) { best2 = n; tail2 = &a; }
        if (int n = tail_carbon_index(a.name, '3'); n > best3) { best3 = n; tail3 = &a; }
        const double d = a.pos.dist(centroid);
        if (d > far) { far = d; farthest = &a; }
    }
    if (!head) {
        if (!sel.head_atom.empty())
            fail(t.source + ": no atom named '" + sel.head_atom + "' (the requested head atom)");
        head = farthest;
    }
    gemmi::Position tail = centroid;
    if (tail2 && tail3) tail = (tail2->pos + tail3->pos) * 0.5;
    gemmi::Position up = head->pos - tail;
    if (up.length() < 1e-3) up = gemmi::Position(0, 1, 0); // single atom or symmetric: any axis
    up /= up.length();
    t.up = Vec3(float(up.x), float(up.y), float(up.z));
    float lo = 0, hi = 0;
    for (const BodyAtom& b : t.atoms) {
        const float p = glm::dot(b.position, t.up);
        lo = std::min(lo, p);
        hi = std::max(hi, p);
        t.bounding_radius = std::max(t.bounding_radius, glm::length(b.position));
    }
    t.extent_below = -lo;
    t.extent_above = hi;
    const gemmi::Position h = head->pos - centroid;
    t.head_height = std::clamp(float(h.x * up.x + h.y * up.y + h.z * up.z) - lo, 0.0f, hi - lo);
    return t;
}

} // namespace

MoleculeSelection parse_molecule_spec(const std::string& spec) {
    MoleculeSelection sel;
    sel.path = spec;
    const size_t colon = spec.rfind(':');
    // A colon followed by something that is not a path component names the residue.
    if (colon != std::string::npos && colon + 1 < spec.size() &&
        spec.find('/', colon) == std::string::npos) {
        sel.path = spec.substr(0, colon);
        sel.residue_name = spec.substr(colon + 1);
    }
    return sel;
}

MoleculeSelection lipid_selection(const std::string& spec, const std::string& head_atom,
                                  float atom_radius) {
    MoleculeSelection sel;
    if (spec.empty()) {
        sel.path = default_lipid_file;
        sel.residue_name = default_lipid_residue;
    } else {
        sel = parse_molecule_spec(spec);
    }
    sel.head_atom = head_atom;
    sel.atom_radius = atom_radius;
    return sel;
}

std::vector<MoleculeType> read_molecule_types(const MoleculeSelection& sel,
                                              std::vector<std::string>* notes) {
    gemmi::Structure st = read_structure_checked(sel.path, notes);
    if (st.models.size() > 1 && notes)
        notes->push_back(sel.path + ": " + std::to_string(st.models.size()) +
                         " models, using the first");
    gemmi::Model& model = st.models[0];
    if (const size_t dropped = keep_first_altloc(model); dropped > 0 && notes)
        notes->push_back(sel.path + ": " + std::to_string(dropped) +
                         " atoms of alternate locations skipped (first kept)");
    std::string name = sel.residue_name;
    std::map<std::string, size_t> counts;
    for (const gemmi::Chain& ch : model.chains)
        for (const gemmi::Residue& r : ch.residues)
            if (!is_water_or_ion(r)) ++counts[r.name];
    if (name.empty()) {
        if (counts.empty()) fail(sel.path + ": no molecules other than water and ions");
        size_t best = 0;
        for (const auto& [n, c] : counts)
            if (c > best) { best = c; name = n; }
        if (notes && counts.size() > 1)
            notes->push_back(sel.path + ": several residue names, using the most common: " + name);
    }
    std::vector<MoleculeType> types;
    for (const gemmi::Chain& ch : model.chains)
        for (const gemmi::Residue& r : ch.residues)
            if (r.name == name) types.push_back(make_type(ch, r, sel));
    if (types.empty()) {
        std::string found;
        for (const auto& [n, c] : counts) found += (found.empty() ? "" : ", ") + n;
        fail(sel.path + ": no residue named '" + name + "'" +
             (found.empty() ? std::string() : " (residues found: " + found + ")"));
    }
    return types;
}

AtomTable read_atom_table(const std::string& path) {
    AtomTable table;
    gemmi::Structure st = read_structure_checked(path, &table.notes);
    if (st.models.size() > 1)
        table.notes.push_back(std::to_string(st.models.size()) + " models, checking the first");
    gemmi::Model& model = st.models[0];
    if (st.cell.is_crystal()) {
        table.has_cell = true;
        const double c[6] = {st.cell.a, st.cell.b, st.cell.c, st.cell.alpha, st.cell.beta, st.cell.gamma};
        for (int k = 0; k < 6; ++k) table.cell[k] = c[k];
    }
    const size_t dropped = keep_first_altloc(model);
    // The bounding-box centre becomes the origin of the float coordinates.
    double lo[3] = {HUGE_VAL, HUGE_VAL, HUGE_VAL}, hi[3] = {-HUGE_VAL, -HUGE_VAL, -HUGE_VAL};
    for (const gemmi::Chain& ch : model.chains)
        for (const gemmi::Residue& r : ch.residues)
            for (const gemmi::Atom& a : r.atoms) {
                const double p[3] = {a.pos.x, a.pos.y, a.pos.z};
                for (int k = 0; k < 3; ++k)
                    if (std::isfinite(p[k])) { lo[k] = std::min(lo[k], p[k]); hi[k] = std::max(hi[k], p[k]); }
            }
    for (int k = 0; k < 3; ++k) table.origin[k] = lo[k] <= hi[k] ? 0.5 * (lo[k] + hi[k]) : 0.0;
    for (const gemmi::Chain& ch : model.chains) {
        for (const gemmi::Residue& r : ch.residues) {
            const uint32_t index = uint32_t(table.residues.size());
            table.residues.push_back({ch.name, r.name, r.seqid.str()});
            for (const gemmi::Atom& a : r.atoms) {
                if (!std::isfinite(a.pos.x) || !std::isfinite(a.pos.y) || !std::isfinite(a.pos.z))
                    fail(path + ": atom " + a.name + " of " + residue_label(ch, r) +
                         " has a non-finite coordinate");
                table.x.push_back(float(a.pos.x - table.origin[0]));
                table.y.push_back(float(a.pos.y - table.origin[1]));
                table.z.push_back(float(a.pos.z - table.origin[2]));
                table.residue.push_back(index);
                table.atom_name.push_back(a.name);
                table.element.push_back(a.element.name());
            }
        }
    }
    if (dropped > 0)
        table.notes.push_back(std::to_string(dropped) +
                              " atoms of alternate locations skipped (first kept)");
    if (table.x.empty()) fail(path + ": no atoms found");
    return table;
}

void check_input_file(const std::string& path) {
    std::error_code ec;
    if (!fs::exists(path, ec)) fail(path + ": no such file");
    if (fs::is_directory(path, ec)) fail(path + ": is a directory, not a structure file");
    if (fs::file_size(path, ec) == 0 && !ec) fail(path + ": the file is empty");
}

int tail_carbon_index(const std::string& name, char chain) {
    if (name.size() < 3 || name[0] != 'C' || name[1] != chain) return -1;
    if (name.size() > 8) return -1; // no real tail carbon has that many digits
    int n = 0;
    for (size_t k = 2; k < name.size(); ++k) {
        if (name[k] < '0' || name[k] > '9') return -1;
        n = n * 10 + (name[k] - '0');
    }
    return n;
}

} // namespace declash
