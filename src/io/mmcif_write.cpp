// The scene as mmCIF text, through gemmi. This translation unit compiles gemmi's writers
// (GEMMI_WRITE_IMPLEMENTATION, defined in exactly one file of the library), the PDB writer
// included for structure_edit.cpp too.
#define GEMMI_WRITE_IMPLEMENTATION
#include "declash/io/mmcif_write.hpp"

#include <gemmi/modify.hpp>
#include <gemmi/polyheur.hpp>
#include <gemmi/to_cif.hpp>
#include <gemmi/to_mmcif.hpp>
#include <gemmi/to_pdb.hpp> // compiled here for src/io/structure_edit.cpp too

#include <map>
#include <sstream>

#include "declash/io/output_files.hpp"

namespace declash {

namespace {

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

// The rows of _atom_site exactly as gemmi's writer (add_cif_atoms, group_PDB on) formats them,
// appended straight to `out` instead of through a cif::Document of one string per value: for
// 1M atoms that document alone is some 19 million strings. Structures with calc flags, TLS groups
// or anisotropic B (which add columns or loops) return false and are left to gemmi.
bool append_atom_site(std::string& out, const gemmi::Structure& st) {
    for (const gemmi::Model& model : st.models)
        for (const gemmi::Chain& chain : model.chains)
            for (const gemmi::Residue& res : chain.residues)
                for (const gemmi::Atom& atom : res.atoms)
                    if (atom.calc_flag != gemmi::CalcFlag::NotSet || atom.tls_group_id >= 0 ||
                        atom.aniso.nonzero())
                        return false;
    std::map<std::string, std::string> entity_of_subchain;
    for (const gemmi::Entity& ent : st.entities)
        for (const std::string& sub : ent.subchains)
            entity_of_subchain.emplace(sub, gemmi::cif::quote(ent.name));
    out += "\nloop_";
    for (const char* tag : {"group_PDB", "id", "type_symbol", "label_atom_id", "label_alt_id",
                            "label_comp_id", "label_asym_id", "label_entity_id", "label_seq_id",
                            "pdbx_PDB_ins_code", "Cartn_x", "Cartn_y", "Cartn_z", "occupancy",
                            "B_iso_or_equiv", "pdbx_formal_charge", "auth_seq_id",
                            "auth_asym_id", "pdbx_PDB_model_num"}) {
        out += "\n_atom_site.";
        out += tag;
    }
    size_t serial = 0;
    for (const gemmi::Model& model : st.models) {
        const std::string model_name = model.name.empty() ? "?" : gemmi::cif::quote(model.name);
        for (const gemmi::Chain& chain : model.chains) {
            const std::string chain_name = gemmi::cif::quote(chain.name);
            for (const gemmi::Residue& res : chain.residues) {
                // One residue's columns that do not change from atom to atom.
                std::string entity_id;
                if (auto it = entity_of_subchain.find(res.subchain); it != entity_of_subchain.end())
                    entity_id = it->second;
                else
                    entity_id = res.entity_id.empty() ? "." : gemmi::cif::quote(res.entity_id);
                const std::string comp = gemmi::cif::quote(res.name);
                const std::string subchain = res.subchain.empty() ? "." : gemmi::cif::quote(res.subchain);
                const std::string seq_columns = entity_id + " " + res.label_seq.str('.') + " " +
                                                std::string(1, res.seqid.has_icode() ? res.seqid.icode : '?');
                const std::string auth_columns = res.seqid.num.str() + " " + chain_name + " " + model_name;
                const char* group = res.het_flag != 'H' ? "\nATOM " : "\nHETATM ";
                for (const gemmi::Atom& atom : res.atoms) {
                    out += group;
                    out += std::to_string(++serial);
                    out += ' ';
                    out += atom.element.uname();
                    out += ' ';
                    out += gemmi::cif::quote(atom.name);
                    out += ' ';
                    out += atom.altloc_or('.');
                    out += ' ';
                    out += comp;
                    out += ' ';
                    out += subchain;
                    out += ' ';
                    out += seq_columns;
                    for (double c : {atom.pos.x, atom.pos.y, atom.pos.z}) {
                        out += ' ';
                        out += gemmi::to_str(c); // gemmi's own number format
                    }
                    out += ' ';
                    out += gemmi::to_str(atom.occ);
                    out += ' ';
                    out += gemmi::to_str(atom.b_iso);
                    out += ' ';
                    out += atom.charge == 0 ? std::string("?") : std::to_string(atom.charge);
                    out += ' ';
                    out += auth_columns;
                }
            }
        }
    }
    out += '\n';
    return true;
}

// The mmCIF text declash writes for a structure: entry, entity, struct_asym, title, chem_comp,
// atom_type and atom_site with group_PDB.
std::string mmcif_text(const gemmi::Structure& st, MmcifRows rows) {
    gemmi::MmcifOutputGroups groups(false);
    groups.block_name = true;
    groups.entry = true;
    groups.entity = true;
    groups.struct_asym = true;
    groups.title_keywords = true;
    groups.chem_comp = true;
    groups.atom_type = true;
    groups.group_pdb = true;
    groups.cell = st.cell.is_crystal(); // a periodic box only (never gemmi's 1 x 1 x 1 default)
    groups.symmetry = st.cell.is_crystal();
    std::ostringstream header;
    gemmi::cif::write_cif_to_stream(header, gemmi::make_mmcif_document(st, groups),
                                    gemmi::cif::Style::PreferPairs);
    std::string text = header.str();
    size_t atoms = 0;
    for (const gemmi::Model& model : st.models)
        for (const gemmi::Chain& chain : model.chains)
            for (const gemmi::Residue& res : chain.residues) atoms += res.atoms.size();
    text.reserve(text.size() + 100 * atoms); // about 87 bytes per atom row
    if (rows == MmcifRows::fast && append_atom_site(text, st)) return text;
    groups.atoms = true; // gemmi writes what the fast rows do not cover
    std::ostringstream full;
    gemmi::cif::write_cif_to_stream(full, gemmi::make_mmcif_document(st, groups),
                                    gemmi::cif::Style::PreferPairs);
    return full.str();
}
} // namespace

std::string scene_mmcif_text(const Scene& scene, const std::string& title, const float* x,
                             const float* y, const float* z, MmcifRows rows) {
    constexpr size_t residues_per_chain = 9999;
    gemmi::Structure st;
    st.name = "declash";
    st.info["_struct.title"] = title;
    if (scene.periodic.enabled()) { // the periodic box as the unit cell (_cell, _symmetry P 1)
        const Vec3 l = scene.periodic.length();
        st.cell.set(l.x, l.y, l.z, 90.0, 90.0, 90.0);
        st.spacegroup_hm = "P 1";
    }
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
    return mmcif_text(st, rows);
}

// A member of OutputBatch (output_files.hpp) defined here, where the mmCIF text is made.
void OutputBatch::add_scene_mmcif(const std::string& path, const Scene& scene,
                                  const std::string& title, const float* x, const float* y,
                                  const float* z) {
    add_text(path, scene_mmcif_text(scene, title, x, y, z));
}

void write_scene_mmcif(const Scene& scene, const std::string& path, const std::string& title) {
    std::vector<float> x, y, z;
    world_coordinates(scene, x, y, z);
    OutputBatch batch(/*overwrite=*/true);
    batch.add_scene_mmcif(path, scene, title, x.data(), y.data(), z.data());
    batch.publish();
}

} // namespace declash
