// Uniform cell grid for the fixed-radius neighbour search (Hoetzlein's FFRNN, thesis 3.1/4.2).
//
// Built from scratch every iteration in four stages: cell of each atom, count per cell,
// exclusive prefix sum, stable counting-sort scatter. The grid always spans the bounding box of
// all atoms plus one empty cell on every side, so the 27-cell scan never needs a bounds test and
// no atom is ever dropped (the thesis ignored atoms outside a fixed grid). Cells are at least
// `min_cell_size`; when the box would need more than `max_cells`, cells grow instead (a search
// over larger cells is still exact, only slower).
//
// Invariant after build: sorted_atom is a permutation of [0, n); atoms of cell c occupy
// [cell_start[c], cell_start[c+1]) in ascending atom index (stable, so the result does not
// depend on the number of threads).
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#if defined(__AVX512F__)
#include <immintrin.h>
#endif

namespace declash {

struct CellGrid {
    float cell_size = 0.0f;             // Å
    float origin[3] = {0, 0, 0};        // Å, min corner of cell (0,0,0) (a padding cell)
    int64_t dims[3] = {0, 0, 0};        // cells per axis, padding included
    std::vector<uint32_t> atom_cell;    // per atom (input order): flat cell index
    std::vector<uint32_t> cell_start;   // per cell + 1: exclusive prefix sum of counts
    std::vector<uint32_t> sorted_atom;  // sorted slot -> input atom index
    std::vector<uint32_t> atom_slot;    // input atom index -> sorted slot
    // Atom data in sorted (cell) order, structure of arrays for the pair scan.
    std::vector<float> x, y, z;
    std::vector<uint32_t> body;         // molecule (or residue) id of each sorted atom
    // Scratch reused between builds (per-cell write cursors).
    std::vector<uint32_t> cursor;

