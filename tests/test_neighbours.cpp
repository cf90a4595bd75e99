// find_neighbour_pairs against a double-precision brute force (the same rule: i < j, squared
// distance dx^2 + dy^2 + dz^2 below radius^2, minimum image in a box, pairs of one group left
// out), sorted by (i, j), on every SIMD path and for 1 and 2 threads: uniform points (the half-shell
// scan of open space), a dense cluster (rows of hundreds of candidates: the multi-vector loop and
// growth of the key buffers), a lattice with pairs exactly at the radius (the exact decision),
// and a periodic box with groups (all rows and the index rule).
#include <cmath>
#include <random>
#include <vector>

#include "declash/engine/neighbours.hpp"
#include "declash/engine/simd.hpp"
#include "test_util.hpp"

namespace declash::test {
namespace {

struct Case {
    std::vector<double> points;
    std::vector<int64_t> groups; // empty: none
    double radius = 2.0;
    bool periodic = false;
    double box[3] = {0, 0, 0};
};

NeighbourPairs brute_force(const Case& c, bool distances) {
    NeighbourPairs out;
    const size_t n = c.points.size() / 3;
    for (size_t i = 0; i < n; ++i)
        for (size_t j = i + 1; j < n; ++j) {
            if (!c.groups.empty() && c.groups[i] == c.groups[j]) continue;
            double d[3];
            for (int a = 0; a < 3; ++a) {
                d[a] = c.points[3 * i + size_t(a)] - c.points[3 * j + size_t(a)];
                if (c.periodic) d[a] -= c.box[a] * std::nearbyint(d[a] / c.box[a]);
            }
            const double d2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
            if (!(d2 < c.radius * c.radius)) continue;
            out.pairs.push_back(int64_t(i));
            out.pairs.push_back(int64_t(j));
            if (distances) out.distance.push_back(std::sqrt(d2));
        }
    return out;
}

// Runs every path and thread count against the brute force; the pairs must be identical.
void expect_brute_force_pairs(const Case& c, const char* what) {
    const NeighbourPairs expected = brute_force(c, true);
    ASSERT_GT(expected.count(), 0u) << what;
    struct Restore {
        ~Restore() { select_simd_path(best_simd_path()); }
    } restore;
    for (SimdPath path : {SimdPath::scalar, SimdPath::avx2, SimdPath::avx512}) {
        if (!cpu_supports(path)) continue;
        select_simd_path(path);
        for (int threads : {1, 2}) {
            NeighbourQuery q;
            q.radius = c.radius;
            q.groups = c.groups.empty() ? nullptr : c.groups.data();
            q.box = c.periodic ? c.box : nullptr;
            q.distances = true;
            q.threads = threads;
            const NeighbourPairs got = find_neighbour_pairs(c.points.data(), c.points.size() / 3, q);
            EXPECT_EQ(got.pairs, expected.pairs) << what << ", " << to_string(path) << ", " << threads << " threads";
            ASSERT_EQ(got.distance.size(), expected.distance.size()) << what;
            for (size_t k = 0; k < got.distance.size(); ++k)
                ASSERT_EQ(got.distance[k], expected.distance[k]) << what << ", pair " << k;
        }
    }
}

Case uniform(size_t n, double edge, uint32_t seed) {
    Case c;
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(0.0, edge);
    for (size_t k = 0; k < 3 * n; ++k) c.points.push_back(u(rng) + 50.0);
    return c;
}

TEST(Neighbours, UniformPointsEqualBruteForce) {
    Case c = uniform(4000, 34.0, 1); // 0.1 per cubic unit, as the benchmark
    expect_brute_force_pairs(c, "uniform");
    std::mt19937 rng(2);
    for (size_t i = 0; i < 4000; ++i) c.groups.push_back(int64_t(rng() % 300) * 1'000'003 - 7);
    expect_brute_force_pairs(c, "uniform, groups");
}

TEST(Neighbours, DenseClusterEqualsBruteForce) {
    // 14 points per cubic unit: a few hundred candidates per row, about 700k pairs.
    expect_brute_force_pairs(uniform(3000, 6.0, 3), "dense cluster");
}

TEST(Neighbours, PairsAtExactlyTheRadiusFollowTheDoubleRule) {
    Case c;
    for (int x = 0; x < 12; ++x)
        for (int y = 0; y < 12; ++y)
            for (int z = 0; z < 12; ++z) c.points.insert(c.points.end(), {double(x), double(y), double(z)});
    NeighbourQuery q;
    q.radius = 1.0; // every lattice neighbour lies exactly at the radius: none is a pair
    EXPECT_EQ(find_neighbour_pairs(c.points.data(), c.points.size() / 3, q).count(), 0u);
    c.radius = 1.0 + 1e-12; // just above: the lattice neighbours are
    expect_brute_force_pairs(c, "lattice, radius 1 + 1e-12");
    c.radius = std::sqrt(2.0); // the diagonal ones: as the double rule decides sqrt(2)^2 > 2
    expect_brute_force_pairs(c, "lattice, radius sqrt(2)");
}

TEST(Neighbours, PeriodicBoxWithGroupsEqualsBruteForce) {
    Case c = uniform(3000, 30.0, 4);
    c.periodic = true;
    c.box[0] = 20.0; c.box[1] = 25.0; c.box[2] = 9.0; // points outside the box too: wrapped
    c.radius = 3.0;
    std::mt19937 rng(5);
    for (size_t i = 0; i < 3000; ++i) c.groups.push_back(int64_t(rng() % 500));
    expect_brute_force_pairs(c, "periodic, groups");
    c.groups.clear();
    expect_brute_force_pairs(c, "periodic");
}

} // namespace
} // namespace declash::test
