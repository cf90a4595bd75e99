// Grid and brute-force contact passes agree on a small vesicle: the same contacts per atom and
// the same forces, torques and overlaps, bit for bit (the terms are summed in fixed point, so
// the order the candidates come in does not matter), for both force models.
#include <cmath>
#include <cstring>

#include "declash/engine/contacts.hpp"
#include "declash/engine/solver.hpp"
#include "test_util.hpp"

namespace declash::test {
namespace {

// moves_first: steps the grid solver takes before the comparison, so that its grid is built from
// atoms in the previous step's cell order (the path every step after the first takes).
void expect_same_contacts(ForceModel model, int moves_first = 0) {
    Scene a = small_vesicle(300, 65, 3); // ~40k atoms: the brute force is quadratic
    SolverSettings s;
    s.force_model = model;
    Solver grid(a, s, NeighbourSearch::grid);
    for (int k = 0; k < moves_first; ++k) grid.step();
    Scene b = a;
    Solver brute(b, s, NeighbourSearch::brute_force);
    grid.record_atom_contacts(true);
    brute.record_atom_contacts(true);
    grid.step(false);
    brute.step(false);
    const auto& g = grid.atom_contacts();
    const auto& r = brute.atom_contacts();
    ASSERT_EQ(g.size(), r.size());
    uint64_t total = 0;
    for (size_t i = 0; i < g.size(); ++i) {
        ASSERT_EQ(g[i].contacts, r[i].contacts) << "atom " << i;
        total += g[i].contacts;
        ASSERT_EQ(std::memcmp(g[i].force, r[i].force, sizeof g[i].force), 0) << "atom " << i;
        ASSERT_EQ(std::memcmp(g[i].torque, r[i].torque, sizeof g[i].torque), 0) << "atom " << i;
        ASSERT_EQ(std::memcmp(&g[i].overlap2, &r[i].overlap2, sizeof g[i].overlap2), 0) << "atom " << i;
    }
    EXPECT_GT(total, 1000u); // the scene really has contacts
    EXPECT_EQ(grid.colliding(), brute.colliding());
    // The per-molecule sums the solver uses agree too.
    const auto& gm = grid.molecule_contacts();
    const auto& bm = brute.molecule_contacts();
    ASSERT_EQ(gm.size(), bm.size());
    for (size_t m = 0; m < gm.size(); ++m) {
        ASSERT_EQ(gm[m].contacts, bm[m].contacts) << "molecule " << m;
        ASSERT_EQ(gm[m].touching, bm[m].touching) << "molecule " << m;
        ASSERT_EQ(std::memcmp(gm[m].force, bm[m].force, sizeof gm[m].force), 0) << "molecule " << m;
        ASSERT_EQ(std::memcmp(gm[m].torque, bm[m].torque, sizeof gm[m].torque), 0) << "molecule " << m;
    }
}

TEST(Contacts, GridEqualsBruteForceThesisModel) {
    DECLASH_REQUIRE_POPC();
    expect_same_contacts(ForceModel::thesis);
}

TEST(Contacts, GridEqualsBruteForceOverlapModel) {
    DECLASH_REQUIRE_POPC();
    expect_same_contacts(ForceModel::overlap);
}

TEST(Contacts, GridFromThePreviousCellOrderEqualsBruteForceOverlapModel) {
    DECLASH_REQUIRE_POPC();
    expect_same_contacts(ForceModel::overlap, 6);
}

TEST(Contacts, GridFromThePreviousCellOrderEqualsBruteForceThesisModel) {
    DECLASH_REQUIRE_POPC();
    expect_same_contacts(ForceModel::thesis, 3);
}

// One-atom molecules at the given positions.
Scene single_atoms(std::initializer_list<Vec3> positions) {
    Scene scene;
    MoleculeType t;
    t.name = "ATM";
    t.atoms.push_back({Vec3(0), "X", "C", 1.0f});
    scene.types = {t};
    for (Vec3 p : positions) {
        Molecule m;
        m.position = p;
        scene.molecules.push_back(m);
    }
    return scene;
}

TEST(Contacts, ThesisForceOfOnePairMatchesEquation41) {
    // Two one-atom molecules 1.5 Å apart on x: strength = 1 / (d^2 + |local|^2), local = 0.
    Scene scene = single_atoms({Vec3(0, 0, 0), Vec3(1.5f, 0, 0)});
    SolverSettings s;
    s.force_model = ForceModel::thesis;
    s.thesis.k_force = 2.0f;
    Solver solver(scene, s);
    solver.record_atom_contacts(true);
    solver.step(false);
    const auto& c = solver.atom_contacts();
    EXPECT_NEAR(c[0].force[0], -2.0f / (1.5f * 1.5f), 1e-6);
    EXPECT_NEAR(c[1].force[0], 2.0f / (1.5f * 1.5f), 1e-6);
    EXPECT_EQ(c[0].contacts, 1u);
}

TEST(Contacts, CoincidentMoleculesAreStillPushedApart) {
    Scene scene = single_atoms({Vec3(0), Vec3(0)});
    SolverSettings s;
    Solver solver(scene, s);
    RunResult r = run_until_rest(solver, {});
    EXPECT_TRUE(r.converged);
    EXPECT_GE(glm::length(scene.molecules[0].position - scene.molecules[1].position), 2.0f);
}

} // namespace
} // namespace declash::test
