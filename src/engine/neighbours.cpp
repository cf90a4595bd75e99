// Fixed-radius neighbour pairs on the cell grid (see neighbours.hpp).
//
// 1. Points (periodic: wrapped into [0, L) per axis) are shifted to the centre of their box and
//    copied to floats; periodic boxes add ghost images of the points within the search radius of
//    a face (up to 7 per point, in corners), each carrying its original index. The periodic code
//    is local to this file on purpose: the solver's grid gets its own periodic support
//    separately (Scene::periodic), and this search must not depend on it.
// 2. One cell grid over real points and ghosts, cells at least the search radius
//    rs = radius * (1 + 1e-5) + 1e-6 * (extent + 1): a little more than the radius, so float
//    rounding never hides a pair; body id = group (or the point itself), so the grid's masked
//    compare already drops pairs of one group.
// 3. Every real point (threads own contiguous slot ranges) scans its 2 x 2 rows of 3 cells; each
//    candidate j > i is kept when its distance is below the radius: decided by the float distance
//    when that is below radius - 2 * (rs - radius) (float rounding cannot move it past the
//    radius), otherwise by the double-precision distance (minimum image) of the input points.
// 4. Pairs are placed by a counting sort on i (each i is counted and scattered by the one thread
//    that owns its slot: no atomics) and each i's short list is sorted by j, so the output is the
//    same for any number of threads.
#include "declash/engine/neighbours.hpp"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "declash/engine/cell_grid.hpp"

