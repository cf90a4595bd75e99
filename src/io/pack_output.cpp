// Packmol-format writers (see pack_output.hpp). Written after reading Packmol's output.f90 for
// the record layout: columns 1-6 record name, 7-11 serial (hexadecimal past 99,999), 12-21 kept
// from the structure file (atom name, altloc, residue name), 22 chain, 23-26 residue number,
// 27 insertion code, 31-54 coordinates, 55-80 kept from the structure file. CONECT records are
// grouped as Packmol groups them: a new record when the bonded serials stop increasing or after
// five on one record.
#include "declash/pack_output.hpp"

#include <cmath>
#include <stdexcept>

#include <fmt/format.h>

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

std::string serial5(long i, bool hex) {
    return hex || i > 99999 ? fmt::format("{:>5X}", i).substr(0, 5) : fmt::format("{:>5}", i);
}
std::string resnum4(long i, bool hex) {
    return hex || i > 9999 ? fmt::format("{:>4X}", i).substr(0, 4) : fmt::format("{:>4}", i);
}

void put(std::FILE* out, const std::string& s) {
    if (std::fwrite(s.data(), 1, s.size(), out) != s.size())
        throw std::runtime_error("writing the output failed (disk full?)");
}

std::string coordinate(double v) {
    if (!(v > -999.9995 && v < 9999.9995))
        throw std::runtime_error(fmt::format(
            "a coordinate ({:.3f}) does not fit the 8 columns of PDB: write mmCIF (-o OUT.cif)", v));
    return fmt::format("{:8.3f}", v);
}

} // namespace

