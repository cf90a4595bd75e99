// The cell grid against brute force: same neighbour pairs, a valid stable counting sort.
#include <algorithm>
#include <cmath>
#include <numeric>
#include <set>
#include <utility>

#include "declash/cell_grid.hpp"
#include "test_util.hpp"

namespace declash::test {
namespace {

using PairSet = std::set<std::pair<uint32_t, uint32_t>>;

PairSet brute_pairs(const Points& p, float r) {
    PairSet out;
    for (uint32_t i = 0; i < p.size(); ++i)
        for (uint32_t j = i + 1; j < p.size(); ++j) {
            const float dx = p.x[i] - p.x[j], dy = p.y[i] - p.y[j], dz = p.z[i] - p.z[j];
            if (dx * dx + dy * dy + dz * dz < r * r) out.insert({i, j});
        }
    return out;
}

PairSet grid_pairs(const Points& p, float r, float cell, int threads) {
    CellGrid g;
    build_cell_grid(g, p.x.data(), p.y.data(), p.z.data(), p.body.data(), p.size(), cell, threads);
    PairSet out;
    for (uint32_t s = 0; s < p.size(); ++s)
        for_each_neighbour(g, s, r, [&](uint32_t j, float, float, float, float) {
            const uint32_t a = g.sorted_atom[s], b = g.sorted_atom[j];
            out.insert({std::min(a, b), std::max(a, b)});
        });
    return out;
}

TEST(CellGrid, PairsEqualBruteForceOnRandomPoints) {
    for (uint64_t seed : {1, 2, 3}) {
        for (float box : {6.0f, 15.0f, 40.0f}) { // dense to sparse
            const Points p = random_points(1500, -box / 2, box / 2, seed);
            const PairSet expected = brute_pairs(p, 2.0f);
            EXPECT_EQ(grid_pairs(p, 2.0f, 2.0f, 1), expected) << "seed " << seed << " box " << box;
            EXPECT_EQ(grid_pairs(p, 2.0f, 2.0f, 2), expected) << "seed " << seed << " box " << box;
            EXPECT_EQ(grid_pairs(p, 2.0f, 3.1f, 2), expected) << "larger cells";
        }
    }
}

TEST(CellGrid, PointsOnCellBordersAndNegativeCoordinates) {
    Points p;
    // A lattice with spacing exactly the cell size and half of it, around negative coordinates.
    for (int i = -4; i <= 4; ++i)
        for (int j = -4; j <= 4; ++j)
            for (int k = -2; k <= 2; ++k) {
                p.x.push_back(-100.0f + 1.0f * float(i));
                p.y.push_back(-50.0f + 2.0f * float(j));
                p.z.push_back(-7.0f + 1.999f * float(k));
                p.body.push_back(uint32_t(p.x.size()));
            }
    EXPECT_EQ(grid_pairs(p, 2.0f, 2.0f, 2), brute_pairs(p, 2.0f));
    EXPECT_EQ(grid_pairs(p, 2.0001f, 2.0001f, 1), brute_pairs(p, 2.0001f));
}

TEST(CellGrid, SingleCellAndAllPointsInOneCell) {
    const Points small = random_points(200, 10.0f, 11.5f, 7); // fits one cell
    EXPECT_EQ(grid_pairs(small, 2.0f, 2.0f, 2), brute_pairs(small, 2.0f));
    Points same;
    for (int i = 0; i < 50; ++i) {
        same.x.push_back(3.0f); same.y.push_back(-3.0f); same.z.push_back(0.5f);
        same.body.push_back(uint32_t(i));
    }
    const PairSet all = grid_pairs(same, 2.0f, 2.0f, 2);
    EXPECT_EQ(all.size(), 50u * 49u / 2u);
    Points one = random_points(1, 0.0f, 1.0f, 3);
    EXPECT_TRUE(grid_pairs(one, 2.0f, 2.0f, 2).empty());
}

TEST(CellGrid, CountingSortIsAStablePermutationWithContiguousCells) {
    const Points p = random_points(20000, -30.0f, 30.0f, 11);
    for (int threads : {1, 2}) {
        CellGrid g;
        build_cell_grid(g, p.x.data(), p.y.data(), p.z.data(), p.body.data(), p.size(), 2.0f, threads);
        std::vector<uint32_t> perm = g.sorted_atom;
        std::sort(perm.begin(), perm.end());
        std::vector<uint32_t> identity(p.size());
        std::iota(identity.begin(), identity.end(), 0u);
        ASSERT_EQ(perm, identity);
        for (size_t s = 0; s < p.size(); ++s) {
            const uint32_t atom = g.sorted_atom[s];
            const uint32_t c = g.atom_cell[atom];
            ASSERT_GE(s, g.cell_start[c]);
            ASSERT_LT(s, g.cell_start[c + 1]);
            ASSERT_EQ(g.atom_slot[atom], s);
            ASSERT_EQ(g.x[s], p.x[atom]);
            if (s > 0 && g.atom_cell[g.sorted_atom[s - 1]] == c) {
                ASSERT_LT(g.sorted_atom[s - 1], atom); // stable: ascending atoms within a cell
            }
        }
    }
}

TEST(CellGrid, PrefixSumMatchesSerialSum) {
    const Points p = random_points(5000, -20.0f, 25.0f, 5);
    CellGrid g;
    grid_assign_cells(g, p.x.data(), p.y.data(), p.z.data(), p.size(), 2.0f,
                      default_max_cells(p.size()), 2);
    std::vector<uint32_t> counts(size_t(g.cell_count()), 0);
    for (uint32_t c : g.atom_cell) ++counts[c];
    grid_count(g, 2);
    for (size_t c = 0; c < counts.size(); ++c) ASSERT_EQ(g.cell_start[c + 1], counts[c]);
    grid_prefix_sum(g, 2);
    uint32_t run = 0;
    for (size_t c = 0; c < counts.size(); ++c) {
        ASSERT_EQ(g.cell_start[c], run);
        run += counts[c];
    }
    ASSERT_EQ(g.cell_start[counts.size()], uint32_t(p.size()));
}

TEST(CellGrid, HugeExtentGrowsCellsInsteadOfDroppingAtoms) {
    Points p = random_points(100, -5.0f, 5.0f, 9);
    p.x.push_back(1e6f); p.y.push_back(-1e6f); p.z.push_back(1e6f); p.body.push_back(999);
    p.x.push_back(1e6f + 1.0f); p.y.push_back(-1e6f); p.z.push_back(1e6f); p.body.push_back(1000);
    CellGrid g;
    build_cell_grid(g, p.x.data(), p.y.data(), p.z.data(), p.body.data(), p.size(), 2.0f, 2);
    EXPECT_LE(g.cell_count(), default_max_cells(p.size()));
    EXPECT_EQ(grid_pairs(p, 2.0f, 2.0f, 2), brute_pairs(p, 2.0f));
}

TEST(CellGrid, NonFiniteCoordinateIsAnError) {
    Points p = random_points(10, 0.0f, 5.0f, 1);
    p.y[3] = std::nanf("");
    CellGrid g;
    EXPECT_THROW(build_cell_grid(g, p.x.data(), p.y.data(), p.z.data(), p.body.data(), p.size(),
                                 2.0f, 1),
                 std::runtime_error);
}

} // namespace
} // namespace declash::test