namespace declash {

namespace {

// Scratch memory of one search, kept per calling thread for the next call: fresh allocations of
// this size cost more in page faults than the search itself (about 70 MB at 1M points).
struct NeighbourWorkspace {
    std::vector<uint32_t> body, ghost_of, count;
    std::vector<float> fx, fy, fz;
    std::vector<uint64_t> offset;
    std::vector<std::vector<uint64_t>> found;
    CellGrid grid;
};

} // namespace

NeighbourPairs find_neighbour_pairs(const double* points, size_t n, const NeighbourQuery& q) {
    const double r = q.radius;
    if (!(r > 0.0) || !std::isfinite(r))
        throw std::invalid_argument("radius must be a positive finite number, got " + std::to_string(r));
    // Ghosts at most 7 per point; slots are 32-bit with headroom for 16-wide loops.
    if (n > size_t(std::numeric_limits<uint32_t>::max() / 16))
        throw std::invalid_argument("too many points for 32-bit indices");
    const int threads = q.threads > 0 ? q.threads : omp_get_max_threads();
    NeighbourPairs out;

    bool finite = true;
#pragma omp parallel for num_threads(threads) reduction(&& : finite)
    for (size_t k = 0; k < 3 * n; ++k) finite = finite && std::isfinite(points[k]);
    if (!finite) throw std::invalid_argument("points must be finite (found NaN or infinity)");

    const bool periodic = q.box != nullptr;
    double box[3] = {0, 0, 0};
    std::vector<double> wrapped;
    const double* c = points; // coordinates the distances are taken from
    if (periodic) {
        for (int a = 0; a < 3; ++a) {
            box[a] = q.box[a];
            if (!std::isfinite(box[a]) || !(box[a] > 2.0 * r))
                throw std::invalid_argument("box edges must be finite and more than twice the radius (" +
                                            std::to_string(2.0 * r) + "), got " + std::to_string(box[a]));
        }
        wrapped.resize(3 * n);
#pragma omp parallel for num_threads(threads)
        for (size_t k = 0; k < 3 * n; ++k) {
            const double L = box[k % 3];
            double v = points[k] - L * std::floor(points[k] / L);
            if (!(v < L)) v = 0.0; // rounding of a point just below a multiple of L
            wrapped[k] = v;
        }
        c = wrapped.data();
    }
    if (n < 2) return out;

    // Bounding box (periodic: the box itself) -> float origin and extent.
    double lo[3], hi[3];
    for (int a = 0; a < 3; ++a) { lo[a] = periodic ? 0.0 : c[a]; hi[a] = periodic ? box[a] : c[a]; }
    if (!periodic)
        for (size_t i = 1; i < n; ++i)
            for (int a = 0; a < 3; ++a) {
                lo[a] = std::min(lo[a], c[3 * i + a]);
                hi[a] = std::max(hi[a], c[3 * i + a]);
            }
    double origin[3], extent = 0.0;
    for (int a = 0; a < 3; ++a) {
        origin[a] = 0.5 * (lo[a] + hi[a]);
        extent = std::max(extent, hi[a] - lo[a]);
    }
    const double rs = r * (1.0 + 1e-5) + 1e-6 * (extent + 1.0); // search radius, Å
    if (periodic)
        for (int a = 0; a < 3; ++a)
            if (!(box[a] > 2.0 * rs))
                throw std::invalid_argument("box edges must be more than twice the radius (with a 1e-5 "
                                            "margin: " + std::to_string(2.0 * rs) + ")");

    // Body ids: dense group ids, or the point itself.
    static thread_local NeighbourWorkspace work;
    std::vector<uint32_t>& body = work.body;
    body.resize(n);
    if (q.groups) {
        std::vector<int64_t> ids(q.groups, q.groups + n);
        std::sort(ids.begin(), ids.end());
        ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
#pragma omp parallel for num_threads(threads)
        for (size_t i = 0; i < n; ++i)
            body[i] = uint32_t(std::lower_bound(ids.begin(), ids.end(), q.groups[i]) - ids.begin());
    } else {
        for (size_t i = 0; i < n; ++i) body[i] = uint32_t(i);
    }

    // Float positions of the points, then the ghosts (periodic).
    std::vector<float>& fx = work.fx;
    std::vector<float>& fy = work.fy;
    std::vector<float>& fz = work.fz;
    fx.resize(n); fy.resize(n); fz.resize(n);
#pragma omp parallel for num_threads(threads)
    for (size_t i = 0; i < n; ++i) {
        fx[i] = float(c[3 * i] - origin[0]);
        fy[i] = float(c[3 * i + 1] - origin[1]);
        fz[i] = float(c[3 * i + 2] - origin[2]);
    }
    std::vector<uint32_t>& ghost_of = work.ghost_of; // per ghost: original index
    ghost_of.clear();
    if (periodic) {
        for (size_t i = 0; i < n; ++i) {
            double shifts[3][2];
            int options[3];
            for (int a = 0; a < 3; ++a) {
                const double v = c[3 * i + a];
                shifts[a][0] = 0.0;
                options[a] = 1;
                if (v < rs) shifts[a][options[a]++] = box[a];
                else if (v >= box[a] - rs) shifts[a][options[a]++] = -box[a];
            }
            for (int sx = 0; sx < options[0]; ++sx)
                for (int sy = 0; sy < options[1]; ++sy)
                    for (int sz = 0; sz < options[2]; ++sz) {
                        if (sx == 0 && sy == 0 && sz == 0) continue;
                        fx.push_back(float(c[3 * i] + shifts[0][sx] - origin[0]));
                        fy.push_back(float(c[3 * i + 1] + shifts[1][sy] - origin[1]));
                        fz.push_back(float(c[3 * i + 2] + shifts[2][sz] - origin[2]));
                        body.push_back(body[i]);
                        ghost_of.push_back(uint32_t(i));
                    }
        }
    }
    const size_t total = fx.size();

    CellGrid& grid = work.grid;
    const float rs_float = float(rs);
    build_cell_grid(grid, fx.data(), fy.data(), fz.data(), body.data(), total, rs_float, threads);
    const float rs2 = rs_float * rs_float;
    const double r2 = r * r;
    // Candidates whose float distance is below r - margin are pairs; those between r - margin
    // and rs are decided in double precision (a thin shell: few of them).
    const double margin = rs - r;
    const float inside2 = r > 2.0 * margin ? float((r - 2.0 * margin) * (r - 2.0 * margin)) : 0.0f;

    const bool want_distance = q.distances;
    std::vector<std::vector<uint64_t>>& found = work.found; // per thread: (i << 32) | j
    if (found.size() < size_t(threads)) found.resize(size_t(threads));
    std::vector<uint32_t>& count = work.count;
    count.assign(n, 0);
    std::vector<uint64_t>& offset = work.offset;
    offset.assign(n + 1, 0);
    const uint32_t* sorted = grid.sorted_atom.data();
    const SimdPath simd_choice = simd_path(); // the pass's one SIMD dispatch (simd.hpp)
    auto point_of = [&](uint32_t slot) { const uint32_t e = sorted[slot]; return e < n ? e : ghost_of[e - n]; };
    auto exact_d2 = [&](uint32_t i, uint32_t j) {
        double dx = c[3 * size_t(i)] - c[3 * size_t(j)];
        double dy = c[3 * size_t(i) + 1] - c[3 * size_t(j) + 1];
        double dz = c[3 * size_t(i) + 2] - c[3 * size_t(j) + 2];
        if (periodic) {
            dx -= box[0] * std::nearbyint(dx / box[0]);
            dy -= box[1] * std::nearbyint(dy / box[1]);
            dz -= box[2] * std::nearbyint(dz / box[2]);
        }
        return dx * dx + dy * dy + dz * dz;
    };
#pragma omp parallel num_threads(threads)
    {
        const size_t t = size_t(omp_get_thread_num()), team = size_t(omp_get_num_threads());
        const size_t begin = total * t / team, end = total * (t + 1) / team;
        std::vector<uint64_t>& mine = found[t];
        // Reserved, not touched: pages are only mapped as pairs arrive, and no regrowth copies
        // in any ordinary density (8 pairs per point). Kept for the next call (the workspace).
        mine.clear();
        mine.reserve(8 * (end - begin) + 1024);
        with_simd_path(simd_choice, [&](auto simd) {
            for (size_t s = begin; s < end; ++s) {
                if (sorted[s] >= n) continue; // ghosts are only found, never searched from
                const uint32_t i = sorted[s];
                uint32_t pairs_of_i = 0;
                for_each_in_rows(simd, grid, grid.x[s], grid.y[s], grid.z[s], rs2, grid.body[s],
                                 [&](uint32_t slot, float, float, float, float d2f) {
                                     const uint32_t j = point_of(slot);
                                     if (j <= i) return;
                                     if (!(d2f < inside2) && !(exact_d2(i, j) < r2)) return;
                                     mine.push_back(uint64_t(i) << 32 | j);
                                     ++pairs_of_i;
                                 });
                count[i] = pairs_of_i;
            }
        });
#pragma omp barrier
#pragma omp single
        {
            for (size_t i = 0; i < n; ++i) offset[i + 1] = offset[i] + count[i];
            out.pairs.resize(2 * offset[n]);
            if (want_distance) out.distance.resize(offset[n]);
        }
        // Scatter: entry k of pair list i counts down from its end (the lists are sorted below).
        int64_t* pairs = out.pairs.data();
        for (const uint64_t f : mine) {
            const uint32_t i = uint32_t(f >> 32);
            const uint64_t k = offset[i + 1] - count[i]--;
            pairs[2 * k] = i;
            pairs[2 * k + 1] = int64_t(f & 0xffffffffu);
        }
#pragma omp barrier
#pragma omp for schedule(static)
        for (size_t i = 0; i < n; ++i) {
            // Insertion sort by j of list i (a few entries), then the distances.
            for (uint64_t k = offset[i] + 1; k < offset[i + 1]; ++k) {
                const int64_t jk = pairs[2 * k + 1];
                uint64_t m = k;
                for (; m > offset[i] && pairs[2 * (m - 1) + 1] > jk; --m) pairs[2 * m + 1] = pairs[2 * (m - 1) + 1];
                pairs[2 * m + 1] = jk;
            }
            if (want_distance)
                for (uint64_t k = offset[i]; k < offset[i + 1]; ++k)
                    out.distance[k] = std::sqrt(exact_d2(uint32_t(i), uint32_t(pairs[2 * k + 1])));
        }
    }
    return out;
}

} // namespace declash
