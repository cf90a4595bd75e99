// Active-set iterations (solver.cpp "Active sets"): at every iteration of moving scenes, the
// contacts of each molecule (the solver's, from the resting grid plus the active grid) equal a
// full grid pass built afresh from the same positions, and the brute force. Open space (a POPC
// vesicle, uniform and per-element radii) and a periodic box with region constraints and fixed
// molecules; the active set kept for the whole run (fraction 1) and rebuilt along the way.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <utility>
#include <memory>

#include <glm/geometric.hpp>

#include "declash/engine/cell_grid.hpp"
#include "declash/engine/contacts.hpp"
#include "declash/engine/elements.hpp"
#include "declash/engine/solver.hpp"
#include "test_util.hpp"

namespace declash::test {
namespace {

// The contact pass of `scene` at the poses `poses` (the molecules as the step measured them),
// by a grid built afresh and by the brute force, compared molecule by molecule with `got`.
void expect_contacts_equal(const Scene& scene, const std::vector<Molecule>& poses,
                           const SolverSettings& s, const std::vector<MoleculeContact>& got,
                           bool brute, const std::string& where) {
    Scene at = scene;
    at.molecules = poses;
    std::vector<float> x, y, z;
    world_coordinates(at, x, y, z);
    const std::vector<uint32_t> first = atom_offsets(at);
    std::vector<uint32_t> body(x.size());
    std::vector<Vec3> centres;
    std::vector<float> radius;
    for (size_t m = 0; m < poses.size(); ++m) {
        centres.push_back(poses[m].position);
        for (uint32_t a = first[m]; a < first[m + 1]; ++a) body[a] = uint32_t(m);
        if (s.radii.mode == RadiusMode::vdw)
            for (const BodyAtom& b : at.types[poses[m].type].atoms)
                radius.push_back(vdw_radius(b.element) * s.radii.scale);
    }
    ContactInput in{centres.data(), first.data(), poses.size()};
    in.x = x.data(); in.y = y.data(); in.z = z.data(); in.body = body.data();
    if (!radius.empty()) {
        in.radius = radius.data();
        for (float r : radius) in.max_radius = std::max(in.max_radius, r);
    }
    const bool boxed = at.periodic.enabled();
    if (boxed) in.periodic = &at.periodic;
    std::vector<MoleculeContact> full(poses.size()), brute_force(poses.size());
    CellGrid g;
    const Vec3 L = at.periodic.length();
    const float lo[3] = {at.periodic.lo.x, at.periodic.lo.y, at.periodic.lo.z}, len[3] = {L.x, L.y, L.z};
    build_cell_grid(g, x.data(), y.data(), z.data(), body.data(), x.size(), max_contact_distance(in, s), 2,
                    boxed ? lo : nullptr, boxed ? len : nullptr);
    std::vector<uint32_t> all(poses.size());
    for (size_t m = 0; m < all.size(); ++m) all[m] = uint32_t(m);
    contacts_grid(g, in, {all.data(), all.size()}, s, {full.data()}, 2);
    if (brute) contacts_brute_force(in, s, {brute_force.data()}, 2);
    ASSERT_EQ(got.size(), full.size());
    // Pairs of molecule m within 1e-4 Å of their contact distance, in double at the minimum
    // image: the float grid (wrapped coordinates) and the float brute force may see those
    // either way.
    auto borderline_pairs = [&](size_t m) {
        uint64_t n = 0;
        const double Lx = L.x, Ly = L.y, Lz = L.z;
        for (uint32_t i = first[m]; i < first[m + 1]; ++i)
            for (uint32_t j = 0; j < x.size(); ++j) {
                if (body[j] == m) continue;
                double d[3] = {double(x[i]) - x[j], double(y[i]) - y[j], double(z[i]) - z[j]};
                if (boxed) {
                    d[0] -= Lx * std::round(d[0] / Lx); d[1] -= Ly * std::round(d[1] / Ly);
                    d[2] -= Lz * std::round(d[2] / Lz);
                }
                const double t = radius.empty() ? s.contact_distance : double(radius[i]) + radius[j] - s.radii.tolerance;
                n += std::fabs(std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]) - t) < 1e-4;
            }
        return n;
    };
    auto same = [&](const MoleculeContact& a, const MoleculeContact& b, size_t m, const char* what) {
        if (a.contacts != b.contacts || a.touching != b.touching) {
            const uint64_t border = borderline_pairs(m);
            const uint64_t diff = a.contacts > b.contacts ? a.contacts - b.contacts : b.contacts - a.contacts;
            ASSERT_LE(diff, border) << where << " molecule " << m << " vs " << what << ": "
                                    << a.contacts << " vs " << b.contacts << " contacts";
            return; // a borderline pair: its force terms differ too
        }
        ASSERT_NEAR(a.overlap2, b.overlap2, 1e-4 * (1.0 + b.overlap2)) << where << " molecule " << m;
        for (int k = 0; k < 3; ++k) {
            ASSERT_NEAR(a.force[k], b.force[k], 1e-4 * (1.0 + std::fabs(b.force[k]))) << where << " molecule " << m;
            ASSERT_NEAR(a.torque[k], b.torque[k], 1e-4 * (1.0 + std::fabs(b.torque[k]))) << where << " molecule " << m;
        }
    };
    for (size_t m = 0; m < got.size(); ++m) {
        same(got[m], full[m], m, "a full grid pass");
        if (brute) same(got[m], brute_force[m], m, "the brute force");
    }
}

