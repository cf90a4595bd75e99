// GROMACS output: .rtp reading, pdb2gmx-style generation of a residue's bonded terms, matching a
// structure's atoms to an rtp residue by the bond graph, and the .gro writer (gromacs.hpp).
#include "declash/io/gromacs.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <iterator>
#include <set>
#include <sstream>
#include <stdexcept>

#include <fmt/format.h>

namespace declash {

namespace {

std::string trim(const std::string& s) {
    const size_t a = s.find_first_not_of(" \t\r\n");
    if (a == std::string::npos) return "";
    const size_t b = s.find_last_not_of(" \t\r\n");
    return s.substr(a, b - a + 1);
}

std::vector<std::string> words(const std::string& s) {
    std::istringstream in(s);
    std::vector<std::string> w;
    std::string t;
    while (in >> t) w.push_back(t);
    return w;
}

// A line without its comment (';' to the end), trimmed.
std::string content(const std::string& line) {
    return trim(line.substr(0, line.find(';')));
}

bool to_int(const std::string& s, int& v) {
    char* end = nullptr;
    const long l = std::strtol(s.c_str(), &end, 10);
    if (s.empty() || *end != '\0') return false;
    v = int(l);
    return true;
}

bool to_double(const std::string& s, double& v) {
    char* end = nullptr;
    v = std::strtod(s.c_str(), &end);
    return !s.empty() && *end == '\0' && std::isfinite(v);
}

} // namespace

std::string element_of_mass(double mass) {
    static const std::pair<const char*, double> table[] = {
        {"H", 1.008}, {"C", 12.011}, {"N", 14.007}, {"O", 15.999}, {"F", 18.998}, {"NA", 22.990},
        {"MG", 24.305}, {"P", 30.974}, {"S", 32.06}, {"CL", 35.45}, {"K", 39.098}, {"CA", 40.078},
        {"ZN", 65.38}, {"CS", 132.905}};
    for (const auto& [element, m] : table)
        if (std::fabs(mass - m) < 0.1) return element;
    return "";
}

std::map<std::string, double> read_atomtype_masses(const std::string& path) {
    std::ifstream in(path);
    if (!in) throw std::runtime_error(path + ": cannot be read (the force field's atom types)");
    std::map<std::string, double> masses;
    std::string line;
    int n = 0;
    while (std::getline(in, line)) {
        ++n;
        const std::vector<std::string> w = words(content(line));
        if (w.empty()) continue;
        double mass = 0;
        if (w.size() < 2 || !to_double(w[1], mass))
            throw std::runtime_error(fmt::format("{}: line {}: expected TYPE MASS", path, n));
        masses[w[0]] = mass;
    }
    return masses;
}

RtpFile read_rtp(const std::string& path, const std::map<std::string, double>& masses) {
    std::ifstream in(path);
    if (!in) throw std::runtime_error(path + ": cannot be read (the force field's residue topologies)");
    RtpFile rtp;
    RtpResidue* residue = nullptr;
    std::map<std::string, uint32_t> index; // of the current residue's atoms
    std::string section, line;
    int n = 0;
    auto bad = [&](const std::string& why) {
        return std::runtime_error(fmt::format("{}: line {}: {}", path, n, why));
    };
    auto atom = [&](const std::string& name) -> uint32_t {
        if (!name.empty() && (name[0] == '-' || name[0] == '+'))
            throw bad(fmt::format("residue {} refers to a neighbouring residue's atom {}: declash writes single-residue molecules only", residue->name, name));
        auto it = index.find(name);
        if (it == index.end()) throw bad(fmt::format("residue {} has no atom {}", residue->name, name));
        return it->second;
    };
    while (std::getline(in, line)) {
        ++n;
        const std::string c = content(line);
        if (c.empty()) continue;
        if (c.front() == '[') {
            if (c.back() != ']') throw bad("a section header without ']'");
            const std::string name = trim(c.substr(1, c.size() - 2));
            if (name == "bondedtypes" || name == "atoms" || name == "bonds" || name == "impropers" ||
                name == "angles" || name == "dihedrals" || name == "exclusions" || name == "cmap") {
                if (name != "bondedtypes" && residue == nullptr) throw bad("[ " + name + " ] outside a residue");
                section = name;
                continue;
            }
            section = "residue";
            residue = &rtp.residues[name];
            if (!residue->name.empty()) throw bad("residue " + name + " is defined twice");
            residue->name = name;
            index.clear();
            continue;
        }
        const std::vector<std::string> w = words(c);
        if (section == "bondedtypes") {
            int v[8] = {1, 1, 1, 1, 0, 3, 1, 0};
            if (w.size() < 4) throw bad("[ bondedtypes ] needs at least 4 numbers");
            for (size_t k = 0; k < w.size() && k < 8; ++k)
                if (!to_int(w[k], v[k])) throw bad("[ bondedtypes ]: '" + w[k] + "' is not an integer");
            rtp.types = {v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7]};
        } else if (section == "atoms") {
            RtpAtom a;
            if (w.size() < 4 || !to_double(w[2], a.charge) || !to_int(w[3], a.charge_group))
                throw bad("expected NAME TYPE CHARGE CGNR");
            a.name = w[0];
            a.type = w[1];
            auto m = masses.find(a.type);
            const std::string element = m == masses.end() ? "" : element_of_mass(m->second);
            if (element.empty()) throw bad(fmt::format("atom {} of {}: no element for type {} (atomtypes.atp)", a.name, residue->name, a.type));
            if (!index.emplace(a.name, uint32_t(residue->atoms.size())).second)
                throw bad(fmt::format("atom {} repeats in residue {}", a.name, residue->name));
            residue->atoms.push_back(a);
            residue->elements.push_back(element);
        } else if (section == "bonds") {
            if (w.size() < 2) throw bad("expected two atom names");
            residue->bonds.push_back({atom(w[0]), atom(w[1])});
        } else if (section == "impropers") {
            if (w.size() < 4) throw bad("expected four atom names");
            residue->impropers.push_back({atom(w[0]), atom(w[1]), atom(w[2]), atom(w[3])});
        } else if (section == "angles" || section == "dihedrals" || section == "exclusions" || section == "cmap") {
            throw bad(fmt::format("residue {} has [ {} ] of its own, which declash does not write", residue->name, section));
        } else {
            throw bad("text outside a section");
        }
    }
    return rtp;
}