void write_pack_pdb(std::FILE* out, const PackInput& in, const PackScene& pack,
                    const std::vector<PackStructureFile>& files, const double* x, const double* y,
                    const double* z, const std::string& title) {
    const Scene& scene = pack.scene;
    const bool hex = in.hexadecimal_indices;
    put(out, "HEADER \n");
    put(out, fmt::format("TITLE    {:<64}\n", " " + title));
    put(out, "REMARK   declash pack: Packmol input written as Packmol writes it\n");
    put(out, "REMARK\n");
    if (hex) put(out, "REMARK  Atom and residue indices are in hexadecimal format.\nREMARK\n");
    if (in.add_box_sides || in.periodic) {
        double side[3];
        if (in.periodic) {
            for (int k = 0; k < 3; ++k) side[k] = in.pbc_hi[k] - in.pbc_lo[k];
        } else {
            put(out, "REMARK  CRYST1 info below is (extrema(coordinates) +/- 1.1*tolerance) because no explicit\n");
            put(out, "REMARK  PBCs were defined. To apply PBCs, use the `pbc` keyword.\n");
            const size_t n = scene.atom_count();
            for (int k = 0; k < 3; ++k) {
                const double* c = k == 0 ? x : k == 1 ? y : z;
                double lo = 1e300, hi = -1e300;
                for (size_t i = 0; i < n; ++i) { lo = std::min(lo, c[i]); hi = std::max(hi, c[i]); }
                side[k] = hi - lo + 2 * 1.1 * in.tolerance + in.add_box_sides_fix;
            }
        }
        put(out, fmt::format("CRYST1{:9.2f}{:9.2f}{:9.2f}{:7.2f}{:7.2f}{:7.2f} P 1           1\n",
                             side[0], side[1], side[2], 90.0, 90.0, 90.0));
    }
    // Per structure: its residue numbering and the residues its file spans.
    const size_t ns = in.structures.size();
    std::vector<int> resnumbers(ns);
    for (size_t s = 0; s < ns; ++s)
        resnumbers[s] = in.structures[s].resnumbers >= 0 ? in.structures[s].resnumbers : default_resnumbers(files[s]);
    size_t atom = 0;   // atom index in molecule order
    long serial = 0;   // written serial
    long irescount = 1;
    long iimol = 0;    // molecules written so far (resnumbers 3)
    int ichain = 0;
    size_t m = 0;
    std::string line;
    for (size_t s = 0; s < ns; ++s) {
        const PackStructure& st = in.structures[s];
        const PackStructureFile& f = files[s];
        const long ifres = f.first_residue;
        const long nres = long(f.last_residue) - f.first_residue + 1;
        char even = ' ', odd = ' ';
        for (uint64_t c = 0; c < st.number; ++c, ++m) {
            const long imol = long(c) + 1;
            ++iimol;
            char chain;
            if (st.fixed) {
                chain = st.chain; // '#': the file's own chain, per atom (below)
            } else if (st.chain == '#') {
                if (imol == 1 || imol % 9999 == 1) {
                    ++ichain;
                    if (st.changechains) {
                        odd = packmol_chain_letter(ichain);
                        ++ichain;
                        even = packmol_chain_letter(ichain);
                    } else {
                        even = odd = packmol_chain_letter(ichain);
                    }
                }
                chain = imol % 2 == 0 ? even : odd;
            } else {
                chain = st.chain;
            }
            for (size_t a = 0; a < f.x.size(); ++a, ++atom) {
                ++serial;
                if (f.records.empty()) throw std::runtime_error("write_pack_pdb needs PDB structure files");
                const std::string& r = f.records[a];
                long imark = 1;
                try {
                    imark = std::stol(r.substr(22, 4));
                } catch (...) {
                    imark = 1;
                }
                long iires = 1;
                switch (resnumbers[s]) {
                case 0: iires = st.fixed ? 1 : imol % 9999; break;
                case 1: iires = imark; break;
                case 2: iires = (imark - ifres + irescount) % 9999; break;
                case 3: iires = iimol % 9999; break;
                }
                if (!st.fixed && iires == 0) iires = 9999;
                const char ch = st.fixed && chain == '#' ? r[21] : chain;
                line.clear();
                line += r.compare(0, 6, "HETATM") == 0 ? "HETATM" : "ATOM  ";
                line += serial5(serial, hex);
                line += r.substr(11, 10);
                line += ch;
                line += resnum4(iires, hex);
                line += r[26];
                line += "   ";
                line += coordinate(x[atom]);
                line += coordinate(y[atom]);
                line += coordinate(z[atom]);
                line += r.substr(54, 26);
                line += '\n';
                put(out, line);
                if (in.amber_ter_preserve && !f.ter_after[a].empty()) put(out, "TER\n");
            }
            irescount += nres;
            if (in.add_amber_ter) put(out, "TER\n");
        }
    }
    // CONECT, molecule by molecule, serials offset by the molecule's first atom.
    if (!in.ignore_conect) {
        long first_serial = 1;
        for (size_t s = 0; s < ns; ++s) {
            const PackStructure& st = in.structures[s];
            const PackStructureFile& f = files[s];
            for (uint64_t c = 0; c < st.number; ++c) {
                if (st.connect)
                    for (size_t a = 0; a < f.conect.size(); ++a) {
                        const std::vector<uint32_t>& bonded = f.conect[a];
                        if (bonded.empty()) continue;
                        const std::string head = "CONECT" + serial5(long(a) + first_serial, hex);
                        line = head;
                        for (size_t k = 0; k < bonded.size(); ++k) {
                            line += serial5(long(bonded[k]) + first_serial, hex);
                            const bool last = k + 1 == bonded.size();
                            const bool continues = !last && bonded[k + 1] > bonded[k] && (k + 1) % 5 != 0;
                            if (!continues) {
                                put(out, line + "\n");
                                line = head;
                            }
                        }
                    }
                first_serial += long(f.x.size());
            }
        }
    }
    put(out, "END\n");
    (void)m;
}

void write_pack_xyz(std::FILE* out, const PackScene& pack, const std::vector<PackStructureFile>& files,
                    const double* x, const double* y, const double* z, const std::string& title) {
    const Scene& scene = pack.scene;
    put(out, fmt::format("{}\n{}\n", scene.atom_count(), title));
    size_t atom = 0;
    for (size_t m = 0; m < scene.molecules.size(); ++m) {
        const PackStructureFile& f = files[pack.structure_of[m]];
        for (size_t a = 0; a < f.x.size(); ++a, ++atom)
            put(out, fmt::format("  {:<3}  {:14.6f}  {:14.6f}  {:14.6f}\n", f.elements[a], x[atom], y[atom], z[atom]));
    }
}

} // namespace declash
