// Cell grid for the fixed-radius neighbour search (Hoetzlein's FFRNN, thesis 3.1/4.2).
//
// Cells are `cell_size` long in x and twice that across in y and z. A search of radius
// r <= cell_size then needs 2 x 2 rows of 3 cells instead of the thesis's 3 x 3 x 3 cells: in y
// (and z) the neighbours lie in the atom's cell and in the one on the side of the half the atom
// sits in. The rows hold about as many candidates as the 27 cubes, but there are 4 of them, not
// 9, and each is one contiguous slot range; the grid has 4 times fewer cells.
//
// Built every iteration in four stages: cell of each input atom, count per cell, exclusive prefix
// sum, stable counting-sort scatter. The grid always spans the bounding box of all atoms plus one
// empty cell on every side, so the row scan never needs a bounds test and no atom is ever
// dropped (the thesis ignored atoms outside a fixed grid). Cells are at least `min_cell_size`;
// when the box would need more than `max_cells`, cells grow instead (a search over larger cells
// is still exact, only slower).
//
// Cell starts, dense or sparse (CellGrid::start): a grid over a hollow scene (a vesicle's shell;
// up to 16 cells per atom) is nearly all empty cells, and one 4-byte start per cell was 8.5 of
// the 400 nm vesicle's 23.7 GB. Above sparse_cells_per_atom the flat cell indices are cut into
// blocks of 32 and only the blocks with atoms store their cells' starts; an empty block stores
// one start. Slots stay in flat cell order, so a row of 3 cells is still one contiguous range
// and every search, sort and result is the same in both layouts (tests/test_cell_grid.cpp,
// tests/test_active_set.cpp); a lookup costs one more load in the sparse layout.
//
// The input may come in any order; the solver feeds the previous iteration's cell order, so the
// scatter reads and writes nearly sequentially (most atoms stay in their cell).
// Invariant after build: sorted_atom is a permutation of the input atom ids; atoms of cell c
// occupy slots [start(c), start(c+1)) in input order (stable, so the result does not
// depend on the number of threads).
//
// Periodic boxes (grid_set_periodic_box): the interior cells tile the box exactly (per axis
// n = floor(L / edge) cells of edge L / n, at least the edge above), every atom is stored at its
// image inside [lo, hi) (its real position is never changed; `image` says how many box lengths
// were added), and the padding layers hold image copies ("ghosts") of the atoms of the opposite
// interior layer, faces, edges and corners (grid_add_images). A ghost is an ordinary slot with
// the real atom's body id, sorted_atom = the real atom (so per-atom lookups by slot find it) and
// its own image counts; atom_slot points at the real slot only. The row scan is therefore the
// same code with and without a box, and sees each image as a candidate with the minimum-image
// dx. Chosen over wrapping cell indices inside the scan: that would break the 3 contiguous cells
// of a row into up to 2 ranges, add a shift per range and slow the open-space kernel; ghosts
// cost memory only in periodic scenes (the layers next to the faces, about 2 / n of the atoms
// per axis). Every edge must be at least twice the search radius, so at most one image of an
// atom lies within reach. An axis shorter than 2 x (1 + 1e-5) x the radius gets one cell across
// whose two padding layers both hold its ghosts (shifted by -L and +L); there the half-cell
// test has less than the usual 1e-5 margin against rounding. Slots: real atoms and ghosts interleave, so slot_count() may exceed
// the atom count; is_ghost(slot) tells them apart.
//
// The row scan has one kernel per SIMD path (scalar, AVX2, AVX-512; grid_rows below), chosen once
// per pass at run time (simd.hpp, DECLASH_SIMD). Invariant: every path visits the same hits in
// the same order with the same float d2 and dx, so results never depend on the path. The AVX
// kernels carry GCC target attributes; rejected: per-path translation units with per-file -m
// flags, whose copies of shared inline functions (CellGrid's, glm's, std's) the linker may keep
// from the AVX unit and then run on a CPU without AVX (ODR).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

#if defined(__x86_64__)
#include <immintrin.h>
#endif

#include "declash/engine/simd.hpp"

