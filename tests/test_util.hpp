// Shared helpers of the unit tests: a temporary directory, random points, the POPC conformers,
// small vesicles, a periodic box with regions.
#pragma once

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <glm/geometric.hpp>
#include <glm/gtc/quaternion.hpp>

#include "declash/engine/constraints.hpp"
#include "declash/engine/random.hpp"
#include "declash/engine/scene.hpp"
#include "declash/io/structure_io.hpp"
#include "declash/builders/vesicle.hpp"

namespace declash::test {

// A directory of its own for a test (named by the test and gtest's seed), removed with it.
struct TempDir {
    std::filesystem::path path;
    TempDir() {
        path = std::filesystem::temp_directory_path() /
               ("declash_test_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
                "_" + ::testing::UnitTest::GetInstance()->current_test_info()->test_suite_name() +
                "_" + ::testing::UnitTest::GetInstance()->current_test_info()->name());
        std::filesystem::remove_all(path);
        std::filesystem::create_directories(path);
    }
    ~TempDir() { std::filesystem::remove_all(path); }
    TempDir(const TempDir&) = delete;
    TempDir& operator=(const TempDir&) = delete;
    // The path of `name` in it.
    std::string file(const std::string& name) const { return (path / name).string(); }
    // Writes `text` (bytes as given) to `name` in it; returns its path.
    std::string write(const std::string& name, const std::string& text) const {
        std::ofstream(path / name, std::ios::binary) << text;
        return file(name);
    }
};

struct Points {
    std::vector<float> x, y, z;
    std::vector<uint32_t> body;
    size_t size() const { return x.size(); }
};

// n points uniform in [lo, hi)^3, body = i / per_body.
inline Points random_points(size_t n, float lo, float hi, uint64_t seed, uint32_t per_body = 1) {
    Random rng(seed);
    Points p;
    for (size_t i = 0; i < n; ++i) {
        p.x.push_back(lo + float(rng.uniform()) * (hi - lo));
        p.y.push_back(lo + float(rng.uniform()) * (hi - lo));
        p.z.push_back(lo + float(rng.uniform()) * (hi - lo));
        p.body.push_back(uint32_t(i / per_body));
    }
    return p;
}

inline bool have_popc() { return std::filesystem::exists(default_lipid_file); }

inline std::vector<MoleculeType> popc_conformers() {
    MoleculeSelection sel;
    sel.path = default_lipid_file;
    sel.residue_name = default_lipid_residue;
    return read_molecule_types(sel);
}

// CI=true in the environment: the data must be there (a skip would let CI pass without testing).
inline bool in_ci() {
    const char* ci = std::getenv("CI");
    return ci != nullptr && std::string(ci) == "true";
}

// Skips a test that needs Debian's POPC conformers when they are absent, except under CI=true,
// where their absence fails the test.
#define DECLASH_REQUIRE_POPC()                                                                  \
    do {                                                                                        \
        if (!::declash::test::have_popc()) {                                                    \
            if (::declash::test::in_ci())                                                       \
                FAIL() << "POPC.pdb of Debian's python3-simtk is needed in CI (CI=true)";       \
            GTEST_SKIP() << "POPC.pdb of Debian's python3-simtk is not installed";              \
        }                                                                                       \
    } while (0)

// A POPC vesicle of about `lipids` lipids on a radius that holds them at `apl`. The lipids are
// placed at random (Alg. 4.2) as any conformer, not on the builder's default spiral as
// conformers of their leaflet's shape: such a vesicle takes more iterations to rest, so the
// solver tests see more steps of every kind (full, active set, trials).
inline Scene small_vesicle(uint64_t lipids, double apl, uint64_t seed,
                           SpherePoints points = SpherePoints::random, double conformer_share = 1.0) {
    auto types = popc_conformers();
    VesicleRequest req;
    req.lipids = lipids;
    req.area_per_lipid = apl;
    req.points = points;
    req.conformer_share = conformer_share;
    const VesiclePlan plan = plan_vesicle(types, req);
    return build_vesicle(std::move(types), plan, seed);
}

// Small molecules in a periodic box, centres near faces and outside the box, some fixed, all
// held inside a sphere that crosses the box's faces (region pushes move them too).
inline Scene periodic_region_scene(uint64_t seed) {
    Random rng(seed);
    Scene scene;
    scene.periodic.lo = Vec3(-6.0f, -4.0f, 1.0f);
    scene.periodic.hi = Vec3(12.0f, 13.0f, 17.5f);
    const Vec3 lo = scene.periodic.lo, hi = scene.periodic.hi;
    static const char* elements[] = {"H", "C", "N", "O", "S"};
    for (int t = 0; t < 4; ++t) {
        MoleculeType type;
        type.name = "M" + std::to_string(t);
        for (int a = 0; a < 2 + t; ++a) {
            BodyAtom b;
            b.position = Vec3(float(rng.uniform()) * 2.4f - 1.2f, float(rng.uniform()) * 2.4f - 1.2f,
                              float(rng.uniform()) * 2.4f - 1.2f);
            b.name = "A" + std::to_string(a);
            b.element = elements[rng.below(5)];
            type.atoms.push_back(b);
        }
        type.bounding_radius = 2.1f;
        scene.types.push_back(type);
        ConstraintSet set;
        Constraint sphere;
        sphere.shape = ConstraintShape::sphere;
        sphere.p[0] = lo.x; sphere.p[1] = 0.5 * (lo.y + hi.y); sphere.p[2] = hi.z; sphere.p[3] = 16.0;
        set.entries.push_back({sphere, {}});
        scene.type_constraints.push_back(set);
    }
    for (int m = 0; m < 110; ++m) {
        Molecule mol;
        mol.type = uint32_t(rng.below(4));
        mol.position = Vec3(lo.x + float(rng.uniform() * 1.4 - 0.2) * (hi.x - lo.x),
                            lo.y + float(rng.uniform() * 1.4 - 0.2) * (hi.y - lo.y),
                            lo.z + float(rng.uniform() * 1.4 - 0.2) * (hi.z - lo.z));
        const Vec3 axis = glm::normalize(Vec3(float(rng.uniform()) - 0.5f, float(rng.uniform()) - 0.5f,
                                              float(rng.uniform()) - 0.5f) + Vec3(1e-3f));
        mol.orientation = glm::angleAxis(float(2 * pi * rng.uniform()), axis);
        scene.molecules.push_back(mol);
        scene.fixed.push_back(m % 13 == 0);
    }
    return scene;
}

} // namespace declash::test