// pdb2gmx's generation for one molecule: angles i-j-k for every two bonds at j; proper dihedrals
// i-j-k-l for every bond j-k and neighbours i of j, l of k (i != k, l != j, i != l), each once;
// 1-4 pairs i-l of those dihedrals, each once, unless i and l are also 1-2 or 1-3 neighbours
// (rings), and between two hydrogens only under HH14. With all_dihedrals 0 pdb2gmx keeps one
// dihedral per central bond (the one with fewest hydrogens) and drops those on a bond that the
// rtp's own dihedrals cover; declash supports all_dihedrals 1 only (CHARMM's choice) and refuses
// the other rule rather than guess it.
std::string format_moleculetype(const RtpResidue& r, const RtpBondedTypes& t, MoleculeTypeCounts* counts) {
    if (t.all_dihedrals != 1)
        throw std::runtime_error(fmt::format("residue {}: the force field's [ bondedtypes ] keeps one dihedral per bond (all_dihedrals 0): declash generates topologies for all_dihedrals 1 (CHARMM) only", r.name));
    const size_t n = r.atoms.size();
    std::vector<std::vector<uint32_t>> nb(n);
    std::set<std::pair<uint32_t, uint32_t>> bonded;
    for (const auto& b : r.bonds) {
        if (b[0] == b[1] || !bonded.insert(std::minmax(b[0], b[1])).second)
            throw std::runtime_error(fmt::format("residue {}: the bond {}-{} repeats or joins an atom to itself", r.name, r.atoms[b[0]].name, r.atoms[b[1]].name));
        nb[b[0]].push_back(b[1]);
        nb[b[1]].push_back(b[0]);
    }
    for (auto& v : nb) std::sort(v.begin(), v.end());
    std::vector<std::array<uint32_t, 3>> angles;
    for (uint32_t j = 0; j < n; ++j)
        for (size_t a = 0; a < nb[j].size(); ++a)
            for (size_t b = a + 1; b < nb[j].size(); ++b) angles.push_back({nb[j][a], j, nb[j][b]});
    std::sort(angles.begin(), angles.end());
    std::vector<std::array<uint32_t, 4>> dihedrals;
    std::set<std::pair<uint32_t, uint32_t>> one_three;
    for (const auto& a : angles) one_three.insert(std::minmax(a[0], a[2]));
    for (const auto& b : r.bonds) {
        const uint32_t j = std::min(b[0], b[1]), k = std::max(b[0], b[1]);
        for (uint32_t i : nb[j]) {
            if (i == k) continue;
            for (uint32_t l : nb[k]) {
                if (l == j || l == i) continue;
                dihedrals.push_back(i < l ? std::array<uint32_t, 4>{i, j, k, l} : std::array<uint32_t, 4>{l, k, j, i});
            }
        }
    }
    std::sort(dihedrals.begin(), dihedrals.end());
    dihedrals.erase(std::unique(dihedrals.begin(), dihedrals.end()), dihedrals.end());
    if (t.remove_dih == 1 && !r.impropers.empty()) {
        std::set<std::pair<uint32_t, uint32_t>> improper_bonds;
        for (const auto& im : r.impropers) improper_bonds.insert(std::minmax(im[1], im[2]));
        std::erase_if(dihedrals, [&](const auto& d) { return improper_bonds.count(std::minmax(d[1], d[2])) > 0; });
    }
    std::set<std::pair<uint32_t, uint32_t>> pairs;
    for (const auto& d : dihedrals) {
        const auto p = std::minmax(d[0], d[3]);
        if (bonded.count(p) || one_three.count(p)) continue;
        if (!t.hh14 && r.elements[d[0]] == "H" && r.elements[d[3]] == "H") continue;
        pairs.insert(p);
    }
    std::string s = fmt::format("[ moleculetype ]\n; name  nrexcl\n{}  {}\n\n[ atoms ]\n;   nr  type  resnr  residue  atom  cgnr  charge\n", r.name, t.nrexcl);
    double total = 0;
    int group = 0, last_group = 0;
    for (size_t i = 0; i < n; ++i) {
        const RtpAtom& a = r.atoms[i];
        if (i == 0 || a.charge_group != last_group) ++group;
        last_group = a.charge_group;
        total += a.charge;
        s += fmt::format("{:6d} {:>6} {:6d} {:>6} {:>6} {:6d} {:10.4f}   ; qtot {:.4f}\n", i + 1, a.type, 1, r.name, a.name, group, a.charge, total);
    }
    s += "\n[ bonds ]\n";
    for (const auto& b : r.bonds) s += fmt::format("{:6d} {:6d} {:4d}\n", b[0] + 1, b[1] + 1, t.bond);
    s += "\n[ pairs ]\n";
    for (const auto& p : pairs) s += fmt::format("{:6d} {:6d} {:4d}\n", p.first + 1, p.second + 1, 1);
    s += "\n[ angles ]\n";
    for (const auto& a : angles) s += fmt::format("{:6d} {:6d} {:6d} {:4d}\n", a[0] + 1, a[1] + 1, a[2] + 1, t.angle);
    s += "\n[ dihedrals ]\n";
    for (const auto& d : dihedrals)
        s += fmt::format("{:6d} {:6d} {:6d} {:6d} {:4d}\n", d[0] + 1, d[1] + 1, d[2] + 1, d[3] + 1, t.dihedral);
    s += "\n[ dihedrals ]\n";
    for (const auto& d : r.impropers)
        s += fmt::format("{:6d} {:6d} {:6d} {:6d} {:4d}\n", d[0] + 1, d[1] + 1, d[2] + 1, d[3] + 1, t.improper);
    s += "\n";
    if (counts) *counts = {n, r.bonds.size(), pairs.size(), angles.size(), dihedrals.size(), r.impropers.size(), total};
    return s;
}