struct RunCounts {
    int active_steps = 0; // steps that used the active set
    int rebuilds = 0;     // full steps right after an active-set step
};

// Runs `steps` iterations and compares every one.
RunCounts run_and_compare(Scene scene, const SolverSettings& s, int steps, int brute_every) {
    Solver solver(scene, s);
    RunCounts counts;
    bool was_active = false;
    for (int i = 0; i < steps; ++i) {
        const std::vector<Molecule> poses = scene.molecules;
        const StepStatus st = solver.step();
        counts.active_steps += solver.last_step_active_set();
        counts.rebuilds += was_active && !solver.last_step_active_set();
        was_active = solver.last_step_active_set();
        if (solver.last_step_active_set()) {
            EXPECT_LE(st.active_atoms, solver.atom_body().size());
        } else {
            EXPECT_EQ(st.active_atoms, solver.atom_body().size());
        }
        expect_contacts_equal(scene, poses, s, solver.molecule_contacts(),
                              brute_every > 0 && i % brute_every == 0, "step " + std::to_string(i));
        if (std::getenv("DECLASH_TEST_VERBOSE"))
            std::printf("step %d colliding %u out %u active %d atoms %llu\n", i, st.colliding_molecules, st.out_of_place, int(solver.last_step_active_set()), (unsigned long long)st.active_atoms);
        if (::testing::Test::HasFatalFailure()) return counts;
        if (st.resting) break;
    }
    // The positions the last step measured are the ones world_x() gives (the atom-order copy
    // the active set keeps, or gathered from the grid).
    std::vector<float> x, y, z;
    solver.step(false);
    world_coordinates(scene, x, y, z);
    for (size_t a = 0; a < x.size(); ++a) {
        EXPECT_NEAR(solver.world_x()[a], x[a], 1e-4f) << "atom " << a;
        EXPECT_NEAR(solver.world_z()[a], z[a], 1e-4f) << "atom " << a;
    }
    return counts;
}

TEST(ActiveSet, VesicleContactsEqualAFullPassEveryIteration) {
    DECLASH_REQUIRE_POPC();
    for (float fraction : {1.0f, 0.3f}) {
        for (RadiusMode radii : {RadiusMode::uniform, RadiusMode::vdw}) {
            SolverSettings s;
            s.active_set_fraction = fraction;
            s.radii.mode = radii;
            s.threads = 2;
            const RunCounts n = run_and_compare(small_vesicle(300, 65, 5), s, 40, fraction == 1.0f ? 20 : 0);
            EXPECT_GT(n.active_steps, 10) << "fraction " << fraction;
        }
    }
}

