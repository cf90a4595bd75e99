// Fixed-radius neighbour pairs of a point set (declash.neighbours in Python): every pair i < j
// closer than a radius, optionally leaving out pairs of the same group and taking distances at
// the minimum image of an orthorhombic periodic box. Built on the cell grid (cell_grid.hpp).
//
// Exact in double precision: the grid scans float copies of the points with a slightly larger
// radius, and every candidate is then kept only if its double-precision distance
// sqrt(dx^2 + dy^2 + dz^2) is below the radius, so the pair set is the one a double-precision
// brute force (or scipy's cKDTree) finds. The output is sorted by (i, j) and does not depend on
// the number of threads (nor on the SIMD path).
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <vector>

namespace declash {

struct NeighbourQuery {
    double radius = 0.0;             // Å (any unit): pairs with distance < radius
    const int64_t* groups = nullptr; // optional, one id per point: pairs of equal ids are left out
    const double* box = nullptr;     // optional periodic box, 3 edge lengths (> 2 * radius each):
                                     // distances at the minimum image; points may lie anywhere
    bool distances = false;          // also return the distance of every pair
    int threads = 0;                 // OpenMP threads; 0 = all available
};

struct NeighbourPairs {
    std::vector<int64_t> pairs;   // 2 per pair (i, j), i < j, sorted by i then j
    std::vector<double> distance; // per pair when NeighbourQuery::distances, else empty
    size_t count() const { return pairs.size() / 2; }
};

// points: n rows of x, y, z (row-major, 3 doubles per point). Throws std::invalid_argument for a
// radius that is not a positive finite number, a non-finite coordinate, a box edge that is not
// finite or not more than twice the radius, or more points than 32-bit indices hold.
NeighbourPairs find_neighbour_pairs(const double* points, size_t n, const NeighbourQuery& query);

// Where find_neighbour_pairs_into writes the pairs: 2 * count int64 (i, j, i, j, ...) and, when
// NeighbourQuery::distances, count doubles (else distance may be null).
struct PairArrays {
    int64_t* pairs = nullptr;
    double* distance = nullptr;
};
// Called once per search, on the calling thread and outside any parallel region, as soon as the
// number of pairs is known (0 included); the arrays need not be initialised.
using PairAllocator = std::function<PairArrays(size_t count)>;

// find_neighbour_pairs into memory the caller allocates (the Python module: the NumPy arrays
// themselves, so the output is written once and never copied). Returns the number of pairs.
size_t find_neighbour_pairs_into(const double* points, size_t n, const NeighbourQuery& query,
                                 const PairAllocator& allocate);

// The calling thread's scratch (grid, float copies, pair keys), which the searches keep between
// calls, given back: for a one-off search over millions of points (the bilayer's water tiling)
// whose scratch would otherwise stay for the rest of the run.
void release_neighbour_workspace();

} // namespace declash
