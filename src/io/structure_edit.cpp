// Editing the coordinates of a structure file in place, through gemmi (the second and last
// translation unit that includes gemmi's headers; the writers' implementations are compiled in
// src/io/mmcif_write.cpp).
#include "declash/io/structure_edit.hpp"

#include <gemmi/cif.hpp>
#include <gemmi/fileutil.hpp>
#include <gemmi/gz.hpp>
#include <gemmi/mmcif.hpp>
#include <gemmi/mmread.hpp>
#include <gemmi/pdb.hpp>
#include <gemmi/to_cif.hpp>
#include <gemmi/to_mmcif.hpp>
#include <gemmi/to_pdb.hpp>

#include <algorithm>
#include <cctype>
#include <ostream>
#include <streambuf>
#include <cmath>
#include <cstdio>
#include <functional>
#include <set>
#include <tuple>
#include <sstream>
#include <string_view>
#include <stdexcept>
#include <unordered_map>

#include "declash/io/chunked_output.hpp"
#include "declash/io/number_text.hpp"

namespace declash {

namespace {

[[noreturn]] void fail(const std::string& message) { throw std::runtime_error(message); }

bool ends_with_ci(const std::string& s, const std::string& suffix) {
    if (s.size() < suffix.size()) return false;
    for (size_t k = 0; k < suffix.size(); ++k)
        if (std::tolower(static_cast<unsigned char>(s[s.size() - suffix.size() + k])) != suffix[k])
            return false;
    return true;
}

// A coordinate rounded to the 0.001 Å of the written files.
double round_milli(double v) { return std::round(v * 1000.0) / 1000.0; }

std::string format_milli(double v) {
    char buf[48];
    std::snprintf(buf, sizeof buf, "%.3f", v);
    return buf;
}

} // namespace

StructureFormat structure_format_from_path(const std::string& path) {
    std::string p = path;
    if (ends_with_ci(p, ".gz")) p.resize(p.size() - 3);
    if (ends_with_ci(p, ".cif") || ends_with_ci(p, ".mmcif")) return StructureFormat::mmcif;
    if (ends_with_ci(p, ".pdb") || ends_with_ci(p, ".ent")) return StructureFormat::pdb;
    fail(path + ": cannot tell the output format from the extension (use .cif, .mmcif, .pdb or "
                ".ent, optionally with .gz)");
}

struct EditableStructure::Impl {
    std::string path;
    StructureFormat format = StructureFormat::pdb;
    gemmi::cif::Document doc; // mmCIF input only
    gemmi::Structure st;
    // Every atom of the first model (alternate locations included), in model order.
    std::vector<gemmi::Atom*> atoms;
    std::vector<uint32_t> residue_of;   // per atom: index into table.residues
    std::vector<gemmi::Position> input; // per atom: input position
    std::vector<size_t> row;            // mmCIF: per atom, its _atom_site row
    std::vector<std::string> input_text[3]; // mmCIF: per atom, the input Cartn_x/y/z values
    std::vector<uint8_t> moved;         // per atom
    std::vector<uint8_t> removed;       // per atom: left out of the output (remove_residues)
    std::vector<uint8_t> removed_residue; // per table residue
    bool any_removed = false;
    // mmCIF: the rows each loop leaves out (remove_residues)
    std::vector<std::pair<const gemmi::cif::Loop*, std::vector<uint8_t>>> skipped_rows;
    void skip_mmcif_rows();
    std::vector<uint32_t> primary;      // table atom -> index into atoms
    // PDB input: the file text and, per atom, the offset of its ATOM/HETATM line (empty when
    // the lines could not be matched to the atoms one to one: then gemmi writes the PDB).
    std::string pdb_text;
    std::vector<size_t> pdb_line;
    AtomTable table;
    std::vector<double> x, y, z;        // table atoms, input