namespace {

// Colour refinement (1-dimensional Weisfeiler-Leman) of a graph whose atoms start with colours
// `start`: each round an atom's colour becomes (its colour, the sorted colours of its
// neighbours), renumbered in sorted order, until the number of colours stops growing. Two graphs
// refined *together* (one disjoint union) get comparable colours.
std::vector<uint32_t> refine(const std::vector<std::vector<uint32_t>>& nb, std::vector<uint32_t> colour) {
    size_t classes = std::set<uint32_t>(colour.begin(), colour.end()).size();
    for (;;) {
        std::vector<std::pair<std::vector<uint32_t>, uint32_t>> keys(colour.size());
        for (size_t i = 0; i < colour.size(); ++i) {
            std::vector<uint32_t> k{colour[i]};
            for (uint32_t j : nb[i]) k.push_back(colour[j]);
            std::sort(k.begin() + 1, k.end());
            keys[i] = {k, uint32_t(i)};
        }
        std::vector<std::vector<uint32_t>> distinct;
        for (const auto& k : keys) distinct.push_back(k.first);
        std::sort(distinct.begin(), distinct.end());
        distinct.erase(std::unique(distinct.begin(), distinct.end()), distinct.end());
        for (size_t i = 0; i < colour.size(); ++i)
            colour[i] = uint32_t(std::lower_bound(distinct.begin(), distinct.end(), keys[i].first) - distinct.begin());
        if (distinct.size() == classes) return colour;
        classes = distinct.size();
    }
}

std::string upper(std::string s) {
    for (char& c : s) c = char(std::toupper(static_cast<unsigned char>(c)));
    return s;
}

} // namespace

