// The scene as mmCIF, streamed: the header categories by gemmi's document writer (from a
// structure of one residue per residue name, not of the scene's atoms), the _struct_asym and
// _atom_site rows formatted by hand in parallel chunks (chunked_output.hpp) with gemmi's number
// format and quoting; the whole scene through gemmi is kept as the reference the tests compare
// with (MmcifRows::gemmi). This translation unit compiles gemmi's writers
// (GEMMI_WRITE_IMPLEMENTATION, defined in exactly one file of the library), the PDB writer
// included for structure_edit.cpp too.
#define GEMMI_WRITE_IMPLEMENTATION
#include "declash/io/mmcif_write.hpp"
#include "declash/engine/unit_cell.hpp"

#include <gemmi/modify.hpp>
#include <gemmi/polyheur.hpp>
#include <gemmi/to_cif.hpp>
#include <gemmi/to_mmcif.hpp>
#include <gemmi/to_pdb.hpp> // compiled here for src/io/structure_edit.cpp too

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <map>
#include <stdexcept>
#include <sstream>
#include <unordered_map>

#include "declash/io/chunked_output.hpp"
#include "declash/io/number_text.hpp"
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

// The output groups of declash's mmCIF: entry, entity, struct_asym (added by add_struct_asym),
// title, chem_comp, atom_type and atom_site with group_PDB; the cell and symmetry of a periodic box.
gemmi::MmcifOutputGroups mmcif_groups(const gemmi::Structure& st, bool atoms) {
    gemmi::MmcifOutputGroups groups(false);
    groups.block_name = true;
    groups.entry = true;
    groups.entity = true;
    groups.struct_asym = false; // add_struct_asym: gemmi's looks each subchain up linearly
    groups.title_keywords = true;
    groups.chem_comp = true;
    groups.atom_type = true;
    groups.group_pdb = true;
    groups.cell = st.cell.is_crystal(); // a periodic box only (never gemmi's 1 x 1 x 1 default)
    groups.symmetry = st.cell.is_crystal();
    groups.atoms = atoms;
    return groups;
}

