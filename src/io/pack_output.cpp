// Packmol-format writers (see pack_output.hpp). Written after reading Packmol's output.f90 for
// the record layout: columns 1-6 record name, 7-11 serial (hexadecimal past 99,999), 12-21 kept
// from the structure file (atom name, altloc, residue name), 22 chain, 23-26 residue number,
// 27 insertion code, 31-54 coordinates, 55-80 kept from the structure file. CONECT records are
// grouped as Packmol groups them: a new record when the bonded serials stop increasing or after
// five on one record. Every writer formats its atom records (and CONECT records) in parallel chunks
// of WriteSettings::chunk_atoms atoms, written in order (chunked_output.hpp): the labels that
// run on from molecule to molecule (serials, chains, residue counters, TER) are made first, in
// one pass over the molecules.
#include "declash/io/pack_output.hpp"
#include "declash/engine/unit_cell.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>
#include <set>
#include <stdexcept>

#include <fmt/format.h>

#include "declash/io/mmcif_write.hpp"
#include "declash/io/number_text.hpp"

namespace declash {

double round_to_pdb(double v) { return std::round(v * 1000.0) / 1000.0; }

char packmol_chain_letter(int i) {
    static const char letters[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZ1234567890";
    if (i <= 0) return ' ';
    if (i > 36) return '#';
    return letters[i - 1];
}

int default_resnumbers(const PackStructureFile& f) {
    // Packmol's setrnum: the number of distinct consecutive residue numbers in the file.
    int residues = 0;
    long last = -1e9;
    for (const std::string& r : f.records) {
        long n = 0;
        try {
            n = std::stol(r.substr(22, 4));
        } catch (...) {
            n = 1;
        }
        if (n != last) ++residues;
        last = n;
    }
    return residues > 1 ? 1 : 0;
}

namespace {

// Right-aligned decimal of v >= 0 in `width` columns (the caller knows it fits).
void put_decimal(char* at, long v, int width) {
    for (int k = width - 1; k >= 0; --k) {
        at[k] = v > 0 || k == width - 1 ? char('0' + v % 10) : ' ';
        v /= 10;
    }
}
void put_hex(char* at, long v, int width) {
    static const char digits[] = "0123456789ABCDEF";
    for (int k = width - 1; k >= 0; --k) {
        at[k] = v > 0 || k == width - 1 ? digits[v % 16] : ' ';
        v /= 16;
    }
}
// Fortran's i5 / z5, as Packmol writes serials: hexadecimal past 99,999, and asterisks when even
// that does not fit (past 0xFFFFF); the same with i4 / z4 for residue numbers.
void put_serial5(char* at, long i, bool hex) {
    if (i > 0xFFFFF) std::memset(at, '*', 5);
    else if (hex || i > 99999) put_hex(at, i, 5);
    else put_decimal(at, i, 5);
}
std::string serial5(long i, bool hex) {
    char b[5];
    put_serial5(b, i, hex);
    return std::string(b, 5);
}
void put_resnum4(char* at, long i, bool hex) {
    if (i > 0xFFFF) std::memset(at, '*', 4);
    else if (hex || i > 9999) put_hex(at, i, 4);
    else put_decimal(at, std::max(0L, i), 4);
}
// f8.3 of a value already rounded to 0.001; false when it does not fit 8 columns.
bool put_coordinate(char* at, double v) {
    if (!(v > -999.9995 && v < 9999.9995)) return false;
    long n = std::lround(v * 1000.0);
    const bool negative = n < 0;
    if (negative) n = -n;
    char digits[12];
    int k = 0;
    do {
        digits[k++] = char('0' + n % 10);
        n /= 10;
    } while (n > 0 || k < 4);
    // digits[0..2] are the decimals, the rest the integer part (at least one digit).
    char field[16];
    int len = 0;
    if (negative) field[len++] = '-';
    for (int i = k - 1; i >= 3; --i) field[len++] = digits[i];
    field[len++] = '.';
    for (int i = 2; i >= 0; --i) field[len++] = digits[i];
    if (len > 8) return false;
    std::memset(at, ' ', size_t(8 - len));
    std::memcpy(at + 8 - len, field, size_t(len));
    return true;
}
// The residue number of a PDB record (columns 23-26).
bool parse_residue(const std::string& r, long& v) {
    long n = 0;
    bool any = false, negative = false;
    for (size_t i = 22; i < 26; ++i) {
        const char c = r[i];
        if (c == ' ') {
            if (any) break;
            continue;
        }
        if (c == '-' && !any) { negative = true; continue; }
        if (c < '0' || c > '9') return false;
        n = n * 10 + (c - '0');
        any = true;
    }
    v = negative ? -n : n;
    return any;
}

} // namespace

namespace {

// The molecule whose atoms include `atom` (first: atom_offsets).
size_t molecule_of_atom(const std::vector<uint32_t>& first, size_t atom) {
    return size_t(std::upper_bound(first.begin(), first.end(), uint32_t(atom)) - first.begin()) - 1;
}

// Calls row(m, a, atom) for the atoms [a0, a1) in order (molecule m, its a-th atom, atom index)
// and end(m) after the last atom of each molecule that ends in the range.
template <class Row, class End>
void for_atoms(const std::vector<uint32_t>& first, size_t a0, size_t a1, Row&& row, End&& end) {
    for (size_t m = molecule_of_atom(first, a0), atom = a0; atom < a1; ++m) {
        for (; atom < a1 && atom < first[m + 1]; ++atom) row(m, atom - first[m], atom);
        if (atom == first[m + 1]) end(m);
    }
}

} // namespace

std::vector<int> packmol_resnumbers(const PackInput& in, const std::vector<PackStructureFile>& files) {
    std::vector<int> resnumbers(in.structures.size());
    for (size_t s = 0; s < resnumbers.size(); ++s)
        resnumbers[s] = in.structures[s].resnumbers >= 0 ? in.structures[s].resnumbers : default_resnumbers(files[s]);
    return resnumbers;
}

std::vector<PackmolLabel> packmol_labels(const PackInput& in, const PackScene& pack,
                                         const std::vector<PackStructureFile>& files) {
    const Scene& scene = pack.scene;
    const size_t ns = in.structures.size();
    std::vector<PackmolLabel> labels(scene.molecules.size());
    long serial = 0, irescount = 1, iimol = 0;
    int ichain = 0;
    // Molecules in order (a structure's copies are contiguous; some may have been removed).
    std::vector<long> seen(ns, 0);
    std::vector<char> even(ns, ' '), odd(ns, ' ');
    for (size_t m = 0; m < scene.molecules.size(); ++m) {
        const size_t s = pack.structure_of[m];
        const PackStructure& st = in.structures[s];
        const PackStructureFile& f = files[s];
        const long nres = long(f.last_residue) - f.first_residue + 1;
        const long imol = ++seen[s];
        ++iimol;
        char chain;
        if (st.fixed) {
            chain = st.chain; // '#': the file's own chain, per atom
        } else if (st.chain == '#') {
            if (imol == 1 || imol % 9999 == 1) {
                ++ichain;
                if (st.changechains) {
                    odd[s] = packmol_chain_letter(ichain);
                    ++ichain;
                    even[s] = packmol_chain_letter(ichain);
                } else {
                    even[s] = odd[s] = packmol_chain_letter(ichain);
                }
            }
            chain = imol % 2 == 0 ? even[s] : odd[s];
        } else {
            chain = st.chain;
        }
        labels[m] = {serial, imol, iimol, irescount, chain};
        serial += long(f.x.size());
        irescount += nres;
    }
    return labels;
}

long packmol_residue_number(int resnumbers, const PackStructure& st, const PackStructureFile& f,
                            const PackmolLabel& L, long file_residue) {
    long iires = 1;
    switch (resnumbers) {
    case 0: iires = st.fixed ? 1 : L.imol % 9999; break;
    case 1: iires = file_residue; break;
    case 2: iires = (file_residue - f.first_residue + L.irescount) % 9999; break;
    case 3: iires = L.iimol % 9999; break;
    }
    if (!st.fixed && iires == 0) iires = 9999;
    return iires;
}

void write_pack_pdb(TextSink& out, const PackInput& in, const PackScene& pack,
                    const std::vector<PackStructureFile>& files, const double* x, const double* y,
                    const double* z, const std::string& title, const WriteSettings& settings) {
    const Scene& scene = pack.scene;
    const bool hex = in.hexadecimal_indices;
    put_text(out, "HEADER \n");
    put_text(out, fmt::format("TITLE    {:<64}\n", " " + title));
    put_text(out, "REMARK   declash pack: Packmol input written as Packmol writes it\n");
    put_text(out, "REMARK\n");
    if (hex) put_text(out, "REMARK  Atom and residue indices are in hexadecimal format.\nREMARK\n");
    if (in.add_box_sides || in.periodic) {
        double side[3];
        if (in.periodic) {
            for (int k = 0; k < 3; ++k) side[k] = in.pbc_hi[k] - in.pbc_lo[k];
        } else {
            put_text(out, "REMARK  CRYST1 info below is (extrema(coordinates) +/- 1.1*tolerance) because no explicit\n");
            put_text(out, "REMARK  PBCs were defined. To apply PBCs, use the `pbc` keyword.\n");
            const size_t n = scene.atom_count();
            for (int k = 0; k < 3; ++k) {
                const double* c = k == 0 ? x : k == 1 ? y : z;
                double lo = 1e300, hi = -1e300;
                for (size_t i = 0; i < n; ++i) { lo = std::min(lo, c[i]); hi = std::max(hi, c[i]); }
                side[k] = hi - lo + 2 * 1.1 * in.tolerance + in.add_box_sides_fix;
            }
        }
        double angle[3] = {90.0, 90.0, 90.0};
        if (in.periodic && in.cell.triclinic) {
            const CellParameters c = cell_parameters(in.cell);
            side[0] = c.a; side[1] = c.b; side[2] = c.c;
            angle[0] = c.alpha; angle[1] = c.beta; angle[2] = c.gamma;
        }
        put_text(out, fmt::format("CRYST1{:9.2f}{:9.2f}{:9.2f}{:7.2f}{:7.2f}{:7.2f} P 1           1\n",
                             side[0], side[1], side[2], angle[0], angle[1], angle[2]));
    }
    for (const PackStructureFile& f : files)
        if (f.records.empty()) throw std::runtime_error("write_pack_pdb needs PDB structure files");
    const std::vector<int> resnumbers = packmol_resnumbers(in, files);
    const std::vector<PackmolLabel> labels = packmol_labels(in, pack, files);
    const std::vector<uint32_t> first = atom_offsets(scene);
    const size_t atoms = first.back();
    const size_t chunk = std::max<size_t>(1, settings.chunk_atoms);
    write_chunks(out, chunk_count(atoms, chunk), settings, [&](size_t c, std::string& text) {
        bool too_far = false;
        for_atoms(first, c * chunk, std::min(atoms, (c + 1) * chunk),
            [&](size_t m, size_t a, size_t atom) {
                const uint32_t s = pack.structure_of[m];
                const PackStructure& st = in.structures[s];
                const PackStructureFile& f = files[s];
                const PackmolLabel& L = labels[m];
                const std::string& r = f.records[a];
                long imark = 1;
                if (!parse_residue(r, imark)) imark = 1;
                const long iires = packmol_residue_number(resnumbers[s], st, f, L, imark);
                const char ch = st.fixed && L.chain == '#' ? r[21] : L.chain;
                char line[96];
                std::memcpy(line, r.compare(0, 6, "HETATM") == 0 ? "HETATM" : "ATOM  ", 6);
                put_serial5(line + 6, L.serial0 + long(a) + 1, hex);
                std::memcpy(line + 11, r.data() + 11, 10);
                line[21] = ch;
                put_resnum4(line + 22, iires, hex);
                line[26] = r[26];
                line[27] = line[28] = line[29] = ' ';
                too_far = !put_coordinate(line + 30, x[atom]) || too_far;
                too_far = !put_coordinate(line + 38, y[atom]) || too_far;
                too_far = !put_coordinate(line + 46, z[atom]) || too_far;
                std::memcpy(line + 54, r.data() + 54, 26);
                line[80] = '\n';
                text.append(line, 81);
                if (in.amber_ter_preserve && !f.ter_after[a].empty()) text += "TER\n";
            },
            [&](size_t) {
                if (in.add_amber_ter) text += "TER\n";
            });
        if (too_far)
            throw std::runtime_error("a coordinate does not fit the 8 columns of PDB (|x| >= 10000 or x <= -1000): write mmCIF (-o OUT.cif)");
    });
    // CONECT, molecule by molecule, serials offset by the molecule's first atom.
    if (!in.ignore_conect) {
        write_chunks(out, chunk_count(atoms, chunk), settings, [&](size_t c, std::string& text) {
            std::string line;
            for_atoms(first, c * chunk, std::min(atoms, (c + 1) * chunk),
                [&](size_t m, size_t a, size_t) {
                    const size_t s = pack.structure_of[m];
                    const PackStructureFile& f = files[s];
                    if (!in.structures[s].connect || a >= f.conect.size()) return;
                    const std::vector<uint32_t>& bonded = f.conect[a];
                    if (bonded.empty()) return;
                    const long first_serial = long(first[m]) + 1;
                    const std::string head = "CONECT" + serial5(long(a) + first_serial, hex);
                    line = head;
                    for (size_t k = 0; k < bonded.size(); ++k) {
                        line += serial5(long(bonded[k]) + first_serial, hex);
                        const bool last = k + 1 == bonded.size();
                        const bool continues = !last && bonded[k + 1] > bonded[k] && (k + 1) % 5 != 0;
                        if (!continues) {
                            text += line;
                            text += '\n';
                            line = head;
                        }
                    }
                },
                [](size_t) {});
        });
    }
    put_text(out, "END\n");
}

void write_md_pdb(TextSink& out, const PackInput& in, const PackScene& pack,
                  const std::vector<PackStructureFile>& files,
                  const std::vector<uint32_t>& segment_of_structure, const double* x,
                  const double* y, const double* z, const std::string& title,
                  const WriteSettings& settings) {
    const Scene& scene = pack.scene;
    const size_t atoms = scene.atom_count();
    if (atoms > 0xFFFFF)
        throw std::runtime_error(fmt::format("PDB holds at most 1,048,575 atoms (with hexadecimal serials); this model has {}: write mmCIF (-o OUT.cif)", atoms));
    put_text(out, fmt::format("TITLE     {}\n", title));
    put_text(out, "REMARK   declash: one residue per molecule, chains change every 9999 residues\n");
    if (in.periodic && in.cell.triclinic) {
        const CellParameters c = cell_parameters(in.cell);
        put_text(out, fmt::format("CRYST1{:9.3f}{:9.3f}{:9.3f}{:7.2f}{:7.2f}{:7.2f} P 1           1\n", c.a, c.b, c.c,
                             c.alpha, c.beta, c.gamma));
    } else if (in.periodic)
        put_text(out, fmt::format("CRYST1{:9.3f}{:9.3f}{:9.3f}{:7.2f}{:7.2f}{:7.2f} P 1           1\n", in.pbc_hi[0] - in.pbc_lo[0],
                             in.pbc_hi[1] - in.pbc_lo[1], in.pbc_hi[2] - in.pbc_lo[2], 90.0, 90.0, 90.0));
    static const char letters[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789";
    // Per molecule, in order: whether a chain ends before it (TER), its chain letter and residue
    // number; then the atom records in parallel chunks.
    struct MoleculeLabel {
        long residue;
        char chain;
        bool ter_before, own_residues;
    };
    std::vector<MoleculeLabel> labels(scene.molecules.size());
    {
        int chain = -1;
        long residue = 0;
        uint32_t segment = ~0u;
        for (size_t m = 0; m < scene.molecules.size(); ++m) {
            const uint32_t s = pack.structure_of[m];
            const PackStructureFile& f = files[pack.structure_of[m]];
            const bool own_residues = f.last_residue != f.first_residue;
            bool ter = false;
            if (own_residues || segment_of_structure[s] != segment || residue == 9999) {
                ter = chain >= 0;
                ++chain;
                residue = 0;
                segment = segment_of_structure[s];
            }
            ++residue;
            labels[m] = {residue, letters[size_t(chain) % (sizeof(letters) - 1)], ter, own_residues};
            if (own_residues) segment = ~0u; // the next molecule starts a chain of its own
        }
    }
    const std::vector<uint32_t> first = atom_offsets(scene);
    const size_t chunk = std::max<size_t>(1, settings.chunk_atoms);
    write_chunks(out, chunk_count(atoms, chunk), settings, [&](size_t c, std::string& text) {
        bool too_far = false;
        char line[96];
        for_atoms(first, c * chunk, std::min(atoms, (c + 1) * chunk),
            [&](size_t m, size_t a, size_t atom) {
                const MoleculeLabel& L = labels[m];
                if (a == 0 && L.ter_before) text += "TER\n";
                const std::string& r = files[pack.structure_of[m]].records[a];
                std::memcpy(line, r.data(), 80);
                put_serial5(line + 6, long(atom) + 1, false);
                if (!L.own_residues) {
                    line[21] = L.chain;
                    put_resnum4(line + 22, L.residue, false);
                    line[26] = ' ';
                }
                too_far = !put_coordinate(line + 30, x[atom]) || too_far;
                too_far = !put_coordinate(line + 38, y[atom]) || too_far;
                too_far = !put_coordinate(line + 46, z[atom]) || too_far;
                line[80] = '\n';
                text.append(line, 81);
            },
            [](size_t) {});
        if (too_far) throw std::runtime_error("a coordinate does not fit the 8 columns of PDB: write mmCIF (-o OUT.cif)");
    });
    put_text(out, "TER\n");
    write_chunks(out, chunk_count(atoms, chunk), settings, [&](size_t c, std::string& text) {
        for_atoms(first, c * chunk, std::min(atoms, (c + 1) * chunk),
            [&](size_t m, size_t a, size_t) {
                const PackStructureFile& f = files[pack.structure_of[m]];
                if (a >= f.conect.size()) return;
                const long first_serial = long(first[m]) + 1;
                const std::vector<uint32_t>& bonded = f.conect[a];
                for (size_t k = 0; k < bonded.size(); k += 4) {
                    text += "CONECT" + serial5(long(a) + first_serial, false);
                    for (size_t j = k; j < bonded.size() && j < k + 4; ++j) text += serial5(long(bonded[j]) + first_serial, false);
                    text += "\n";
                }
            },
            [](size_t) {});
    });
    put_text(out, "END\n");
}

void write_pack_xyz(TextSink& out, const PackScene& pack, const std::vector<PackStructureFile>& files,
                    const double* x, const double* y, const double* z, const std::string& title,
                    const WriteSettings& settings) {
    const Scene& scene = pack.scene;
    put_text(out, fmt::format("{}\n{}\n", scene.atom_count(), title));
    const std::vector<uint32_t> first = atom_offsets(scene);
    const size_t atoms = first.back();
    const size_t chunk = std::max<size_t>(1, settings.chunk_atoms);
    // "  {:<3}  {:14.6f}  {:14.6f}  {:14.6f}\n" per atom.
    write_chunks(out, chunk_count(atoms, chunk), settings, [&](size_t c, std::string& text) {
        for_atoms(first, c * chunk, std::min(atoms, (c + 1) * chunk),
            [&](size_t m, size_t a, size_t atom) {
                const std::string& element = files[pack.structure_of[m]].elements[a];
                const double v[3] = {x[atom], y[atom], z[atom]};
                if (element.size() > 32 || !(std::fabs(v[0]) < 1e20 && std::fabs(v[1]) < 1e20 && std::fabs(v[2]) < 1e20)) {
                    text += fmt::format("  {:<3}  {:14.6f}  {:14.6f}  {:14.6f}\n", element, v[0], v[1], v[2]);
                    return;
                }
                char line[160]; // 2 + 32 + 3 x (2 + 32) + 1 at most
                char* p = line;
                *p++ = ' ';
                *p++ = ' ';
                std::memcpy(p, element.data(), element.size());
                p += element.size();
                for (size_t k = element.size(); k < 3; ++k) *p++ = ' ';
                for (double c : v) {
                    *p++ = ' ';
                    *p++ = ' ';
                    p = put_fixed6_w14(p, c);
                }
                *p++ = '\n';
                text.append(line, size_t(p - line));
            },
            [](size_t) {});
    });
}

} // namespace declash

namespace declash {

namespace {

// What write_pack_mmcif needs of each structure file, made once per structure written.
struct MmcifStructureLayout {
    bool used = false;
    std::vector<uint32_t> residue_of_atom;   // index of the atom's residue in the file
    std::vector<std::string> entity_of_residue; // entity id of each residue
    std::vector<std::string> head;   // per atom: " El name alt comp " (type_symbol to label_comp_id)
    std::vector<std::string> insertion; // per atom: pdbx_PDB_ins_code
    std::vector<std::string> tail;   // per atom: " occupancy B charge " (the columns after z)
    std::vector<std::string> partner_comp, partner_atom; // per atom: _struct_conn's " comp " and
                                      // " name alt symmetry" (before and after label_seq_id)
    std::vector<std::string> chain;   // per atom: its file's chain, quoted
    std::vector<std::pair<uint32_t, uint32_t>> bonds; // a < b, in order of the first CONECT
};

std::string residue_name_or_mol(const std::string& name) { return name.empty() ? "MOL" : name; }

} // namespace

void write_pack_mmcif(TextSink& out, const PackInput& in, const PackScene& pack,
                      const std::vector<PackStructureFile>& files, const float* x, const float* y,
                      const float* z, const std::string& title, const WriteSettings& settings) {
    const Scene& scene = pack.scene;
    const size_t molecules = scene.molecules.size();
    const std::vector<int> resnumbers = packmol_resnumbers(in, files);
    const std::vector<PackmolLabel> labels = packmol_labels(in, pack, files);
    // Per structure written: its residues (a new one wherever the written residue number, the
    // insertion code, the residue name or the written chain changes from the atom before), entities (one per residue name, in
    // order of first appearance), the text of each atom's columns and its bonds.
    std::vector<MmcifStructureLayout> layout(in.structures.size());
    std::vector<std::string> entity_names, elements;
    std::map<std::string, size_t> entity_of_name;
    std::set<std::string> element_seen;
    for (size_t m = 0; m < molecules; ++m) {
        const uint32_t s = pack.structure_of[m];
        MmcifStructureLayout& L = layout[s];
        if (L.used) continue;
        L.used = true;
        const PackStructureFile& f = files[s];
        const size_t atoms = f.x.size();
        if (f.residue_names.size() != atoms || f.element_symbols.size() != atoms)
            throw std::logic_error("write_pack_mmcif: a structure file without its atoms' labels");
        const bool bonds = !in.ignore_conect && in.structures[s].connect;
        // The residues as written: the residue number follows the file's under resnumbers 1
        // and 2 (else it is one number per molecule), the chain is the file's only for a fixed
        // structure without `chain`.
        const bool numbers_from_file = resnumbers[s] == 1 || resnumbers[s] == 2;
        const bool chains_from_file = in.structures[s].fixed && in.structures[s].chain == '#';
        std::set<std::pair<uint32_t, uint32_t>> bonded;
        for (size_t a = 0; a < atoms; ++a) {
            const std::string comp = residue_name_or_mol(f.residue_names[a]);
            const bool new_residue = a == 0 || (numbers_from_file && f.residue_numbers[a] != f.residue_numbers[a - 1]) ||
                                     f.insertion_codes[a] != f.insertion_codes[a - 1] ||
                                     f.residue_names[a] != f.residue_names[a - 1] ||
                                     (chains_from_file && f.chains[a] != f.chains[a - 1]);
            if (new_residue) {
                auto [it, added] = entity_of_name.emplace(comp, entity_names.size());
                if (added) entity_names.push_back(comp);
                L.entity_of_residue.push_back(std::to_string(it->second + 1));
            }
            L.residue_of_atom.push_back(uint32_t(L.entity_of_residue.size() - 1));
            const std::string element = mmcif_element_symbol(f.element_symbols[a]);
            if (element_seen.insert(element).second) elements.push_back(element);
            const std::string name = mmcif_quote(f.names[a]);
            const std::string alt = f.altlocs[a] ? mmcif_quote(std::string(1, f.altlocs[a])) : ".";
            const std::string quoted_comp = mmcif_quote(comp);
            L.head.push_back(fmt::format(" {} {} {} {} ", element, name, alt, quoted_comp));
            L.insertion.push_back(f.insertion_codes[a] != ' ' ? mmcif_quote(std::string(1, f.insertion_codes[a])) : "?");
            L.tail.push_back(fmt::format(" {} {} {} ", f.occupancy[a], f.b_factor[a],
                                         f.charges[a] ? std::to_string(int(f.charges[a])) : "?"));
            L.partner_comp.push_back(fmt::format(" {} ", quoted_comp));
            L.partner_atom.push_back(fmt::format(" {} {} 1_555", name, f.altlocs[a] ? alt : "?"));
            L.chain.push_back(mmcif_quote(f.chains[a]));
            if (bonds && a < f.conect.size())
                for (uint32_t b : f.conect[a]) {
                    const std::pair<uint32_t, uint32_t> pair(std::min(uint32_t(a), b), std::max(uint32_t(a), b));
                    if (pair.first != pair.second && bonded.insert(pair).second) L.bonds.push_back(pair);
                }
        }
    }
    // Per molecule: its first residue (subchain) and first bond among all written.
    std::vector<size_t> residue_base(molecules + 1, 0), bond_base(molecules + 1, 0);
    for (size_t m = 0; m < molecules; ++m) {
        const MmcifStructureLayout& L = layout[pack.structure_of[m]];
        residue_base[m + 1] = residue_base[m] + L.entity_of_residue.size();
        bond_base[m + 1] = bond_base[m] + L.bonds.size();
    }
    const size_t residues = residue_base[molecules], bonds = bond_base[molecules];
    MmcifHeader header;
    header.title = title;
    header.periodic = in.periodic;
    for (int k = 0; k < 3; ++k) header.box[k] = in.pbc_hi[k] - in.pbc_lo[k];
    if (in.periodic && in.cell.triclinic) {
        const CellParameters c = cell_parameters(in.cell);
        header.box[0] = c.a; header.box[1] = c.b; header.box[2] = c.c;
        header.angles[0] = c.alpha; header.angles[1] = c.beta; header.angles[2] = c.gamma;
    }
    header.entity_names = entity_names;
    header.elements = elements;
    header.subchains = residues;
    if (residues == 1) {
        header.sole_subchain = mmcif_chain_name(0);
        header.sole_subchain_entity = layout[pack.structure_of[0]].entity_of_residue[0];
    }
    std::string before, after;
    mmcif_header_text(header, before, after);
    put_text(out, before);
    const size_t chunk = std::max<size_t>(1, settings.chunk_atoms);
    // The atom's labels that depend on its molecule: residue number and chain.
    auto residue_number = [&](size_t m, size_t a) {
        const uint32_t s = pack.structure_of[m];
        return packmol_residue_number(resnumbers[s], in.structures[s], files[s], labels[m], files[s].residue_numbers[a]);
    };
    auto chain_of = [&](size_t m, size_t a) {
        const uint32_t s = pack.structure_of[m];
        const char c = labels[m].chain;
        return in.structures[s].fixed && c == '#' ? layout[s].chain[a] : mmcif_quote(std::string(1, c));
    };
    if (residues >= 2) {
        write_chunks(out, chunk_count(molecules, chunk), settings, [&](size_t c, std::string& text) {
            for (size_t m = c * chunk; m < std::min(molecules, (c + 1) * chunk); ++m) {
                const MmcifStructureLayout& L = layout[pack.structure_of[m]];
                for (size_t r = 0; r < L.entity_of_residue.size(); ++r) {
                    text += mmcif_chain_name(residue_base[m] + r);
                    text += ' ';
                    text += L.entity_of_residue[r];
                    text += '\n';
                }
            }
        });
        put_text(out, after);
    }
    put_text(out, "\nloop_\n_atom_site.group_PDB\n_atom_site.id\n_atom_site.type_symbol\n_atom_site.label_atom_id"
             "\n_atom_site.label_alt_id\n_atom_site.label_comp_id\n_atom_site.label_asym_id"
             "\n_atom_site.label_entity_id\n_atom_site.label_seq_id\n_atom_site.pdbx_PDB_ins_code"
             "\n_atom_site.Cartn_x\n_atom_site.Cartn_y\n_atom_site.Cartn_z\n_atom_site.occupancy"
             "\n_atom_site.B_iso_or_equiv\n_atom_site.pdbx_formal_charge\n_atom_site.auth_seq_id"
             "\n_atom_site.auth_asym_id\n_atom_site.pdbx_PDB_model_num");
    const std::vector<uint32_t> first = atom_offsets(scene);
    const size_t atoms = first.back();
    write_chunks(out, chunk_count(atoms, chunk), settings, [&](size_t c, std::string& text) {
        std::string subchain, number;
        size_t subchain_of = SIZE_MAX;
        for_atoms(first, c * chunk, std::min(atoms, (c + 1) * chunk),
            [&](size_t m, size_t a, size_t atom) {
                const uint32_t s = pack.structure_of[m];
                const MmcifStructureLayout& L = layout[s];
                const size_t residue = residue_base[m] + L.residue_of_atom[a];
                if (residue != subchain_of) {
                    subchain_of = residue;
                    subchain = mmcif_chain_name(residue);
                    number = std::to_string(residue_number(m, a));
                }
                char coordinates[3 * 40];
                char* p = coordinates;
                p = put_cif_float(p, x[atom]);
                *p++ = ' ';
                p = put_cif_float(p, y[atom]);
                *p++ = ' ';
                p = put_cif_float(p, z[atom]);
                text += files[s].hetatm[a] ? "\nHETATM " : "\nATOM ";
                text += std::to_string(atom + 1);
                text += L.head[a];
                text += subchain;
                text += ' ';
                text += L.entity_of_residue[L.residue_of_atom[a]];
                text += ' ';
                text += number;
                text += ' ';
                text += L.insertion[a];
                text += ' ';
                text.append(coordinates, size_t(p - coordinates));
                text += L.tail[a];
                text += number;
                text += ' ';
                text += chain_of(m, a);
                text += " 1";
            },
            [](size_t) {});
    });
    put_text(out, "\n");
    if (bonds == 0) return;
    put_text(out, struct_conn_loop_header);
    write_chunks(out, chunk_count(molecules, chunk), settings, [&](size_t c, std::string& text) {
        for (size_t m = c * chunk; m < std::min(molecules, (c + 1) * chunk); ++m) {
            const MmcifStructureLayout& L = layout[pack.structure_of[m]];
            auto partner = [&](uint32_t a) { // "subchain comp seq name alt 1_555"
                text += mmcif_chain_name(residue_base[m] + L.residue_of_atom[a]);
                text += L.partner_comp[a];
                text += std::to_string(residue_number(m, a));
                text += L.partner_atom[a];
            };
            for (size_t b = 0; b < L.bonds.size(); ++b) {
                text += "covale";
                text += std::to_string(bond_base[m] + b + 1);
                text += " covale ";
                partner(L.bonds[b].first);
                text += ' ';
                partner(L.bonds[b].second);
                text += '\n';
            }
        }
    });
}

// The FILE* forms of the writers above.
void write_pack_pdb(std::FILE* out, const PackInput& in, const PackScene& pack,
                    const std::vector<PackStructureFile>& files, const double* x, const double* y,
                    const double* z, const std::string& title, const WriteSettings& settings) {
    FileSink sink(out);
    write_pack_pdb(sink, in, pack, files, x, y, z, title, settings);
}

void write_md_pdb(std::FILE* out, const PackInput& in, const PackScene& pack,
                  const std::vector<PackStructureFile>& files,
                  const std::vector<uint32_t>& segment_of_structure, const double* x,
                  const double* y, const double* z, const std::string& title,
                  const WriteSettings& settings) {
    FileSink sink(out);
    write_md_pdb(sink, in, pack, files, segment_of_structure, x, y, z, title, settings);
}

void write_pack_xyz(std::FILE* out, const PackScene& pack, const std::vector<PackStructureFile>& files,
                    const double* x, const double* y, const double* z, const std::string& title,
                    const WriteSettings& settings) {
    FileSink sink(out);
    write_pack_xyz(sink, pack, files, x, y, z, title, settings);
}

void write_pack_mmcif(std::FILE* out, const PackInput& in, const PackScene& pack,
                      const std::vector<PackStructureFile>& files, const float* x, const float* y,
                      const float* z, const std::string& title, const WriteSettings& settings) {
    FileSink sink(out);
    write_pack_mmcif(sink, in, pack, files, x, y, z, title, settings);
}

} // namespace declash