// Rebuilds come from the fraction (0.6) or from the surplus rule (active_set_rebuild_ratio);
// with neither (fraction 1, ratio 0) the active set is kept all along.
TEST(ActiveSet, PeriodicBoxWithRegionsAndFixedMoleculesEqualsAFullPassEveryIteration) {
    const std::pair<float, float> runs[] = {{1.0f, 0.0f}, {0.6f, 0.0f}, {1.0f, 0.5f}}; // (fraction, ratio)
    for (const auto& [fraction, ratio] : runs) {
        for (RadiusMode radii : {RadiusMode::uniform, RadiusMode::vdw}) {
            SolverSettings s;
            s.active_set_fraction = fraction;
            s.active_set_rebuild_ratio = ratio;
            s.radii.mode = radii;
            s.threads = 2;
            s.radii.tolerance = 1.0f; // room for them all with van der Waals radii too
            const RunCounts n = run_and_compare(periodic_region_scene(3), s, 120, 1);
            const std::string run = "fraction " + std::to_string(fraction) + " ratio " + std::to_string(ratio);
            EXPECT_GT(n.active_steps, 10) << run;
            if (fraction < 1.0f || ratio > 0.0f) {
                EXPECT_GT(n.rebuilds, 0) << run;
            } else {
                EXPECT_EQ(n.rebuilds, 0) << run;
            }
        }
    }
}

// 1 and 2 threads give the same bits with the active set.
TEST(ActiveSet, OneAndTwoThreadsGiveTheSameBits) {
    DECLASH_REQUIRE_POPC();
    auto poses = [](int threads) {
        Scene scene = small_vesicle(300, 65, 8);
        SolverSettings s;
        s.threads = threads;
        s.active_set_fraction = 0.5f;
        Solver solver(scene, s);
        int active = 0;
        for (int i = 0; i < 60; ++i) {
            solver.step();
            active += solver.last_step_active_set();
        }
        EXPECT_GT(active, 10);
        std::vector<float> out;
        for (const Molecule& m : scene.molecules)
            out.insert(out.end(), {m.position.x, m.position.y, m.position.z, m.orientation.x,
                                   m.orientation.y, m.orientation.z, m.orientation.w, float(m.type)});
        return out;
    };
    const std::vector<float> one = poses(1), two = poses(2);
    ASSERT_EQ(one.size(), two.size());
    EXPECT_EQ(std::memcmp(one.data(), two.data(), one.size() * sizeof(float)), 0);
}

// The poses of every molecule, bit for bit.
std::vector<float> pose_bits(const Scene& scene) {
    std::vector<float> out;
    for (const Molecule& m : scene.molecules)
        out.insert(out.end(), {m.position.x, m.position.y, m.position.z, m.orientation.x,
                               m.orientation.y, m.orientation.z, m.orientation.w, float(m.type)});
    return out;
}

// The sums are in fixed point (contacts.cpp), so the order in which the active set finds an
// atom's candidates cannot change them: a run with the active set (kept all along, or rebuilt)
// and the same run with the full pipeline every step have the same contacts and the same poses,
// bit for bit, at every step, in open space and in a periodic box with regions.
// With compared_sparse >= 0 the compared runs use that sparse_cells_per_atom (0: the sparse cell
// starts in every grid) and the full run the dense layout.
// Each compared run is (active_set_fraction, active_set_rebuild_ratio).
struct ActiveSetRun {
    float fraction;
    float rebuild_ratio;
};
void expect_active_set_runs_equal_full_runs(const Scene& start, SolverSettings s, int steps,
                                            std::initializer_list<ActiveSetRun> runs,
                                            float compared_sparse = -1.0f) {
    s.active_set_fraction = 0.0f; // the full pipeline every step
    if (compared_sparse >= 0.0f) s.sparse_cells_per_atom = 1e9f;
    Scene full_scene = start;
    Solver full(full_scene, s);
    if (compared_sparse >= 0.0f) s.sparse_cells_per_atom = compared_sparse;
    std::vector<Scene> scenes(runs.size(), start); // sized once: the solvers hold references
    std::vector<std::unique_ptr<Solver>> solvers;
    for (const ActiveSetRun& run : runs) {
        s.active_set_fraction = run.fraction;
        s.active_set_rebuild_ratio = run.rebuild_ratio;
        solvers.push_back(std::make_unique<Solver>(scenes[solvers.size()], s));
    }
    std::vector<int> active(solvers.size(), 0);
    for (int i = 0; i < steps; ++i) {
        const StepStatus want = full.step();
        ASSERT_FALSE(full.last_step_active_set());
        for (size_t r = 0; r < solvers.size(); ++r) {
            const StepStatus got = solvers[r]->step();
            active[r] += solvers[r]->last_step_active_set();
            ASSERT_EQ(got.colliding_molecules, want.colliding_molecules) << "step " << i << " run " << r;
            const auto& a = solvers[r]->molecule_contacts();
            const auto& b = full.molecule_contacts();
            ASSERT_EQ(a.size(), b.size());
            for (size_t m = 0; m < a.size(); ++m) {
                ASSERT_EQ(a[m].contacts, b[m].contacts) << "step " << i << " run " << r << " molecule " << m;
                ASSERT_EQ(std::memcmp(a[m].force, b[m].force, sizeof a[m].force), 0)
                    << "step " << i << " run " << r << " molecule " << m;
                ASSERT_EQ(std::memcmp(a[m].torque, b[m].torque, sizeof a[m].torque), 0)
                    << "step " << i << " run " << r << " molecule " << m;
                ASSERT_EQ(std::memcmp(&a[m].overlap2, &b[m].overlap2, sizeof a[m].overlap2), 0)
                    << "step " << i << " run " << r << " molecule " << m;
            }
            const std::vector<float> pa = pose_bits(scenes[r]), pb = pose_bits(full_scene);
            ASSERT_EQ(std::memcmp(pa.data(), pb.data(), pa.size() * sizeof(float)), 0) << "step " << i << " run " << r;
        }
        if (want.resting) break;
    }
    for (size_t r = 0; r < solvers.size(); ++r)
        if (runs.begin()[r].fraction > 0.0f) { EXPECT_GT(active[r], 10) << "run " << r; }
}

