// Structure reading/writing and vesicle planning, including bad input.
#include <cmath>
#include <filesystem>
#include <fstream>

#include <glm/geometric.hpp>

#include "declash/structure_io.hpp"
#include "declash/vesicle.hpp"
#include "test_util.hpp"

namespace declash::test {
namespace {

namespace fs = std::filesystem;

struct TempDir {
    fs::path path;
    TempDir() {
        path = fs::temp_directory_path() /
               ("declash_test_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
                "_" + ::testing::UnitTest::GetInstance()->current_test_info()->name());
        fs::remove_all(path);
        fs::create_directories(path);
    }
    ~TempDir() { fs::remove_all(path); }
    std::string file(const std::string& name, const std::string& text) const {
        const fs::path p = path / name;
        std::ofstream(p) << text;
        return p.string();
    }
};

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
    const std::string path = dir.file("two.pdb", two_residues_pdb);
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
    const std::string path = dir.file(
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
    EXPECT_EQ(t.notes.size(), 1u); // one altloc atom skipped, and said so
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
    sel.path = dir.file("empty.pdb", "");
    EXPECT_NE(message(sel).find("empty"), std::string::npos);
    sel.path = dir.file("garbage.pdb", "this is not a structure\nat all\n");
    EXPECT_NE(message(sel).find("no "), std::string::npos) << message(sel);
    sel.path = dir.file("two.pdb", two_residues_pdb);
    sel.residue_name = "POP";
    EXPECT_NE(message(sel).find("no residue named 'POP'"), std::string::npos);
    sel.residue_name.clear();
    sel.path = dir.file("nan.pdb",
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
    EXPECT_NEAR(t.x[0], w.x, 1e-3);
    EXPECT_NEAR(t.z[0], w.z, 1e-3);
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
    scene.types = {t};
    for (int m = 0; m < 10001; ++m) { // more than one chain of 9999 residues
        Molecule mol;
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
        const Scene v = small_vesicle(300, 65, 4);
        world_coordinates(v, x, y, z);
        EXPECT_EQ(scene_mmcif_text(v, "v", x.data(), y.data(), z.data()),
                  scene_mmcif_text(v, "v", x.data(), y.data(), z.data(), MmcifRows::gemmi));
    }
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
    const std::string existing = dir.file("keep.cif", "precious");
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
