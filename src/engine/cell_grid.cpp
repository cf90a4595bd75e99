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
#include "declash/cell_grid.hpp"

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
constexpr int64_t cell_index_limit = int64_t(std::numeric_limits<uint32_t>::max()) - 1;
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
    g.cell_size = float(cell);
    g.cell_size_yz = float(edge(cell, 1));
    for (int a = 0; a < 3; ++a) {
        const double e = edge(cell, a);
        g.origin[a] = float(double(lo[a]) - e); // one padding cell below the lowest atom
        g.dims[a] = int64_t(std::floor((double(hi[a]) - lo[a]) / e)) + 3;
        g.inverse_cell[a] = 1.0 / e;
    }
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

namespace {
// Cells [lo, hi) owned by thread t of T.
inline void owned_cells(int64_t cells, int t, int T, int64_t& lo, int64_t& hi) {
    lo = cells * t / T;
    hi = cells * (t + 1) / T;
}
} // namespace

void grid_count(CellGrid& g, int threads) {
    const int64_t cells = g.cell_count();
    g.cell_start.assign(size_t(cells) + 2, 0);
    uint32_t* count = g.cell_start.data() + 2; // count of cell c at cell_start[c + 2]
    const uint32_t* cell = g.input_cell.data();
    const size_t n = g.input_cell.size();
#pragma omp parallel num_threads(threads)
    {
        int64_t lo, hi;
        owned_cells(cells, omp_get_thread_num(), omp_get_num_threads(), lo, hi);
        const uint32_t span = uint32_t(hi - lo), base = uint32_t(lo);
        // Branch-free: atoms of other threads' cells count into a private dummy slot (a branch
        // here is mispredicted about half the time with two threads).
        uint32_t dummy = 0;
        for (size_t i = 0; i < n; ++i) {
            const uint32_t c = cell[i];
            uint32_t* slot = c - base < span ? count + c : &dummy;
            ++*slot;
        }
    }
}

void grid_prefix_sum(CellGrid& g, int threads) {
    // Two passes over blocks: block totals, then each block adds its predecessors' total.
    const int64_t cells = g.cell_count();
    // In: a[c+2] = count of cell c. Out: a[c+2] = end of cell c, a[c+1] = start of cell c.
    uint32_t* a = g.cell_start.data() + 1;
    std::vector<uint64_t> block_total;
#pragma omp parallel num_threads(threads)
    {
        const int T = omp_get_num_threads(), t = omp_get_thread_num();
#pragma omp single
        block_total.assign(size_t(T) + 1, 0);
        int64_t lo, hi;
        owned_cells(cells, t, T, lo, hi);
        uint64_t sum = 0;
        for (int64_t c = lo; c < hi; ++c) sum += a[c + 1];
        block_total[size_t(t) + 1] = sum;
#pragma omp barrier
#pragma omp single
        for (int k = 1; k <= T; ++k) block_total[size_t(k)] += block_total[size_t(k) - 1];
        uint64_t run = block_total[size_t(t)];
        for (int64_t c = lo; c < hi; ++c) {
            run += a[c + 1];
            a[c + 1] = uint32_t(run);
        }
    }
}

void grid_scatter(CellGrid& g, const float* x, const float* y, const float* z,
                  const uint32_t* body, const uint32_t* input_atom, int threads) {
    const int64_t cells = g.cell_count();
    const size_t n = g.input_cell.size();
    g.sorted_atom.resize(n);
    g.atom_slot.resize(n);
    g.x.resize(n); g.y.resize(n); g.z.resize(n); g.body.resize(n);
    const uint32_t* cell = g.input_cell.data();
    // cursor[c] starts at the start of cell c and ends at the start of cell c + 1, so that
    // afterwards cell_start[c] is the start of cell c for every c.
    uint32_t* cursor = g.cell_start.data() + 1;
#pragma omp parallel num_threads(threads)
    {
        int64_t lo, hi;
        owned_cells(cells, omp_get_thread_num(), omp_get_num_threads(), lo, hi);
        const uint32_t span = uint32_t(hi - lo), base = uint32_t(lo);
        for (size_t i = 0; i < n; ++i) {
            const uint32_t c = cell[i];
            if (c - base < span) {
                const uint32_t s = cursor[c]++;
                const uint32_t atom = input_atom ? input_atom[i] : uint32_t(i);
                g.sorted_atom[s] = atom;
                g.atom_slot[atom] = s;
                g.x[s] = x[i]; g.y[s] = y[i]; g.z[s] = z[i];
                g.body[s] = body[i];
            }
        }
    }
}

void build_cell_grid(CellGrid& grid, const float* x, const float* y, const float* z,
                     const uint32_t* body, size_t n, float min_cell_size, int threads) {
    grid_assign_cells(grid, x, y, z, n, min_cell_size, default_max_cells(n), threads);
    grid_count(grid, threads);
    grid_prefix_sum(grid, threads);
    grid_scatter(grid, x, y, z, body, nullptr, threads);
}

} // namespace declash
