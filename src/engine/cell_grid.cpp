// Cell grid build: the four preprocessing stages of thesis Table 5.2 on the CPU.
//
// Hot path: called every iteration on every atom. Counting and scattering are split by cell
// range, not by atom range: thread t owns cells [lo_t, hi_t) and scans all atoms, touching only
// its own cells. That needs no atomics and no per-thread histograms (which would cost threads x
// cells of memory on a hollow vesicle whose bounding box is mostly empty cells), and the scatter
// stays stable for any thread count.
// Rejected: atomics (order within a cell would depend on timing, so the float sums of the pair
// pass would too). The count array doubles as the scatter's write cursor (no copy of it): after
// the scatter each cursor has advanced to the start of the next cell, which is exactly the
// start array shifted by one.
// Periodic boxes (cell_grid.hpp): the scatter wraps each real atom into the box as it writes it
// and then writes the ghosts grid_add_images appended to the input (each thread still only its
// own cells, so ghosts of a cell keep their input order too); the open-space loop is unchanged.
#include "declash/engine/cell_grid.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include <omp.h>

namespace declash {

int64_t default_max_cells(size_t atoms) { return std::max<int64_t>(4096, int64_t(atoms) * 16); }

namespace {
// Flat cell indices and slot counts are 32-bit.
constexpr int64_t cell_index_limit = int64_t(std::numeric_limits<uint32_t>::max()) - 64; // (whole sparse blocks)
} // namespace

void grid_set_box(CellGrid& g, const float lo[3], const float hi[3], size_t n, float min_cell_size,
                  int64_t max_cells) {
    if (!(min_cell_size > 0.0f) || !std::isfinite(min_cell_size))
        throw std::invalid_argument("cell size must be a positive number of Å");
    if (n >= size_t(std::numeric_limits<uint32_t>::max()) - 64) // headroom for 16-wide loops
        throw std::invalid_argument("too many atoms for 32-bit indices");
    if (max_cells < 27) throw std::invalid_argument("a cell grid needs room for at least 27 cells");
    for (int a = 0; a < 3; ++a)
        if (!std::isfinite(lo[a]) || !std::isfinite(hi[a]) || !(lo[a] <= hi[a]))
            throw std::runtime_error("an atom has a non-finite coordinate (NaN or inf)");
    // Cell size: at least the minimum, and large enough that the padded box fits max_cells.
    // Cells are twice as wide in y and z as they are long in x (see cell_grid.hpp), plus a
    // relative 1e-5: an atom in one half of a cell is then farther than the search radius from
    // the far face by a margin that no rounding of its cell coordinate can eat up.
    max_cells = std::min(max_cells, cell_index_limit);
    double cell = min_cell_size;
    auto edge = [&](double c, int axis) { return axis == 0 ? c : 2.0 * c * (1.0 + 1e-5); };
    auto cells_for = [&](double c) {
        double total = 1.0;
        for (int a = 0; a < 3; ++a) total *= std::floor((double(hi[a]) - lo[a]) / edge(c, a)) + 3.0;
        return total;
    };
    while (cells_for(cell) > double(max_cells)) cell *= 1.25;
    g.periodic = false;
    g.triclinic = false;
    g.atoms = n;
    g.cell_size = float(cell);
    g.cell_size_yz = float(edge(cell, 1));
    for (int a = 0; a < 3; ++a) {
        const double e = edge(cell, a);
        g.origin[a] = float(double(lo[a]) - e); // one padding cell below the lowest atom
        g.dims[a] = int64_t(std::floor((double(hi[a]) - lo[a]) / e)) + 3;
        g.inverse_cell[a] = 1.0 / e;
    }
}

void grid_set_periodic_box(CellGrid& g, const float lo[3], const float length[3], size_t n,
                           float min_cell_size, int64_t max_cells) {
    if (!(min_cell_size > 0.0f) || !std::isfinite(min_cell_size))
        throw std::invalid_argument("cell size must be a positive number of Å");
    if (n >= size_t(std::numeric_limits<uint32_t>::max()) - 64)
        throw std::invalid_argument("too many atoms for 32-bit indices");
    if (max_cells < 27) throw std::invalid_argument("a cell grid needs room for at least 27 cells");
    static const char* axis_name[3] = {"x", "y", "z"};
    for (int a = 0; a < 3; ++a) {
        if (!std::isfinite(lo[a]) || !std::isfinite(length[a]) || !(length[a] > 0.0f))
            throw std::invalid_argument("the periodic box must have finite corners and positive edges");
        if (!(length[a] >= 2.0f * min_cell_size))
            throw std::invalid_argument(
                "the periodic box's " + std::string(axis_name[a]) + " edge (" +
                std::to_string(length[a]) + " Å) is shorter than twice the largest contact distance (" +
                std::to_string(2.0f * min_cell_size) +
                " Å): an atom could touch two images of the same atom");
    }
    // Interior cells per axis for a search radius c: x edges >= c, y and z edges >= 2c plus the
    // same relative 1e-5 as in open space (one cell when the edge is shorter than that).
    max_cells = std::min(max_cells, cell_index_limit);
    auto cells_on = [&](double c, int a) {
        const double want = a == 0 ? c : 2.0 * c * (1.0 + 1e-5);
        return std::max<int64_t>(1, int64_t(std::floor(double(length[a]) / want)));
    };
    auto total = [&](double c) {
        double t = 1.0;
        for (int a = 0; a < 3; ++a) t *= double(cells_on(c, a) + 2);
        return t;
    };
    double cell = min_cell_size;
    while (total(cell) > double(max_cells)) cell *= 1.25; // 27 cells at most fit any max_cells
    g.periodic = true;
    g.triclinic = false;
    g.atoms = n;
    double edge[3];
    for (int a = 0; a < 3; ++a) {
        const int64_t cells = cells_on(cell, a);
        edge[a] = double(length[a]) / double(cells);
        g.box_lo[a] = lo[a];
        g.box_length[a] = length[a];
        g.inverse_length[a] = 1.0 / double(length[a]);
        g.dims[a] = cells + 2;
        g.origin[a] = float(double(lo[a]) - edge[a]);
        g.inverse_cell[a] = 1.0 / edge[a];
    }
    // The largest radius the row scan covers: the x edge, half the narrower y/z edge.
    g.cell_size = float(std::min({edge[0], 0.5 * edge[1] / (1.0 + 1e-5), 0.5 * edge[2] / (1.0 + 1e-5)}));
    if (g.cell_size < min_cell_size) g.cell_size = min_cell_size; // an edge of exactly 2 * c
    g.cell_size_yz = float(std::min(edge[1], edge[2]));
}

void grid_set_periodic_cell(CellGrid& g, const float lo[3], const double h[3][3], size_t n,
                            float min_cell_size, int64_t max_cells) {
    for (int i = 0; i < 3; ++i)
        for (int k = 0; k < 3; ++k)
            if (!std::isfinite(h[i][k]) || (k > i && h[i][k] != 0.0))
                throw std::invalid_argument("the periodic cell's vectors must be finite and lower-triangular");
    // (1 + 1e-9: a half edge rounded up, as unit_cell.cpp accepts; the image bounds of
    // for_each_cell_image have whole cells of slack)
    const double half = 0.5 * (1.0 + 1e-9);
    if (!(std::abs(h[1][0]) <= half * h[0][0] && std::abs(h[2][0]) <= half * h[0][0] &&
          std::abs(h[2][1]) <= half * h[1][1]))
        throw std::invalid_argument("the periodic cell must be reduced (|b_x|, |c_x| <= a_x / 2, |c_y| <= b_y / 2)");
    const float brick[3] = {float(h[0][0]), float(h[1][1]), float(h[2][2])};
    grid_set_periodic_box(g, lo, brick, n, min_cell_size, max_cells);
    g.triclinic = true;
    for (int i = 0; i < 3; ++i)
        for (int k = 0; k < 3; ++k) g.cell_h[i][k] = h[i][k];
}

void grid_assign_cells(CellGrid& g, const float* x, const float* y, const float* z, size_t n,
                       float min_cell_size, int64_t max_cells, int threads) {
    float lo[3] = {0, 0, 0}, hi[3] = {0, 0, 0};
    if (n > 0) {
        float mn0 = x[0], mn1 = y[0], mn2 = z[0], mx0 = x[0], mx1 = y[0], mx2 = z[0];
        bool finite = true;
#pragma omp parallel for num_threads(threads) reduction(min : mn0, mn1, mn2) \
    reduction(max : mx0, mx1, mx2) reduction(&& : finite) schedule(static)
        for (size_t i = 0; i < n; ++i) {
            finite = finite && std::isfinite(x[i]) && std::isfinite(y[i]) && std::isfinite(z[i]);
            mn0 = std::min(mn0, x[i]); mx0 = std::max(mx0, x[i]);
            mn1 = std::min(mn1, y[i]); mx1 = std::max(mx1, y[i]);
            mn2 = std::min(mn2, z[i]); mx2 = std::max(mx2, z[i]);
        }
        if (!finite) throw std::runtime_error("an atom has a non-finite coordinate (NaN or inf)");
        lo[0] = mn0; lo[1] = mn1; lo[2] = mn2;
        hi[0] = mx0; hi[1] = mx1; hi[2] = mx2;
    }
    grid_set_box(g, lo, hi, n, min_cell_size, max_cells);
    g.input_cell.resize(n);
#pragma omp parallel for num_threads(threads) schedule(static)
    for (size_t i = 0; i < n; ++i) g.input_cell[i] = g.cell_of(x[i], y[i], z[i]);
}

void grid_assign_cells_periodic(CellGrid& g, const float* x, const float* y, const float* z,
                                size_t n, const float lo[3], const float length[3],
                                float min_cell_size, int64_t max_cells, int threads) {
    bool finite = true;
#pragma omp parallel for num_threads(threads) reduction(&& : finite) schedule(static)
    for (size_t i = 0; i < n; ++i)
        finite = finite && std::isfinite(x[i]) && std::isfinite(y[i]) && std::isfinite(z[i]);
    if (!finite) throw std::runtime_error("an atom has a non-finite coordinate (NaN or inf)");
    grid_set_periodic_box(g, lo, length, n, min_cell_size, max_cells);
    g.input_cell.resize(n);
#pragma omp parallel for num_threads(threads) schedule(static)
    for (size_t i = 0; i < n; ++i) g.input_cell[i] = g.any_cell_of(x[i], y[i], z[i]);
}

namespace {
// The images of an atom in interior cell (cx, cy, cz) that lie in padding cells: per axis the
// shift 0, and +1 box length if the cell is the first interior one (its image lands in the upper
// padding layer), -1 if it is the last one. Calls emit(shift[3], flat cell) for each image but
// the atom itself, in a fixed order.
template <class Emit>
inline void for_each_image(const CellGrid& g, uint32_t cell, Emit&& emit) {
    const int64_t nx = g.dims[0], nxy = g.dims[0] * g.dims[1];
    const int64_t c[3] = {int64_t(cell) % nx, (int64_t(cell) / nx) % g.dims[1], int64_t(cell) / nxy};
    int shifts[3][3];
    int count[3];
    for (int a = 0; a < 3; ++a) {
        count[a] = 0;
        shifts[a][count[a]++] = 0;
        if (c[a] == 1) shifts[a][count[a]++] = 1;
        if (c[a] == g.dims[a] - 2) shifts[a][count[a]++] = -1;
    }
    if (count[0] == 1 && count[1] == 1 && count[2] == 1) return;
    const int64_t inner[3] = {g.dims[0] - 2, g.dims[1] - 2, g.dims[2] - 2};
    for (int k = 0; k < count[2]; ++k)
        for (int j = 0; j < count[1]; ++j)
            for (int i = 0; i < count[0]; ++i) {
                const int shift[3] = {shifts[0][i], shifts[1][j], shifts[2][k]};
                if (shift[0] == 0 && shift[1] == 0 && shift[2] == 0) continue;
                const int64_t at[3] = {c[0] + shift[0] * inner[0], c[1] + shift[1] * inner[1],
                                       c[2] + shift[2] * inner[2]};
                emit(shift, uint32_t(at[0] + at[1] * nx + at[2] * nxy));
            }
}
// Triclinic cells: the images of a real atom stored at w (its wrapped position in the brick)
// that fall in the padding: w + h^T n for the lattice shifts n != 0 that land inside the padded
// grid but outside its interior. The reduced cell bounds them: |n_c| <= 1, |n_b| <= 2,
// |n_a| <= 3 (the brick's images tile space, the padding is at most one brick edge thick and the
// reduced vectors lean by at most half an edge). A function of w alone (grid_remove_atom finds
// the same cells again from the stored position); w is first clamped into the brick, so that a
// position rounded onto the far face still gets every image once and no image lands inside.
// Calls emit(shift[3], flat cell), shifts in a fixed order.
template <class Emit>
inline void for_each_cell_image(const CellGrid& g, const float wf[3], Emit&& emit) {
    double w[3], pad_lo[3], pad_hi[3];
    for (int a = 0; a < 3; ++a) {
        const double lo = g.box_lo[a], hi = g.box_lo[a] + g.box_length[a];
        const double v = double(wf[a]);
        w[a] = v == v ? std::min(std::max(v, lo), std::nextafter(hi, lo)) : lo;
        pad_lo[a] = double(g.origin[a]);
        pad_hi[a] = double(g.origin[a]) + double(g.dims[a]) / g.inverse_cell[a];
    }
    const double (*h)[3] = g.cell_h;
    const int64_t nx = g.dims[0], nxy = g.dims[0] * g.dims[1];
    auto index = [&](double p, int a) {
        const double f = std::floor((p - pad_lo[a]) * g.inverse_cell[a]);
        return f < 0.0 ? int64_t(0) : f >= double(g.dims[a] - 1) ? g.dims[a] - 1 : int64_t(f);
    };
    for (int kc = -1; kc <= 1; ++kc) {
        const double z = w[2] + kc * h[2][2];
        if (!(z >= pad_lo[2] && z < pad_hi[2])) continue;
        for (int kb = -2; kb <= 2; ++kb) {
            const double y = w[1] + kc * h[2][1] + kb * h[1][1];
            if (!(y >= pad_lo[1] && y < pad_hi[1])) continue;
            for (int ka = -3; ka <= 3; ++ka) {
                if (ka == 0 && kb == 0 && kc == 0) continue;
                const double x = w[0] + kc * h[2][0] + kb * h[1][0] + ka * h[0][0];
                if (!(x >= pad_lo[0] && x < pad_hi[0])) continue;
                const int64_t c[3] = {index(x, 0), index(y, 1), index(z, 2)};
                bool padding = false;
                for (int a = 0; a < 3; ++a) padding = padding || c[a] == 0 || c[a] == g.dims[a] - 1;
                if (!padding) continue; // only by rounding at a face: the atom is there already
                const int shift[3] = {ka, kb, kc};
                emit(shift, uint32_t(c[0] + c[1] * nx + c[2] * nxy));
            }
        }
    }
}

// The images in padding cells of a real atom: by cell (orthorhombic) or by stored position
// (triclinic).
template <class Emit>
inline void for_each_padding_image(const CellGrid& g, uint32_t cell, const float w[3], Emit&& emit) {
    if (g.triclinic)
        for_each_cell_image(g, w, emit);
    else
        for_each_image(g, cell, emit);
}
} // namespace

void grid_add_images(CellGrid& g, const float* x, const float* y, const float* z,
                     const uint32_t* body, const uint32_t* input_atom, int threads) {
    const size_t n = g.atoms;
    g.ghost_x.clear(); g.ghost_y.clear(); g.ghost_z.clear();
    g.ghost_body.clear(); g.ghost_atom.clear(); g.ghost_image.clear();
    if (!g.periodic) return;
    g.input_cell.resize(n);
    // Two passes over fixed element blocks: ghosts per block, then each block writes at its
    // offset. The ghost order (input order, then image order) does not depend on the threads.
    std::vector<size_t> block_first;
    std::vector<uint32_t> ghost_cell;
#pragma omp parallel num_threads(threads)
    {
        const int T = omp_get_num_threads(), t = omp_get_thread_num();
#pragma omp single
        block_first.assign(size_t(T) + 1, 0);
        const size_t lo = n * size_t(t) / size_t(T), hi = n * size_t(t + 1) / size_t(T);
        size_t mine = 0;
        if (g.triclinic) {
            for (size_t i = lo; i < hi; ++i) {
                const float p[3] = {x[i], y[i], z[i]};
                int32_t k[3];
                float w[3];
                g.wrap_counts(p[0], p[1], p[2], k);
                g.image_point(p, k, w);
                for_each_cell_image(g, w, [&](const int*, uint32_t) { ++mine; });
            }
        } else {
            for (size_t i = lo; i < hi; ++i)
                for_each_image(g, g.input_cell[i], [&](const int*, uint32_t) { ++mine; });
        }
        block_first[size_t(t) + 1] = mine;
#pragma omp barrier
#pragma omp single
        {
            for (int k = 1; k <= T; ++k) block_first[size_t(k)] += block_first[size_t(k) - 1];
            const size_t ghosts = block_first[size_t(T)];
            g.ghost_x.resize(ghosts); g.ghost_y.resize(ghosts); g.ghost_z.resize(ghosts);
            g.ghost_body.resize(ghosts); g.ghost_atom.resize(ghosts);
            g.ghost_image.resize(3 * ghosts);
            ghost_cell.resize(ghosts);
        }
        size_t out = block_first[size_t(t)];
        for (size_t i = lo; i < hi; ++i) {
            const float p[3] = {x[i], y[i], z[i]};
            int32_t k[3];
            float w[3] = {0, 0, 0};
            if (g.triclinic) {
                g.wrap_counts(p[0], p[1], p[2], k);
                g.image_point(p, k, w);
            } else {
                for (int a = 0; a < 3; ++a) k[a] = g.wrap_count(p[a], a);
            }
            for_each_padding_image(g, g.input_cell[i], w, [&](const int* shift, uint32_t cell) {
                int32_t img[3];
                for (int a = 0; a < 3; ++a) img[a] = k[a] + shift[a];
                if (g.triclinic) {
                    float q[3];
                    g.image_point(p, img, q);
                    g.ghost_x[out] = q[0]; g.ghost_y[out] = q[1]; g.ghost_z[out] = q[2];
                } else {
                    g.ghost_x[out] = g.image_position(p[0], img[0], 0);
                    g.ghost_y[out] = g.image_position(p[1], img[1], 1);
                    g.ghost_z[out] = g.image_position(p[2], img[2], 2);
                }
                g.ghost_body[out] = body[i];
                g.ghost_atom[out] = input_atom ? input_atom[i] : uint32_t(i);
                for (int a = 0; a < 3; ++a) g.ghost_image[3 * out + size_t(a)] = img[a];
                ghost_cell[out] = cell;
                ++out;
            });
        }
    }
    if (n + ghost_cell.size() >= size_t(std::numeric_limits<uint32_t>::max()) - 64)
        throw std::invalid_argument("too many atoms and periodic images for 32-bit indices");
    g.input_cell.insert(g.input_cell.end(), ghost_cell.begin(), ghost_cell.end());
}

namespace {
// Cells [lo, hi) owned by thread t of T; in the sparse layout whole blocks (so that a thread
// owns each block it writes).
inline void owned_cells(const CellGrid& g, int t, int T, int64_t& lo, int64_t& hi) {
    if (!g.sparse) {
        const int64_t cells = g.cell_count();
        lo = cells * t / T;
        hi = cells * (t + 1) / T;
        return;
    }
    const int64_t blocks = int64_t(g.blocks.size());
    lo = blocks * t / T * CellGrid::cells_per_block;
    hi = blocks * (t + 1) / T * CellGrid::cells_per_block;
}

// The counter (grid_count), then the write cursor (grid_scatter), of cell c: the entry after
// the one that ends up holding the cell's start.
inline uint32_t& cell_cursor(CellGrid& g, uint32_t c) {
    if (!g.sparse) return g.cell_start[size_t(c) + 1];
    const uint32_t ordinal = g.blocks[c / CellGrid::cells_per_block].ordinal;
    return g.cell_start[CellGrid::block_stride * ordinal + c % CellGrid::cells_per_block + 1];
}

// The two passes of a parallel exclusive scan over the threads' shares (each thread owns one
// contiguous share, as owned_cells gives): total(t, T) is the sum of thread t's share; then
// write(t, T, before) runs with the sum of the shares before it. Returns the sum of all.
template <class Total, class Write>
uint64_t scan_shares(int threads, Total&& total, Write&& write) {
    std::vector<uint64_t> share_total;
#pragma omp parallel num_threads(threads)
    {
        const int T = omp_get_num_threads(), t = omp_get_thread_num();
#pragma omp single
        share_total.assign(size_t(T) + 1, 0);
        share_total[size_t(t) + 1] = total(t, T);
#pragma omp barrier
#pragma omp single
        for (int k = 1; k <= T; ++k) share_total[size_t(k)] += share_total[size_t(k) - 1];
        write(t, T, share_total[size_t(t)]);
    }
    return share_total.back();
}

// The blocks of thread t's cells (sparse layout).
inline void owned_blocks(const CellGrid& g, int t, int T, size_t& b_lo, size_t& b_hi) {
    int64_t lo, hi;
    owned_cells(g, t, T, lo, hi);
    b_lo = size_t(lo / CellGrid::cells_per_block);
    b_hi = size_t(hi / CellGrid::cells_per_block);
}

// Sparse layout: the blocks that hold input elements get ordinals in block order, the others
// empty_block.
void number_occupied_blocks(CellGrid& g, int threads) {
    const uint32_t* cell = g.input_cell.data();
    const size_t n = g.input_cell.size();
    const uint64_t occupied = scan_shares(threads,
        [&](int t, int T) {
            size_t b_lo, b_hi;
            owned_blocks(g, t, T, b_lo, b_hi);
            for (size_t i = 0; i < n; ++i) {
                const size_t b = cell[i] / CellGrid::cells_per_block;
                if (b - b_lo < b_hi - b_lo) g.blocks[b].ordinal = 0; // occupied
            }
            uint64_t mine = 0;
            for (size_t b = b_lo; b < b_hi; ++b) mine += g.blocks[b].ordinal == 0;
            return mine;
        },
        [&](int t, int T, uint64_t next) {
            size_t b_lo, b_hi;
            owned_blocks(g, t, T, b_lo, b_hi);
            for (size_t b = b_lo; b < b_hi; ++b)
                if (g.blocks[b].ordinal == 0) g.blocks[b].ordinal = uint32_t(next++);
        });
    if (occupied >= uint64_t(CellGrid::empty_block))
        throw std::invalid_argument("too many occupied cell blocks for 32-bit indices");
    g.cell_start.assign(size_t(occupied) * CellGrid::block_stride, 0);
}
} // namespace

void grid_count(CellGrid& g, int threads) {
    const int64_t cells = g.cell_count();
    const size_t n = g.input_cell.size();
    g.sparse = double(cells) > double(g.sparse_cells_per_atom) * double(n);
    if (g.sparse) {
        g.blocks.assign(size_t((cells + 2 + CellGrid::cells_per_block - 1) / CellGrid::cells_per_block),
                        CellGrid::CellBlock{});
        number_occupied_blocks(g, threads);
    } else {
        g.blocks.clear();
        g.blocks.shrink_to_fit();
        g.cell_start.assign(size_t(cells) + 2, 0);
    }
    const uint32_t* cell = g.input_cell.data();
#pragma omp parallel num_threads(threads)
    {
        int64_t lo, hi;
        owned_cells(g, omp_get_thread_num(), omp_get_num_threads(), lo, hi);
        const uint32_t span = uint32_t(hi - lo), base = uint32_t(lo);
        if (!g.sparse) {
            uint32_t* count = g.cell_start.data() + 2; // count of cell c at cell_start[c + 2]
            // Branch-free: atoms of other threads' cells count into a private dummy slot (a
            // branch here is mispredicted about half the time with two threads).
            uint32_t dummy = 0;
            for (size_t i = 0; i < n; ++i) {
                const uint32_t c = cell[i];
                uint32_t* slot = c - base < span ? count + c : &dummy;
                ++*slot;
            }
        } else {
            // The count of cell c goes one entry past its cursor (as the dense cell_start[c + 2]).
            for (size_t i = 0; i < n; ++i) {
                const uint32_t c = cell[i];
                if (c - base < span) ++(&cell_cursor(g, c))[1];
            }
        }
    }
}

void grid_prefix_sum(CellGrid& g, int threads) {
    // Two passes over each thread's cells: their total, then each adds its predecessors' total.
    // Dense. In: a[c+2] = count of cell c. Out: a[c+2] = end of cell c, a[c+1] = start of cell c.
    // Sparse, per block with atoms (p = its block_stride entries): in p[k+2] = count of its
    // cell k; out p[0] = p[1] = start of its first cell, p[k+2] = end of cell k; an empty
    // block's first_slot is the running total.
    uint32_t* a = g.cell_start.data() + 1;
    scan_shares(threads,
        [&](int t, int T) {
            uint64_t sum = 0;
            if (!g.sparse) {
                int64_t lo, hi;
                owned_cells(g, t, T, lo, hi);
                for (int64_t c = lo; c < hi; ++c) sum += a[c + 1];
                return sum;
            }
            size_t b_lo, b_hi;
            owned_blocks(g, t, T, b_lo, b_hi);
            for (size_t b = b_lo; b < b_hi; ++b) {
                if (g.blocks[b].ordinal == CellGrid::empty_block) continue;
                const uint32_t* p = g.cell_start.data() + CellGrid::block_stride * g.blocks[b].ordinal;
                for (size_t k = 2; k < CellGrid::block_stride; ++k) sum += p[k];
            }
            return sum;
        },
        [&](int t, int T, uint64_t run) {
            if (!g.sparse) {
                int64_t lo, hi;
                owned_cells(g, t, T, lo, hi);
                for (int64_t c = lo; c < hi; ++c) {
                    run += a[c + 1];
                    a[c + 1] = uint32_t(run);
                }
                return;
            }
            size_t b_lo, b_hi;
            owned_blocks(g, t, T, b_lo, b_hi);
            for (size_t b = b_lo; b < b_hi; ++b) {
                CellGrid::CellBlock& block = g.blocks[b];
                block.first_slot = uint32_t(run);
                if (block.ordinal == CellGrid::empty_block) continue;
                uint32_t* p = g.cell_start.data() + CellGrid::block_stride * block.ordinal;
                p[0] = p[1] = uint32_t(run);
                for (size_t k = 2; k < CellGrid::block_stride; ++k) {
                    run += p[k];
                    p[k] = uint32_t(run);
                }
            }
        });
}

void grid_scatter(CellGrid& g, const float* x, const float* y, const float* z,
                  const uint32_t* body, const uint32_t* input_atom, int threads) {
    const size_t total = g.input_cell.size(); // real atoms, then ghosts (periodic)
    const size_t n = g.periodic ? g.atoms : total;
    g.sorted_atom.resize(total);
    g.atom_slot.resize(n);
    g.x.resize(total); g.y.resize(total); g.z.resize(total); g.body.resize(total);
    if (g.periodic) g.image.resize(3 * total);
    const uint32_t* cell = g.input_cell.data();
    // A cell's cursor (cell_cursor) starts at the start of the cell and ends at the start of
    // the next, so that afterwards start(c) is the start of cell c for every c.
#pragma omp parallel num_threads(threads)
    {
        int64_t lo, hi;
        owned_cells(g, omp_get_thread_num(), omp_get_num_threads(), lo, hi);
        const uint32_t span = uint32_t(hi - lo), base = uint32_t(lo);
        // Real atom i into the next slot of its cell (its index, slot and body recorded);
        // returns the slot, whose coordinates the caller writes.
        auto claim = [&](size_t i) {
            const uint32_t s = cell_cursor(g, cell[i])++;
            const uint32_t atom = input_atom ? input_atom[i] : uint32_t(i);
            g.sorted_atom[s] = atom;
            g.atom_slot[atom] = s;
            g.body[s] = body[i];
            return s;
        };
        if (!g.periodic) {
            for (size_t i = 0; i < n; ++i) {
                if (cell[i] - base < span) {
                    const uint32_t s = claim(i);
                    g.x[s] = x[i]; g.y[s] = y[i]; g.z[s] = z[i];
                }
            }
        } else if (g.triclinic) {
            for (size_t i = 0; i < n; ++i) {
                if (cell[i] - base < span) {
                    const uint32_t s = claim(i);
                    const float p[3] = {x[i], y[i], z[i]};
                    int32_t k[3];
                    float w[3];
                    g.wrap_counts(p[0], p[1], p[2], k);
                    g.image_point(p, k, w);
                    g.x[s] = w[0]; g.y[s] = w[1]; g.z[s] = w[2];
                    for (int a = 0; a < 3; ++a) g.image[3 * size_t(s) + size_t(a)] = k[a];
                }
            }
        } else {
            // Real atoms at their image inside the box, then the ghosts (stable: real atoms of a
            // padding cell do not exist, ghosts of an interior cell neither).
            for (size_t i = 0; i < n; ++i) {
                if (cell[i] - base < span) {
                    const uint32_t s = claim(i);
                    const float p[3] = {x[i], y[i], z[i]};
                    float* out[3] = {&g.x[s], &g.y[s], &g.z[s]};
                    for (int a = 0; a < 3; ++a) {
                        const int32_t k = g.wrap_count(p[a], a);
                        *out[a] = g.image_position(p[a], k, a);
                        g.image[3 * size_t(s) + size_t(a)] = k;
                    }
                }
            }
        }
        if (g.periodic) {
            for (size_t i = n; i < total; ++i) {
                const uint32_t c = cell[i];
                if (c - base < span) {
                    const uint32_t s = cell_cursor(g, c)++;
                    const size_t e = i - n;
                    g.sorted_atom[s] = g.ghost_atom[e];
                    g.x[s] = g.ghost_x[e]; g.y[s] = g.ghost_y[e]; g.z[s] = g.ghost_z[e];
                    for (int a = 0; a < 3; ++a)
                        g.image[3 * size_t(s) + size_t(a)] = g.ghost_image[3 * e + size_t(a)];
                    g.body[s] = g.ghost_body[e];
                }
            }
        }
    }
}

void grid_remove_atom(CellGrid& g, uint32_t atom) {
    const uint32_t s = g.atom_slot[atom];
    if (g.periodic && g.x[s] == g.x[s]) {
        // The ghosts lie in the padding cells for_each_image gives for the real slot's cell (the
        // cell of its stored, wrapped position: the cell the scatter put it in; triclinic: those
        // for_each_cell_image gives for that position).
        const uint32_t cell = g.cell_of(g.x[s], g.y[s], g.z[s]);
        const float w[3] = {g.x[s], g.y[s], g.z[s]};
        for_each_padding_image(g, cell, w, [&](const int*, uint32_t ghost_cell) {
            for (uint32_t k = g.start(ghost_cell), end = g.start(ghost_cell + 1); k < end; ++k)
                if (g.sorted_atom[k] == atom && k != s) g.x[k] = g.y[k] = g.z[k] = std::numeric_limits<float>::quiet_NaN();
        });
    }
    g.x[s] = g.y[s] = g.z[s] = std::numeric_limits<float>::quiet_NaN();
}

void build_cell_grid(CellGrid& grid, const float* x, const float* y, const float* z,
                     const uint32_t* body, size_t n, float min_cell_size, int threads,
                     const float* box_lo, const float* box_length, const double (*cell_h)[3]) {
    if (box_lo && cell_h) {
        bool finite = true;
        for (size_t i = 0; i < n; ++i)
            finite = finite && std::isfinite(x[i]) && std::isfinite(y[i]) && std::isfinite(z[i]);
        if (!finite) throw std::runtime_error("an atom has a non-finite coordinate (NaN or inf)");
        grid_set_periodic_cell(grid, box_lo, cell_h, n, min_cell_size, default_max_cells(n));
        grid.input_cell.resize(n);
#pragma omp parallel for num_threads(threads) schedule(static)
        for (size_t i = 0; i < n; ++i) grid.input_cell[i] = grid.any_cell_of(x[i], y[i], z[i]);
        grid_add_images(grid, x, y, z, body, nullptr, threads);
    } else if (box_lo && box_length) {
        grid_assign_cells_periodic(grid, x, y, z, n, box_lo, box_length, min_cell_size,
                                   default_max_cells(n), threads);
        grid_add_images(grid, x, y, z, body, nullptr, threads);
    } else {
        grid_assign_cells(grid, x, y, z, n, min_cell_size, default_max_cells(n), threads);
    }
    grid_count(grid, threads);
    grid_prefix_sum(grid, threads);
    grid_scatter(grid, x, y, z, body, nullptr, threads);
}

} // namespace declash