namespace declash {

struct CellGrid {
    float cell_size = 0.0f;             // Å, cell length in x (the largest search radius)
    float cell_size_yz = 0.0f;          // Å, cell width in y and z (2 * cell_size * (1 + 1e-5))
    float origin[3] = {0, 0, 0};        // Å, min corner of cell (0,0,0) (a padding cell)
    int64_t dims[3] = {0, 0, 0};        // cells per axis, padding included
    double inverse_cell[3] = {0, 0, 0}; // 1 / cell edge per axis
    std::vector<uint32_t> input_cell;   // per input element: flat cell index
    // Where each cell's slots begin: start(c), for c in [0, cell_count() + 1] (start(c + 1) is
    // the end of cell c). Two layouts with the same starts, chosen by grid_count:
    //   dense: cell_start[c] for every cell (cell_count() + 2 entries; one entry more than the
    //     cells so that the scatter can use the array as its own write cursor);
    //   sparse (more than sparse_cells_per_atom cells per input element: a hollow scene such as
    //     a vesicle's shell, whose bounding box is nearly all empty cells): the flat cell indices
    //     in blocks of cells_per_block; a block holds its first slot, and only a block with
    //     atoms has its cells' starts, cell_start[block_stride * ordinal + (c % cells_per_block)]
    //     (the two spare entries per block play the dense layout's cursor role). At 16 cells per
    //     atom that is 0.25 B per cell plus the occupied blocks, against 4 B per cell.
    static constexpr int64_t cells_per_block = 32;
    static constexpr size_t block_stride = size_t(cells_per_block) + 2;
    static constexpr uint32_t empty_block = 0xffffffffu;
    struct CellBlock {
        uint32_t first_slot = 0;         // start of the block's first cell
        uint32_t ordinal = empty_block;  // rank among the blocks with atoms; empty_block: none
    };
    float sparse_cells_per_atom = 4.0f; // the layout's threshold (SolverSettings); 0: sparse always
    bool sparse = false;
    std::vector<uint32_t> cell_start;
    std::vector<CellBlock> blocks;      // sparse: per block of cells_per_block cells
    uint32_t start(int64_t c) const {
        if (!sparse) return cell_start[size_t(c)];
        const CellBlock b = blocks[size_t(c) / size_t(cells_per_block)];
        return b.ordinal == empty_block
                   ? b.first_slot
                   : cell_start[block_stride * b.ordinal + size_t(c) % size_t(cells_per_block)];
    }
    std::vector<uint32_t> sorted_atom;  // slot -> atom id (a ghost slot: the atom it is an image of)
    std::vector<uint32_t> atom_slot;    // atom id -> slot (its real slot, never a ghost)
    // Atom data in sorted (cell) order, structure of arrays for the pair scan.
    std::vector<float> x, y, z;
    std::vector<uint32_t> body;         // molecule (or residue) id of each sorted atom
    size_t atoms = 0;                   // real atoms (input elements before the ghosts)