    gemmi::cif::Table atom_site() {
        return doc.blocks.at(0).find("_atom_site.", {"id", "Cartn_x", "Cartn_y", "Cartn_z",
                                                      "?pdbx_PDB_model_num"});
    }
    void map_rows();
    void map_pdb_lines();
};

// Maps every atom of the first model to its _atom_site row by _atom_site.id (gemmi groups rows
// into residues, so model order is not row order).
void EditableStructure::Impl::map_rows() {
    gemmi::cif::Table t = atom_site();
    const std::string& model_name = st.models[0].name;
    std::unordered_map<int, size_t> by_id;
    for (size_t r = 0; r < t.length(); ++r) {
        gemmi::cif::Table::Row rw = t[r];
        if (rw.has(4) && gemmi::cif::as_string(rw[4]) != model_name) continue;
        const std::string id = gemmi::cif::as_string(rw[0]);
        char* end = nullptr;
        const long v = std::strtol(id.c_str(), &end, 10);
        if (id.empty() || *end != '\0' || !by_id.emplace(int(v), r).second)
            fail(path + ": _atom_site.id values of the first model are not unique integers ('" + id +
                 "'); cannot edit the file in place");
    }
    row.resize(atoms.size());
    for (int k = 0; k < 3; ++k) input_text[k].resize(atoms.size());
    for (size_t a = 0; a < atoms.size(); ++a) {
        auto it = by_id.find(atoms[a]->serial);
        if (it == by_id.end()) fail(path + ": cannot find the _atom_site row of atom " + atoms[a]->name);
        row[a] = it->second;
        gemmi::cif::Table::Row rw = t[it->second];
        for (int k = 0; k < 3; ++k) input_text[k][a] = rw[1 + k];
    }
}

// Walks the ATOM/HETATM lines of the first model next to the atoms in model order; when every
// line names its atom (atom name, alternate location, residue name) the text can be edited in
// place, keeping every other record (REMARK, CONECT, ...) exactly.
void EditableStructure::Impl::map_pdb_lines() {
    std::vector<size_t> lines;
    size_t at = 0;
    while (at < pdb_text.size()) {
        size_t end = pdb_text.find('\n', at);
        if (end == std::string::npos) end = pdb_text.size();
        const std::string_view line(pdb_text.data() + at, end - at);
        if (line.substr(0, 6) == "ENDMDL") break;
        if ((line.substr(0, 6) == "ATOM  " || line.substr(0, 6) == "HETATM") && line.size() >= 54)
            lines.push_back(at);
        at = end + 1;
    }
    if (lines.size() != atoms.size()) return;
    auto field = [&](size_t line, size_t from, size_t length) {
        std::string f = pdb_text.substr(line + from, length);
        const size_t a = f.find_first_not_of(' '), b = f.find_last_not_of(' ');
        return a == std::string::npos ? std::string() : f.substr(a, b - a + 1);
    };
    for (size_t k = 0; k < atoms.size(); ++k) {
        const gemmi::Atom& a = *atoms[k];
        const ResidueLabel& r = table.residues[residue_of[k]];
        const char alt = pdb_text[lines[k] + 16];
        if (field(lines[k], 12, 4) != a.name || field(lines[k], 17, 3) != r.name ||
            (alt == ' ' ? '\0' : alt) != a.altloc)
            return;
    }
    pdb_line = std::move(lines);
}

EditableStructure::EditableStructure(const std::string& path) : impl_(std::make_unique<Impl>()) {
    Impl& m = *impl_;
    m.path = path;
    check_input_file(path);
    try {
        gemmi::MaybeGzipped input(path);
        gemmi::CharArray mem = gemmi::read_into_buffer(input);
        const gemmi::CoorFormat found =
            gemmi::coor_format_from_content(mem.data(), mem.data() + mem.size());
        if (found == gemmi::CoorFormat::Mmcif) {
            m.format = StructureFormat::mmcif;
            m.doc = gemmi::cif::read_memory(mem.data(), mem.size(), path.c_str());
            m.st = gemmi::make_structure(m.doc);
        } else if (found == gemmi::CoorFormat::Pdb) {
            m.format = StructureFormat::pdb;
            m.st = gemmi::read_pdb_from_memory(mem.data(), mem.size(), path);
            m.pdb_text.assign(mem.data(), mem.size());
        } else {
            fail("neither PDB nor mmCIF");
        }
    } catch (const std::exception& e) {
        fail(path + ": cannot read as PDB or mmCIF: " + e.what());
    }
    if (m.st.models.empty()) fail(path + ": no atoms found (not a PDB or mmCIF coordinate file?)");
    if (m.st.models.size() > 1)
        m.table.notes.push_back(std::to_string(m.st.models.size()) +
                                " models: the first is resolved, the others are written unchanged");
    if (m.st.cell.is_crystal())
        m.table.notes.push_back("the unit cell is kept in the output, but periodic images are not "
                                "considered (bodies may clash with images of others)");
    gemmi::Model& model = m.st.models[0];
    size_t skipped = 0, hydrogens = 0, unknown = 0;
    double lo[3] = {HUGE_VAL, HUGE_VAL, HUGE_VAL}, hi[3] = {-HUGE_VAL, -HUGE_VAL, -HUGE_VAL};
    for (gemmi::Chain& ch : model.chains) {
        for (gemmi::Residue& r : ch.residues) {
            const uint32_t index = uint32_t(m.table.residues.size());
            m.table.residues.push_back({ch.name, r.name, r.seqid.str()});
            char first = '\0';
            for (const gemmi::Atom& a : r.atoms)
                if (a.altloc != '\0') { first = a.altloc; break; }
            for (gemmi::Atom& a : r.atoms) {
                if (!std::isfinite(a.pos.x) || !std::isfinite(a.pos.y) || !std::isfinite(a.pos.z))
                    fail(path + ": atom " + a.name + " of " + r.name + " " + ch.name + "/" +
                         r.seqid.str() + " has a non-finite coordinate");
                m.atoms.push_back(&a);
                m.residue_of.push_back(index);
                m.input.push_back(a.pos);
                if (a.altloc != '\0' && a.altloc != first) { ++skipped; continue; }
                m.primary.push_back(uint32_t(m.atoms.size() - 1));
                const double p[3] = {a.pos.x, a.pos.y, a.pos.z};
                for (int k = 0; k < 3; ++k) { lo[k] = std::min(lo[k], p[k]); hi[k] = std::max(hi[k], p[k]); }
                m.x.push_back(a.pos.x);
                m.y.push_back(a.pos.y);
                m.z.push_back(a.pos.z);
                m.table.residue.push_back(index);
                m.table.atom_name.push_back(a.name);
                m.table.element.push_back(a.element.name());
                hydrogens += a.element.is_hydrogen();
                unknown += a.element == gemmi::El::X;
            }
        }
    }
    if (m.x.empty()) fail(path + ": no atoms found");
    for (int k = 0; k < 3; ++k) m.table.origin[k] = 0.5 * (lo[k] + hi[k]);
    for (size_t i = 0; i < m.x.size(); ++i) {
        m.table.x.push_back(float(m.x[i] - m.table.origin[0]));
        m.table.y.push_back(float(m.y[i] - m.table.origin[1]));
        m.table.z.push_back(float(m.z[i] - m.table.origin[2]));
    }
    const double extent = std::max({hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]});
    if (extent > 1e5)
        m.table.notes.push_back("the atoms span " + std::to_string(long(extent)) +
                                " Å: the solver's float coordinates are precise to about " +
                                std::to_string(extent * 6e-8).substr(0, 6) + " Å there");
    if (skipped > 0)
        m.table.notes.push_back(std::to_string(skipped) + " atoms of other alternate locations: "
                                "not used for clashes, moved with their residue's body");
    if (hydrogens == 0)
        m.table.notes.push_back("no hydrogen atoms: clashes are between the atoms present only");
    if (unknown > 0)
        m.table.notes.push_back(std::to_string(unknown) + " atoms of unknown element (radius 1.0 Å)");
    m.moved.assign(m.atoms.size(), 0);
    m.removed.assign(m.atoms.size(), 0);
    m.removed_residue.assign(m.table.residues.size(), 0);
    if (m.format == StructureFormat::mmcif) m.map_rows();
    else m.map_pdb_lines();
}

