// declash resolve's library parts: selections of fixed residues, bodies from an atom table,
// the motions written back (against the solver's own world coordinates), anchor springs (with
// the integrator's sign convention) and fixed molecules.
#include <cmath>

#include <glm/geometric.hpp>

#include "declash/builders/assembly.hpp"
#include "declash/engine/solver.hpp"
#include "declash/engine/springs.hpp"
#include "test_util.hpp"

namespace declash::test {
namespace {

std::vector<ResidueLabel> labels() {
    return {{"A", "ALA", "1"}, {"A", "GLY", "2"}, {"A", "SER", "3"}, {"B", "LIG", "5"},
            {"B", "LIG", "5A"}, {"B", "HOH", "7"}, {"C", "HOH", "-2"}};
}

std::vector<uint8_t> flags(std::initializer_list<int> v) { return {v.begin(), v.end()}; }

TEST(Assembly, SelectionsNameChainsResiduesAndRanges) {
    const auto r = labels();
    EXPECT_EQ(select_residues(r, "A"), flags({1, 1, 1, 0, 0, 0, 0}));
    EXPECT_EQ(select_residues(r, "A/2"), flags({0, 1, 0, 0, 0, 0, 0}));
    EXPECT_EQ(select_residues(r, "B/5A"), flags({0, 0, 0, 0, 1, 0, 0}));
    EXPECT_EQ(select_residues(r, "B/5-7"), flags({0, 0, 0, 1, 1, 1, 0})); // insertion codes included
    EXPECT_EQ(select_residues(r, "A/1, C/-2"), flags({1, 0, 0, 0, 0, 0, 1}));
    for (const char* bad : {"Z", "A/9", "A/", "/3", "A/x", "A,,B", "A/3-1", ""})
        EXPECT_THROW(select_residues(r, bad), std::runtime_error) << bad;
}

TEST(Assembly, ChainBodiesGroupByChainName) {
    const auto r = labels();
    EXPECT_EQ(residue_bodies(r, RigidUnit::chain), (std::vector<uint32_t>{0, 0, 0, 1, 1, 1, 2}));
    EXPECT_EQ(residue_bodies(r, RigidUnit::residue), (std::vector<uint32_t>{0, 1, 2, 3, 4, 5, 6}));
}

// A table of two residues of three atoms, far from the origin.
AtomTable two_residue_table(std::vector<double>& x, std::vector<double>& y, std::vector<double>& z) {
    AtomTable t;
    t.residues = {{"A", "LIG", "1"}, {"B", "LIG", "1"}};
    const double p[6][3] = {{1000, 2000, 3000}, {1001.5, 2000, 3000}, {1000, 2001.2, 3000.4},
                            {1003, 2000, 3000}, {1004.5, 2000.3, 3000}, {1003.2, 2001.1, 2999.1}};
    for (int i = 0; i < 6; ++i) {
        x.push_back(p[i][0]); y.push_back(p[i][1]); z.push_back(p[i][2]);
        t.x.push_back(float(p[i][0])); t.y.push_back(float(p[i][1])); t.z.push_back(float(p[i][2]));
        t.residue.push_back(i < 3 ? 0 : 1);
        t.atom_name.push_back("C" + std::to_string(i));
        t.element.push_back(i == 2 ? "O" : "C");
    }
    return t;
}

TEST(Assembly, MotionsReproduceTheSolversWorldCoordinates) {
    std::vector<double> x, y, z;
    const AtomTable table = two_residue_table(x, y, z);
    AssemblyScene a = build_assembly_scene(table, x.data(), y.data(), z.data(), RigidUnit::residue,
                                           select_residues(table.residues, "B"));
    ASSERT_EQ(a.scene.molecules.size(), 2u);
    EXPECT_EQ(a.scene.fixed, (std::vector<uint8_t>{0, 1}));
    // Before any move: the scene's world coordinates are the input (relative to the origin).
    std::vector<float> wx, wy, wz;
    world_coordinates(a.scene, wx, wy, wz);
    for (size_t i = 0; i < x.size(); ++i) EXPECT_NEAR(wx[i] + a.origin[0], x[i], 1e-4);
    // Move and turn body 0 as the solver would, then compare the double-precision motion.
    Molecule& m = a.scene.molecules[0];
    m.position += Vec3(0.7f, -1.1f, 2.3f);
    m.orientation = glm::normalize(glm::angleAxis(0.6f, glm::normalize(Vec3(1, 2, 3))) * m.orientation);
    const std::vector<RigidMotion> motions = body_motions(a);
    EXPECT_FALSE(motions[0].identity);
    EXPECT_TRUE(motions[1].identity); // fixed
    world_coordinates(a.scene, wx, wy, wz);
    for (size_t i = 0; i < 3; ++i) {
        const RigidMotion& mo = motions[0];
        const double p[3] = {x[i] - mo.from[0], y[i] - mo.from[1], z[i] - mo.from[2]};
        const float world[3] = {wx[i], wy[i], wz[i]};
        for (int k = 0; k < 3; ++k) {
            const double moved = mo.rotation[k][0] * p[0] + mo.rotation[k][1] * p[1] +
                                 mo.rotation[k][2] * p[2] + mo.to[k];
            EXPECT_NEAR(moved, world[k] + a.origin[k], 1e-3) << "atom " << i;
        }
    }
}

// Applies a rotation vector as Solver::integrate does (world frame, left multiplication).
void integrate(Molecule& m, const SpringResult& r) {
    m.position += r.force;
    const float angle = glm::length(r.torque);
    if (angle > 0.0f) m.orientation = glm::normalize(glm::angleAxis(angle, r.torque / angle) * m.orientation);
}

TEST(Assembly, AnchorSpringPullsBackOnlyBeyondTheLeeways) {
    SolverSettings s;
    s.leeway_position = 1.0f;
    s.leeway_angle = 10.0f;
    s.anchor.rate = 0.2f;
    s.anchor.angle_rate = 0.2f;
    const Anchor anchor{Vec3(1, 2, 3), glm::angleAxis(0.3f, Vec3(0, 1, 0))};
    Molecule m;
    m.position = anchor.position + Vec3(5, 0, 0);
    m.orientation = glm::normalize(glm::angleAxis(glm::radians(40.0f), glm::normalize(Vec3(1, 1, 0))) *
                                   anchor.orientation);
    const SpringResult first = anchor_spring(m, anchor, s);
    EXPECT_NEAR(first.force.x, -(5.0f - 1.0f) * 0.2f, 1e-5); // the part beyond the leeway
    EXPECT_NEAR(glm::length(first.torque), glm::radians(40.0f - 10.0f) * 0.2f, 1e-4);
    for (int i = 0; i < 200; ++i) integrate(m, anchor_spring(m, anchor, s));
    const AnchorError e = anchor_error(m, anchor);
    EXPECT_NEAR(e.distance, 1.0f, 1e-3); // pulled to the edge of the leeway, not further
    EXPECT_NEAR(e.angle, glm::radians(10.0f), 1e-3);
    // Within both leeways: no pull at all.
    const SpringResult none = anchor_spring(m, anchor, s);
    EXPECT_LT(glm::length(none.force), 1e-4f);
    EXPECT_LT(glm::length(none.torque), 1e-4f);
}

TEST(Assembly, FixedMoleculesNeverMoveButPushOthers) {
    Scene scene;
    MoleculeType t;
    t.name = "ATM";
    t.atoms.push_back({Vec3(0), "C", "C", 1.0f});
    scene.types = {t};
    scene.molecules.resize(2);
    scene.molecules[1].position = Vec3(0.5f, 0, 0);
    scene.fixed = {1, 0};
    scene.anchors = {{scene.molecules[0].position, scene.molecules[0].orientation},
                     {scene.molecules[1].position, scene.molecules[1].orientation}};
    SolverSettings s;
    s.radii.mode = RadiusMode::vdw; // C-C: 1.7 + 1.7 - 0.4 = 3.0 Å
    Solver solver(scene, s);
    const RunResult r = run_until_rest(solver, {});
    EXPECT_TRUE(r.converged);
    EXPECT_EQ(scene.molecules[0].position, Vec3(0));
    EXPECT_GE(glm::length(scene.molecules[1].position), 3.0f);
    // Every molecule fixed: nothing moves, and the clash cannot count as something to resolve.
    Scene both = scene;
    both.molecules[1].position = Vec3(0.5f, 0, 0);
    both.fixed = {1, 1};
    Solver stuck(both, s);
    EXPECT_TRUE(run_until_rest(stuck, {}).converged);
    EXPECT_EQ(both.molecules[1].position, Vec3(0.5f, 0, 0));
}

} // namespace
} // namespace declash::test
