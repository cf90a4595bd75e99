// Structure file I/O through gemmi: the only translation unit that includes gemmi's headers.
#define GEMMI_WRITE_IMPLEMENTATION
#include "declash/structure_io.hpp"

#include <gemmi/gz.hpp>
#include <gemmi/mmread.hpp>
#include <gemmi/modify.hpp>
#include <gemmi/polyheur.hpp>
#include <gemmi/resinfo.hpp>
#include <gemmi/to_cif.hpp>
#include <gemmi/to_mmcif.hpp>

#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <stdexcept>

#include <glm/geometric.hpp>
#include <glm/mat3x3.hpp>

namespace declash {

const char* const default_lipid_file = "/usr/lib/python3/dist-packages/openmm/app/data/POPC.pdb";
const char* const default_lipid_residue = "POP";

namespace fs = std::filesystem;

namespace {

[[noreturn]] void fail(const std::string& message) { throw std::runtime_error(message); }

fs::path directory_of(const fs::path& p) { return p.has_parent_path() ? p.parent_path() : fs::path("."); }

gemmi::Structure read_structure_checked(const std::string& path) {
    std::error_code ec;
    if (!fs::exists(path, ec)) fail(path + ": no such file");
    if (fs::is_directory(path, ec)) fail(path + ": is a directory, not a structure file");
    if (fs::file_size(path, ec) == 0 && !ec) fail(path + ": the file is empty");
    gemmi::Structure st;
    try {
        st = gemmi::read_structure(gemmi::MaybeGzipped(path), gemmi::CoorFormat::Detect);
    } catch (const std::exception& e) {
        fail(path + ": cannot read as PDB or mmCIF: " + e.what());
    }
    if (st.models.empty()) fail(path + ": no atoms found (not a PDB or mmCIF coordinate file?)");
    return st;
}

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

// Number n of a CHARMM-style tail carbon name "C<chain><n>" for chain '2' or '3', else -1.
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
        b.element = a.element == gemmi::El::X ? std::string(a.name.substr(0, 1)) : a.element.name();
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
    gemmi::Structure st = read_structure_checked(sel.path);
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
    gemmi::Structure st = read_structure_checked(path);
    AtomTable table;
    if (st.models.size() > 1)
        table.notes.push_back(std::to_string(st.models.size()) + " models, checking the first");
    gemmi::Model& model = st.models[0];
    const size_t dropped = keep_first_altloc(model);
    for (const gemmi::Chain& ch : model.chains) {
        for (const gemmi::Residue& r : ch.residues) {
            const uint32_t index = uint32_t(table.residues.size());
            table.residues.push_back({ch.name, r.name, r.seqid.str()});
            for (const gemmi::Atom& a : r.atoms) {
                if (!std::isfinite(a.pos.x) || !std::isfinite(a.pos.y) || !std::isfinite(a.pos.z))
                    fail(path + ": atom " + a.name + " of " + residue_label(ch, r) +
                         " has a non-finite coordinate");
                table.x.push_back(float(a.pos.x));
                table.y.push_back(float(a.pos.y));
                table.z.push_back(float(a.pos.z));
                table.residue.push_back(index);
                table.atom_name.push_back(a.name);
            }
        }
    }
    if (dropped > 0)
        table.notes.push_back(std::to_string(dropped) +
                              " atoms of alternate locations skipped (first kept)");
    if (table.x.empty()) fail(path + ": no atoms found");
    return table;
}

void check_output_path(const std::string& path, bool overwrite) {
    if (path.empty()) fail("the output path is empty");
    std::error_code ec;
    const fs::path p(path);
    if (fs::is_directory(p, ec)) fail(path + ": is a directory; give a file name");
    const fs::path dir = directory_of(p);
    if (!fs::is_directory(dir, ec)) fail(path + ": the directory " + dir.string() + " does not exist");
    if (access(dir.c_str(), W_OK) != 0) fail(path + ": the directory " + dir.string() + " is not writable");
    if (fs::exists(p, ec) && !overwrite)
        fail(path + ": exists already; pass --overwrite to replace it");
}

namespace {
// Runs write(stream) into a new temporary file beside `path`; returns the temporary's name.
template <class Write>
std::string write_temporary(const std::string& path, Write&& write) {
    const fs::path p(path);
    std::string tmp = (directory_of(p) / ("." + p.filename().string() + ".tmpXXXXXX")).string();
    const int fd = mkstemp(tmp.data());
    if (fd < 0) fail(path + ": cannot create a temporary file: " + std::strerror(errno));
    close(fd);
    try {
        {
            std::ofstream os(tmp, std::ios::binary | std::ios::trunc);
            if (!os) fail(path + ": cannot write " + tmp);
            write(os);
            os.flush();
            if (!os) fail(path + ": write failed (disk full?)");
        }
        // mkstemp makes the file private; give it the usual permissions.
        const mode_t mask = umask(0);
        umask(mask);
        chmod(tmp.c_str(), 0666 & ~mask);
    } catch (...) {
        std::remove(tmp.c_str());
        throw;
    }
    return tmp;
}

// Moves a finished temporary into place. Without overwrite, a file that appeared at `path`
// meanwhile is kept (link fails with EEXIST) instead of being replaced.
void publish_file(const std::string& tmp, const std::string& path, bool overwrite) {
    if (overwrite) {
        if (std::rename(tmp.c_str(), path.c_str()) != 0)
            fail(path + ": cannot move the finished file into place: " + std::strerror(errno));
        return;
    }
    if (link(tmp.c_str(), path.c_str()) != 0)
        fail(path + (errno == EEXIST ? ": appeared while declash ran; kept it (use --overwrite)"
                                     : ": cannot move the finished file into place: " +
                                           std::string(std::strerror(errno))));
    unlink(tmp.c_str());
}

// Chain names: A..Z, a..z, 0..9, then two characters, then three, ... (never repeating).
std::string chain_name(size_t index) {
    static const std::string symbols =
        "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789";
    const size_t k = symbols.size();
    size_t length = 1, block = k;
    while (index >= block) {
        index -= block;
        ++length;
        block *= k;
    }
    std::string name(length, 'A');
    for (size_t i = length; i-- > 0; index /= k) name[i] = symbols[index % k];
    return name;
}
} // namespace

OutputBatch::OutputBatch(bool overwrite) : overwrite_(overwrite) {}

OutputBatch::~OutputBatch() {
    for (const Item& item : items_)
        if (!item.tmp.empty()) std::remove(item.tmp.c_str());
}

void OutputBatch::add_text(const std::string& path, const std::string& text) {
    items_.push_back({path, write_temporary(path, [&](std::ostream& os) { os << text; })});
}

void OutputBatch::publish() {
    if (!overwrite_)
        for (const Item& item : items_)
            if (fs::exists(item.path)) fail(item.path + ": exists already; pass --overwrite to replace it");
    for (Item& item : items_) {
        publish_file(item.tmp, item.path, overwrite_);
        item.tmp.clear();
    }
}

void write_file_atomically(const std::string& path, const std::string& text) {
    OutputBatch batch(/*overwrite=*/true);
    batch.add_text(path, text);
    batch.publish();
}

void OutputBatch::add_scene_mmcif(const std::string& path, const Scene& scene,
                                  const std::string& title, const float* x, const float* y,
                                  const float* z) {
    constexpr size_t residues_per_chain = 9999;
    gemmi::Structure st;
    st.name = "declash";
    st.info["_struct.title"] = title;
    st.models.emplace_back("1");
    gemmi::Model& model = st.models.back();
    size_t atom = 0;
    for (size_t m = 0; m < scene.molecules.size(); ++m) {
        if (m % residues_per_chain == 0) model.chains.emplace_back(chain_name(m / residues_per_chain));
        gemmi::Chain& chain = model.chains.back();
        const Molecule& mol = scene.molecules[m];
        const MoleculeType& type = scene.types[mol.type];
        gemmi::Residue res;
        res.name = type.name;
        res.seqid = gemmi::SeqId(int(m % residues_per_chain) + 1, ' ');
        res.het_flag = 'H';
        res.entity_type = gemmi::EntityType::NonPolymer;
        res.atoms.reserve(type.atoms.size());
        for (const BodyAtom& b : type.atoms) {
            const Vec3 w(x[atom], y[atom], z[atom]);
            ++atom;
            gemmi::Atom a;
            a.name = b.name;
            a.element = gemmi::Element(b.element);
            a.pos = gemmi::Position(w.x, w.y, w.z);
            a.occ = 1.0f;
            a.b_iso = 0.0f;
            res.atoms.push_back(std::move(a));
        }
        chain.residues.push_back(std::move(res));
    }
    gemmi::setup_entities(st);
    // Entity ids as the PDB writes them ("1", "2", ...) rather than gemmi's default names.
    for (size_t e = 0; e < st.entities.size(); ++e) st.entities[e].name = std::to_string(e + 1);
    gemmi::assign_serial_numbers(st);
    gemmi::MmcifOutputGroups groups(false);
    groups.atoms = true;
    groups.block_name = true;
    groups.entry = true;
    groups.entity = true;
    groups.struct_asym = true;
    groups.title_keywords = true;
    groups.chem_comp = true;
    groups.atom_type = true;
    groups.group_pdb = true;
    const gemmi::cif::Document doc = gemmi::make_mmcif_document(st, groups);
    items_.push_back({path, write_temporary(path, [&](std::ostream& os) {
                          gemmi::cif::write_cif_to_stream(os, doc, gemmi::cif::Style::PreferPairs);
                      })});
}

void write_scene_mmcif(const Scene& scene, const std::string& path, const std::string& title) {
    std::vector<float> x, y, z;
    world_coordinates(scene, x, y, z);
    OutputBatch batch(/*overwrite=*/true);
    batch.add_scene_mmcif(path, scene, title, x.data(), y.data(), z.data());
    batch.publish();
}

float vdw_radius(const std::string& element) {
    return gemmi::Element(element.c_str()).vdw_r();
}

} // namespace declash