TEST(ActiveSet, VesicleRunsEqualFullRunsBitForBit) {
    DECLASH_REQUIRE_POPC();
    for (RadiusMode radii : {RadiusMode::uniform, RadiusMode::vdw}) {
        SolverSettings s;
        s.radii.mode = radii;
        s.threads = 2;
        expect_active_set_runs_equal_full_runs(small_vesicle(300, 65, 5), s, 60, {{1.0f, 0.0f}, {0.3f, 0.0f}, {1.0f, 0.5f}});
    }
}

TEST(ActiveSet, PeriodicRunsWithRegionsEqualFullRunsBitForBit) {
    for (RadiusMode radii : {RadiusMode::uniform, RadiusMode::vdw}) {
        SolverSettings s;
        s.radii.mode = radii;
        s.threads = 2;
        s.radii.tolerance = 1.0f;
        expect_active_set_runs_equal_full_runs(periodic_region_scene(3), s, 120, {{1.0f, 0.0f}, {0.6f, 0.0f}, {1.0f, 0.5f}});
    }
}

// The sparse cell starts (cell_grid.hpp) give the same contacts and poses as the dense ones, bit
// for bit at every step, with and without the active set, open and periodic.
TEST(ActiveSet, SparseCellStartsGiveTheSameRunsBitForBit) {
    DECLASH_REQUIRE_POPC();
    SolverSettings s;
    s.threads = 2;
    expect_active_set_runs_equal_full_runs(small_vesicle(300, 65, 5), s, 60, {{0.0f, 0.0f}, {1.0f, 0.0f}, {0.3f, 0.5f}}, 0.0f);
    s.radii.tolerance = 1.0f;
    expect_active_set_runs_equal_full_runs(periodic_region_scene(3), s, 120, {{0.0f, 0.0f}, {1.0f, 0.0f}, {0.6f, 0.5f}}, 0.0f);
}

TEST(ActiveSet, RemovedGridAtomsAreNeverFound) {
    // Every atom removed from a built periodic grid (real slot and ghosts) is missing from every
    // search; the others are found as before.
    Points p = random_points(400, -5.0f, 5.0f, 17, 4);
    CellGrid g;
    const float lo[3] = {-5, -5, -5}, len[3] = {10, 10, 10};
    build_cell_grid(g, p.x.data(), p.y.data(), p.z.data(), p.body.data(), p.size(), 2.0f, 2, lo, len);
    ASSERT_GT(g.slot_count(), p.size()); // ghosts exist
    for (uint32_t a = 0; a < p.size(); a += 3) grid_remove_atom(g, a);
    size_t found = 0;
    for (uint32_t i = 0; i < p.size(); ++i)
        for_each_atom_near(g, p.x[i], p.y[i], p.z[i], 2.0f, p.body[i], [&](uint32_t j, float, float, float, float) {
            EXPECT_NE(g.sorted_atom[j] % 3, 0u) << "removed atom " << g.sorted_atom[j] << " found";
            ++found;
        });
    EXPECT_GT(found, 100u);
}

} // namespace
} // namespace declash::test