    // Periodic box (grid_set_periodic_box; periodic == false: open space, nothing below is used).
    bool periodic = false;
    double box_lo[3] = {0, 0, 0};          // Å
    double box_length[3] = {0, 0, 0};      // Å, L per axis
    double inverse_length[3] = {0, 0, 0};  // 1 / L
    // Per slot, 3 entries (x, y, z): slot position = real atom position + image * L.
    std::vector<int32_t> image;
    // Ghost input elements written by grid_add_images (input elements atoms.. of the sort).
    std::vector<float> ghost_x, ghost_y, ghost_z;
    std::vector<uint32_t> ghost_body, ghost_atom;
    std::vector<int32_t> ghost_image; // 3 per ghost
    // Non-orthogonal cell (grid_set_periodic_cell): the lattice rows a, b, c (Å, lower-triangular
    // and reduced, unit_cell.hpp); box_lo / box_length are then the brick [lo, lo + (a_x, b_y,
    // c_z)), an orthorhombic fundamental domain of the lattice that the cells tile. Slot position
    // = real position + h^T image (image: integer lattice coordinates), and the padding holds
    // every image of a real atom that falls in it (any of the lattice shifts, not only the
    // opposite layer's).
    bool triclinic = false;
    double cell_h[3][3] = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}};

    int64_t cell_count() const { return dims[0] * dims[1] * dims[2]; }
    size_t slot_count() const { return sorted_atom.size(); }
    // A ghost slot holds an image copy of an atom whose real slot is atom_slot[sorted_atom[s]].
    bool is_ghost(uint32_t slot) const { return atom_slot[sorted_atom[slot]] != slot; }
    // Periodic: the number of box lengths to add to p (axis a) to bring it into [lo, hi).
    int32_t wrap_count(float p, int a) const {
        const double k = -std::floor((double(p) - box_lo[a]) * inverse_length[a]);
        if (!(k > -2147483647.0)) return k != k ? 0 : -2147483647; // NaN: 0
        return k > 2147483647.0 ? 2147483647 : int32_t(k);
    }
    // Periodic: p + image * L (the one formula for stored real and ghost positions).
    float image_position(float p, int32_t k, int a) const {
        return float(double(p) + double(k) * box_length[a]);
    }
    // Periodic: the lattice counts that bring p into the box (triclinic: into the brick, c
    // first, then b, then a; orthorhombic: wrap_count per axis).
    void wrap_counts(float px, float py, float pz, int32_t k[3]) const {
        if (!triclinic) {
            k[0] = wrap_count(px, 0); k[1] = wrap_count(py, 1); k[2] = wrap_count(pz, 2);
            return;
        }
        const double z = double(pz) - box_lo[2];
        k[2] = clamp_count(-std::floor(z * inverse_length[2]));
        const double y = double(py) - box_lo[1] + double(k[2]) * cell_h[2][1];
        k[1] = clamp_count(-std::floor(y * inverse_length[1]));
        const double x = double(px) - box_lo[0] + double(k[2]) * cell_h[2][0] + double(k[1]) * cell_h[1][0];
        k[0] = clamp_count(-std::floor(x * inverse_length[0]));
    }
    static int32_t clamp_count(double k) {
        if (!(k > -2147483647.0)) return k != k ? 0 : -2147483647; // NaN: 0
        return k > 2147483647.0 ? 2147483647 : int32_t(k);
    }
    // Periodic: p + h^T k (the one formula for stored real and ghost positions; orthorhombic:
    // image_position per axis).
    void image_point(const float p[3], const int32_t k[3], float out[3]) const {
        if (!triclinic) {
            for (int a = 0; a < 3; ++a) out[a] = image_position(p[a], k[a], a);
            return;
        }
        for (int a = 0; a < 3; ++a)
            out[a] = float(double(p[a]) + (double(k[0]) * cell_h[0][a] + double(k[1]) * cell_h[1][a] +
                                           double(k[2]) * cell_h[2][a]));
    }
    // Triclinic: the vector h^T dk (Å) between two images dk lattice steps apart.
    void image_shift(const int32_t dk[3], float out[3]) const {
        for (int a = 0; a < 3; ++a)
            out[a] = float(double(dk[0]) * cell_h[0][a] + double(dk[1]) * cell_h[1][a] +
                           double(dk[2]) * cell_h[2][a]);
    }
    // Periodic: the image of a point inside the box.
    void wrap(float& px, float& py, float& pz) const {
        if (triclinic) {
            int32_t k[3];
            wrap_counts(px, py, pz, k);
            const float p[3] = {px, py, pz};
            float w[3];
            image_point(p, k, w);
            px = w[0]; py = w[1]; pz = w[2];
            return;
        }
        px = image_position(px, wrap_count(px, 0), 0);
        py = image_position(py, wrap_count(py, 1), 1);
        pz = image_position(pz, wrap_count(pz, 2), 2);
    }
    // The cell of a point anywhere in space: its own cell in open space, its image's in a box.
    uint32_t any_cell_of(float px, float py, float pz) const {
        if (periodic) wrap(px, py, pz);
        return cell_of(px, py, pz);
    }
    // Flat cell of a point inside the grid's box, clamped to the interior (the one formula used
    // when assigning atoms and when finding an atom's cell again from its position).
    uint32_t cell_of(float px, float py, float pz) const {
        int64_t c[3];
        const float p[3] = {px, py, pz};
        for (int a = 0; a < 3; ++a) c[a] = axis_cell((double(p[a]) - origin[a]) * inverse_cell[a], a);
        return uint32_t(c[0] + c[1] * dims[0] + c[2] * dims[0] * dims[1]);
    }
    // Interior cell index along an axis for a position in cell units (NaN -> 1).
    int64_t axis_cell(double f, int axis) const {
        return !(f >= 1.0) ? 1 : f >= double(dims[axis] - 2) ? dims[axis] - 2 : int64_t(f);
    }
};