// The whole text by gemmi's document writer (MmcifRows::gemmi, the reference).
std::string gemmi_mmcif_text(const gemmi::Structure& st) {
    std::ostringstream full;
    gemmi::cif::Document doc = gemmi::make_mmcif_document(st, mmcif_groups(st, true));
    add_struct_asym(doc.blocks.at(0), st);
    gemmi::cif::write_cif_to_stream(full, doc, gemmi::cif::Style::PreferPairs);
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

namespace {

constexpr size_t residues_per_chain = 9999;

// Where every molecule's residues are written (TypeResidues): without a split type, residue m
// is molecule m, in chain m / 9999 as number m % 9999 + 1.
struct ResidueMap {
    const SceneResidues* types = nullptr;
    bool split = false;
    std::vector<size_t> first;                          // per molecule + 1 (split)
    std::vector<uint32_t> chain, number;                // per residue (split)
    std::vector<uint8_t> whole_chain;                   // per residue (split): of a split type
    std::vector<std::vector<uint32_t>> residue_of_atom; // per split type
    size_t residues = 0;
    bool is_split(uint32_t t) const { return split && t < types->size() && !(*types)[t].empty(); }
    size_t chain_of(size_t u) const { return split ? chain[u] : u / residues_per_chain; }
    size_t number_of(size_t u) const { return split ? number[u] : u % residues_per_chain + 1; }
    size_t residue_of(size_t m, uint32_t t, size_t atom) const {
        return split ? first[m] + (is_split(t) ? residue_of_atom[t][atom] : 0) : m;
    }
    size_t residue_count(uint32_t t) const { return is_split(t) ? (*types)[t].first_atom.size() : 1; }
    // The residue's subchain (label_asym_id): its chain name and number, so every molecule is a
    // subchain of its own; a split type's residues share their chain's (the bare chain name,
    // never a name + number), so that a protein chain is one (OpenMM's PDBxFile joins residues
    // into chains by it, and the peptide bonds with them).
    bool own_subchain(size_t u) const { return !split || !whole_chain[u]; }
    std::string subchain(size_t u) const {
        return own_subchain(u) ? mmcif_chain_name(chain_of(u)) + std::to_string(number_of(u)) : mmcif_chain_name(chain_of(u));
    }
    // Whether residue u starts a subchain (it is not a later residue of a shared one).
    bool starts_subchain(size_t u) const {
        return own_subchain(u) || u == 0 || own_subchain(u - 1) || chain[u - 1] != chain[u];
    }
    size_t subchains = 0;
};

ResidueMap residue_map(const Scene& scene, const SceneResidues* types) {
    ResidueMap r;
    r.types = types;
    const size_t molecules = scene.molecules.size();
    r.residues = r.subchains = molecules;
    if (types)
        for (const Molecule& mol : scene.molecules)
            r.split = r.split || (mol.type < types->size() && !(*types)[mol.type].empty());
    if (!r.split) return r;
    r.residue_of_atom.resize(scene.types.size());
    for (size_t t = 0; t < scene.types.size() && t < types->size(); ++t) {
        const TypeResidues& tr = (*types)[t];
        if (tr.empty()) continue;
        if (tr.first_atom.front() != 0 || tr.name.size() != tr.first_atom.size() || tr.new_chain.size() != tr.first_atom.size())
            throw std::invalid_argument("write_scene_mmcif: a type's residues do not start at its first atom, or their lists differ in length");
        std::vector<uint32_t>& of = r.residue_of_atom[t];
        of.assign(scene.types[t].atoms.size(), 0);
        for (size_t k = 0; k < tr.first_atom.size(); ++k) {
            if (tr.first_atom[k] >= of.size() || (k > 0 && tr.first_atom[k] <= tr.first_atom[k - 1]))
                throw std::invalid_argument("write_scene_mmcif: a type's residues are not ascending within its atoms");
            const size_t end = k + 1 < tr.first_atom.size() ? tr.first_atom[k + 1] : of.size();
            for (size_t a = tr.first_atom[k]; a < end; ++a) of[a] = uint32_t(k);
        }
    }
    r.first.assign(molecules + 1, 0);
    size_t chain = 0, in_chain = 0; // residues in the current chain
    auto add = [&](bool new_chain, bool whole) {
        if ((new_chain && in_chain > 0) || in_chain == residues_per_chain) {
            ++chain;
            in_chain = 0;
        }
        r.chain.push_back(uint32_t(chain));
        r.number.push_back(uint32_t(++in_chain));
        r.whole_chain.push_back(whole ? 1 : 0);
    };
    for (size_t m = 0; m < molecules; ++m) {
        r.first[m] = r.chain.size();
        const uint32_t t = scene.molecules[m].type;
        if (!r.is_split(t)) {
            add(false, false);
            continue;
        }
        const TypeResidues& tr = (*types)[t];
        for (size_t k = 0; k < tr.first_atom.size(); ++k) add(k == 0 || tr.new_chain[k], true);
        ++chain; // the molecules after it start a chain of their own
        in_chain = 0;
    }
    r.first[molecules] = r.chain.size();
    r.residues = r.chain.size();
    for (size_t u = 0; u < r.residues; ++u) r.subchains += r.starts_subchain(u);
    return r;
}

// The name of residue k of a molecule of type t.
const std::string& residue_name(const Scene& scene, const ResidueMap& map, uint32_t t, size_t k) {
    return map.is_split(t) ? (*map.types)[t].name[k] : scene.types[t].name;
}

// The scene as a gemmi::Structure, every atom in it (the reference writer's input).
gemmi::Structure scene_structure(const Scene& scene, const std::string& title, const float* x,
                                 const float* y, const float* z) {
    gemmi::Structure st;
    st.name = "declash";
    st.info["_struct.title"] = title;
    if (scene.periodic.enabled()) { // the periodic box as the unit cell (_cell, _symmetry P 1)
        const Vec3 l = scene.periodic.length();
        if (scene.periodic.triclinic) {
            const CellParameters c = cell_parameters(scene.periodic);
            st.cell.set(c.a, c.b, c.c, c.alpha, c.beta, c.gamma);
        } else {
            st.cell.set(l.x, l.y, l.z, 90.0, 90.0, 90.0);
        }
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
    return st;
}


// What the streamed writer needs of a scene, made once (linear in molecules and in the atoms
// of the molecule types used):
struct MmcifLayout {
    // per type used: its entity id, and per atom the columns from type_symbol to label_comp_id
    // (" C C1 . POP ") concatenated, with the offset of each atom's piece (size atoms + 1).
    std::vector<int64_t> entity_of_type; // -1: type not used
    std::vector<std::vector<int64_t>> entity_of_residue; // per split type used: per residue
    std::vector<std::string> entity_ids; // "1", "2", ... in order of first appearance
    std::vector<std::string> entity_names; // the residue name of each entity
    std::vector<std::string> atom_columns;
    std::vector<std::vector<uint32_t>> atom_column_offset;
    std::vector<uint8_t> element_used; // per gemmi::El ordinal
    // The entity id of residue k of a molecule of type t.
    const std::string& entity(const ResidueMap& map, uint32_t t, size_t k) const {
        return entity_ids[size_t(map.is_split(t) ? entity_of_residue[t][k] : entity_of_type[t])];
    }
};

MmcifLayout mmcif_layout(const Scene& scene, const ResidueMap& map) {
    MmcifLayout L;
    const size_t types = scene.types.size();
    L.entity_of_type.assign(types, -1);
    L.entity_of_residue.resize(types);
    L.atom_columns.resize(types);
    L.atom_column_offset.resize(types);
    L.element_used.assign(size_t(gemmi::El::END), 0);
    std::unordered_map<std::string, size_t> entity_of_name;
    auto entity_of = [&](const std::string& name) {
        auto [it, added] = entity_of_name.emplace(name, L.entity_ids.size());
        if (added) {
            L.entity_ids.push_back(std::to_string(L.entity_ids.size() + 1));
            L.entity_names.push_back(name);
        }
        return int64_t(it->second);
    };
    for (const Molecule& mol : scene.molecules) {
        if (L.entity_of_type[mol.type] >= 0) continue;
        const MoleculeType& type = scene.types[mol.type];
        const bool split = map.is_split(mol.type);
        if (split) {
            for (const std::string& name : (*map.types)[mol.type].name) L.entity_of_residue[mol.type].push_back(entity_of(name));
            L.entity_of_type[mol.type] = L.entity_of_residue[mol.type].front();
        } else {
            L.entity_of_type[mol.type] = entity_of(type.name);
        }
        const std::string comp = gemmi::cif::quote(type.name);
        std::string& columns = L.atom_columns[mol.type];
        std::vector<uint32_t>& offset = L.atom_column_offset[mol.type];
        offset.push_back(0);
        for (size_t a = 0; a < type.atoms.size(); ++a) {
            const BodyAtom& b = type.atoms[a];
            const gemmi::Element el(b.element);
            L.element_used[size_t(el.ordinal())] = 1;
            columns += ' ';
            columns += el.uname();
            columns += ' ';
            columns += gemmi::cif::quote(b.name);
            columns += " . ";
            columns += split ? gemmi::cif::quote(residue_name(scene, map, mol.type, map.residue_of_atom[mol.type][a])) : comp;
            columns += ' ';
            offset.push_back(uint32_t(columns.size()));
        }
    }
    return L;
}

} // namespace

std::string mmcif_quote(const std::string& value) { return gemmi::cif::quote(value); }

std::string mmcif_element_symbol(const std::string& symbol) { return gemmi::Element(symbol).uname(); }

void mmcif_header_text(const MmcifHeader& h, std::string& before, std::string& after) {
    std::vector<uint8_t> element_used(size_t(gemmi::El::END), 0);
    for (const std::string& symbol : h.elements) element_used[size_t(gemmi::Element(symbol).ordinal())] = 1;
    gemmi::Structure st;
    st.name = "declash";
    st.info["_struct.title"] = h.title;
    if (h.periodic) {
        st.cell.set(h.box[0], h.box[1], h.box[2], h.angles[0], h.angles[1], h.angles[2]);
        st.spacegroup_hm = "P 1";
    }
    st.models.emplace_back("1");
    if (h.subchains > 0) {
        gemmi::Model& model = st.models.back();
        model.chains.emplace_back("A");
        for (const std::string& name : h.entity_names) {
            gemmi::Residue res;
            res.name = name;
            model.chains.back().residues.push_back(std::move(res));
        }
        for (size_t e = 0; e < element_used.size(); ++e)
            if (element_used[e]) {
                gemmi::Atom a;
                a.element = gemmi::Element(gemmi::El(e));
                model.chains.back().residues.front().atoms.push_back(a);
            }
    }
    for (size_t e = 0; e < h.entity_names.size(); ++e) {
        st.entities.emplace_back(std::to_string(e + 1));
        st.entities.back().entity_type = gemmi::EntityType::NonPolymer;
    }
    gemmi::cif::Document doc = gemmi::make_mmcif_document(st, mmcif_groups(st, false));
    gemmi::cif::Block& block = doc.blocks.at(0);
    // add_struct_asym's item and place.
    gemmi::cif::Item item{gemmi::cif::LoopArg{}};
    item.loop.tags = {"_struct_asym.id", "_struct_asym.entity_id"};
    const bool placeholder = h.subchains >= 2;
    if (placeholder) {
        item.loop.add_row({"\x01", "\x02"});
        item.loop.add_row({"\x03", "\x04"});
    } else if (h.subchains == 1) {
        item.loop.add_row({gemmi::cif::quote(h.sole_subchain), gemmi::cif::quote(h.sole_subchain_entity)});
    }
    auto at = std::find_if(block.items.begin(), block.items.end(), [](const gemmi::cif::Item& it) {
        return it.type == gemmi::cif::ItemType::Loop && !it.loop.tags.empty() &&
               (it.loop.tags[0].rfind("_atom_type.", 0) == 0 || it.loop.tags[0].rfind("_atom_site.", 0) == 0);
    });
    block.items.insert(at, std::move(item));
    std::ostringstream os;
    gemmi::cif::write_cif_to_stream(os, doc, gemmi::cif::Style::PreferPairs);
    const std::string text = os.str();
    if (!placeholder) {
        before = text;
        after.clear();
        return;
    }
    const std::string rows = "\x01 \x02\n\x03 \x04\n"; // the loop's rows and the newline after it
    const size_t p = text.find(rows);
    if (p == std::string::npos || text.find(rows, p + 1) != std::string::npos)
        throw std::logic_error("mmcif_header_text: the _struct_asym placeholder rows not found once");
    before = text.substr(0, p);
    after = text.substr(p + rows.size());
}

namespace {

// The header of a scene's mmCIF (mmcif_header_text with its entities, elements and one subchain
// per molecule).
void mmcif_header(const Scene& scene, const std::string& title, const MmcifLayout& L, const ResidueMap& map,
                  std::string& before, std::string& after) {
    MmcifHeader h;
    h.title = title;
    h.periodic = scene.periodic.enabled();
    if (h.periodic) {
        const Vec3 l = scene.periodic.length();
        h.box[0] = l.x;
        h.box[1] = l.y;
        h.box[2] = l.z;
        if (scene.periodic.triclinic) {
            const CellParameters c = cell_parameters(scene.periodic);
            h.box[0] = c.a; h.box[1] = c.b; h.box[2] = c.c;
            h.angles[0] = c.alpha; h.angles[1] = c.beta; h.angles[2] = c.gamma;
        }
    }
    h.entity_names = L.entity_names;
    for (size_t e = 0; e < L.element_used.size(); ++e)
        if (L.element_used[e]) h.elements.push_back(gemmi::Element(gemmi::El(e)).name());
    h.subchains = map.subchains;
    if (h.subchains == 1) {
        h.sole_subchain = map.subchain(0);
        h.sole_subchain_entity = L.entity_ids.at(0);
    }
    mmcif_header_text(h, before, after);
}

const char* const atom_site_tags =
    "\nloop_\n_atom_site.group_PDB\n_atom_site.id\n_atom_site.type_symbol\n_atom_site.label_atom_id"
    "\n_atom_site.label_alt_id\n_atom_site.label_comp_id\n_atom_site.label_asym_id"
    "\n_atom_site.label_entity_id\n_atom_site.label_seq_id\n_atom_site.pdbx_PDB_ins_code"
    "\n_atom_site.Cartn_x\n_atom_site.Cartn_y\n_atom_site.Cartn_z\n_atom_site.occupancy"
    "\n_atom_site.B_iso_or_equiv\n_atom_site.pdbx_formal_charge\n_atom_site.auth_seq_id"
    "\n_atom_site.auth_asym_id\n_atom_site.pdbx_PDB_model_num";

} // namespace

// The rows are those of gemmi's writer (add_cif_atoms with group_PDB) for scene_structure's
// structure: "HETATM serial El name . comp subchain entity . ? x y z 1 0 ? resnum chain 1", the
// subchain being chain name + residue number, coordinates by gemmi::to_str (put_cif_float), names
// quoted by gemmi::cif::quote; each row starts with its newline, and one ends the loop.
void write_scene_mmcif(TextSink& out, const Scene& scene, const std::string& title,
                       const float* x, const float* y, const float* z, const WriteSettings& settings,
                       const std::vector<std::vector<std::pair<uint32_t, uint32_t>>>* bonds,
                       const SceneResidues* residues) {
    const ResidueMap map = residue_map(scene, residues);
    const MmcifLayout L = mmcif_layout(scene, map);
    std::string before, after;
    mmcif_header(scene, title, L, map, before, after);
    const size_t molecules = scene.molecules.size();
    const size_t chunk = std::max<size_t>(1, settings.chunk_atoms);
    out.put(before);
    if (map.subchains >= 2) {
        out.chunks(chunk_count(molecules, chunk), settings, [&](size_t c, std::string& text) {
            const size_t m1 = std::min(molecules, (c + 1) * chunk);
            size_t chain_index = SIZE_MAX;
            std::string chain;
            for (size_t m = c * chunk; m < m1; ++m) {
                const uint32_t t = scene.molecules[m].type;
                const size_t u0 = map.residue_of(m, t, 0);
                for (size_t k = 0; k < map.residue_count(t); ++k) {
                    const size_t u = u0 + k;
                    if (!map.starts_subchain(u)) continue;
                    if (!map.own_subchain(u)) {
                        text += map.subchain(u) + ' ' + L.entity(map, t, k) + '\n';
                        continue;
                    }
                    if (map.chain_of(u) != chain_index) {
                        chain_index = map.chain_of(u);
                        chain = mmcif_chain_name(chain_index);
                    }
                    text += chain;
                    text += std::to_string(map.number_of(u));
                    text += ' ';
                    text += L.entity(map, t, k);
                    text += '\n';
                }
            }
        });
        out.put(after);
    }
    out.put(atom_site_tags);
    const std::vector<uint32_t> first = atom_offsets(scene);
    const size_t atoms = first.back();
    out.chunks(chunk_count(atoms, chunk), settings, [&](size_t c, std::string& text) {
        const size_t a0 = c * chunk, a1 = std::min(atoms, a0 + chunk);
        size_t m = size_t(std::upper_bound(first.begin(), first.end(), uint32_t(a0)) - first.begin()) - 1;
        size_t chain_index = SIZE_MAX, residue = SIZE_MAX;
        std::string chain, middle, tail; // per residue: after the atom's columns; after z
        char row[512];
        for (size_t atom = a0; atom < a1; ++m) {
            const uint32_t t = scene.molecules[m].type;
            const std::string& columns = L.atom_columns[t];
            const std::vector<uint32_t>& offset = L.atom_column_offset[t];
            for (size_t a = atom - first[m]; atom < a1 && atom < first[m + 1]; ++a, ++atom) {
                const size_t u = map.residue_of(m, t, a);
                if (u != residue) {
                    residue = u;
                    if (map.chain_of(u) != chain_index) {
                        chain_index = map.chain_of(u);
                        chain = mmcif_chain_name(chain_index);
                    }
                    const std::string resnum = std::to_string(map.number_of(u));
                    middle = (map.own_subchain(u) ? chain + resnum : chain) + ' ' +
                             L.entity(map, t, map.is_split(t) ? map.residue_of_atom[t][a] : 0) + ' ' + (map.own_subchain(u) ? std::string(".") : resnum) + " ? ";
                    tail = " 1 0 ? " + resnum + ' ' + chain + " 1";
                }
                const size_t piece = offset[a + 1] - offset[a];
                if (piece + middle.size() + tail.size() + 8 + 20 + 3 * 33 > sizeof row) {
                    text += "\nHETATM " + std::to_string(atom + 1) + columns.substr(offset[a], piece) + middle;
                    for (const float* coordinate : {x, y, z}) {
                        char number[40];
                        text.append(number, size_t(put_cif_float(number, coordinate[atom]) - number));
                        if (coordinate != z) text += ' ';
                    }
                    text += tail;
                    continue;
                }
                char* p = row;
                std::memcpy(p, "\nHETATM ", 8);
                p = put_uint(p + 8, atom + 1);
                std::memcpy(p, columns.data() + offset[a], piece);
                p += piece;
                std::memcpy(p, middle.data(), middle.size());
                p += middle.size();
                p = put_cif_float(p, x[atom]);
                *p++ = ' ';
                p = put_cif_float(p, y[atom]);
                *p++ = ' ';
                p = put_cif_float(p, z[atom]);
                std::memcpy(p, tail.data(), tail.size());
                p += tail.size();
                text.append(row, size_t(p - row));
            }
        }
    });
    out.put("\n");
    if (!bonds) return;
    // _struct_conn: partners by label_asym_id (the subchain), label_seq_id (the residue number,
    // as auth_seq_id: OpenMM's PDBxFile looks partners up by those) and atom name.
    std::vector<size_t> bond_base(molecules + 1, 0);
    for (size_t m = 0; m < molecules; ++m) {
        const uint32_t t = scene.molecules[m].type;
        bond_base[m + 1] = bond_base[m] + (t < bonds->size() ? (*bonds)[t].size() : 0);
    }
    if (bond_base[molecules] == 0) return;
    std::vector<std::vector<std::string>> quoted(scene.types.size()); // per type: its atoms' names, quoted
    std::vector<std::vector<std::string>> comp(scene.types.size());   // per type: its residues' names, quoted
    for (size_t t = 0; t < scene.types.size() && t < bonds->size(); ++t) {
        if ((*bonds)[t].empty()) continue;
        for (size_t k = 0; k < map.residue_count(uint32_t(t)); ++k)
            comp[t].push_back(gemmi::cif::quote(residue_name(scene, map, uint32_t(t), k)));
        for (const BodyAtom& a : scene.types[t].atoms) quoted[t].push_back(gemmi::cif::quote(a.name));
    }
    out.put(struct_conn_loop_header);
    out.chunks(chunk_count(molecules, chunk), settings, [&](size_t c, std::string& text) {
        for (size_t m = c * chunk; m < std::min(molecules, (c + 1) * chunk); ++m) {
            const uint32_t t = scene.molecules[m].type;
            if (bond_base[m + 1] == bond_base[m]) continue;
            // The partner's "subchain comp number " of each residue of the molecule.
            std::vector<std::string> partner;
            const size_t u0 = map.residue_of(m, t, 0);
            for (size_t k = 0; k < map.residue_count(t); ++k) {
                const std::string resnum = std::to_string(map.number_of(u0 + k));
                partner.push_back(map.subchain(u0 + k) + ' ' + comp[t][k] + ' ' + resnum + ' ');
            }
            auto partner_of = [&](uint32_t atom) -> const std::string& {
                return partner[map.is_split(t) ? map.residue_of_atom[t].at(atom) : 0];
            };
            const auto& list = (*bonds)[t];
            for (size_t b = 0; b < list.size(); ++b) {
                text += "covale";
                text += std::to_string(bond_base[m] + b + 1);
                text += " covale ";
                text += partner_of(list[b].first);
                text += quoted[t].at(list[b].first);
                text += " ? 1_555 ";
                text += partner_of(list[b].second);
                text += quoted[t].at(list[b].second);
                text += " ? 1_555\n";
            }
        }
    });
}

void write_scene_mmcif(std::FILE* out, const Scene& scene, const std::string& title,
                       const float* x, const float* y, const float* z, const WriteSettings& settings,
                       const std::vector<std::vector<std::pair<uint32_t, uint32_t>>>* bonds,
                       const SceneResidues* residues) {
    FileSink sink(out);
    write_scene_mmcif(sink, scene, title, x, y, z, settings, bonds, residues);
}

std::string scene_mmcif_text(const Scene& scene, const std::string& title, const float* x,
                             const float* y, const float* z, MmcifRows rows,
                             const WriteSettings& settings,
                             const std::vector<std::vector<std::pair<uint32_t, uint32_t>>>* bonds,
                             const SceneResidues* residues) {
    if (rows == MmcifRows::gemmi) {
        if (residue_map(scene, residues).split || bonds)
            throw std::invalid_argument("scene_mmcif_text: the gemmi reference writes one residue per molecule and no bonds");
        return gemmi_mmcif_text(scene_structure(scene, title, x, y, z));
    }
    return render_text([&](std::FILE* f) { write_scene_mmcif(f, scene, title, x, y, z, settings, bonds, residues); });
}

// A member of OutputBatch (output_files.hpp) defined here, where the mmCIF text is made.
void OutputBatch::add_scene_mmcif(const std::string& path, const Scene& scene,
                                  const std::string& title, const float* x, const float* y,
                                  const float* z,
                                  const std::vector<std::vector<std::pair<uint32_t, uint32_t>>>* bonds,
                                  const SceneResidues* residues) {
    const WriteSettings settings = write_;
    add_stream(path, [&](std::FILE* f) { write_scene_mmcif(f, scene, title, x, y, z, settings, bonds, residues); });
}

void write_scene_mmcif(const Scene& scene, const std::string& path, const std::string& title) {
    std::vector<float> x, y, z;
    world_coordinates(scene, x, y, z);
    OutputBatch batch(/*overwrite=*/true);
    batch.add_scene_mmcif(path, scene, title, x.data(), y.data(), z.data());
    batch.publish();
}

} // namespace declash
