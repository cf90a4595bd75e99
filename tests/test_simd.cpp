// The kernels' SIMD paths (engine/simd.hpp, cell_grid.hpp's row scans) give the same bits: every
// path this CPU can run takes the same moving scenes through the same solver steps (contact
// passes, full and active-set, pose trials), the clash check and the fixed-radius pairs, and
// every byte of the results must equal the scalar path's. Paths the CPU cannot run are skipped
// with a message naming them; scalar against the best path always runs.
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "declash/engine/clash_check.hpp"
#include "declash/engine/neighbours.hpp"
#include "declash/engine/simd.hpp"
#include "declash/engine/solver.hpp"
#include "test_util.hpp"

namespace declash::test {
namespace {

// Appends the bytes of `v` to `out`.
template <class T>
void append_bytes(std::vector<unsigned char>& out, const T& v) {
    const auto* p = reinterpret_cast<const unsigned char*>(&v);
    out.insert(out.end(), p, p + sizeof(T));
}

// The paths this CPU runs, scalar first; prints the ones it skips.
std::vector<SimdPath> runnable_paths() {
    std::vector<SimdPath> paths;
    for (SimdPath p : {SimdPath::scalar, SimdPath::avx2, SimdPath::avx512}) {
        if (cpu_supports(p))
            paths.push_back(p);
        else
            std::printf("[ SKIPPED  ] SIMD path %s: this CPU cannot run it\n", to_string(p));
    }
    return paths;
}

// Restores the best path when a test ends (select_simd_path is process-wide).
struct BestPathAfter {
    ~BestPathAfter() { select_simd_path(best_simd_path()); }
};

// Every step of a solver run on `scene` under `path`: per molecule its contact sums, pose and
// type after the step, and the step's status counts; then the clash check and the fixed-radius
// pairs of the final atoms. `trials_ran` counts the molecules whose conformer changed (pose
// trials kept a new one), `active_steps` the active-set steps.
std::vector<unsigned char> run_bytes(Scene scene, const SolverSettings& s, int steps, SimdPath path,
                                     int& trials_ran, int& active_steps) {
    select_simd_path(path);
    EXPECT_EQ(simd_path(), path);
    std::vector<unsigned char> out;
    Solver solver(scene, s);
    trials_ran = 0;
    active_steps = 0;
    for (int i = 0; i < steps; ++i) {
        std::vector<uint32_t> types;
        for (const Molecule& m : scene.molecules) types.push_back(m.type);
        const StepStatus st = solver.step();
        active_steps += solver.last_step_active_set();
        append_bytes(out, st.colliding_molecules);
        append_bytes(out, st.out_of_place);
        append_bytes(out, st.atom_contacts);
        for (const MoleculeContact& c : solver.molecule_contacts()) {
            for (int a = 0; a < 3; ++a) {
                append_bytes(out, c.force[a]);
                append_bytes(out, c.torque[a]);
            }
            append_bytes(out, c.lever2);
            append_bytes(out, c.overlap2);
            append_bytes(out, c.touching);
            append_bytes(out, c.contacts);
        }
        for (size_t m = 0; m < scene.molecules.size(); ++m) {
            const Molecule& mol = scene.molecules[m];
            append_bytes(out, mol.position);
            append_bytes(out, mol.orientation);
            append_bytes(out, mol.type);
            trials_ran += mol.type != types[m];
        }
        if (st.resting) break;
    }
    std::vector<float> x, y, z;
    world_coordinates(scene, x, y, z);
    std::vector<uint32_t> body;
    const std::vector<uint32_t> first = atom_offsets(scene);
    for (size_t m = 0; m < scene.molecules.size(); ++m)
        for (uint32_t a = first[m]; a < first[m + 1]; ++a) body.push_back(uint32_t(m));
    ClashCriterion criterion;
    criterion.distance = s.contact_distance;
    if (scene.periodic.enabled()) criterion.periodic = &scene.periodic;
    const ClashReport clashes = find_clashes(x.data(), y.data(), z.data(), body.data(), x.size(),
                                             criterion, 50, 2);
    append_bytes(out, clashes.clash_pairs);
    append_bytes(out, clashes.bodies_in_clash);
    append_bytes(out, clashes.min_distance);
    for (const ClashPair& p : clashes.closest) append_bytes(out, p);
    std::vector<double> points;
    for (size_t a = 0; a < x.size(); ++a) points.insert(points.end(), {double(x[a]), double(y[a]), double(z[a])});
    NeighbourQuery q;
    q.radius = 2.5;
    q.distances = true;
    q.threads = 2;
    const Vec3 L = scene.periodic.length();
    const double box[3] = {L.x, L.y, L.z};
    if (scene.periodic.enabled()) q.box = box;
    const NeighbourPairs pairs = find_neighbour_pairs(points.data(), x.size(), q);
    EXPECT_GT(pairs.count(), 0u);
    for (int64_t v : pairs.pairs) append_bytes(out, v);
    for (double d : pairs.distance) append_bytes(out, d);
    return out;
}

// Runs the scene on every runnable path and compares each with the scalar path byte for byte.
void expect_paths_equal(const Scene& scene, const SolverSettings& s, int steps, int min_trials,
                        const char* what) {
    BestPathAfter restore;
    const std::vector<SimdPath> paths = runnable_paths();
    ASSERT_EQ(paths.front(), SimdPath::scalar);
    int trials = 0, active = 0;
    const std::vector<unsigned char> scalar = run_bytes(scene, s, steps, SimdPath::scalar, trials, active);
    EXPECT_GE(trials, min_trials) << what << ": pose trials must have kept new poses";
    EXPECT_GT(active, 0) << what << ": the run must include active-set steps";
    // Always at least scalar against the best (which is scalar itself only on a CPU without AVX2).
    for (SimdPath p : paths) {
        if (p == SimdPath::scalar && paths.size() > 1) continue;
        int t = 0, a = 0;
        const std::vector<unsigned char> got = run_bytes(scene, s, steps, p, t, a);
        ASSERT_EQ(got.size(), scalar.size()) << what << ": " << to_string(p);
        size_t first_difference = 0;
        while (first_difference < got.size() && got[first_difference] == scalar[first_difference]) ++first_difference;
        EXPECT_EQ(first_difference, got.size())
            << what << ": path " << to_string(p) << " differs from scalar from byte " << first_difference;
        EXPECT_EQ(t, trials) << what << ": " << to_string(p);
        if (first_difference == got.size())
            std::printf("%s: %s == scalar (%zu bytes, %d steps' results)\n", what, to_string(p), got.size(), steps);
    }
}

TEST(Simd, EveryPathGivesTheSameBitsOnAMovingVesicle) {
    DECLASH_REQUIRE_POPC();
    SolverSettings s;
    s.threads = 2;
    s.active_set_fraction = 0.5f; // full and active-set steps both
    expect_paths_equal(small_vesicle(300, 65, 5), s, 30, 1, "vesicle, uniform radius");
    s.radii.mode = RadiusMode::vdw;
    expect_paths_equal(small_vesicle(300, 65, 7), s, 20, 1, "vesicle, van der Waals radii");
}

TEST(Simd, EveryPathGivesTheSameBitsInAPeriodicBox) {
    SolverSettings s;
    s.threads = 2;
    s.active_set_fraction = 0.6f;
    s.radii.mode = RadiusMode::vdw;
    s.radii.tolerance = 1.0f;
    expect_paths_equal(periodic_region_scene(3), s, 60, 0, "periodic box with regions");
    s.radii.mode = RadiusMode::uniform; // the trials' in-register overlap sums (overlap_near)
    expect_paths_equal(periodic_region_scene(4), s, 60, 0, "periodic box with regions, uniform radius");
}

// The pose trials' overlap sum (overlap_near) against the brute force over every atom, with the
// same float formula, for points inside, at the edge of and outside an open grid, on every path,
// with some atoms taken out of the grid (grid_remove_atom: NaN coordinates) and a skipped body.
TEST(Simd, TrialOverlapSumsEqualTheBruteForceOnEveryPath) {
    const float c = 2.0f;
    const Points p = random_points(3000, 0.0f, 24.0f, 11, 3);
    CellGrid g;
    build_cell_grid(g, p.x.data(), p.y.data(), p.z.data(), p.body.data(), p.size(), c, 1);
    for (uint32_t a = 0; a < p.size(); a += 37) grid_remove_atom(g, a);
    auto removed = [](size_t a) { return a % 37 == 0; };
    const Points q = random_points(400, -3.0f, 27.0f, 12);
    size_t with_hits = 0;
    for (size_t i = 0; i < q.size(); ++i) {
        const uint32_t skip = uint32_t(i % 1000);
        int64_t want = 0;
        for (size_t a = 0; a < p.size(); ++a) {
            if (removed(a) || p.body[a] == skip) continue;
            const float dx = q.x[i] - p.x[a], dy = q.y[i] - p.y[a], dz = q.z[i] - p.z[a];
            const float d2 = (dx * dx + dy * dy) + dz * dz;
            if (!(d2 < c * c)) continue;
            const float gap = c - std::sqrt(d2);
            want += int64_t(gap * gap * 0x1p32f);
        }
        with_hits += want > 0;
        for (SimdPath path : runnable_paths())
            with_simd_path(path, [&](auto tag) {
                EXPECT_EQ(overlap_near(tag, g, q.x[i], q.y[i], q.z[i], c, skip), want)
                    << "point " << i << " path " << to_string(path);
            });
    }
    EXPECT_GT(with_hits, 100u);
}

TEST(Simd, NamesAndSelection) {
    BestPathAfter restore;
    for (SimdPath p : {SimdPath::scalar, SimdPath::avx2, SimdPath::avx512}) {
        ASSERT_TRUE(parse_simd_path(to_string(p)).has_value());
        EXPECT_EQ(*parse_simd_path(to_string(p)), p);
    }
    EXPECT_FALSE(parse_simd_path("AVX512").has_value());
    EXPECT_FALSE(parse_simd_path("sse").has_value());
    EXPECT_FALSE(parse_simd_path("").has_value());
    EXPECT_TRUE(cpu_supports(SimdPath::scalar));
    EXPECT_TRUE(cpu_supports(best_simd_path()));
    for (SimdPath p : {SimdPath::avx2, SimdPath::avx512}) {
        if (cpu_supports(p)) {
            select_simd_path(p);
            EXPECT_EQ(simd_path(), p);
        } else {
            EXPECT_THROW(select_simd_path(p), std::runtime_error);
        }
    }
}

} // namespace
} // namespace declash::test
