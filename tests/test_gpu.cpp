// The GPU backend (src/gpu/) on whatever OpenGL 4.5 driver EGL finds: in CI Mesa's llvmpipe.
// Label `gpu` (not `unit`: the sanitizer job does not run Mesa under ASan); scripts/test.sh's
// release ctest runs it. Without a device the tests fail under CI=true and skip elsewhere.
//
// What is compared:
//  - the pair set: for the same float positions the GPU's directed contact pairs are exactly
//    the CPU grid's (for_each_neighbour). Not a tolerance: both compute dx = x_i - x_j, then
//    d2 = (dx*dx + dy*dy) + dz*dz without fused multiply-add (GLSL `precise`; the CPU's AVX-512
//    compare uses separate multiply and add intrinsics) and test d2 < r2 with the same float r2,
//    so the decision is the same on arbitrary positions, including pairs at the threshold to the
//    last bit (the test places some there on purpose).
//  - the per-molecule sums: the same integers (touching atoms, contacts) exactly; the float sums
//    within a relative tolerance of 1e-4 of the molecule's L1 magnitude (the sum over its
//    atoms of |per-atom term|, from the CPU), plus 1e-6 absolute. Why this size: each per-atom
//    term sums at most a few dozen contacts, each a handful of float operations (sqrt, a
//    division, the blend of two directions) whose last bit may differ between the two (the GPU's
//    sqrt/division, the CPU compiler's FMA contraction of the law); a few dozen contacts x a few
//    operations x 2^-24 is about 1e-5 of the magnitude in the worst case, and 1e-4 leaves a
//    margin of 10. A real error (a missing, extra or doubled contact, a wrong sign or lever) moves
//    the sum by a whole push, 1e-2 to 1 of the magnitude, which the tolerance cannot hide; the
//    integers catch a wrong pair set anyway.
//  - a whole GpuSolver against the CPU Solver on a scene built so that no pair of atoms lies
//    within 1e-3 Å of the contact distance (the two transforms may differ by about 1e-6 Å, so
//    borderline pairs could legitimately differ there; the scene's seed is chosen by that rule).
//  - runs to rest (no clashes left by the CPU's independent counter) and identical bits twice.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstdio>
#include <cstring>
#include <memory>
#include <set>
#include <utility>
#include <vector>

#include "declash/engine/cell_grid.hpp"
#include "declash/engine/clash_check.hpp"
#include "declash/engine/contacts.hpp"
#include "declash/gpu/gpu_backend.hpp"
#include "declash/engine/random.hpp"
#include "declash/engine/solver.hpp"
#include "test_util.hpp"

