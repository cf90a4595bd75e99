// Structure reading/writing and vesicle planning, including bad input.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>

#include <glm/geometric.hpp>

#include "declash/io/mmcif_write.hpp"
#include "declash/io/pack_input.hpp"
#include "declash/io/output_files.hpp"
#include "declash/io/structure_io.hpp"
#include "declash/builders/vesicle.hpp"
#include "test_util.hpp"

namespace declash::test {
namespace {

namespace fs = std::filesystem;


const char* two_residues_pdb =
    "ATOM      1  P   LIP A   1       0.000   0.000  10.000  1.00  0.00           P\n"
    "ATOM      2  C1  LIP A   1       0.000   0.000   5.000  1.00  0.00           C\n"
    "ATOM      3  C2  LIP A   1       0.000   0.000   0.000  1.00  0.00           C\n"
    "ATOM      4  P   LIP A   2      10.000   0.000  10.000  1.00  0.00           P\n"
    "ATOM      5  C1  LIP A   2      10.000   0.000   5.000  1.00  0.00           C\n"
    "ATOM      6  C2  LIP A   2      10.000   0.000   0.000  1.00  0.00           C\n"
    "HETATM    7  O   HOH A   3      20.000   0.000   0.000  1.00  0.00           O\n"
    "END\n";

TEST(StructureIO, ReadsPopcConformersWithHeadsUp) {
    DECLASH_REQUIRE_POPC();
    const auto types = popc_conformers();
    ASSERT_EQ(types.size(), 128u);
    for (const MoleculeType& t : types) {
        ASSERT_EQ(t.atoms.size(), 134u);
        EXPECT_EQ(t.name, "POP");
        EXPECT_NEAR(glm::length(t.up), 1.0f, 1e-5f);
        float p_height = 0, tail = 0;
        Vec3 centroid(0.0f);
        for (const BodyAtom& a : t.atoms) {
            centroid += a.position;
            if (a.name == "P") p_height = glm::dot(a.position, t.up);
            if (a.name == "C218" || a.name == "C316") tail += 0.5f * glm::dot(a.position, t.up);
        }
        EXPECT_LT(glm::length(centroid / 134.0f), 1e-3f); // body frame centred
        EXPECT_GT(p_height, 0.0f);
        EXPECT_LT(tail, p_height - 5.0f); // the tail point lies below the head
        EXPECT_GT(t.head_height, 10.0f);
        EXPECT_GT(t.extent_below + t.extent_above, 15.0f);
    }
}

TEST(StructureIO, SelectsResiduesSkipsWaterAndUsesTheHeadAtom) {
    TempDir dir;
    const std::string path = dir.write("two.pdb", two_residues_pdb);
    std::vector<std::string> notes;
    MoleculeSelection sel = parse_molecule_spec(path); // no resname: most common non-water
    const auto types = read_molecule_types(sel, &notes);
    ASSERT_EQ(types.size(), 2u);
    EXPECT_NEAR(types[0].up.z, 1.0f, 1e-5f); // centroid -> P
    sel.head_atom = "C2";
    EXPECT_NEAR(read_molecule_types(sel)[0].up.z, -1.0f, 1e-5f);
    sel.head_atom = "NOPE";
    EXPECT_THROW(read_molecule_types(sel), std::runtime_error);
}

TEST(StructureIO, KeepsTheFirstAltlocButNotOnlyUniqueNames) {
    TempDir dir;
    // Residue 1: atom names repeat without altlocs (as in MD and Packmol files) -> all kept.
    // Residue 2: CB in altlocs A and B -> only A kept. Residue 2 of another name shares the
    // number (Packmol's palmitoil does this) -> still its own residue.
    const std::string path = dir.write(
        "alt.pdb",
        "HETATM    1  C   PAT A   1       0.000   0.000   0.000  1.00  0.00           C\n"
        "HETATM    2  C   PAT A   1       1.500   0.000   0.000  1.00  0.00           C\n"
        "HETATM    3  H   PAT A   1       2.500   0.000   0.000  1.00  0.00           H\n"
        "ATOM      4  CA  ALA A   2      10.000   0.000   0.000  1.00  0.00           C\n"
        "ATOM      5  CB AALA A   2      11.000   0.000   0.000  0.50  0.00           C\n"
        "ATOM      6  CB BALA A   2      11.000   1.000   0.000  0.50  0.00           C\n"
        "HETATM    7  O   PAH A   2      20.000   0.000   0.000  1.00  0.00           O\n"
        "HETATM    8  O   PAH A   2      21.500   0.000   0.000  1.00  0.00           O\n");
    MoleculeSelection sel;
    sel.path = path;
    sel.residue_name = "PAT";
    EXPECT_EQ(read_molecule_types(sel).at(0).atoms.size(), 3u);
    sel.residue_name = "ALA";
    EXPECT_EQ(read_molecule_types(sel).at(0).atoms.size(), 2u);
    const AtomTable t = read_atom_table(path);
    EXPECT_EQ(t.x.size(), 7u);
    EXPECT_EQ(t.residues.size(), 3u);
    EXPECT_EQ(std::count_if(t.notes.begin(), t.notes.end(),
                            [](const std::string& n) { return n.find("alternate locations") != std::string::npos; }),
              1); // one altloc atom skipped, and said so
}

TEST(StructureIO, ParsesFileAndResidueName) {
    const MoleculeSelection a = parse_molecule_spec("/some/dir/file.pdb:POP");
    EXPECT_EQ(a.path, "/some/dir/file.pdb");
    EXPECT_EQ(a.residue_name, "POP");
    const MoleculeSelection b = parse_molecule_spec("file.cif.gz");
    EXPECT_EQ(b.path, "file.cif.gz");
    EXPECT_TRUE(b.residue_name.empty());
}

TEST(StructureIO, BadInputIsAClearError) {
    TempDir dir;
    auto message = [](const MoleculeSelection& sel) {
        try {
            read_molecule_types(sel);
        } catch (const std::runtime_error& e) {
            return std::string(e.what());
        }
        return std::string("no error");
    };
    MoleculeSelection sel;
    sel.path = (dir.path / "missing.pdb").string();
    EXPECT_NE(message(sel).find("no such file"), std::string::npos);
    sel.path = dir.write("empty.pdb", "");
    EXPECT_NE(message(sel).find("empty"), std::string::npos);
    sel.path = dir.write("garbage.pdb", "this is not a structure\nat all\n");
    EXPECT_NE(message(sel).find("no "), std::string::npos) << message(sel);
    sel.path = dir.write("two.pdb", two_residues_pdb);
    sel.residue_name = "POP";
    EXPECT_NE(message(sel).find("no residue named 'POP'"), std::string::npos);
    sel.residue_name.clear();
    sel.path = dir.write("nan.pdb",
                        "ATOM      1  P   LIP A   1         nan   0.000  10.000  1.00  0.00           P\n"
                        "ATOM      2  C1  LIP A   1       0.000   0.000   5.000  1.00  0.00           C\n");
    EXPECT_NE(message(sel).find("non-finite"), std::string::npos) << message(sel);
    sel.path = dir.path.string();
    EXPECT_NE(message(sel).find("directory"), std::string::npos);
}

TEST(StructureIO, WrittenMmcifReadsBackWithTheSameAtoms) {
    DECLASH_REQUIRE_POPC();
    TempDir dir;
    Scene scene = small_vesicle(600, 65, 2);
    const std::string out = (dir.path / "v.cif").string();
    write_scene_mmcif(scene, out, "test");
    const AtomTable t = read_atom_table(out);
    ASSERT_EQ(t.x.size(), scene.atom_count());
    EXPECT_EQ(t.residues.size(), scene.molecules.size());
    EXPECT_EQ(t.atom_name[19], scene.types[scene.molecules[0].type].atoms[19].name);
    // Coordinates survive (gemmi writes 9 significant digits).
    const Molecule& m = scene.molecules[0];
    const Vec3 w = m.orientation * scene.types[m.type].atoms[0].position + m.position;
    EXPECT_NEAR(t.x[0] + t.origin[0], w.x, 1e-3);
    EXPECT_NEAR(t.z[0] + t.origin[2], w.z, 1e-3);
}

// The fast _atom_site rows against gemmi's own document writer: the same bytes, for a real
// vesicle and for names that need CIF quoting, several chains and an unknown element.
TEST(StructureIO, FastAtomSiteRowsAreGemmisBytes) {
    Scene scene;
    MoleculeType t;
    t.name = "NUC";
    for (const char* name : {"C1'", "O\"2", "H 1", "P", "XX"}) {
        BodyAtom a;
        a.name = name;
        a.element = std::string(name) == "XX" ? "Q" : std::string(1, name[0]);
        a.position = Vec3(float(t.atoms.size()) * 1.25f, -3.5f, 1e-7f);
        t.atoms.push_back(a);
    }
    MoleculeType one_atom = t;
    one_atom.name = "ION";
    one_atom.atoms.resize(1);
    scene.types = {t, one_atom};
    for (int m = 0; m < 10001; ++m) { // more than one chain of 9999 residues
        Molecule mol;
        mol.type = m % 100 == 0 ? 0 : 1;
        mol.position = Vec3(float(m) * 0.1f, 12345.678f, -0.001f);
        scene.molecules.push_back(mol);
    }
    std::vector<float> x, y, z;
    world_coordinates(scene, x, y, z);
    const std::string fast = scene_mmcif_text(scene, "quoting 'test'", x.data(), y.data(), z.data());
    EXPECT_EQ(fast, scene_mmcif_text(scene, "quoting 'test'", x.data(), y.data(), z.data(),
                                     MmcifRows::gemmi));
    EXPECT_NE(fast.find("\"C1'\""), std::string::npos) << "a name that needs quoting";
    EXPECT_NE(fast.find("'H 1'"), std::string::npos);
    if (have_popc()) {
        const Scene v = small_vesicle(200, 65, 4);
        world_coordinates(v, x, y, z);
        EXPECT_EQ(scene_mmcif_text(v, "v", x.data(), y.data(), z.data()),
                  scene_mmcif_text(v, "v", x.data(), y.data(), z.data(), MmcifRows::gemmi));
    }
}

// TypeResidues (vesicle proteins): a split type's residues and chains, read back by the
// reader (gemmi underneath: atom_site labels, _struct_conn bonds); residues that split no used
// type leave the text as it was; any thread count and chunk size give the same bytes.
TEST(StructureIO, SplitTypesAreWrittenAsTheirResiduesAndChains) {
    Scene scene;
    MoleculeType ion, protein;
    ion.name = "SOD";
    BodyAtom na;
    na.name = "SOD";
    na.element = "Na";
    ion.atoms.push_back(na);
    protein.name = "ALA";
    for (const char* name : {"N", "CA", "OG", "SG"}) {
        BodyAtom a;
        a.name = name;
        a.element = std::string(1, name[0]);
        a.position = Vec3(float(protein.atoms.size()) * 1.5f, 0.0f, 0.0f);
        protein.atoms.push_back(a);
    }
    scene.types = {ion, protein};
    for (const uint32_t t : {0u, 0u, 0u, 1u, 0u, 0u}) {
        Molecule m;
        m.type = t;
        m.position = Vec3(float(scene.molecules.size()) * 10.0f, 0.0f, 0.0f);
        scene.molecules.push_back(m);
    }
    std::vector<float> x, y, z;
    world_coordinates(scene, x, y, z);
    SceneResidues residues(2);
    residues[1].first_atom = {0, 2, 3};
    residues[1].name = {"ALA", "GLY", "SER"};
    residues[1].new_chain = {1, 0, 1}; // SER starts a chain of the file
    const std::vector<std::vector<std::pair<uint32_t, uint32_t>>> bonds = {{}, {{1, 2}, {2, 3}}};
    const std::string text = scene_mmcif_text(scene, "t", x.data(), y.data(), z.data(), MmcifRows::fast, {}, &bonds, &residues);
    EXPECT_EQ(text, scene_mmcif_text(scene, "t", x.data(), y.data(), z.data(), MmcifRows::fast, WriteSettings{2, 1}, &bonds, &residues));
    const TempDir dir;
    const std::string path = dir.write("split.cif", text);
    const PackStructureFile f = read_pack_structure(path, "mmcif", 0, true, false);
    ASSERT_EQ(f.x.size(), 9u);
    EXPECT_EQ(f.chains, (std::vector<std::string>{"A", "A", "A", "B", "B", "B", "C", "D", "D"}));
    EXPECT_EQ(f.residue_numbers, (std::vector<int>{1, 2, 3, 1, 1, 2, 1, 1, 2}));
    EXPECT_EQ(f.residue_names, (std::vector<std::string>{"SOD", "SOD", "SOD", "ALA", "ALA", "GLY", "SER", "SOD", "SOD"}));
    EXPECT_EQ(f.conect[4], (std::vector<uint32_t>{5})); // ALA CA - GLY OG
    EXPECT_EQ(f.conect[6], (std::vector<uint32_t>{5})); // SER SG - GLY OG, across chains
    // A protein chain is one subchain (its bare name); the others one per residue.
    EXPECT_NE(text.find("\nA1 1\n"), std::string::npos);
    EXPECT_NE(text.find("\nB 2\n"), std::string::npos); // B's first residue is ALA, entity 2
    EXPECT_NE(text.find("\nC 4\n"), std::string::npos); // SER, entity 4
    EXPECT_EQ(text.find("\nB1 "), std::string::npos);
    // Residues that split no type a molecule uses: the text of no residues.
    SceneResidues unused(3);
    unused[2] = residues[1];
    EXPECT_EQ(scene_mmcif_text(scene, "t", x.data(), y.data(), z.data(), MmcifRows::fast, {}, nullptr, &unused),
              scene_mmcif_text(scene, "t", x.data(), y.data(), z.data()));
    EXPECT_THROW(scene_mmcif_text(scene, "t", x.data(), y.data(), z.data(), MmcifRows::gemmi, {}, nullptr, &residues),
                 std::invalid_argument);
}

TEST(StructureIO, ChainNamesAreLettersAndNeverRepeat) {
    // A subchain id is chain name + residue number: with a digit in a chain name, chain "A"'s
    // residue 11 and chain "A1"'s residue 1 would share one.
    std::set<std::string> names;
    for (size_t i = 0; i < 52 * 53 + 10; ++i) { // all of one and two letters, and some of three
        const std::string n = mmcif_chain_name(i);
        EXPECT_TRUE(std::all_of(n.begin(), n.end(), [](char c) { return std::isalpha(static_cast<unsigned char>(c)); })) << n;
        EXPECT_TRUE(names.insert(n).second) << "repeated: " << n;
    }
    EXPECT_EQ(mmcif_chain_name(0), "A");
    EXPECT_EQ(mmcif_chain_name(51), "z");
    EXPECT_EQ(mmcif_chain_name(52), "AA");
    EXPECT_EQ(mmcif_chain_name(52 + 52 * 52), "AAA");
}

TEST(StructureIO, GzipOutputReadsBackLikePlain) {
    DECLASH_REQUIRE_POPC();
    TempDir dir;
    const Scene scene = small_vesicle(300, 65, 2);
    const std::string plain = (dir.path / "v.cif").string(), gz = (dir.path / "v.cif.gz").string();
    write_scene_mmcif(scene, plain, "t");
    write_scene_mmcif(scene, gz, "t");
    std::ifstream in(gz, std::ios::binary);
    unsigned char magic[2] = {0, 0};
    in.read(reinterpret_cast<char*>(magic), 2);
    EXPECT_EQ(magic[0], 0x1f); // gzip
    EXPECT_EQ(magic[1], 0x8b);
    EXPECT_LT(fs::file_size(gz), fs::file_size(plain) / 2);
    const AtomTable a = read_atom_table(plain), b = read_atom_table(gz);
    EXPECT_EQ(a.x, b.x);
    EXPECT_EQ(a.z, b.z);
    EXPECT_EQ(a.atom_name, b.atom_name);
    EXPECT_EQ(a.residue, b.residue);
}

TEST(StructureIO, OutputPathChecksAndAtomicWrites) {
    TempDir dir;
    EXPECT_THROW(check_output_path(dir.path.string(), true), std::runtime_error);
    EXPECT_THROW(check_output_path((dir.path / "no/such/dir/x.cif").string(), true),
                 std::runtime_error);
    const std::string existing = dir.write("keep.cif", "precious");
    EXPECT_THROW(check_output_path(existing, false), std::runtime_error);
    EXPECT_NO_THROW(check_output_path(existing, true));
    write_file_atomically(existing, "new");
    std::ifstream in(existing);
    std::string text((std::istreambuf_iterator<char>(in)), {});
    EXPECT_EQ(text, "new");
    size_t files = 0;
    for (auto& e : fs::directory_iterator(dir.path)) (void)e, ++files;
    EXPECT_EQ(files, 1u); // no temporary left behind
}

TEST(VesicleBuild, ConeOfAConformerIsItsHeadsSpreadOverItsTails) {
    // Heads (top 40 % of the length) 2 Å from the axis, tails (bottom 40 %) 1 Å: 4.
    MoleculeType t;
    t.up = Vec3(0, 0, 1);
    for (float z : {-10.0f, -9.0f}) t.atoms.push_back(BodyAtom{Vec3(1, 0, z)});
    for (float z : {9.0f, 10.0f}) t.atoms.push_back(BodyAtom{Vec3(0, -2, z)});
    t.atoms.push_back(BodyAtom{Vec3(5, 5, 0)}); // the middle fifth counts for neither
    t.extent_below = 10;
    t.extent_above = 10;
    EXPECT_NEAR(conformer_cone(t), 4.0, 1e-6);
    t.up = Vec3(0, 0, -1); // turned over: the same atoms are an inverted cone
    std::swap(t.extent_below, t.extent_above);
    EXPECT_NEAR(conformer_cone(t), 0.25, 1e-6);
}

TEST(VesicleBuild, LeafletsStartAsConformersOfTheirShape) {
    DECLASH_REQUIRE_POPC();
    const auto types = popc_conformers();
    ASSERT_GE(types.size(), 8u);
    std::vector<double> cones;
    for (const MoleculeType& t : types) cones.push_back(conformer_cone(t));
    std::vector<double> sorted = cones;
    std::sort(sorted.begin(), sorted.end());
    const size_t pool = size_t(std::ceil(0.25 * double(types.size())));
    VesicleRequest req;
    req.lipids = 2000;
    for (double share : {0.25, 1.0}) {
        req.conformer_share = share;
        const Scene scene = build_vesicle(types, plan_vesicle(types, req), 7);
        size_t outer_narrow = 0, inner_wide = 0;
        for (const Molecule& m : scene.molecules) {
            const double c = cones[m.type];
            if (m.leaflet == Leaflet::outer) {
                if (share < 1) { ASSERT_GE(c, sorted[types.size() - pool]); }
                outer_narrow += c < sorted[types.size() / 2];
            } else {
                if (share < 1) { ASSERT_LE(c, sorted[pool - 1]); }
                inner_wide += c >= sorted[types.size() / 2];
            }
        }
        if (share < 1) {
            EXPECT_EQ(outer_narrow + inner_wide, 0u);
        } else { // any conformer: about half of each leaflet from the other half of the list
            EXPECT_GT(outer_narrow, 300u);
            EXPECT_GT(inner_wide, 300u);
        }
    }
    for (double bad : {0.0, -1.0, 1.5}) {
        req.conformer_share = bad;
        EXPECT_THROW(plan_vesicle(types, req), std::invalid_argument);
    }
}

TEST(VesiclePlan, SizesAndRefusals) {
    DECLASH_REQUIRE_POPC();
    const auto types = popc_conformers();
    VesicleRequest req;
    req.lipids = 2000;
    VesiclePlan plan = plan_vesicle(types, req);
    EXPECT_EQ(plan.outer + plan.inner, 2000u);
    EXPECT_GT(plan.outer, plan.inner);
    EXPECT_TRUE(plan.fits);
    // Inner and outer counts follow the areas of the leaflets' narrowest spheres.
    EXPECT_NEAR(double(plan.outer) / double(plan.inner),
                plan.outer_capacity / plan.inner_capacity, 0.01);
    req = VesicleRequest{};
    req.radius = 10; // smaller than one lipid
    EXPECT_THROW(plan_vesicle(types, req), std::invalid_argument);
    req = VesicleRequest{};
    req.radius = 60;
    req.lipids = 100000; // far more than the shells hold
    plan = plan_vesicle(types, req);
    EXPECT_FALSE(plan.fits);
    EXPECT_FALSE(plan.problem.empty());
    req = VesicleRequest{};
    req.atoms = 1000000;
    plan = plan_vesicle(types, req);
    EXPECT_NEAR(double(plan.expected_atoms), 1e6, 200);
}

} // namespace
} // namespace declash::test