// Default upper bound on the number of cells: a few per atom keeps clearing and prefix-summing
// cells from costing more than the atoms themselves.
int64_t default_max_cells(size_t atoms);

// Cell size, dimensions and origin for atoms that all lie in the box [lo, hi] (Å), n atoms.
// Throws std::runtime_error for a non-finite or empty box, std::invalid_argument for bad sizes.
void grid_set_box(CellGrid& grid, const float lo[3], const float hi[3], size_t n,
                  float min_cell_size, int64_t max_cells);

// A periodic box [lo, lo + length) (Å): interior cells tile it exactly, x edges at least
// min_cell_size, y and z edges at least twice that (a single cell across an axis shorter than
// that); cells grow while more than max_cells would be needed. Throws std::invalid_argument when
// an edge is below 2 * min_cell_size or not finite. Sets periodic = true; cell_size is then the
// largest search radius the tiling allows.
void grid_set_periodic_box(CellGrid& grid, const float lo[3], const float length[3], size_t n,
                           float min_cell_size, int64_t max_cells);

// A non-orthogonal periodic cell with origin lo and lattice rows h (Å; lower-triangular and
// reduced, unit_cell.hpp): the cells tile the brick [lo, lo + (h[0][0], h[1][1], h[2][2])) as
// grid_set_periodic_box tiles a box, and triclinic = true. The caller must make sure the search
// radius is at most half the cell's smallest perpendicular width (then at most one image of an
// atom is in reach, and every brick edge, being at least that width, passes the box's test).
void grid_set_periodic_cell(CellGrid& grid, const float lo[3], const double h[3][3], size_t n,
                            float min_cell_size, int64_t max_cells);

// Stage 1: bounding box, cell size and dimensions, and the cell of every input atom.
// Throws std::runtime_error on a non-finite coordinate.
void grid_assign_cells(CellGrid& grid, const float* x, const float* y, const float* z, size_t n,
                       float min_cell_size, int64_t max_cells, int threads);
// Stage 1 in a periodic box (lo, length as for grid_set_periodic_box): the cell of every atom's
// image inside the box.
void grid_assign_cells_periodic(CellGrid& grid, const float* x, const float* y, const float* z,
                                size_t n, const float lo[3], const float length[3],
                                float min_cell_size, int64_t max_cells, int threads);
// Stage 1b, periodic boxes only (a no-op otherwise): appends to input_cell one ghost element per
// image of an input atom that lies in a padding cell (in input order, then by image), filling
// the ghost_* arrays. input_atom as for grid_scatter. input_cell must hold exactly the n real
// elements (their cells from any_cell_of).
void grid_add_images(CellGrid& grid, const float* x, const float* y, const float* z,
                     const uint32_t* body, const uint32_t* input_atom, int threads);
// Stage 2: the layout of the cell starts (dense or sparse, CellGrid::start) and the atoms per
// cell (dense: the count of cell c in cell_start[c + 2]).
void grid_count(CellGrid& grid, int threads);
// Stage 3: exclusive prefix sum of the counts in place.
void grid_prefix_sum(CellGrid& grid, int threads);
// Stage 4: stable scatter of positions and body ids into cell order. input_atom[i] is the atom
// id of input element i (null: i itself); ids must be a permutation of [0, n).
void grid_scatter(CellGrid& grid, const float* x, const float* y, const float* z,
                  const uint32_t* body, const uint32_t* input_atom, int threads);

// Takes atom `atom` out of the searches of a built grid without rebuilding it: its real slot,
// and in a periodic grid its ghost slots, get NaN coordinates, which no distance test accepts
// (the slots stay, so cell ranges and the other atoms' slots are unchanged). The active-set
// iterations use it for the resting grid's entries of a molecule that starts to move
// (solver.cpp). O(atoms of the cells that hold the atom's images).
void grid_remove_atom(CellGrid& grid, uint32_t atom);

