// The cell grid against brute force: same neighbour pairs, a valid stable counting sort.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <numeric>
#include <set>
#include <utility>

#include <glm/geometric.hpp>

#include "declash/engine/cell_grid.hpp"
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
            const uint32_t c = g.input_cell[atom];
            ASSERT_GE(s, g.start(c));
            ASSERT_LT(s, g.start(c + 1));
            ASSERT_EQ(g.atom_slot[atom], s);
            ASSERT_EQ(g.x[s], p.x[atom]);
            if (s > 0 && g.input_cell[g.sorted_atom[s - 1]] == c) {
                ASSERT_LT(g.sorted_atom[s - 1], atom); // stable: ascending atoms within a cell
            }
        }
    }
}

// The solver feeds the grid its atoms in the previous build's cell order, with atom ids that
// are not the input positions: the result must still be the same pairs, a permutation of the
// ids with atom_slot its inverse, and stable in input order within each cell.
TEST(CellGrid, InputInAnyOrderWithAtomIdsGivesTheSamePairs) {
    const Points p = random_points(8000, -15.0f, 15.0f, 21);
    std::vector<uint32_t> order(p.size());
    std::iota(order.begin(), order.end(), 0u);
    Random rng(5);
    for (size_t i = order.size() - 1; i > 0; --i) std::swap(order[i], order[rng.below(i + 1)]);
    Points q; // q's element k is atom order[k] of p
    for (uint32_t a : order) {
        q.x.push_back(p.x[a]); q.y.push_back(p.y[a]); q.z.push_back(p.z[a]); q.body.push_back(p.body[a]);
    }
    for (int threads : {1, 2}) {
        CellGrid g;
        grid_assign_cells(g, q.x.data(), q.y.data(), q.z.data(), q.size(), 2.0f,
                          default_max_cells(q.size()), threads);
        grid_count(g, threads);
        grid_prefix_sum(g, threads);
        grid_scatter(g, q.x.data(), q.y.data(), q.z.data(), q.body.data(), order.data(), threads);
        std::vector<uint32_t> input_position(p.size());
        for (size_t k = 0; k < order.size(); ++k) input_position[order[k]] = uint32_t(k);
        for (uint32_t s = 0; s < p.size(); ++s) {
            const uint32_t atom = g.sorted_atom[s];
            ASSERT_EQ(g.atom_slot[atom], s);
            ASSERT_EQ(g.x[s], p.x[atom]);
            ASSERT_EQ(g.body[s], p.body[atom]);
            if (s > 0 && g.cell_of(g.x[s - 1], g.y[s - 1], g.z[s - 1]) == g.cell_of(g.x[s], g.y[s], g.z[s])) {
                ASSERT_LT(input_position[g.sorted_atom[s - 1]], input_position[atom]);
            }
        }
        PairSet pairs;
        for (uint32_t s = 0; s < p.size(); ++s)
            for_each_neighbour(g, s, 2.0f, [&](uint32_t j, float, float, float, float) {
                const uint32_t a = g.sorted_atom[s], b = g.sorted_atom[j];
                pairs.insert({std::min(a, b), std::max(a, b)});
            });
        EXPECT_EQ(pairs, brute_pairs(p, 2.0f)) << threads << " threads";
    }
}

// Pairs just inside and just outside the search radius, in every direction and at every
// position within a cell (the y/z half-cell choice of the 2 x 2 row scan is tested here).
TEST(CellGrid, PairsAtTheSearchRadiusAreFoundExactly) {
    Random rng(17);
    Points p;
    const float r = 2.0f;
    for (int k = 0; k < 4000; ++k) {
        const Vec3 a(float(rng.uniform() * 40.0 - 20.0), float(rng.uniform() * 40.0 - 20.0),
                     float(rng.uniform() * 40.0 - 20.0));
        Vec3 dir(float(rng.uniform() - 0.5), float(rng.uniform() - 0.5), float(rng.uniform() - 0.5));
        dir = glm::normalize(dir + Vec3(1e-6f));
        const float d = r * float(1.0 + (rng.uniform() - 0.5) * 2e-4); // within 0.01 % of r
        const Vec3 b = a + dir * d;
        for (const Vec3& v : {a, b}) {
            p.x.push_back(v.x); p.y.push_back(v.y); p.z.push_back(v.z);
            p.body.push_back(uint32_t(p.body.size()));
        }
    }
    EXPECT_EQ(grid_pairs(p, r, r, 1), brute_pairs(p, r));
    EXPECT_EQ(grid_pairs(p, r, r, 2), brute_pairs(p, r));
}