namespace declash {
namespace {

using gpu::GpuSolver;
using gpu::HeadlessContext;

std::unique_ptr<HeadlessContext> open_context() {
    try {
        return std::make_unique<HeadlessContext>();
    } catch (const gpu::GpuUnavailable& e) {
        const char* ci = std::getenv("CI");
        if (ci && std::string(ci) == "true") ADD_FAILURE() << "needed in CI, but absent: " << e.what();
        return nullptr;
    }
}

#define DECLASH_REQUIRE_GPU(ctx)                                                                 \
    auto ctx = open_context();                                                                   \
    if (!ctx) GTEST_SKIP() << "no OpenGL 4.5 compute device (EGL)";

// "T12" (std::to_string concatenation trips a false -Wrestrict of GCC 12 here).
std::string fmt_name(char c, uint64_t k) {
    char buf[24];
    std::snprintf(buf, sizeof buf, "%c%llu", c, static_cast<unsigned long long>(k));
    return buf;
}

// A type of `atoms` atoms spread over a few Å (centroid at the origin).
MoleculeType small_type(uint32_t atoms, uint64_t seed) {
    Random rng(seed);
    MoleculeType t;
    t.name = fmt_name('T', seed);
    Vec3 mean(0.0f);
    for (uint32_t a = 0; a < atoms; ++a) {
        BodyAtom b;
        b.position = Vec3(float(rng.uniform()) * 4 - 2, float(rng.uniform()) * 4 - 2, float(rng.uniform()) * 4 - 2);
        b.name = fmt_name('C', a);
        b.element = std::string(1, 'C');
        mean += b.position;
        t.atoms.push_back(b);
    }
    mean /= float(atoms);
    for (BodyAtom& b : t.atoms) {
        b.position -= mean;
        t.bounding_radius = std::max(t.bounding_radius, glm::length(b.position));
    }
    t.up = Vec3(0, 0, 1);
    return t;
}

// n molecules of three small types at random positions in a cube of edge `edge` Å, random
// orientations; no leaflets.
Scene random_scene(uint32_t n, float edge, uint64_t seed) {
    Scene s;
    for (uint32_t t = 0; t < 3; ++t) s.types.push_back(small_type(5 + 3 * t, 100 + t));
    Random rng(seed);
    for (uint32_t m = 0; m < n; ++m) {
        Molecule mol;
        mol.type = m % 3;
        mol.position = Vec3(float(rng.uniform()), float(rng.uniform()), float(rng.uniform())) * edge;
        mol.orientation = glm::normalize(Quat(float(rng.uniform()) - 0.5f, float(rng.uniform()) - 0.5f,
                                              float(rng.uniform()) - 0.5f, float(rng.uniform()) - 0.5f));
        s.molecules.push_back(mol);
    }
    return s;
}

struct Atoms {
    std::vector<float> x, y, z;
    std::vector<uint32_t> body;
    std::vector<Vec3> centres;
};

Atoms atoms_of(const Scene& s) {
    Atoms a;
    world_coordinates(s, a.x, a.y, a.z);
    const std::vector<uint32_t> first = atom_offsets(s);
    for (size_t m = 0; m < s.molecules.size(); ++m) {
        a.body.insert(a.body.end(), first[m + 1] - first[m], uint32_t(m));
        a.centres.push_back(s.molecules[m].position);
    }
    return a;
}

// The CPU's directed contact pairs (i, j) by the grid's own row scan, sorted.
std::vector<std::pair<uint32_t, uint32_t>> cpu_pairs(const Atoms& a, float c) {
    CellGrid g;
    build_cell_grid(g, a.x.data(), a.y.data(), a.z.data(), a.body.data(), a.x.size(), c, 2);
    std::vector<std::pair<uint32_t, uint32_t>> out;
    for (uint32_t i = 0; i < a.x.size(); ++i)
        for_each_neighbour(g, g.atom_slot[i], c, [&](uint32_t j, float, float, float, float) {
            out.emplace_back(i, g.sorted_atom[j]);
        });
    std::sort(out.begin(), out.end());
    return out;
}

TEST(GpuContacts, PairSetEqualsCpuExactly) {
    DECLASH_REQUIRE_GPU(ctx);
    const float c = 2.0f;
    Scene scene = random_scene(3000, 60.0f, 7);
    Atoms a = atoms_of(scene);
    // Pairs at the threshold to the last bit: a molecule of one atom at distance exactly c, one
    // float below and one above from atom 0, along x and along a diagonal.
    const float x0 = a.x[0], y0 = a.y[0], z0 = a.z[0];
    const float offsets[] = {c, std::nextafter(c, 0.0f), std::nextafter(c, 4.0f)};
    for (float d : offsets) {
        a.x.push_back(x0 + d); a.y.push_back(y0); a.z.push_back(z0);
        a.body.push_back(uint32_t(a.centres.size()));
        a.centres.push_back(Vec3(a.x.back(), a.y.back(), a.z.back()));
        const float e = d / std::sqrt(3.0f);
        a.x.push_back(x0 - e); a.y.push_back(y0 - e); a.z.push_back(z0 - e);
        a.body.push_back(uint32_t(a.centres.size()));
        a.centres.push_back(Vec3(a.x.back(), a.y.back(), a.z.back()));
    }
    // Atom 0 must be molecule 0's: the added molecules come after every other, ascending.
    SolverSettings s;
    s.contact_distance = c;
    const gpu::GpuContactResult r = gpu::gpu_contacts_for_positions(a.x, a.y, a.z, a.body, a.centres, s, true);
    std::vector<std::pair<uint32_t, uint32_t>> gpu_pairs = r.pairs;
    std::sort(gpu_pairs.begin(), gpu_pairs.end());
    const auto cpu = cpu_pairs(a, c);
    ASSERT_GT(cpu.size(), 1000u);
    EXPECT_EQ(gpu_pairs.size(), cpu.size());
    EXPECT_TRUE(gpu_pairs == cpu) << "the GPU's pair set differs from the CPU's";
    // Independently of both grids: a double-precision brute force must agree on every pair not
    // within 1e-4 Å of the threshold (float positions cannot decide those the same way in double).
    size_t checked = 0;
    const std::set<std::pair<uint32_t, uint32_t>> set(cpu.begin(), cpu.end());
    for (uint32_t i = 0; i < a.x.size(); i += 7) // every 7th atom against all (time)
        for (uint32_t j = 0; j < a.x.size(); ++j) {
            if (a.body[i] == a.body[j]) continue;
            const double d = std::sqrt(std::pow(double(a.x[i]) - a.x[j], 2) + std::pow(double(a.y[i]) - a.y[j], 2) +
                                       std::pow(double(a.z[i]) - a.z[j], 2));
            if (std::fabs(d - c) < 1e-4) continue;
            ASSERT_EQ(set.count({i, j}) == 1, d < c) << i << " " << j << " at " << d;
            ++checked;
        }
    EXPECT_GT(checked, 10000000u);
}

void expect_sums_agree(const Scene& scene, const SolverSettings& s) {
    const Atoms a = atoms_of(scene);
    const gpu::GpuContactResult r = gpu::gpu_contacts_for_positions(a.x, a.y, a.z, a.body, a.centres, s, false);
    // The CPU pass on the same positions, its grid built from atom order (so its candidates come
    // in the same order as the GPU's canonical cell order).
    CellGrid g;
    build_cell_grid(g, a.x.data(), a.y.data(), a.z.data(), a.body.data(), a.x.size(), s.contact_distance, 2);
    const std::vector<uint32_t> first = atom_offsets(scene);
    ContactInput in{a.centres.data(), first.data(), scene.molecules.size()};
    std::vector<uint32_t> all(scene.molecules.size());
    for (uint32_t m = 0; m < all.size(); ++m) all[m] = m;
    std::vector<MoleculeContact> cpu(scene.molecules.size());
    std::vector<AtomContact> cpu_atoms(a.x.size());
    contacts_grid(g, in, {all.data(), all.size()}, s, {cpu.data(), cpu_atoms.data()}, 2);
    size_t touching = 0;
    double worst = 0; // largest |gpu - cpu| / L1 magnitude seen (printed: the tolerance's margin)
    auto seen = [&](double g, double c, double l1) {
        if (l1 > 0) worst = std::max(worst, std::fabs(g - c) / l1);
    };
    for (size_t m = 0; m < cpu.size(); ++m) {
        const MoleculeContact& c = cpu[m];
        const MoleculeContact& q = r.molecules[m];
        ASSERT_EQ(q.touching, c.touching) << "molecule " << m;
        ASSERT_EQ(q.contacts, c.contacts) << "molecule " << m;
        touching += c.touching;
        double lf[3] = {0, 0, 0}, lt[3] = {0, 0, 0}, lo = 0;
        for (uint32_t i = first[m]; i < first[m + 1]; ++i) {
            EXPECT_EQ(r.atoms[i].contacts, cpu_atoms[i].contacts) << "atom " << i;
            for (int k = 0; k < 3; ++k) {
                lf[k] += std::fabs(cpu_atoms[i].force[k]);
                lt[k] += std::fabs(cpu_atoms[i].torque[k]);
            }
            lo += cpu_atoms[i].overlap2;
        }
        for (int k = 0; k < 3; ++k) {
            seen(q.force[k], c.force[k], lf[k]);
            seen(q.torque[k], c.torque[k], lt[k]);
            EXPECT_NEAR(q.force[k], c.force[k], 1e-4 * lf[k] + 1e-6) << "molecule " << m << " force " << k;
            EXPECT_NEAR(q.torque[k], c.torque[k], 1e-4 * lt[k] + 1e-6) << "molecule " << m << " torque " << k;
        }
        EXPECT_NEAR(q.overlap2, c.overlap2, 1e-4 * lo + 1e-6) << "molecule " << m;
        // Squares of the same float levers summed in double in the same order: identical.
        EXPECT_EQ(q.lever2, c.lever2) << "molecule " << m;
    }
    EXPECT_GT(touching, 100u);
    std::printf("largest |gpu - cpu| / L1 magnitude: %.3g (tolerance 1e-4), %zu touching atoms\n", worst, touching);
}

TEST(GpuContacts, PerMoleculeSumsAgreeWithCpuOverlapModel) {
    DECLASH_REQUIRE_GPU(ctx);
    SolverSettings s;
    s.force_model = ForceModel::overlap;
    expect_sums_agree(random_scene(2000, 45.0f, 11), s);
}

TEST(GpuContacts, PerMoleculeSumsAgreeWithCpuThesisModel) {
    DECLASH_REQUIRE_GPU(ctx);
    SolverSettings s;
    s.force_model = ForceModel::thesis;
    expect_sums_agree(random_scene(2000, 45.0f, 12), s);
}

// Smallest |d - c| over all pairs of atoms of different molecules (double precision).
double closest_to_threshold(const Atoms& a, double c) {
    double best = 1e9;
    for (size_t i = 0; i < a.x.size(); ++i)
        for (size_t j = i + 1; j < a.x.size(); ++j) {
            if (a.body[i] == a.body[j]) continue;
            const double d = std::sqrt(std::pow(double(a.x[i]) - a.x[j], 2) + std::pow(double(a.y[i]) - a.y[j], 2) +
                                       std::pow(double(a.z[i]) - a.z[j], 2));
            best = std::min(best, std::fabs(d - c));
        }
    return best;
}

TEST(GpuSolver, MeasuresAsTheCpuSolverDoes) {
    DECLASH_REQUIRE_GPU(ctx);
    SolverSettings s;
    s.overlap.trial_interval = 0;
    s.threads = 2;
    // The first seed whose scene has no pair within 1e-3 Å of the contact distance.
    Scene scene;
    uint64_t seed = 1;
    for (; seed < 200; ++seed) {
        scene = random_scene(60, 16.0f, seed);
        if (closest_to_threshold(atoms_of(scene), s.contact_distance) > 1e-3) break;
    }
    ASSERT_LT(seed, 200u);
    Scene cpu_scene = scene, gpu_scene = scene;
    Solver cpu(cpu_scene, s);
    GpuSolver g(gpu_scene, s);
    const StepStatus a = cpu.step(false), b = g.step(false);
    EXPECT_GT(a.colliding_molecules, 10u);
    EXPECT_EQ(b.colliding_molecules, a.colliding_molecules);
    EXPECT_EQ(b.atom_contacts, a.atom_contacts);
    EXPECT_EQ(b.out_of_place, a.out_of_place);
    for (size_t i = 0; i < cpu.world_x().size(); ++i) {
        EXPECT_NEAR(g.world_x()[i], cpu.world_x()[i], 1e-4);
        EXPECT_NEAR(g.world_y()[i], cpu.world_y()[i], 1e-4);
        EXPECT_NEAR(g.world_z()[i], cpu.world_z()[i], 1e-4);
    }
    const std::vector<MoleculeContact> gm = g.molecule_contacts();
    const std::vector<uint8_t> gc = g.colliding();
    for (size_t m = 0; m < gm.size(); ++m) {
        EXPECT_EQ(gm[m].touching, cpu.molecule_contacts()[m].touching);
        EXPECT_EQ(gc[m], cpu.colliding()[m]);
    }
}

// Runs a GpuSolver to rest; returns the final poses' bits.
std::vector<float> run_to_rest(Scene& scene, const SolverSettings& s, RunResult& result) {
    GpuSolver g(scene, s);
    result = run_until_rest(g, {});
    std::vector<float> out;
    for (const Molecule& m : scene.molecules)
        out.insert(out.end(), {m.position.x, m.position.y, m.position.z, m.orientation.x,
                               m.orientation.y, m.orientation.z, m.orientation.w});
    const ClashReport check = find_clashes(g.world_x().data(), g.world_y().data(), g.world_z().data(),
                                           g.atom_body().data(), g.world_x().size(), s.contact_distance, 0, 2);
    EXPECT_EQ(check.clash_pairs, 0u);
    return out;
}

TEST(GpuSolver, RunsToRestDeterministically) {
    DECLASH_REQUIRE_GPU(ctx);
    for (ForceModel model : {ForceModel::overlap, ForceModel::thesis}) {
        SolverSettings s;
        s.force_model = model;
        s.overlap.trial_interval = 0;
        s.max_iterations = 3000;
        s.thesis.k_force = 4.0f;
        Scene first = random_scene(400, 30.0f, 3), second = first;
        RunResult r1, r2;
        const std::vector<float> a = run_to_rest(first, s, r1);
        const std::vector<float> b = run_to_rest(second, s, r2);
        EXPECT_TRUE(r1.converged) << to_string(model);
        EXPECT_GT(r1.iterations, 3u);
        EXPECT_EQ(r1.iterations, r2.iterations);
        ASSERT_EQ(a.size(), b.size());
        EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size() * sizeof(float)), 0) << "two runs differ";
    }
}

TEST(GpuSolver, RefusesWhatItDoesNotRun) {
    Scene scene = random_scene(10, 10.0f, 1);
    SolverSettings s;
    EXPECT_THROW(gpu::check_gpu_support(scene, s), std::invalid_argument); // pose trials on
    std::vector<std::string> notes;
    const SolverSettings off = gpu::gpu_settings(s, &notes);
    EXPECT_EQ(off.overlap.trial_interval, 0u);
    EXPECT_EQ(notes.size(), 1u);
    EXPECT_NO_THROW(gpu::check_gpu_support(scene, off));
    SolverSettings vdw = off;
    vdw.radii.mode = RadiusMode::vdw;
    EXPECT_THROW(gpu::check_gpu_support(scene, vdw), std::invalid_argument);
    Scene box = scene;
    box.periodic.lo = Vec3(0.0f);
    box.periodic.hi = Vec3(20.0f);
    EXPECT_THROW(gpu::check_gpu_support(box, off), std::invalid_argument);
    Scene fixed = scene;
    fixed.fixed.assign(scene.molecules.size(), 0);
    EXPECT_THROW(gpu::check_gpu_support(fixed, off), std::invalid_argument);
}

} // namespace
} // namespace declash