// All four stages, the input's atom ids being 0..n-1. With box_lo and box_length (both or
// neither): the periodic grid of that box, ghosts included.
// With cell_h too (rows a, b, c, as for grid_set_periodic_cell; box_length is then ignored):
// the grid of that non-orthogonal cell.
void build_cell_grid(CellGrid& grid, const float* x, const float* y, const float* z,
                     const uint32_t* body, size_t n, float min_cell_size, int threads,
                     const float* box_lo = nullptr, const float* box_length = nullptr,
                     const double (*cell_h)[3] = nullptr);

namespace grid_rows {

// The 2 x 2 x-rows of 3 cells around a point, as 4 contiguous slot ranges [begin, end).
struct RowRanges {
    uint32_t begin[4], end[4];
};

// Whether coordinate p (axis a) lies in the upper half of cell index c along that axis: the test
// that picks rows_around's neighbouring rows (and the half shell of neighbours.cpp).
inline bool in_upper_half(const CellGrid& g, float p, int a, int64_t c) {
    return (double(p) - g.origin[a]) * g.inverse_cell[a] - double(c) >= 0.5;
}

// The point's cell, and in y and z the neighbouring cell on the side of its half (outside the
// grid: the side toward the point, whose neighbour is the empty padding). Shared by every path.
inline RowRanges rows_around(const CellGrid& g, float px, float py, float pz) {
    const int64_t nx = g.dims[0], nxy = g.dims[0] * g.dims[1];
    const double fx = (double(px) - g.origin[0]) * g.inverse_cell[0];
    const double fy = (double(py) - g.origin[1]) * g.inverse_cell[1];
    const double fz = (double(pz) - g.origin[2]) * g.inverse_cell[2];
    const int64_t cx = g.axis_cell(fx, 0), cy = g.axis_cell(fy, 1), cz = g.axis_cell(fz, 2);
    const int64_t y0 = in_upper_half(g, py, 1, cy) ? cy : cy - 1;
    const int64_t z0 = in_upper_half(g, pz, 2, cz) ? cz : cz - 1;
    const int64_t cell = cx + y0 * nx + z0 * nxy;
    RowRanges r;
    for (int64_t dz = 0; dz <= 1; ++dz)
        for (int64_t dy = 0; dy <= 1; ++dy) {
            const int64_t row = cell + dy * nx + dz * nxy; // centre cell of this x-row
            r.begin[2 * dz + dy] = g.start(row - 1);
            r.end[2 * dz + dy] = g.start(row + 2);
        }
    return r;
}

// The point, the squared radius and the skipped body of one scan, and the grid's arrays.
struct RowQuery {
    float px, py, pz, r2;
    uint32_t skip_body;
    const float* __restrict x;
    const float* __restrict y;
    const float* __restrict z;
    const uint32_t* __restrict body;
};

inline RowQuery row_query(const CellGrid& g, float px, float py, float pz, float r2, uint32_t skip) {
    return {px, py, pz, r2, skip, g.x.data(), g.y.data(), g.z.data(), g.body.data()};
}

// Every path computes dx = p - x_j per axis, then d2 = (dx*dx + dy*dy) + dz*dz with separate
// multiplies and adds (no FMA: the build has -ffp-contract=off, and the intrinsics are separate
// mul/add), and keeps d2 < r2 of another body, visiting hits in ascending slot order. So the
// paths visit the same hits with the same bits, in the same order.
template <class Visit>
inline void scan_rows_scalar(const RowRanges& rows, const RowQuery& q, Visit& visit) {
    for (int r = 0; r < 4; ++r)
        for (uint32_t j = rows.begin[r]; j < rows.end[r]; ++j) {
            const float dx = q.px - q.x[j], dy = q.py - q.y[j], dz = q.pz - q.z[j];
            const float d2 = (dx * dx + dy * dy) + dz * dz;
            if (d2 < q.r2 && q.body[j] != q.skip_body) visit(j, dx, dy, dz, d2);
        }
}

#if defined(__x86_64__)
// One vector's per-lane differences and squared distances, stored for the visits.
template <int Lanes>
struct alignas(4 * Lanes) LaneValues {
    float dx[Lanes], dy[Lanes], dz[Lanes], d2[Lanes];
};

// Visits the hits of one vector compare in ascending lane order: lane k is slot j + k.
template <int Lanes, class Visit>
inline void visit_lane_hits(unsigned hit, uint32_t j, const LaneValues<Lanes>& lanes, Visit& visit) {
    while (hit) {
        const unsigned k = unsigned(__builtin_ctz(hit));
        hit &= hit - 1;
        visit(j + k, lanes.dx[k], lanes.dy[k], lanes.dz[k], lanes.d2[k]);
    }
}

// 8 candidates per compare (AVX2): lanes past the row's end and of the skipped body are masked
// out of the loads and the compare.
template <class Visit>
__attribute__((target("avx2"))) inline void scan_rows_avx2(const RowRanges& rows,
                                                            const RowQuery& q, Visit& visit) {
    const __m256 vx = _mm256_set1_ps(q.px), vy = _mm256_set1_ps(q.py), vz = _mm256_set1_ps(q.pz);
    const __m256 vr2 = _mm256_set1_ps(q.r2);
    const __m256i vskip = _mm256_set1_epi32(int(q.skip_body));
    const __m256i lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
    for (int r = 0; r < 4; ++r) {
        const uint32_t end = rows.end[r];
        for (uint32_t j = rows.begin[r];; j += 8) {
            const uint32_t left = end - j;
            const __m256i load = _mm256_cmpgt_epi32(_mm256_set1_epi32(int(left < 8 ? left : 8)), lane);
            const __m256i b = _mm256_maskload_epi32(reinterpret_cast<const int*>(q.body + j), load);
            const __m256i other = _mm256_andnot_si256(_mm256_cmpeq_epi32(b, vskip), load);
            const __m256 ddx = _mm256_sub_ps(vx, _mm256_maskload_ps(q.x + j, other));
            const __m256 ddy = _mm256_sub_ps(vy, _mm256_maskload_ps(q.y + j, other));
            const __m256 ddz = _mm256_sub_ps(vz, _mm256_maskload_ps(q.z + j, other));
            const __m256 d2 = _mm256_add_ps(
                _mm256_add_ps(_mm256_mul_ps(ddx, ddx), _mm256_mul_ps(ddy, ddy)),
                _mm256_mul_ps(ddz, ddz));
            unsigned hit = unsigned(_mm256_movemask_ps(
                _mm256_and_ps(_mm256_cmp_ps(d2, vr2, _CMP_LT_OQ), _mm256_castsi256_ps(other))));
            if (hit) [[unlikely]] {
                LaneValues<8> lanes;
                _mm256_store_ps(lanes.dx, ddx); _mm256_store_ps(lanes.dy, ddy);
                _mm256_store_ps(lanes.dz, ddz); _mm256_store_ps(lanes.d2, d2);
                visit_lane_hits(hit, j, lanes, visit);
            }
            if (left <= 8) break;
        }
    }
}

// The point of an AVX-512 scan, broadcast, and one chunk of up to 16 candidates from slot j (of
// `left` still in the row): the differences, the squared distances and the mask of the hits
// (d2 < r2, another body, within the row). Shared by the visiting scan and the trials' sum.
struct Scan16 {
    __m512 px, py, pz, r2;
    __m512i skip;
};
struct Chunk16 {
    __m512 dx, dy, dz, d2;
    __mmask16 hit;
};
__attribute__((target("avx512f,bmi2"))) inline Scan16 scan16(const RowQuery& q) {
    return {_mm512_set1_ps(q.px), _mm512_set1_ps(q.py), _mm512_set1_ps(q.pz), _mm512_set1_ps(q.r2),
            _mm512_set1_epi32(int(q.skip_body))};
}
__attribute__((target("avx512f,bmi2"))) inline Chunk16 chunk16(const Scan16& v, const RowQuery& q,
                                                               uint32_t j, uint32_t left) {
    const __mmask16 load = __mmask16(_bzhi_u32(0xffffu, left < 16 ? left : 16));
    const __mmask16 other = _mm512_mask_cmpneq_epi32_mask(load, _mm512_maskz_loadu_epi32(load, q.body + j), v.skip);
    Chunk16 c;
    c.dx = _mm512_sub_ps(v.px, _mm512_maskz_loadu_ps(other, q.x + j));
    c.dy = _mm512_sub_ps(v.py, _mm512_maskz_loadu_ps(other, q.y + j));
    c.dz = _mm512_sub_ps(v.pz, _mm512_maskz_loadu_ps(other, q.z + j));
    c.d2 = _mm512_add_ps(_mm512_add_ps(_mm512_mul_ps(c.dx, c.dx), _mm512_mul_ps(c.dy, c.dy)),
                         _mm512_mul_ps(c.dz, c.dz));
    c.hit = _mm512_mask_cmp_ps_mask(other, c.d2, v.r2, _CMP_LT_OQ);
    return c;
}

// 16 candidates per masked compare (AVX-512F). Branch-free for the usual row of at most 16
// atoms (an empty row gives an empty mask): the only data-dependent branch is on a hit, which
// is rare once the atoms of the own molecule are masked out. Longer rows (large cells) loop.
template <class Visit>
__attribute__((target("avx512f,bmi2"))) inline void scan_rows_avx512(const RowRanges& rows,
                                                                      const RowQuery& q,
                                                                      Visit& visit) {
    const Scan16 v = scan16(q);
    for (int r = 0; r < 4; ++r) {
        const uint32_t end = rows.end[r];
        for (uint32_t j = rows.begin[r];; j += 16) {
            const uint32_t left = end - j;
            const Chunk16 c = chunk16(v, q, j, left);
            if (c.hit) [[unlikely]] {
                LaneValues<16> lanes;
                _mm512_store_ps(lanes.dx, c.dx); _mm512_store_ps(lanes.dy, c.dy);
                _mm512_store_ps(lanes.dz, c.dz); _mm512_store_ps(lanes.d2, c.d2);
                visit_lane_hits(unsigned(c.hit), j, lanes, visit);
            }
            if (left <= 16) break;
        }
    }
}

// The pose trials' sum (uniform contact distance c, r2 = c * c): the fixed-point squared gaps
// int64(gap * gap * 2^32), gap = c - sqrt(d2), of the hits of a scan, summed in the vector
// registers, with no branch per hit. Each lane rounds exactly as the scalar formula does (IEEE
// sqrt, mul, sub; the scaling by 2^32 is exact), and the sum is of integers, so it equals the
// scalar path's sum of the same hits bit for bit (tests/test_simd.cpp).
__attribute__((target("avx512f,avx512dq,bmi2"))) inline int64_t overlap_rows_avx512(const RowRanges& rows,
                                                                                    const RowQuery& q,
                                                                                    float c) {
    const Scan16 v = scan16(q);
    const __m512 vc = _mm512_set1_ps(c), vscale = _mm512_set1_ps(0x1p32f);
    __m512i sum = _mm512_setzero_si512();
    for (int r = 0; r < 4; ++r) {
        const uint32_t end = rows.end[r];
        for (uint32_t j = rows.begin[r];; j += 16) {
            const uint32_t left = end - j;
            const Chunk16 ch = chunk16(v, q, j, left);
            const __mmask16 hit = ch.hit;
            const __m512 gap = _mm512_sub_ps(vc, _mm512_sqrt_ps(ch.d2));
            const __m512 term = _mm512_mul_ps(_mm512_mul_ps(gap, gap), vscale);
            sum = _mm512_add_epi64(sum, _mm512_maskz_cvttps_epi64(__mmask8(hit), _mm512_castps512_ps256(term)));
            sum = _mm512_add_epi64(sum, _mm512_maskz_cvttps_epi64(__mmask8(hit >> 8),
                                                                  _mm256_castpd_ps(_mm512_extractf64x4_pd(_mm512_castps_pd(term), 1))));
            if (left <= 16) break;
        }
    }
    return _mm512_reduce_add_epi64(sum);
}
#endif

} // namespace grid_rows

