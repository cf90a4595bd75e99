// declash pack's structure files through gemmi: the text of any structure file (plain or gzip)
// and mmCIF structure files read into what the PDB reader of pack_input.cpp makes of a PDB (see
// read_pack_structure in pack_input.hpp).
#include <gemmi/gz.hpp>
#include <gemmi/model.hpp>
#include <gemmi/pdb.hpp>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <unordered_map>

#include <fmt/format.h>

#include "declash/io/pack_input.hpp"
#include "structure_read_gemmi.hpp"

namespace declash {

std::string read_pack_structure_text(const std::string& path, int input_line) {
    std::error_code ec;
    if (std::filesystem::file_size(path, ec) == 0 && !ec) return ""; // refused as "has no atoms"
    gemmi::MaybeGzipped input(path);
    try {
        const gemmi::CharArray text = gemmi::read_into_buffer(input);
        return std::string(text.data(), text.size());
    } catch (const std::exception& e) {
        throw PackInputError(input_line, input.is_compressed()
            ? fmt::format("cannot decompress the structure file '{}' (a truncated or damaged gzip file?)", path)
            : fmt::format("cannot open the structure file '{}'", path));
    }
}

std::vector<std::string> gemmi_pdb_elements(const std::vector<std::string>& records) {
    std::string text;
    for (const std::string& r : records) text += r + "\n";
    std::vector<std::string> elements;
    try {
        const gemmi::Structure st = gemmi::read_pdb_from_memory(text.data(), text.size(), "records");
        if (!st.models.empty())
            for (const gemmi::Chain& chain : st.models[0].chains)
                for (const gemmi::Residue& res : chain.residues)
                    for (const gemmi::Atom& a : res.atoms) elements.push_back(a.element.name());
    } catch (const std::exception&) {
        elements.clear();
    }
    if (elements.size() != records.size()) elements.clear();
    return elements;
}

namespace {

// The PDB record Packmol's writer copies columns from (1-6, 12-21, 23-27 and 55-80): the
// atom's record name, its name placed as a PDB writer places it (gemmi's padded_name), alternate
// location, residue name (columns 18-21), chain (its first character), residue number (its last
// 4 digits), insertion code, occupancy, B factor, element and charge. Serial and coordinates are
// left blank: the writers put their own there.
std::string pdb_record(const gemmi::Chain& chain, const gemmi::Residue& res, const gemmi::Atom& a) {
    const int number = res.seqid.num.has_value() ? int(res.seqid.num) : 1;
    std::string digits = std::to_string(number);
    if (digits.size() > 4) digits.erase(0, digits.size() - 4);
    const std::string charge = a.charge == 0 ? "  " : fmt::format("{}{}", std::abs(int(a.charge)) % 10, a.charge > 0 ? '+' : '-');
    std::string r = fmt::format("{:<6}      {:<4.4}{}{:<4.4}{:1.1}{:>4.4}{}                           {:6.2f}{:6.2f}          {:>2.2}{}",
                                res.het_flag == 'H' ? "HETATM" : "ATOM", a.padded_name(), a.altloc ? a.altloc : ' ',
                                res.name.size() < 4 ? fmt::format("{:>3}", res.name) : res.name,
                                chain.name.empty() ? " " : chain.name.substr(0, 1),
                                digits,
                                res.seqid.has_icode() ? res.seqid.icode : ' ', std::min(a.occ, 999.99f),
                                std::min(a.b_iso, 999.99f), a.element.uname(), charge);
    r.resize(80, ' ');
    return r;
}

} // namespace

PackStructureFile read_pack_mmcif(const std::string& path, int line, bool read_conect) {
    PackStructureFile s;
    s.path = path;
    s.format = "mmcif";
    gemmi::Structure st;
    try {
        st = read_structure_checked(path, &s.notes, /*infer_elements=*/false);
    } catch (const std::exception& e) {
        throw PackInputError(line, e.what());
    }
    if (st.models.size() > 1)
        s.notes.push_back(fmt::format("{}: {} models; the first is used", path, st.models.size()));
    const gemmi::Model& model = st.models.at(0);
    std::unordered_map<const gemmi::Atom*, uint32_t> index_of;
    for (const gemmi::Chain& chain : model.chains)
        for (const gemmi::Residue& res : chain.residues)
            for (const gemmi::Atom& a : res.atoms) {
                if (!std::isfinite(a.pos.x) || !std::isfinite(a.pos.y) || !std::isfinite(a.pos.z))
                    throw PackInputError(line, fmt::format("'{}': atom {} ({} of residue {} {}) has a coordinate that is not finite",
                                                           path, s.x.size() + 1, a.name, res.name, res.seqid.str()));
                index_of.emplace(&a, uint32_t(s.x.size()));
                s.records.push_back(pdb_record(chain, res, a));
                s.names.push_back(a.name);
                s.elements.push_back(a.element.name());
                s.element_symbols.push_back(a.element.name());
                s.x.push_back(a.pos.x);
                s.y.push_back(a.pos.y);
                s.z.push_back(a.pos.z);
                s.residue_names.push_back(res.name);
                s.residue_numbers.push_back(res.seqid.num.has_value() ? int(res.seqid.num) : 1);
                s.chains.push_back(chain.name);
                s.altlocs.push_back(a.altloc);
                s.insertion_codes.push_back(res.seqid.has_icode() ? res.seqid.icode : ' ');
                s.hetatm.push_back(res.het_flag == 'H');
                s.occupancy.push_back(a.occ);
                s.b_factor.push_back(a.b_iso);
                s.charges.push_back(a.charge);
            }
    if (s.x.empty()) throw PackInputError(line, fmt::format("the structure file '{}' has no atoms", path));
    const size_t atoms = s.x.size();
    s.conect.resize(atoms);
    s.ter_after.resize(atoms);
    s.residue_name = s.residue_names.front();
    s.first_residue = s.residue_numbers.front();
    s.last_residue = s.residue_numbers.back();
    if (st.cell.is_crystal()) {
        s.cell[0] = st.cell.a;
        s.cell[1] = st.cell.b;
        s.cell[2] = st.cell.c;
        s.cell_orthogonal = st.cell.is_crystal() && st.cell.alpha == 90 && st.cell.beta == 90 && st.cell.gamma == 90;
    }
    // Covalent bonds (_struct_conn covale and disulf), both ways, as CONECT records hold them.
    if (read_conect) {
        size_t unmatched = 0;
        for (const gemmi::Connection& c : st.connections) {
            if (c.type != gemmi::Connection::Covale && c.type != gemmi::Connection::Disulf) continue;
            const gemmi::const_CRA a = model.find_cra(c.partner1, true), b = model.find_cra(c.partner2, true);
            const auto ia = a.atom ? index_of.find(a.atom) : index_of.end();
            const auto ib = b.atom ? index_of.find(b.atom) : index_of.end();
            if (ia == index_of.end() || ib == index_of.end() || ia->second == ib->second) {
                ++unmatched;
                continue;
            }
            s.conect[ia->second].push_back(ib->second);
            s.conect[ib->second].push_back(ia->second);
        }
        for (std::vector<uint32_t>& bonded : s.conect) {
            std::sort(bonded.begin(), bonded.end());
            bonded.erase(std::unique(bonded.begin(), bonded.end()), bonded.end());
        }
        if (unmatched > 0)
            s.notes.push_back(fmt::format("{}: {} covalent _struct_conn rows name atoms the file does not have (or an atom twice): ignored", path, unmatched));
    }
    return s;
}

} // namespace declash