std::vector<uint32_t> match_to_rtp(const RtpResidue& r, const std::vector<std::string>& elements,
                                   const std::vector<std::vector<uint32_t>>& bonds, const std::string& what) {
    const size_t n = r.atoms.size();
    if (elements.size() != n)
        throw std::runtime_error(fmt::format("{}: {} atoms, but {} in the force field has {}", what, elements.size(), r.name, n));
    // One graph of 2n atoms: the rtp's (0..n-1), then the structure's (n..2n-1), bonds symmetric.
    std::vector<std::vector<uint32_t>> nb(2 * n);
    size_t rtp_bonds = 0, file_bonds = 0;
    for (const auto& b : r.bonds) {
        nb[b[0]].push_back(b[1]);
        nb[b[1]].push_back(b[0]);
        ++rtp_bonds;
    }
    std::set<std::pair<uint32_t, uint32_t>> file_edges;
    for (size_t i = 0; i < n && i < bonds.size(); ++i)
        for (uint32_t j : bonds[i]) {
            if (j >= n || j == i) throw std::runtime_error(fmt::format("{}: a bond to atom {} outside the molecule", what, j + 1));
            file_edges.insert(std::minmax(uint32_t(i), j));
        }
    for (const auto& e : file_edges) {
        nb[n + e.first].push_back(uint32_t(n + e.second));
        nb[n + e.second].push_back(uint32_t(n + e.first));
        ++file_bonds;
    }
    if (rtp_bonds != file_bonds)
        throw std::runtime_error(fmt::format("{}: {} bonds (CONECT), but {} in the force field has {}", what, file_bonds, r.name, rtp_bonds));
    std::vector<std::string> el(2 * n);
    for (size_t i = 0; i < n; ++i) {
        el[i] = upper(r.elements[i]);
        el[n + i] = upper(elements[i]);
    }
    std::vector<std::string> names(el);
    std::sort(names.begin(), names.end());
    names.erase(std::unique(names.begin(), names.end()), names.end());
    std::vector<uint32_t> colour(2 * n);
    for (size_t i = 0; i < 2 * n; ++i) colour[i] = uint32_t(std::lower_bound(names.begin(), names.end(), el[i]) - names.begin());
    colour = refine(nb, colour);
    {
        std::vector<uint32_t> a(colour.begin(), colour.begin() + long(n)), b(colour.begin() + long(n), colour.end());
        std::sort(a.begin(), a.end());
        std::sort(b.begin(), b.end());
        if (a != b)
            throw std::runtime_error(fmt::format("{}: its bonds and elements do not match {} of the force field (another molecule, or missing hydrogens?)", what, r.name));
    }
    // Atoms the refinement cannot tell apart must be interchangeable in the topology.
    std::map<uint32_t, uint32_t> first_of_colour;
    for (uint32_t i = 0; i < n; ++i) {
        auto [it, added] = first_of_colour.emplace(colour[i], i);
        const RtpAtom& a = r.atoms[it->second];
        const RtpAtom& b = r.atoms[i];
        if (!added && (a.type != b.type || a.charge != b.charge))
            throw std::runtime_error(fmt::format("{}: the atoms {} and {} of {} look alike by their bonds but differ in type or charge: declash cannot tell which is which", what, a.name, b.name, r.name));
    }
    // Backtracking in breadth-first order from the rtp's first atom: a candidate has the atom's
    // colour and is bonded to the images of its mapped neighbours (degrees are equal by colour,
    // so a full map with every rtp bond mapped to a bond is an isomorphism).
    std::vector<uint32_t> order;
    {
        std::vector<bool> seen(n, false);
        for (uint32_t s = 0; s < n; ++s) {
            if (seen[s]) continue;
            seen[s] = true;
            order.push_back(s);
            for (size_t q = order.size() - 1; q < order.size(); ++q)
                for (uint32_t j : nb[order[q]])
                    if (!seen[j]) {
                        seen[j] = true;
                        order.push_back(j);
                    }
        }
    }
    std::vector<int64_t> image(n, -1);
    std::vector<bool> used(n, false);
    size_t steps = 0;
    std::function<bool(size_t)> place = [&](size_t k) -> bool {
        if (k == n) return true;
        if (++steps > 10'000'000) return false;
        const uint32_t a = order[k];
        for (uint32_t c = 0; c < n; ++c) {
            if (used[c] || colour[n + c] != colour[a]) continue;
            bool fits = true;
            for (uint32_t j : nb[a])
                if (image[j] >= 0 && !file_edges.count(std::minmax(c, uint32_t(image[j])))) { fits = false; break; }
            if (!fits) continue;
            image[a] = c;
            used[c] = true;
            if (place(k + 1)) return true;
            image[a] = -1;
            used[c] = false;
        }
        return false;
    };
    if (!place(0))
        throw std::runtime_error(fmt::format("{}: its bond graph does not match {} of the force field", what, r.name));
    std::vector<uint32_t> result(n);
    for (size_t i = 0; i < n; ++i) result[i] = uint32_t(image[i]);
    return result;
}