// Calls visit(slot_j, dx, dy, dz, d2) for every sorted atom j within sqrt(r2) of the point p
// (dx = px - x_j) whose body id is not `skip_body` (UINT32_MAX: none), scanning 2 x 2 x-rows of
// 3 cells as contiguous slot ranges, with the kernel of SIMD path P (simd.hpp; the caller's
// pass chose it once, and the CPU must support it). sqrt(r2) must not exceed g.cell_size; p may
// lie outside the grid (only the nearest interior layer can then hold atoms within reach). Hits
// are visited in ascending slot order, so sums over them are deterministic, and every path
// visits the same hits with the same bits. Atoms of the skipped body are masked out inside the
// vector compare: in a molecule most atoms within reach are bonded neighbours, so most rows then
// have no hit at all.
template <SimdPath P, class Visit>
inline void for_each_in_rows(SimdTag<P>, const CellGrid& g, float px, float py, float pz,
                             float r2, uint32_t skip_body, Visit&& visit) {
    const grid_rows::RowRanges rows = grid_rows::rows_around(g, px, py, pz);
    const grid_rows::RowQuery q = grid_rows::row_query(g, px, py, pz, r2, skip_body);
#if defined(__x86_64__)
    if constexpr (P == SimdPath::avx512) {
        grid_rows::scan_rows_avx512(rows, q, visit);
        return;
    } else if constexpr (P == SimdPath::avx2) {
        grid_rows::scan_rows_avx2(rows, q, visit);
        return;
    }
#endif
    grid_rows::scan_rows_scalar(rows, q, visit);
}