EditableStructure::~EditableStructure() = default;

StructureFormat EditableStructure::input_format() const { return impl_->format; }
const AtomTable& EditableStructure::table() const { return impl_->table; }
const std::vector<double>& EditableStructure::x() const { return impl_->x; }
const std::vector<double>& EditableStructure::y() const { return impl_->y; }
const std::vector<double>& EditableStructure::z() const { return impl_->z; }

void EditableStructure::apply_motions(const std::vector<uint32_t>& body_of_residue,
                                      const std::vector<RigidMotion>& motions) {
    Impl& m = *impl_;
    if (body_of_residue.size() != m.table.residues.size())
        throw std::invalid_argument("apply_motions: one body per residue is needed");
    for (size_t a = 0; a < m.atoms.size(); ++a) {
        const uint32_t body = body_of_residue[m.residue_of[a]];
        if (body >= motions.size()) throw std::invalid_argument("apply_motions: body without a motion");
        const RigidMotion& mo = motions[body];
        gemmi::Atom& atom = *m.atoms[a];
        m.moved[a] = !mo.identity;
        if (mo.identity) {
            atom.pos = m.input[a];
        } else {
            const double p[3] = {m.input[a].x - mo.from[0], m.input[a].y - mo.from[1],
                                 m.input[a].z - mo.from[2]};
            double q[3];
            for (int i = 0; i < 3; ++i)
                q[i] = round_milli(mo.rotation[i][0] * p[0] + mo.rotation[i][1] * p[1] +
                                   mo.rotation[i][2] * p[2] + mo.to[i]);
            atom.pos = gemmi::Position(q[0], q[1], q[2]);
        }
    }
    if (m.format != StructureFormat::mmcif) return;
    gemmi::cif::Table t = m.atom_site();
    for (size_t a = 0; a < m.atoms.size(); ++a) {
        gemmi::cif::Table::Row rw = t[m.row[a]];
        const gemmi::Position& p = m.atoms[a]->pos;
        const double v[3] = {p.x, p.y, p.z};
        for (int k = 0; k < 3; ++k) rw[1 + k] = m.moved[a] ? format_milli(v[k]) : m.input_text[k][a];
    }
}