TEST(CellGrid, PrefixSumMatchesSerialSum) {
    const Points p = random_points(5000, -20.0f, 25.0f, 5);
    CellGrid g;
    g.sparse_cells_per_atom = 1e9f; // the dense layout, whose stages this test reads
    grid_assign_cells(g, p.x.data(), p.y.data(), p.z.data(), p.size(), 2.0f,
                      default_max_cells(p.size()), 2);
    std::vector<uint32_t> counts(size_t(g.cell_count()), 0);
    for (uint32_t c : g.input_cell) ++counts[c];
    grid_count(g, 2); // count of cell c at cell_start[c + 2]
    for (size_t c = 0; c < counts.size(); ++c) ASSERT_EQ(g.cell_start[c + 2], counts[c]);
    grid_prefix_sum(g, 2); // start of cell c at cell_start[c + 1] until the scatter
    uint32_t run = 0;
    for (size_t c = 0; c < counts.size(); ++c) {
        ASSERT_EQ(g.cell_start[c + 1], run);
        run += counts[c];
    }
    ASSERT_EQ(g.cell_start[counts.size() + 1], uint32_t(p.size()));
    // The scatter uses the starts as cursors; afterwards start of cell c is at cell_start[c].
    grid_scatter(g, p.x.data(), p.y.data(), p.z.data(), p.body.data(), nullptr, 2);
    run = 0;
    for (size_t c = 0; c < counts.size(); ++c) {
        ASSERT_EQ(g.cell_start[c], run);
        run += counts[c];
    }
    ASSERT_EQ(g.cell_start[counts.size()], uint32_t(p.size()));
}

// Points on a thin spherical shell: a bounding box of mostly empty cells, as a vesicle's.
Points shell_points(size_t n, float radius, float thickness, uint64_t seed) {
    Points p = random_points(n, -1.0f, 1.0f, seed);
    for (size_t i = 0; i < n; ++i) {
        const glm::vec3 v(p.x[i], p.y[i], p.z[i]);
        const float len = glm::length(v);
        const float r = radius + thickness * (float(i % 97) / 96.0f - 0.5f);
        const glm::vec3 w = len > 1e-6f ? v * (r / len) : glm::vec3(r, 0, 0);
        p.x[i] = w.x; p.y[i] = w.y; p.z[i] = w.z;
    }
    return p;
}

// The sparse layout's starts equal the dense layout's for every cell and the sort is the same,
// open and periodic (ghosts), with 1 and 2 threads; and its pairs equal the brute force.
TEST(CellGrid, SparseCellStartsEqualDenseOnes) {
    const Points shell = shell_points(6000, 150.0f, 3.0f, 21);
    const Points box = random_points(3000, -12.0f, 12.0f, 22, 3);
    const float lo[3] = {-12, -12, -12}, len[3] = {24, 24, 24};
    for (int periodic = 0; periodic < 2; ++periodic)
        for (int threads : {1, 2}) {
            const Points& p = periodic ? box : shell;
            CellGrid dense, sparse;
            dense.sparse_cells_per_atom = 1e9f;
            sparse.sparse_cells_per_atom = 0.0f;
            for (CellGrid* g : {&dense, &sparse})
                build_cell_grid(*g, p.x.data(), p.y.data(), p.z.data(), p.body.data(), p.size(), 2.0f,
                                threads, periodic ? lo : nullptr, periodic ? len : nullptr);
            ASSERT_FALSE(dense.sparse);
            ASSERT_TRUE(sparse.sparse);
            ASSERT_EQ(dense.cell_count(), sparse.cell_count());
            for (int64_t c = 0; c <= dense.cell_count() + 1; ++c)
                ASSERT_EQ(sparse.start(c), dense.start(c)) << "cell " << c << " periodic " << periodic;
            ASSERT_EQ(sparse.sorted_atom, dense.sorted_atom);
            ASSERT_EQ(sparse.atom_slot, dense.atom_slot);
            ASSERT_EQ(sparse.body, dense.body);
            ASSERT_EQ(std::memcmp(sparse.x.data(), dense.x.data(), dense.x.size() * sizeof(float)), 0);
            ASSERT_EQ(sparse.image, dense.image);
            if (!periodic) {
                // The shell's box has empty blocks, which store no starts.
                const size_t occupied = sparse.cell_start.size() / CellGrid::block_stride;
                EXPECT_LT(occupied, sparse.blocks.size());
            }
        }
    // The default threshold picks the sparse layout for the shell, the dense one for the box.
    CellGrid g;
    build_cell_grid(g, shell.x.data(), shell.y.data(), shell.z.data(), shell.body.data(), shell.size(), 2.0f, 2);
    EXPECT_TRUE(g.sparse);
    build_cell_grid(g, box.x.data(), box.y.data(), box.z.data(), box.body.data(), box.size(), 2.0f, 2);
    EXPECT_FALSE(g.sparse);
}

TEST(CellGrid, SparseCellStartsFindTheBruteForcePairs) {
    const Points p = shell_points(3000, 30.0f, 4.0f, 23);
    CellGrid g;
    g.sparse_cells_per_atom = 0.0f;
    build_cell_grid(g, p.x.data(), p.y.data(), p.z.data(), p.body.data(), p.size(), 2.0f, 2);
    ASSERT_TRUE(g.sparse);
    PairSet found;
    for (uint32_t s = 0; s < p.size(); ++s)
        for_each_neighbour(g, s, 2.0f, [&](uint32_t j, float, float, float, float) {
            const uint32_t a = g.sorted_atom[s], b = g.sorted_atom[j];
            found.insert({std::min(a, b), std::max(a, b)});
        });
    const PairSet want = brute_pairs(p, 2.0f);
    EXPECT_GT(want.size(), 1000u);
    EXPECT_EQ(found, want);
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