std::string gromacs_top_dir(const std::string& given) {
    if (!given.empty()) return given;
    if (const char* lib = std::getenv("GMXLIB"); lib && *lib) return lib;
    if (const char* data = std::getenv("GMXDATA"); data && *data) return std::string(data) + "/top";
    return "/usr/share/gromacs/top";
}

double round_to_gro(double v) {
    return std::nearbyint(v * 100.0) / 100.0;
}

void write_gro(TextSink& out, const std::vector<GromacsSpecies>& species, const std::vector<uint32_t>& species_of,
               const std::vector<uint32_t>& atom_offset, const double* x, const double* y, const double* z,
               const double box[3], const std::string& title, const WriteSettings& settings) {
    const size_t molecules = species_of.size();
    size_t atoms = 0;
    for (uint32_t s : species_of) atoms += species[s].names.size();
    put_text(out, fmt::format("{}\n{}\n", title, atoms));
    // Chunks of molecules of about chunk_atoms atoms: first molecule and first atom number of each.
    std::vector<size_t> chunk_first{0}, atom_first{0};
    {
        size_t in_chunk = 0, count = 0;
        const size_t chunk = std::max<size_t>(1, settings.chunk_atoms);
        for (size_t m = 0; m < molecules; ++m) {
            const size_t k = species[species_of[m]].names.size();
            if (in_chunk >= chunk) {
                chunk_first.push_back(m);
                atom_first.push_back(count);
                in_chunk = 0;
            }
            in_chunk += k;
            count += k;
        }
        chunk_first.push_back(molecules);
    }
    write_chunks(out, chunk_first.size() - 1, settings, [&](size_t c, std::string& text) {
        bool too_far = false;
        size_t serial = atom_first[c];
        for (size_t m = chunk_first[c]; m < chunk_first[c + 1]; ++m) {
            const GromacsSpecies& sp = species[species_of[m]];
            const size_t base = atom_offset[m];
            for (size_t k = 0; k < sp.names.size(); ++k) {
                const size_t a = base + sp.order[k];
                ++serial;
                const double v[3] = {x[a] / 10, y[a] / 10, z[a] / 10};
                for (double q : v)
                    if (!(std::fabs(q) < 9999.9994)) too_far = true;
                fmt::format_to(std::back_inserter(text), "{:5d}{:<5.5}{:>5.5}{:5d}{:8.3f}{:8.3f}{:8.3f}\n", (m + 1) % 100000,
                               sp.residue, sp.names[k], serial % 100000, v[0], v[1], v[2]);
            }
        }
        if (too_far) throw std::runtime_error("a coordinate does not fit the 8 columns of .gro");
    });
    put_text(out, fmt::format("{:10.5f}{:10.5f}{:10.5f}\n", box[0] / 10, box[1] / 10, box[2] / 10));
}