void EditableStructure::remove_residues(const std::vector<uint8_t>& gone) {
    Impl& m = *impl_;
    if (gone.size() != m.table.residues.size())
        throw std::invalid_argument("remove_residues: one flag per residue is needed");
    m.removed_residue = gone;
    m.any_removed = std::find(gone.begin(), gone.end(), 1) != gone.end();
    for (size_t a = 0; a < m.atoms.size(); ++a) m.removed[a] = gone[m.residue_of[a]];
    m.skipped_rows.clear();
    if (m.format == StructureFormat::mmcif && m.any_removed) m.skip_mmcif_rows();
}

namespace {

std::string trimmed(std::string_view v) {
    const size_t b = v.find_first_not_of(' '), e = v.find_last_not_of(' ');
    return b == std::string_view::npos ? std::string() : std::string(v.substr(b, e - b + 1));
}

// (chain, residue number with insertion code, residue name) of the removed residues, as PDB
// records and gemmi's addresses name them.
using ResidueKey = std::tuple<std::string, std::string, std::string>;

} // namespace

// The _atom_site rows of removed atoms, the _atom_site_anisotrop rows of their ids and the
// _struct_conn rows with a removed partner (matched by label_asym_id, label_comp_id and
// auth_seq_id with its insertion code, or label_seq_id where auth_seq_id is absent).
void EditableStructure::Impl::skip_mmcif_rows() {
    gemmi::cif::Block& block = doc.blocks.at(0);
    std::set<int> ids;
    if (gemmi::cif::Loop* loop = block.find_loop("_atom_site.id").get_loop()) {
        std::vector<uint8_t> skip(loop->length(), 0);
        for (size_t a = 0; a < atoms.size(); ++a)
            if (removed[a]) {
                skip[row[a]] = 1;
                ids.insert(atoms[a]->serial);
            }
        skipped_rows.emplace_back(loop, std::move(skip));
    }
    if (gemmi::cif::Loop* loop = block.find_loop("_atom_site_anisotrop.id").get_loop()) {
        const int col = loop->find_tag("_atom_site_anisotrop.id");
        std::vector<uint8_t> skip(loop->length(), 0);
        for (size_t r = 0; r < loop->length(); ++r) {
            const std::string& v = loop->val(r, size_t(col));
            char* end = nullptr;
            const long id = std::strtol(v.c_str(), &end, 10);
            skip[r] = !v.empty() && *end == '\0' && ids.count(int(id));
        }
        skipped_rows.emplace_back(loop, std::move(skip));
    }
    // removed residues: (label_asym_id, label_comp_id, auth_seq_id + icode) and (.., label_seq_id)
    std::set<ResidueKey> by_auth, by_label;
    size_t index = 0;
    for (const gemmi::Chain& ch : st.models[0].chains)
        for (const gemmi::Residue& r : ch.residues) {
            if (removed_residue[index++]) {
                by_auth.emplace(r.subchain, r.seqid.str(), r.name);
                by_label.emplace(r.subchain, r.label_seq.str(), r.name);
            }
        }
    if (gemmi::cif::Loop* loop = block.find_loop("_struct_conn.id").get_loop()) {
        std::vector<uint8_t> skip(loop->length(), 0);
        for (int p = 1; p <= 2; ++p) {
            const std::string n = std::to_string(p);
            const int asym = loop->find_tag("_struct_conn.ptnr" + n + "_label_asym_id");
            const int comp = loop->find_tag("_struct_conn.ptnr" + n + "_label_comp_id");
            const int auth = loop->find_tag("_struct_conn.ptnr" + n + "_auth_seq_id");
            const int label = loop->find_tag("_struct_conn.ptnr" + n + "_label_seq_id");
            const int icode = loop->find_tag("_struct_conn.pdbx_ptnr" + n + "_PDB_ins_code");
            if (asym < 0 || comp < 0 || (auth < 0 && label < 0)) continue;
            for (size_t r = 0; r < loop->length(); ++r) {
                const std::string a = gemmi::cif::as_string(loop->val(r, size_t(asym)));
                const std::string c = gemmi::cif::as_string(loop->val(r, size_t(comp)));
                if (auth >= 0) {
                    std::string seq = gemmi::cif::as_string(loop->val(r, size_t(auth)));
                    if (icode >= 0) {
                        const std::string i = gemmi::cif::as_string(loop->val(r, size_t(icode)));
                        if (!gemmi::cif::is_null(loop->val(r, size_t(icode))) && !i.empty()) seq += i;
                    }
                    if (by_auth.count({a, seq, c})) skip[r] = 1;
                } else if (by_label.count({a, gemmi::cif::as_string(loop->val(r, size_t(label))), c})) {
                    skip[r] = 1;
                }
            }
        }
        skipped_rows.emplace_back(loop, std::move(skip));
    }
}

