// Mixed-lipid vesicles: parsing the --lipid list, largest-remainder counts, the plan's leaflet
// capacities for species of different lengths (against the analytic value), and the built scene.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>

#include "declash/builders/lipid_mix.hpp"
#include "test_util.hpp"

namespace declash::test {
namespace {

// A straight rod of `length` Å along z (tail at the bottom), `atoms` atoms, as a lipid type.
MoleculeType rod(const std::string& name, float length, int atoms = 5) {
    MoleculeType t;
    t.name = name;
    for (int k = 0; k < atoms; ++k) {
        BodyAtom a;
        a.position = Vec3(0.0f, 0.0f, length * (float(k) / float(atoms - 1) - 0.5f));
        a.name = "C";
        a.name += std::to_string(k);
        a.element = "C";
        t.atoms.push_back(a);
    }
    t.up = Vec3(0, 0, 1);
    t.extent_below = t.extent_above = length / 2;
    t.head_height = length;
    t.bounding_radius = length / 2;
    return t;
}

LipidSpecies species_of(const std::string& name, float length, double fraction, int atoms = 5) {
    LipidSpecies s;
    s.name = name;
    s.conformers = {rod(name, length, atoms), rod(name, length, atoms)};
    s.fraction = fraction;
    return s;
}

TEST(LipidMix, LargestRemainderCounts) {
    EXPECT_EQ(largest_remainder(10, {0.7, 0.2, 0.1}), (std::vector<uint64_t>{7, 2, 1}));
    EXPECT_EQ(largest_remainder(7, {1.0 / 3, 1.0 / 3, 1.0 / 3}), (std::vector<uint64_t>{3, 2, 2}));
    EXPECT_EQ(largest_remainder(52, {0.5, 0.3, 0.2}), (std::vector<uint64_t>{26, 16, 10}));
    // Properties for many totals: exact sum, each within 1 of its share, and every species
    // rounded up has a remainder at least as large as every species rounded down.
    const std::vector<double> f = {0.37, 0.29, 0.21, 0.13};
    for (uint64_t total = 0; total < 300; ++total) {
        const auto c = largest_remainder(total, f);
        uint64_t sum = 0;
        double min_up = 2, max_down = -1;
        for (size_t s = 0; s < f.size(); ++s) {
            sum += c[s];
            const double exact = f[s] * double(total);
            ASSERT_LE(std::fabs(double(c[s]) - exact), 1.0) << total;
            const double rem = exact - std::floor(exact);
            if (double(c[s]) > std::floor(exact)) min_up = std::min(min_up, rem);
            else max_down = std::max(max_down, rem);
        }
        ASSERT_EQ(sum, total);
        ASSERT_GE(min_up + 1e-12, max_down) << total;
    }
}

TEST(LipidMix, InnerLeafletIsCountedAtTheTightestSpeciesDepth) {
    VesicleRequest req;
    req.radius = 100;
    req.leaflet_gap = 2;
    // Rods of 20 and 30 Å: head ends of the inner leaflet at 100 - 1 - 20 = 79 Å and 69 Å.
    // Half and half: at 79 Å all lipids pass (79^2 = 6241), at 69 Å half do (69^2 / 0.5 = 9522):
    // the short species' depth binds.
    VesiclePlan plan = plan_vesicle({species_of("S", 20, 0.5), species_of("L", 30, 0.5)}, req);
    EXPECT_NEAR(plan.inner_capacity, 4 * pi * 79.0 * 79.0 / 65.0, 1e-6);
    EXPECT_NEAR(plan.inner_surface_radius, 79.0, 1e-5);
    EXPECT_NEAR(plan.outer_capacity, 4 * pi * 101.0 * 101.0 / 65.0, 1e-6);
    // 90 % long: 69^2 / 0.9 = 5290 < 6241, the long species' depth binds.
    plan = plan_vesicle({species_of("S", 20, 0.1), species_of("L", 30, 0.9)}, req);
    EXPECT_NEAR(plan.inner_capacity, 4 * pi * 69.0 * 69.0 / (65.0 * 0.9), 1e-6);
    EXPECT_NEAR(plan.inner_surface_radius, 69.0, 1e-5);
    // A count instead of a radius: the radius found holds exactly that many lipids.
    for (double f : {0.1, 0.5, 0.9}) {
        VesicleRequest by_count;
        by_count.lipids = 5000;
        plan = plan_vesicle({species_of("S", 20, 1 - f), species_of("L", 30, f)}, by_count);
        EXPECT_NEAR(plan.outer_capacity + plan.inner_capacity, 5000.0, 1e-6) << f;
        EXPECT_TRUE(plan.fits);
    }
}

TEST(LipidMix, TwoHalvesOfOneSpeciesPlanLikeTheSpecies) {
    const LipidSpecies whole = species_of("A", 25, 1.0, 8);
    VesicleRequest req;
    req.lipids = 3001;
    const VesiclePlan one = plan_vesicle({whole}, req);
    const VesiclePlan two = plan_vesicle({species_of("A", 25, 0.5, 8), species_of("B", 25, 0.5, 8)}, req);
    EXPECT_NEAR(one.radius, two.radius, 1e-9);
    EXPECT_EQ(one.outer, two.outer);
    EXPECT_EQ(one.inner, two.inner);
    EXPECT_EQ(one.expected_atoms, two.expected_atoms);
    EXPECT_EQ(two.outer_by_species[0] + two.outer_by_species[1], two.outer);
    // Atoms follow each species' own size: 8-atom and 4-atom rods.
    const VesiclePlan mixed = plan_vesicle({species_of("A", 25, 0.5, 8), species_of("B", 25, 0.5, 4)}, req);
    EXPECT_EQ(mixed.expected_atoms, 8 * (mixed.outer_by_species[0] + mixed.inner_by_species[0]) +
                                        4 * (mixed.outer_by_species[1] + mixed.inner_by_species[1]));
    // Bad fractions.
    EXPECT_THROW(plan_vesicle({species_of("A", 25, 0.5), species_of("B", 25, 0.4)}, req),
                 std::invalid_argument);
    EXPECT_THROW(plan_vesicle({species_of("A", 25, 1.0), species_of("B", 25, 0.0)}, req),
                 std::invalid_argument);
}

TEST(LipidMix, BuiltSceneHasThePlannedSpeciesPerLeaflet) {
    VesicleRequest req;
    req.lipids = 700;
    std::vector<LipidSpecies> species = {species_of("S", 20, 0.6), species_of("L", 30, 0.4, 7)};
    const VesiclePlan plan = plan_vesicle(species, req);
    const Scene scene = build_vesicle(species, plan, 11);
    const Scene again = build_vesicle(species, plan, 11);
    ASSERT_EQ(scene.types.size(), 4u);
    uint64_t count[2][2] = {{0, 0}, {0, 0}}; // [species][outer?]
    for (size_t m = 0; m < scene.molecules.size(); ++m) {
        const Molecule& mol = scene.molecules[m];
        const MoleculeType& t = scene.types[mol.type];
        const int s = t.name == "S" ? 0 : 1;
        ASSERT_EQ(t.atoms.size(), s == 0 ? 5u : 7u); // the type belongs to its species
        ++count[s][mol.leaflet == Leaflet::outer ? 1 : 0];
        // Tail ends gap/2 from the mid-plane, whatever the species' length.
        EXPECT_NEAR(mol.target_radius,
                    plan.radius + leaflet_sign(mol.leaflet) * (1.0 + t.extent_below), 1e-4);
        EXPECT_EQ(mol.type, again.molecules[m].type);
        EXPECT_EQ(mol.position, again.molecules[m].position);
    }
    for (int s = 0; s < 2; ++s) {
        EXPECT_EQ(count[s][1], plan.outer_by_species[size_t(s)]);
        EXPECT_EQ(count[s][0], plan.inner_by_species[size_t(s)]);
    }
}

TEST(LipidMix, ParsesNamesFilesAndFractions) {
    std::vector<std::string> notes;
    auto specs = parse_lipid_mix("POPC:0.7,dopc:0.2,POPE:0.1", &notes);
    ASSERT_EQ(specs.size(), 3u);
    EXPECT_EQ(specs[1].label, "DOPC");
    EXPECT_EQ(specs[2].selection.path, std::string(builtin_lipid_directory) + "/POPE.pdb");
    EXPECT_TRUE(specs[2].selection.residue_name.empty()); // selected by file, not by name
    EXPECT_NEAR(specs[0].fraction, 0.7, 1e-12);
    EXPECT_TRUE(notes.empty());
    specs = parse_lipid_mix("/x/a.pdb:LIP:0.333,/x/b.cif.gz:0.333,POPC:0.333", &notes);
    EXPECT_EQ(specs[0].selection.path, "/x/a.pdb");
    EXPECT_EQ(specs[0].selection.residue_name, "LIP");
    EXPECT_EQ(specs[1].selection.path, "/x/b.cif.gz");
    EXPECT_NEAR(specs[0].fraction + specs[1].fraction + specs[2].fraction, 1.0, 1e-12);
    ASSERT_EQ(notes.size(), 1u); // normalised, and said so
    specs = parse_lipid_mix("/x/a.pdb:LIP");
    ASSERT_EQ(specs.size(), 1u);
    EXPECT_EQ(specs[0].fraction, 1.0);
    EXPECT_EQ(specs[0].label, "LIP");
    for (const char* bad : {"POPC:0.5,DOPC:0.4", "POPC:0.5,DOPC", "POPC:-1,DOPC:2", "NOPC",
                            "POPC:0.5,,DOPC:0.5", "POPC:nan", ":0.5,POPC:0.5"})
        EXPECT_THROW(parse_lipid_mix(bad), std::invalid_argument) << bad;
}

TEST(LipidMix, FileSpeciesWithTheSameResidueNameAreToldApart) {
    namespace fs = std::filesystem;
    const fs::path dir = fs::temp_directory_path() / "declash_test_lipid_mix_names";
    fs::remove_all(dir);
    fs::create_directories(dir);
    const std::string body =
        "ATOM      1  P   LIP A   1       0.000   0.000  10.000  1.00  0.00           P\n"
        "ATOM      2  C1  LIP A   1       0.000   0.000   0.000  1.00  0.00           C\n";
    for (const char* f : {"first.pdb", "second.pdb"}) std::ofstream(dir / f) << body;
    std::vector<std::string> notes;
    auto specs = parse_lipid_mix((dir / "first.pdb").string() + ":0.5," + (dir / "second.pdb").string() + ":0.5");
    const auto species = read_lipid_mix(specs, "", 1.0f, &notes);
    ASSERT_EQ(species.size(), 2u);
    EXPECT_EQ(species[0].name, "LIP");
    EXPECT_EQ(species[1].name, "SECOND");
    EXPECT_EQ(std::count_if(notes.begin(), notes.end(),
                            [](const std::string& n) { return n.find("writing SECOND") != std::string::npos; }),
              1);
    specs = parse_lipid_mix((dir / "first.pdb").string() + ":0.5," + (dir / "first.pdb").string() + ":0.5");
    EXPECT_THROW(read_lipid_mix(specs, "", 1.0f), std::invalid_argument);
    fs::remove_all(dir);
}

} // namespace
} // namespace declash::test