std::string format_top(const std::string& forcefield, const std::vector<std::string>& moleculetypes,
                       const std::vector<std::string>& includes, const std::vector<GromacsSpecies>& species,
                       const std::vector<uint32_t>& species_of, const std::string& title) {
    std::string s = fmt::format("; {}\n; The molecules in the order of the .gro (written together by declash).\n\n#include \"{}.ff/forcefield.itp\"\n\n",
                                title, forcefield);
    for (const std::string& m : moleculetypes) s += m;
    for (const std::string& i : includes) s += fmt::format("#include \"{}.ff/{}\"\n", forcefield, i);
    s += fmt::format("\n[ system ]\n{}\n\n[ molecules ]\n; name  count\n", title);
    for (size_t m = 0; m < species_of.size();) {
        size_t e = m;
        while (e < species_of.size() && species[species_of[e]].moleculetype == species[species_of[m]].moleculetype) ++e;
        s += fmt::format("{:<8} {}\n", species[species_of[m]].moleculetype, e - m);
        m = e;
    }
    return s;
}

void write_gro(std::FILE* out, const std::vector<GromacsSpecies>& species,
               const std::vector<uint32_t>& species_of, const std::vector<uint32_t>& atom_offset,
               const double* x, const double* y, const double* z, const double box[3],
               const std::string& title, const WriteSettings& settings) {
    FileSink sink(out);
    write_gro(sink, species, species_of, atom_offset, x, y, z, box, title, settings);
}

} // namespace declash