namespace declash::test {
namespace {

// Reading bad input (issue 5, item 6): each case either reads with a note saying what was
// chosen, or is refused with a message naming the file.

bool has_note(const std::vector<std::string>& notes, const std::string& words) {
    for (const std::string& n : notes)
        if (n.find(words) != std::string::npos) return true;
    return false;
}

std::string read_error(const std::string& path) {
    try {
        read_atom_table(path);
    } catch (const std::runtime_error& e) {
        return e.what();
    }
    return "no error";
}

std::string types_error(const std::string& path) {
    try {
        MoleculeSelection sel;
        sel.path = path;
        read_molecule_types(sel);
    } catch (const std::runtime_error& e) {
        return e.what();
    }
    return "no error";
}

TEST(ReadingBadInput, MissingElementColumnsAreInferredFromNamesAndSaid) {
    TempDir dir;
    // Columns 77-78 blank: " CA " (column 14) is carbon, "FE  " (column 13) iron, "1HB " and
    // "HG21" hydrogen, " OXT" oxygen.
    const std::string pdb = dir.write(
        "noel.pdb",
        "ATOM      1  CA  ALA A   1       0.000   0.000   0.000  1.00  0.00\n"
        "ATOM      2 1HB  ALA A   1       1.000   0.000   0.000  1.00  0.00\n"
        "ATOM      3  HG21ALA A   1       2.000   0.000   0.000  1.00  0.00\n"
        "ATOM      4  OXT ALA A   1       3.000   0.000   0.000  1.00  0.00\n"
        "HETATM    5 FE   HEM A   2      10.000   0.000   0.000  1.00  0.00\n"
        "HETATM    6  C1  HEM A   2      11.000   0.000   0.000  1.00  0.00          Qq\n"
        "END\n");
    const AtomTable t = read_atom_table(pdb);
    EXPECT_EQ(t.element, (std::vector<std::string>{"C", "H", "H", "O", "Fe", "C"}));
    EXPECT_TRUE(has_note(t.notes, "5 atoms without an element symbol")) << t.notes.size();
    EXPECT_TRUE(has_note(t.notes, "1 atoms with a missing or unknown element symbol"));
    std::vector<std::string> notes;
    MoleculeSelection sel;
    sel.path = pdb;
    sel.residue_name = "HEM";
    EXPECT_EQ(read_molecule_types(sel, &notes).at(0).atoms.at(0).element, "Fe");
    EXPECT_TRUE(has_note(notes, "without an element symbol"));

    // mmCIF without _atom_site.type_symbol: the same names, unpadded, as a PDB writer pads them.
    const std::string cif = dir.write(
        "nosym.cif",
        "data_x\nloop_\n_atom_site.group_PDB\n_atom_site.id\n_atom_site.label_atom_id\n_atom_site.label_alt_id\n"
        "_atom_site.label_comp_id\n_atom_site.label_asym_id\n_atom_site.label_seq_id\n"
        "_atom_site.Cartn_x\n_atom_site.Cartn_y\n_atom_site.Cartn_z\n_atom_site.occupancy\n"
        "_atom_site.B_iso_or_equiv\n_atom_site.auth_seq_id\n"
        "ATOM 1 CA . ALA A 1 0 0 0 1 0 1\nATOM 2 HG21 . ALA A 1 1 0 0 1 0 1\n"
        "ATOM 3 OXT . ALA A 1 2 0 0 1 0 1\nATOM 4 1HB . ALA A 1 3 0 0 1 0 1\n");
    const AtomTable c = read_atom_table(cif);
    EXPECT_EQ(c.element, (std::vector<std::string>{"C", "H", "O", "H"}));
    EXPECT_TRUE(has_note(c.notes, "4 atoms with a missing or unknown element symbol"));
    // Without columns gemmi needs, the message names them.
    std::string without_occupancy = read_error(dir.write("noocc.cif", [&] {
        std::string text = std::string(std::istreambuf_iterator<char>(std::ifstream(cif).rdbuf()), {});
        text.replace(text.find("_atom_site.occupancy"), 20, "_atom_site.something");
        return text;
    }()));
    EXPECT_NE(without_occupancy.find("lacks _atom_site.occupancy"), std::string::npos) << without_occupancy;
}

TEST(ReadingBadInput, TruncatedFilesAreRefusedOrNoted) {
    TempDir dir;
    const std::string whole =
        "ATOM      1  P   LIP A   1       0.000   0.000  10.000  1.00  0.00           P\n"
        "ATOM      2  C1  LIP A   1       0.000   0.000   5.000  1.00  0.00           C\n"
        "ATOM      3  P   LIP A   2      10.000   0.000  10.000  1.00  0.00           P\n"
        "ATOM      4  C1  LIP A   2      10.000   0.000   5.000  1.00  0.00           C\n"
        "END\n";
    // Cut inside a coordinate: refused.
    const std::string cut_line = dir.write("cut.pdb", whole.substr(0, whole.find("10.000   0.000   5") + 3));
    EXPECT_NE(read_error(cut_line).find("cut.pdb"), std::string::npos);
    EXPECT_NE(read_error(cut_line).find("too short"), std::string::npos) << read_error(cut_line);
    EXPECT_NE(types_error(cut_line).find("too short"), std::string::npos);
    // Cut at the end of a line: nothing says so but the missing END, which is noted.
    const std::string cut_record = dir.write("cut2.pdb", whole.substr(0, whole.find("ATOM      4")));
    const AtomTable t = read_atom_table(cut_record);
    EXPECT_EQ(t.x.size(), 3u);
    EXPECT_TRUE(has_note(t.notes, "without an END record"));
    EXPECT_FALSE(has_note(read_atom_table(dir.write("whole.pdb", whole)).notes, "END"));
    // mmCIF cut inside the atom_site loop: refused.
    if (have_popc()) {
        const Scene v = small_vesicle(300, 65, 1);
        std::vector<float> x, y, z;
        world_coordinates(v, x, y, z);
        const std::string text = scene_mmcif_text(v, "t", x.data(), y.data(), z.data());
        const std::string cif = dir.write("cut.cif", text.substr(0, text.size() / 2 + 7));
        EXPECT_NE(read_error(cif).find("Wrong number of values"), std::string::npos) << read_error(cif);
        EXPECT_NE(types_error(cif).find("cut.cif"), std::string::npos);
        // A gzip file cut short: refused as such.
        const std::string gz = (dir.path / "v.cif.gz").string();
        write_scene_mmcif(v, gz, "t");
        fs::resize_file(gz, fs::file_size(gz) / 2);
        EXPECT_NE(read_error(gz).find("truncated or damaged gzip"), std::string::npos) << read_error(gz);
        EXPECT_NE(types_error(gz).find("truncated or damaged gzip"), std::string::npos);
    }
}

TEST(ReadingBadInput, EmptyFilesAreRefused) {
    TempDir dir;
    EXPECT_NE(read_error(dir.write("empty.cif", "")).find("empty"), std::string::npos);
    EXPECT_NE(types_error(dir.write("empty.pdb", "")).find("empty"), std::string::npos);
    // Only blank lines / a gzip of nothing: no atoms, or empty once decompressed.
    EXPECT_NE(read_error(dir.write("blank.pdb", "\n\n  \n")).find("blank.pdb"), std::string::npos);
    const std::string gz = (dir.path / "empty.pdb.gz").string();
    {
        // An empty gzip member: the 10-byte header, an empty deflate block, CRC 0, size 0.
        const unsigned char empty_gzip[] = {0x1f, 0x8b, 8, 0, 0, 0, 0, 0, 0, 3, 3, 0,
                                            0,    0,    0, 0, 0, 0, 0, 0};
        std::ofstream(gz, std::ios::binary).write(reinterpret_cast<const char*>(empty_gzip), sizeof empty_gzip);
    }
    EXPECT_NE(read_error(gz).find("empty once decompressed"), std::string::npos) << read_error(gz);
}

TEST(ReadingBadInput, SeveralModelsUseTheFirstAndSaySo) {
    TempDir dir;
    const std::string path = dir.write(
        "models.pdb",
        "MODEL        1\n"
        "ATOM      1  P   LIP A   1       0.000   0.000  10.000  1.00  0.00           P\n"
        "ATOM      2  C1  LIP A   1       0.000   0.000   5.000  1.00  0.00           C\n"
        "ENDMDL\nMODEL        2\n"
        "ATOM      1  P   LIP A   1       7.000   0.000  10.000  1.00  0.00           P\n"
        "ATOM      2  C1  LIP A   1       7.000   0.000   5.000  1.00  0.00           C\n"
        "ATOM      3  C2  LIP A   1       7.000   0.000   0.000  1.00  0.00           C\n"
        "ENDMDL\nEND\n");
    const AtomTable t = read_atom_table(path);
    ASSERT_EQ(t.x.size(), 2u);
    EXPECT_EQ(t.x[0], 0.0f); // the first model's coordinates
    EXPECT_TRUE(has_note(t.notes, "2 models"));
    std::vector<std::string> notes;
    MoleculeSelection sel;
    sel.path = path;
    EXPECT_EQ(read_molecule_types(sel, &notes).at(0).atoms.size(), 2u);
    EXPECT_TRUE(has_note(notes, "2 models, using the first"));
    // Alternate locations: the molecule reader says so too.
    notes.clear();
    sel.path = dir.write("alt.pdb",
                        "ATOM      1  CA  ALA A   2      10.000   0.000   0.000  1.00  0.00           C\n"
                        "ATOM      2  CB AALA A   2      11.000   0.000   0.000  0.50  0.00           C\n"
                        "ATOM      3  CB BALA A   2      11.000   1.000   0.000  0.50  0.00           C\n");
    EXPECT_EQ(read_molecule_types(sel, &notes).at(0).atoms.size(), 2u);
    EXPECT_TRUE(has_note(notes, "alternate locations skipped (first kept)"));
}

// Packmol's restart files: lines written by Packmol 20.14 (tests/data/pack_restart, box.restart
// lines 1-2 and mix_all.restart line 41: a constrain_rotation methanol at its bound) read back
// to the same numbers and written again byte for byte.
TEST(PackRestart, PackmolsLinesReadAndWrittenByteForByte) {
    const std::string text = "  3.0184413527530842E+00  5.7281444036500115E+00  7.1418397893197438E+00  1.9845483560878876E+00  7.2210149033709070E-01  4.8084691244150379E+00\n"
                             "  1.0887956845270121E+01  5.8166999659960938E-01  5.4204914388694743E+00  7.7711076051303299E-02 -3.4404666833962878E-02  5.1718511359455661E+00\n"
                             "  9.7747926614768073E+00  1.4920712241646580E+01  1.3827867744691407E+00  5.6822097266330109E+00  1.3593914658509705E+00  8.7266462599716466E-01\n";
    const std::filesystem::path path = std::filesystem::temp_directory_path() / "declash_test_packmol.restart";
    { std::ofstream(path, std::ios::binary) << text; }
    const std::vector<PackRestartPose> poses = read_pack_restart(path.string(), 3, 7);
    ASSERT_EQ(poses.size(), 3u);
    EXPECT_EQ(poses[0].centre[0], 3.0184413527530842);
    EXPECT_EQ(poses[1].gama, -3.4404666833962878E-02);
    EXPECT_EQ(poses[2].teta, 8.7266462599716466E-01);
    EXPECT_EQ(format_pack_restart(poses), text);
    // A count other than the input's is refused with the input's line.
    try {
        read_pack_restart(path.string(), 4, 7);
        FAIL() << "a short restart file was accepted";
    } catch (const PackInputError& e) {
        EXPECT_EQ(e.line, 7);
        EXPECT_NE(std::string(e.what()).find("has 3 molecules, expected 4"), std::string::npos) << e.what();
    }
    std::filesystem::remove(path);
}

} // namespace
} // namespace declash::test