// The scalar path, for cold callers (tests, one-off searches): the same hits as every path.
template <class Visit>
inline void for_each_in_rows(const CellGrid& g, float px, float py, float pz, float r2,
                             uint32_t skip_body, Visit&& visit) {
    for_each_in_rows(SimdTag<SimdPath::scalar>{}, g, px, py, pz, r2, skip_body, visit);
}

// Calls visit(slot_j, dx, dy, dz, d2) for every sorted atom j of another body than sorted atom i
// within `radius` (which must not exceed g.cell_size) of atom i (dx = x_i - x_j).
// Tag: the kernel of path P; without: the scalar path.
template <SimdPath P, class Visit>
inline void for_each_neighbour(SimdTag<P> tag, const CellGrid& g, uint32_t i, float radius,
                               Visit&& visit) {
    for_each_in_rows(tag, g, g.x[i], g.y[i], g.z[i], radius * radius, g.body[i], visit);
}
template <class Visit>
inline void for_each_neighbour(const CellGrid& g, uint32_t i, float radius, Visit&& visit) {
    for_each_neighbour(SimdTag<SimdPath::scalar>{}, g, i, radius, visit);
}

// Calls visit(slot_j, dx, dy, dz, d2) for every sorted atom of a body other than skip_body
// (UINT32_MAX: none) within `radius` (<= cell_size) of an arbitrary point, which may lie outside
// the grid (only the nearest interior layer can then hold atoms within reach; NaN ends up in a
// valid cell too). In a periodic grid the point is first moved to its image in the box, so dx
// is the minimum-image difference (and slot_j may be a ghost: sorted_atom[slot_j] is the atom).
// Tag: the kernel of path P; without: the scalar path.
template <SimdPath P, class Visit>
inline void for_each_atom_near(SimdTag<P> tag, const CellGrid& g, float px, float py, float pz,
                               float radius, uint32_t skip_body, Visit&& visit) {
    if (g.periodic) g.wrap(px, py, pz);
    for_each_in_rows(tag, g, px, py, pz, radius * radius, skip_body, visit);
}
template <class Visit>
inline void for_each_atom_near(const CellGrid& g, float px, float py, float pz, float radius,
                               uint32_t skip_body, Visit&& visit) {
    for_each_atom_near(SimdTag<SimdPath::scalar>{}, g, px, py, pz, radius, skip_body, visit);
}

// The sum over the atoms of bodies other than skip_body within c (<= g.cell_size) of a point
// (placed as for_each_atom_near places it) of int64(gap * gap * 2^32), gap = c - distance: the
// pose trials' overlap with one contact distance for every pair. Every path gives the same
// integer: AVX-512 sums in vector registers, the others visit the hits.
template <SimdPath P>
inline int64_t overlap_near(SimdTag<P> tag, const CellGrid& g, float px, float py, float pz,
                            float c, uint32_t skip_body) {
    if (g.periodic) g.wrap(px, py, pz);
#if defined(__x86_64__)
    if constexpr (P == SimdPath::avx512) {
        return grid_rows::overlap_rows_avx512(grid_rows::rows_around(g, px, py, pz),
                                              grid_rows::row_query(g, px, py, pz, c * c, skip_body), c);
    }
#endif
    int64_t sum = 0;
    for_each_in_rows(tag, g, px, py, pz, c * c, skip_body, [&](uint32_t, float, float, float, float d2) {
        const float gap = c - std::sqrt(d2);
        sum += int64_t(gap * gap * 0x1p32f);
    });
    return sum;
}

} // namespace declash