void EditableStructure::output_coordinates(std::vector<double>& x, std::vector<double>& y,
                                           std::vector<double>& z) const {
    const Impl& m = *impl_;
    x.resize(m.primary.size());
    y.resize(m.primary.size());
    z.resize(m.primary.size());
    for (size_t i = 0; i < m.primary.size(); ++i) {
        const gemmi::Position& p = m.atoms[m.primary[i]]->pos;
        x[i] = p.x;
        y[i] = p.y;
        z[i] = p.z;
    }
}

namespace {

// A std::ostream onto a FILE* (gemmi's PDB writer streams into it); a failed write sets badbit.
class FileStreambuf : public std::streambuf {
public:
    explicit FileStreambuf(std::FILE* f) : f_(f) {}

protected:
    int_type overflow(int_type c) override {
        if (traits_type::eq_int_type(c, traits_type::eof())) return traits_type::not_eof(c);
        return std::fputc(c, f_) == EOF ? traits_type::eof() : c;
    }
    std::streamsize xsputn(const char* s, std::streamsize n) override {
        return std::streamsize(std::fwrite(s, 1, size_t(n), f_));
    }

private:
    std::FILE* f_;
};

// gemmi::cif::write_cif_to_stream(doc, Style::Simple), streamed and with the rows of every loop
// formatted in parallel chunks of settings.chunk_atoms rows: the same bytes (gemmi's
// write_out_loop in the Simple style puts no padding, so each row is independent: its first
// value starts a line, a text field starts its own, the others follow a space). Other items are
// written by gemmi's write_out_item.
// skip (may be empty): per loop, the rows to leave out (null: none); a loop left with no row is
// left out whole.
using RowSkip = std::function<const std::vector<uint8_t>*(const gemmi::cif::Loop&)>;
void write_cif_simple(std::FILE* out, const gemmi::cif::Document& doc, const WriteSettings& settings,
                      const RowSkip& skip = {}) {
    using namespace gemmi::cif;
    const size_t chunk = std::max<size_t>(1, settings.chunk_atoms);
    bool first_block = true;
    for (const Block& block : doc.blocks) {
        if (!first_block) put_text(out, "\n");
        first_block = false;
        put_text(out, "data_" + block.name + "\n");
        const Item* prev = nullptr;
        for (const Item& item : block.items) {
            if (item.type == ItemType::Erased) continue;
            if (prev && should_be_separated_(*prev, item)) put_text(out, "\n");
            prev = &item;
            if (item.type != ItemType::Loop) {
                std::ostringstream os;
                write_out_item(os, item, Style::Simple);
                put_text(out, os.str());
                continue;
            }
            const Loop& loop = item.loop;
            if (loop.values.empty()) continue;
            const std::vector<uint8_t>* left_out = skip ? skip(loop) : nullptr;
            if (left_out && std::find(left_out->begin(), left_out->end(), 0) == left_out->end()) continue;
            std::string head = "loop_";
            for (const std::string& tag : loop.tags) head += "\n" + tag;
            put_text(out, head);
            const size_t ncol = loop.tags.size();
            const size_t rows = (loop.values.size() + ncol - 1) / ncol;
            write_chunks(out, chunk_count(rows, chunk), settings, [&](size_t c, std::string& text) {
                const size_t v1 = std::min(loop.values.size(), (c + 1) * chunk * ncol);
                bool need_new_line = true; // at a row's start, always
                for (size_t v = c * chunk * ncol; v < v1; ++v) {
                    if (left_out && (*left_out)[v / ncol]) continue;
                    const std::string& val = loop.values[v];
                    const bool text_field = is_text_field(val);
                    text += need_new_line || text_field ? '\n' : ' ';
                    need_new_line = text_field;
                    if (text_field) { // write_text_field: "\r\n" written as "\n"
                        for (size_t pos = 0, end = 0; end != std::string::npos; pos = end + 1) {
                            end = val.find("\r\n", pos);
                            text.append(val, pos, (end == std::string::npos ? val.size() : end) - pos);
                        }
                    } else {
                        text += val;
                    }
                    if (v % ncol == ncol - 1) need_new_line = true;
                }
            });
            put_text(out, "\n");
        }
    }
}


// PDB text edited in place (chunk text from offset `from` of the file, atoms k0..k1): the lines
// of removed atoms and the ANISOU/SIGATM/SIGUIJ lines after them go; CONECT records lose the
// serials of removed atoms (a record about a removed atom, or left with none, goes); LINK and
// SSBOND records naming a removed residue go.
void drop_removed_records(std::string& text, const std::vector<size_t>& line, size_t from, size_t k0, size_t k1,
                          const std::vector<uint8_t>& removed, const std::set<int>& serials,
                          const std::set<ResidueKey>& residues) {
    auto line_end = [&](size_t pos) {
        const size_t e = text.find('\n', pos);
        return e == std::string::npos ? text.size() : e + 1;
    };
    for (size_t k = k1; k-- > k0;) {
        if (!removed[k]) continue;
        const size_t pos = line[k] - from;
        text.erase(pos, line_end(pos) - pos);
        while (pos < text.size() && (text.compare(pos, 6, "ANISOU") == 0 || text.compare(pos, 6, "SIGATM") == 0 ||
                                     text.compare(pos, 6, "SIGUIJ") == 0))
            text.erase(pos, line_end(pos) - pos);
    }
    auto serial_at = [](const std::string& l, size_t col, int& v) {
        if (l.size() < col + 5) return false;
        const std::string f = trimmed(std::string_view(l).substr(col, 5));
        char* end = nullptr;
        v = int(std::strtol(f.c_str(), &end, 10));
        return !f.empty() && *end == '\0';
    };
    auto names_removed = [&](const std::string& l, size_t name, size_t chain, size_t seq, size_t icode) {
        if (l.size() <= icode) return false;
        std::string number = trimmed(std::string_view(l).substr(seq, 4));
        if (l[icode] != ' ') number += l[icode];
        return residues.count({trimmed(std::string_view(l).substr(chain, 1)), number, trimmed(std::string_view(l).substr(name, 3))}) > 0;
    };
    std::string kept;
    kept.reserve(text.size());
    for (size_t pos = 0; pos < text.size();) {
        const size_t end = line_end(pos);
        std::string l = text.substr(pos, end - pos);
        pos = end;
        if (l.compare(0, 6, "CONECT") == 0) {
            std::string eol;
            while (!l.empty() && (l.back() == '\n' || l.back() == '\r')) {
                eol.insert(eol.begin(), l.back());
                l.pop_back();
            }
            int v = 0;
            if (serial_at(l, 6, v) && serials.count(v)) continue;
            std::string out = l.substr(0, std::min<size_t>(11, l.size()));
            bool any = false, changed = false;
            size_t col = 11;
            for (; col < 31 && col < l.size(); col += 5) {
                if (serial_at(l, col, v) && serials.count(v)) {
                    changed = true;
                    continue;
                }
                const std::string field = l.substr(col, 5);
                any = any || !trimmed(field).empty();
                out += field;
            }
            if (!changed) {
                kept += l + eol;
                continue;
            }
            if (!any) continue;
            if (col < l.size()) out += l.substr(col);
            kept += out + eol;
            continue;
        }
        if (l.compare(0, 6, "LINK  ") == 0 && (names_removed(l, 17, 21, 22, 26) || names_removed(l, 47, 51, 52, 56))) continue;
        if (l.compare(0, 6, "SSBOND") == 0 && (names_removed(l, 11, 15, 17, 21) || names_removed(l, 25, 29, 31, 35))) continue;
        kept += l;
    }
    text.swap(kept);
}

// A copy of the structure without the removed residues of its first model (gone: per residue in
// model order) and the connections that name them.
gemmi::Structure without_removed(const gemmi::Structure& st, const std::vector<uint8_t>& gone) {
    gemmi::Structure copy = st;
    std::set<ResidueKey> keys;
    size_t index = 0;
    for (gemmi::Chain& ch : copy.models[0].chains) {
        std::vector<gemmi::Residue> kept;
        for (gemmi::Residue& r : ch.residues) {
            if (gone[index++]) keys.emplace(ch.name, r.seqid.str(), r.name);
            else kept.push_back(std::move(r));
        }
        ch.residues = std::move(kept);
    }
    auto& chains = copy.models[0].chains;
    chains.erase(std::remove_if(chains.begin(), chains.end(), [](const gemmi::Chain& c) { return c.residues.empty(); }), chains.end());
    auto names = [&](const gemmi::AtomAddress& a) { return keys.count({a.chain_name, a.res_id.seqid.str(), a.res_id.name}) > 0; };
    copy.connections.erase(std::remove_if(copy.connections.begin(), copy.connections.end(),
                                          [&](const gemmi::Connection& c) { return names(c.partner1) || names(c.partner2); }),
                           copy.connections.end());
    return copy;
}
} // namespace