    int64_t cell_count() const { return dims[0] * dims[1] * dims[2]; }
};

// Default upper bound on the number of cells: a few per atom keeps clearing and prefix-summing
// cells from costing more than the atoms themselves.
int64_t default_max_cells(size_t atoms);

// Stage 1: bounding box, cell size and dimensions, and the cell of every atom.
// Throws std::runtime_error on a non-finite coordinate.
void grid_assign_cells(CellGrid& grid, const float* x, const float* y, const float* z, size_t n,
                       float min_cell_size, int64_t max_cells, int threads);
// Stage 2: atoms per cell (into cell_start[c + 1]).
void grid_count(CellGrid& grid, int threads);
// Stage 3: exclusive prefix sum of the counts in place.
void grid_prefix_sum(CellGrid& grid, int threads);
// Stage 4: stable scatter of positions and body ids into cell order.
void grid_scatter(CellGrid& grid, const float* x, const float* y, const float* z,
                  const uint32_t* body, int threads);

// All four stages.
void build_cell_grid(CellGrid& grid, const float* x, const float* y, const float* z,
                     const uint32_t* body, size_t n, float min_cell_size, int threads);

// Calls visit(slot_j, dx, dy, dz, d2) for every sorted atom j != i within `radius` (which must
// not exceed g.cell_size) of sorted atom i (dx = x_i - x_j), scanning the 3x3 x-rows of neighbouring cells as contiguous slot ranges.
// The visiting order is fixed by the grid, so sums over it are deterministic.
template <class Visit>
inline void for_each_neighbour(const CellGrid& g, uint32_t i, float radius, Visit&& visit) {
    const float xi = g.x[i], yi = g.y[i], zi = g.z[i];
    const float r2 = radius * radius;
    const int64_t nx = g.dims[0], nxy = g.dims[0] * g.dims[1];
    const int64_t c = g.atom_cell[g.sorted_atom[i]];
    const uint32_t* start = g.cell_start.data();
#if defined(__AVX512F__)
    // 16 candidates per masked compare; hits are visited in ascending slot order, exactly as
    // the scalar loop below does (same sums, same results).
    const __m512 vx = _mm512_set1_ps(xi), vy = _mm512_set1_ps(yi), vz = _mm512_set1_ps(zi);
    const __m512 vr2 = _mm512_set1_ps(r2);
    alignas(64) float bx[16], by[16], bz[16], bd[16];
#endif
    for (int64_t dz = -1; dz <= 1; ++dz) {
        for (int64_t dy = -1; dy <= 1; ++dy) {
            const int64_t row = c + dy * nx + dz * nxy; // centre cell of this x-row
            const uint32_t begin = start[row - 1], end = start[row + 2];
#if defined(__AVX512F__)
            for (uint32_t j = begin; j < end; j += 16) {
                const uint32_t left = end - j;
                const __mmask16 load = left >= 16 ? __mmask16(0xffff) : __mmask16((1u << left) - 1);
                const __m512 ddx = _mm512_sub_ps(vx, _mm512_maskz_loadu_ps(load, g.x.data() + j));
                const __m512 ddy = _mm512_sub_ps(vy, _mm512_maskz_loadu_ps(load, g.y.data() + j));
                const __m512 ddz = _mm512_sub_ps(vz, _mm512_maskz_loadu_ps(load, g.z.data() + j));
                const __m512 d2 = _mm512_add_ps(
                    _mm512_add_ps(_mm512_mul_ps(ddx, ddx), _mm512_mul_ps(ddy, ddy)),
                    _mm512_mul_ps(ddz, ddz));
                unsigned hit = _mm512_mask_cmp_ps_mask(load, d2, vr2, _CMP_LT_OQ);
                if (!hit) continue;
                _mm512_store_ps(bx, ddx); _mm512_store_ps(by, ddy);
                _mm512_store_ps(bz, ddz); _mm512_store_ps(bd, d2);
                while (hit) {
                    const unsigned k = unsigned(__builtin_ctz(hit));
                    hit &= hit - 1;
                    if (j + k != i) visit(j + k, bx[k], by[k], bz[k], bd[k]);
                }
            }
#else
            for (uint32_t j = begin; j < end; ++j) {
                const float dx = xi - g.x[j], dyv = yi - g.y[j], dzv = zi - g.z[j];
                const float d2 = dx * dx + dyv * dyv + dzv * dzv;
                if (d2 < r2 && j != i) visit(j, dx, dyv, dzv, d2);
            }
#endif
        }
    }
}

} // namespace declash

namespace declash {

// Calls visit(slot_j, d2) for every sorted atom within `radius` (<= cell_size) of an arbitrary
// point, which may lie outside the grid.
template <class Visit>
inline void for_each_atom_near(const CellGrid& g, float px, float py, float pz, float radius,
                               Visit&& visit) {
    const float r2 = radius * radius;
    const float inv = 1.0f / g.cell_size;
    int64_t c[3];
    const float p[3] = {px, py, pz};
    for (int a = 0; a < 3; ++a) {
        const float f = (p[a] - g.origin[a]) * inv;
        // Outside the interior only the nearest interior layer can hold atoms within reach.
        // (NaN takes the first branch, so the integer conversion below is always defined.)
        c[a] = !(f >= 1.0f) ? 1 : f > float(g.dims[a] - 2) ? g.dims[a] - 2 : int64_t(f);
    }
    const int64_t nx = g.dims[0], nxy = g.dims[0] * g.dims[1];
    const int64_t centre = c[0] + c[1] * nx + c[2] * nxy;
    const uint32_t* start = g.cell_start.data();
    for (int64_t dz = -1; dz <= 1; ++dz) {
        for (int64_t dy = -1; dy <= 1; ++dy) {
            const int64_t row = centre + dy * nx + dz * nxy;
            for (uint32_t j = start[row - 1], end = start[row + 2]; j < end; ++j) {
                const float dx = px - g.x[j], dyv = py - g.y[j], dzv = pz - g.z[j];
                const float d2 = dx * dx + dyv * dyv + dzv * dzv;
                if (d2 < r2) visit(j, d2);
            }
        }
    }
}

} // namespace declash
