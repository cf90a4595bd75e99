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

#include <algorithm>
#include <map>
#include <stdexcept>
#include <sstream>
#include <unordered_map>

#include "declash/io/output_files.hpp"

namespace declash {

// Chain names: A..Z, a..z, then two letters, then three, ... (never repeating). Letters only:
// a residue's subchain id is its chain name followed by its number, so a chain named "A1" would
// give chain "A"'s residue 11 and its own residue 1 the same label_asym_id (before, 0..9 were
// used after z: from chain 115, 1.15M molecules, ids repeated).
std::string mmcif_chain_name(size_t index) {
    static const std::string symbols = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz";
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

namespace {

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

// The _struct_asym loop as gemmi's make_mmcif_document writes it (a row per subchain of the
// first model: its id and the first entity that lists it, or ?), at its place (before
// _atom_type, else _atom_site, else last), with a hash map from subchain to entity instead of
// gemmi's search of every entity's subchains for each subchain, which is quadratic in residues.
void add_struct_asym(gemmi::cif::Block& block, const gemmi::Structure& st) {
    if (st.models.empty()) return;
    std::unordered_map<std::string, const gemmi::Entity*> entity_of;
    for (const gemmi::Entity& ent : st.entities)
        for (const std::string& sub : ent.subchains) entity_of.emplace(sub, &ent);
    gemmi::cif::Item item{gemmi::cif::LoopArg{}};
    gemmi::cif::Loop& loop = item.loop;
    loop.tags = {"_struct_asym.id", "_struct_asym.entity_id"};
    for (const gemmi::Chain& chain : st.models[0].chains)
        for (const gemmi::ConstResidueSpan& sub : chain.subchains()) {
            const std::string& id = sub.subchain_id();
            if (id.empty()) continue;
            const auto it = entity_of.find(id);
            loop.add_row({id, it != entity_of.end() ? gemmi::cif::quote(it->second->name) : "?"});
        }
    auto at = std::find_if(block.items.begin(), block.items.end(), [](const gemmi::cif::Item& item) {
        return item.type == gemmi::cif::ItemType::Loop && !item.loop.tags.empty() &&
               (item.loop.tags[0].rfind("_atom_type.", 0) == 0 || item.loop.tags[0].rfind("_atom_site.", 0) == 0);
    });
    block.items.insert(at, std::move(item));
}

// The mmCIF text declash writes for a structure: entry, entity, struct_asym, title, chem_comp,
// atom_type and atom_site with group_PDB.
std::string mmcif_text(const gemmi::Structure& st, MmcifRows rows) {
    gemmi::MmcifOutputGroups groups(false);
    groups.block_name = true;
    groups.entry = true;
    groups.entity = true;
    groups.struct_asym = false; // add_struct_asym below: gemmi's looks each subchain up linearly
    groups.title_keywords = true;
    groups.chem_comp = true;
    groups.atom_type = true;
    groups.group_pdb = true;
    groups.cell = st.cell.is_crystal(); // a periodic box only (never gemmi's 1 x 1 x 1 default)
    groups.symmetry = st.cell.is_crystal();
    std::ostringstream header;
    gemmi::cif::Document doc = gemmi::make_mmcif_document(st, groups);
    add_struct_asym(doc.blocks.at(0), st);
    gemmi::cif::write_cif_to_stream(header, doc, gemmi::cif::Style::PreferPairs);
    std::string text = header.str();
    size_t atoms = 0;
    for (const gemmi::Model& model : st.models)
        for (const gemmi::Chain& chain : model.chains)
            for (const gemmi::Residue& res : chain.residues) atoms += res.atoms.size();
    text.reserve(text.size() + 100 * atoms); // about 87 bytes per atom row
    if (rows == MmcifRows::fast && append_atom_site(text, st)) return text;
    groups.atoms = true; // gemmi writes what the fast rows do not cover
    std::ostringstream full;
    gemmi::cif::Document full_doc = gemmi::make_mmcif_document(st, groups);
    add_struct_asym(full_doc.blocks.at(0), st);
    gemmi::cif::write_cif_to_stream(full, full_doc, gemmi::cif::Style::PreferPairs);
    return full.str();
}
} // namespace

namespace {

// gemmi::setup_entities for a scene's residues, all non-polymers: one entity per residue name,
// in order of first appearance, listing its subchains in order. The same entities, subchains and
// order as setup_entities, in linear time: its ensure_entities looks every subchain up in every
// entity's subchain list, which is quadratic in residues (a million waters did not finish in
// 10 minutes).
void add_entities(gemmi::Structure& st) {
    gemmi::assign_subchains(st, /*force=*/false);
    std::map<std::string, size_t> entity_of_name; // subchain ids are unique (mmcif_chain_name)
    for (gemmi::Model& model : st.models)
        for (gemmi::Chain& chain : model.chains)
            for (gemmi::ResidueSpan& sub : chain.subchains()) {
                if (sub[0].entity_type != gemmi::EntityType::NonPolymer)
                    throw std::logic_error("add_entities: a scene residue that is not a non-polymer");
                const std::string name = sub[0].name + "!"; // setup_entities' name of a non-polymer
                auto [it, added] = entity_of_name.emplace(name, st.entities.size());
                if (added) {
                    st.entities.emplace_back(name);
                    st.entities.back().entity_type = gemmi::EntityType::NonPolymer;
                }
                st.entities[it->second].subchains.push_back(sub.subchain_id());
            }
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
        if (m % residues_per_chain == 0) model.chains.emplace_back(mmcif_chain_name(m / residues_per_chain));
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
    add_entities(st);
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