void EditableStructure::write(std::FILE* out, StructureFormat format, const WriteSettings& settings) const {
    const Impl& m = *impl_;
    try {
        if (format == StructureFormat::pdb) {
            for (const gemmi::Model& model : m.st.models)
                for (const gemmi::Chain& ch : model.chains)
                    for (const gemmi::Residue& r : ch.residues)
                        for (const gemmi::Atom& a : r.atoms)
                            for (double v : {a.pos.x, a.pos.y, a.pos.z})
                                if (!(v >= -999.999 && v <= 9999.999))
                                    fail("coordinate " + format_milli(v) + " of atom " + a.name +
                                         " does not fit the PDB format (-999.999 to 9999.999 Å); "
                                         "write mmCIF (.cif) instead");
            if (!m.pdb_line.empty()) {
                // PDB to PDB: the input text with the coordinate columns (31-54) of moved atoms
                // replaced (printf's "%8.3f%8.3f%8.3f"); every other record stays as it was.
                // Chunk c is the text from the line of its first atom to that of the next
                // chunk's (the first chunk from the file's start, the last to its end).
                const size_t atoms = m.atoms.size(), chunk = std::max<size_t>(1, settings.chunk_atoms);
                std::set<int> removed_serials;
                std::set<ResidueKey> removed_keys;
                if (m.any_removed) {
                    for (size_t a = 0; a < atoms; ++a)
                        if (m.removed[a]) removed_serials.insert(m.atoms[a]->serial);
                    for (size_t r = 0; r < m.table.residues.size(); ++r)
                        if (m.removed_residue[r])
                            removed_keys.emplace(m.table.residues[r].chain, m.table.residues[r].seqid, m.table.residues[r].name);
                }
                write_chunks(out, chunk_count(atoms, chunk), settings, [&](size_t c, std::string& text) {
                    const size_t k0 = c * chunk, k1 = std::min(atoms, k0 + chunk);
                    const size_t from = c == 0 ? 0 : m.pdb_line[k0];
                    const size_t to = k1 == atoms ? m.pdb_text.size() : m.pdb_line[k1];
                    text.assign(m.pdb_text, from, to - from);
                    for (size_t k = k0; k < k1; ++k) {
                        if (!m.moved[k]) continue;
                        const gemmi::Position& p = m.atoms[k]->pos;
                        char buf[3 * 32];
                        char* e = put_fixed3_w8(put_fixed3_w8(put_fixed3_w8(buf, p.x), p.y), p.z);
                        const size_t n = std::min<size_t>(24, size_t(e - buf));
                        text.replace(m.pdb_line[k] - from + 30, 24, buf, n);
                    }
                    if (m.any_removed) drop_removed_records(text, m.pdb_line, from, k0, k1, m.removed, removed_serials, removed_keys);
                });
                return;
            }
            // gemmi writes a 1 Å "P 1" CRYST1 when there is no cell: not when the input had none.
            gemmi::PdbWriteOptions options;
            options.cryst1_record = m.st.cell.is_crystal() || !m.st.spacegroup_hm.empty();
            FileStreambuf buffer(out);
            std::ostream os(&buffer);
            if (m.any_removed) gemmi::write_pdb(without_removed(m.st, m.removed_residue), os, options);
            else gemmi::write_pdb(m.st, os, options);
            if (!os) throw std::runtime_error("writing the output failed (disk full?)");
        } else if (m.format == StructureFormat::mmcif) {
            RowSkip skip;
            if (!m.skipped_rows.empty())
                skip = [&m](const gemmi::cif::Loop& loop) -> const std::vector<uint8_t>* {
                    for (const auto& [l, rows] : m.skipped_rows)
                        if (l == &loop) return &rows;
                    return nullptr;
                };
            write_cif_simple(out, m.doc, settings, skip);
        } else {
            write_cif_simple(out, gemmi::make_mmcif_document(m.any_removed ? without_removed(m.st, m.removed_residue) : m.st), settings);
        }
    } catch (const std::runtime_error& e) {
        fail(std::string("cannot write the structure: ") + e.what());
    }
}

std::string EditableStructure::text(StructureFormat format) const {
    return render_text([&](std::FILE* f) { write(f, format); });
}

void add_structure(OutputBatch& batch, const std::string& path, const EditableStructure& structure) {
    // OutputBatch compresses a path ending in .gz.
    const StructureFormat format = structure_format_from_path(path);
    const WriteSettings settings = batch.write_settings();
    batch.add_stream(path, [&](std::FILE* f) { structure.write(f, format, settings); });
}

} // namespace declash
