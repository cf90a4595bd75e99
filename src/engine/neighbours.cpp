// Fixed-radius neighbour pairs on the cell grid (see neighbours.hpp). The hot path of
// declash.neighbours: at 1M points a few hundred ms were page faults, branches per hit and a
// scatter of pairs to random places, so each stage below is built to avoid one of them.
//
// 1. Points (periodic: wrapped into [0, L) per axis) are shifted to the centre of their box and
//    copied to floats; periodic boxes add ghost images of the points within the search radius of
//    a face (up to 7 per point, in corners), each carrying its original index. The periodic code
//    is local to this file on purpose: the solver's grid gets its own periodic support
//    separately (Scene::periodic), and this search must not depend on it.
// 2. One cell grid over real points and ghosts, cells at least the search radius
//    rs = radius * (1 + 1e-5) + 1e-6 * (extent + 1): a little more than the radius, so float
//    rounding never hides a pair; body id = group (or the point itself), so pairs of one group
//    are masked out in the compare.
// 3. Scan, cells (periodic: slots) handed to threads in chunks as they get to them (a thread that
//    shares its core with another process does less). Open space: each slot s scans half of its
//    2 x 2 rows of 3 cells, the rest of its own row after s and the rows after its own in slot
//    order, so every pair is met once, from its lower slot (the rows are contiguous slot ranges
//    in ascending order, and every point within rs of s lies in its rows, so in those of the
//    lower slot of the two); the row bounds are read once per cell. Periodic: all 4 rows,
//    keeping candidates whose point index is above s's (a pair across a face is met as
//    (i, ghost of j) and as (j, ghost of i); the index rule keeps one). A candidate is a pair
//    when its float distance is below radius - 2 * (rs - radius) (float rounding cannot move it
//    past the radius), else when its double-precision distance (minimum image) of the input
//    points is below the radius. Each pair goes to the thread's buffer as the key
//    (i << 32) | j, i < j; the AVX-512 kernel compresses the keys of the float-decided hits of
//    16 candidates into the buffer with no branch per hit.
// 4. Output: keys are bucketed by i / 1024 (per-thread counts, a scatter), then each bucket, a
//    few kB, is counting-sorted by i in cache, insertion-sorted (the moves stay inside each i's
//    few pairs) and written out once, sequentially, into the caller's array, which it allocates
//    when the count is known (the Python module: the NumPy array itself). The output is sorted
//    by (i, j), a property of the pair set alone: it does not depend on the number of threads,
//    on which thread found a pair, or on the SIMD path.
//
// Measured on 1M uniform points, 0.1 per A^3, r = 2 (1.66M pairs; docs/benchmarks.md), rejected:
// each bucket counting-sorted straight into the output (19.8 ms for all buckets, warm, against
// 13.1 ms through the scratch array) and NumPy's own allocation of the result (write with first
// touch 18-79 ms against 18-19 ms in the module's huge-page mapping).
#include "declash/engine/neighbours.hpp"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <new>
#include <stdexcept>
#include <string>

#include "declash/engine/cell_grid.hpp"

namespace declash {

namespace {

// A growable array of pair keys without value-initialisation: only the entries written are ever
// touched (pages are mapped as the pairs arrive), and growth is a realloc (for large blocks the
// C library remaps the pages instead of copying them). One cache line each: the threads' buffers
// sit side by side in the workspace, and a shared line would bounce between cores on every write
// of the size.
class alignas(64) KeyBuffer {
public:
    KeyBuffer() = default;
    KeyBuffer(const KeyBuffer&) = delete;
    KeyBuffer& operator=(const KeyBuffer&) = delete;
    KeyBuffer(KeyBuffer&& o) noexcept : data_(o.data_), size_(o.size_), capacity_(o.capacity_) {
        o.data_ = nullptr; o.size_ = o.capacity_ = 0;
    }
    KeyBuffer& operator=(KeyBuffer&& o) noexcept {
        if (this != &o) {
            std::free(data_);
            data_ = o.data_; size_ = o.size_; capacity_ = o.capacity_;
            o.data_ = nullptr; o.size_ = o.capacity_ = 0;
        }
        return *this;
    }
    ~KeyBuffer() { std::free(data_); }
    void clear() { size_ = 0; }
    size_t size() const { return size_; }
    const uint64_t* data() const { return data_; }
    uint64_t* data() { return data_; }
    // Room for `more` entries past the end, which it returns: write them there, then commit the
    // ones written with advance().
    uint64_t* room(size_t more) {
        if (capacity_ - size_ < more) {
            const size_t capacity = std::max(size_ + more, 2 * capacity_ + 4096);
            void* grown = std::realloc(data_, capacity * sizeof(uint64_t));
            if (!grown) throw std::bad_alloc();
            data_ = static_cast<uint64_t*>(grown);
            capacity_ = capacity;
        }
        return data_ + size_;
    }
    void advance(size_t written) { size_ += written; }

private:
    uint64_t* data_ = nullptr;
    size_t size_ = 0, capacity_ = 0;
};

constexpr int bucket_bits = 10; // keys are bucketed by i >> bucket_bits

// Scratch memory of one search, kept per calling thread for the next call: fresh allocations of
// this size cost more in page faults than the search itself (tens of MB at 1M points).
struct NeighbourWorkspace {
    std::vector<uint32_t> body, ghost_of, point_of_slot;
    std::vector<float> fx, fy, fz;
    std::vector<KeyBuffer> found;            // per thread: pair keys (i << 32) | j, any order
    std::vector<uint64_t> bucket_start;      // per (bucket, thread): first entry in `bucketed`
    KeyBuffer bucketed;                      // all keys, grouped by bucket
    CellGrid grid;
};

// The calling thread's workspace, kept between calls (repeated calls from Python reuse it).
NeighbourWorkspace& thread_workspace() {
    static thread_local NeighbourWorkspace work;
    return work;
}

inline uint64_t pair_key(uint32_t a, uint32_t b) {
    return a < b ? uint64_t(a) << 32 | b : uint64_t(b) << 32 | a;
}

// One point scanning: its float position, point index and body id.
struct Probe {
    float x, y, z;
    uint32_t point, body;
};

// What a scan needs: the grid, the point index per slot, the squared radii and the exact
// (double-precision) test of a candidate in the thin shell around the radius. IndexRule: keep
// only candidates whose point index is above the probe's (periodic, all 4 rows); without it each
// pair is met once by construction (open space, the half shell).
template <class ExactTest>
struct PairScan {
    const CellGrid& grid;
    const uint32_t* point_of_slot;
    float rs2, inside2;
    const ExactTest& is_pair;

    Probe probe(uint32_t s) const { return {grid.x[s], grid.y[s], grid.z[s], point_of_slot[s], grid.body[s]}; }

    // Each segment reserves room for one key per candidate (and a vector's slack) and writes
    // through a local pointer, which no other store of the loop can alias.
    template <bool IndexRule>
    void segment_scalar(const Probe& p, uint32_t begin, uint32_t end, KeyBuffer& out) const {
        if (begin >= end) return;
        const float* x = grid.x.data(); const float* y = grid.y.data(); const float* z = grid.z.data();
        const uint32_t* body = grid.body.data();
        uint64_t* const first = out.room(end - begin);
        uint64_t* dst = first;
        for (uint32_t j = begin; j < end; ++j) {
            const float dx = p.x - x[j], dy = p.y - y[j], dz = p.z - z[j];
            const float d2 = (dx * dx + dy * dy) + dz * dz;
            if (!(d2 < rs2) || body[j] == p.body) continue;
            const uint32_t b = point_of_slot[j];
            if (IndexRule && !(b > p.point)) continue;
            if (d2 < inside2 || is_pair(p.point, b)) *dst++ = pair_key(p.point, b);
        }
        out.advance(size_t(dst - first));
    }

#if defined(__x86_64__)
    // The same decisions as segment_scalar, 16 candidates per compare.
    template <bool IndexRule>
    __attribute__((target("avx512f,bmi2"))) void segment_avx512(const Probe& p, uint32_t begin, uint32_t end,
                                                                KeyBuffer& out) const {
        const __m512 vx = _mm512_set1_ps(p.x), vy = _mm512_set1_ps(p.y), vz = _mm512_set1_ps(p.z);
        const __m512i vbody = _mm512_set1_epi32(int(p.body)), va = _mm512_set1_epi32(int(p.point));
        const float* x = grid.x.data(); const float* y = grid.y.data(); const float* z = grid.z.data();
        const uint32_t* body = grid.body.data();
        uint64_t* const first = out.room(end - begin + 16);
        uint64_t* dst = first;
        for (uint32_t j = begin;; j += 16) {
            const uint32_t left = end - j;
            const __mmask16 load = __mmask16(_bzhi_u32(0xffffu, left < 16 ? left : 16));
            __mmask16 other = _mm512_mask_cmpneq_epi32_mask(load, _mm512_maskz_loadu_epi32(load, body + j), vbody);
            const __m512i b = _mm512_maskz_loadu_epi32(other, point_of_slot + j);
            if (IndexRule) other = _mm512_mask_cmpgt_epu32_mask(other, b, va);
            const __m512 dx = _mm512_sub_ps(vx, _mm512_maskz_loadu_ps(other, x + j));
            const __m512 dy = _mm512_sub_ps(vy, _mm512_maskz_loadu_ps(other, y + j));
            const __m512 dz = _mm512_sub_ps(vz, _mm512_maskz_loadu_ps(other, z + j));
            const __m512 d2 = _mm512_add_ps(_mm512_add_ps(_mm512_mul_ps(dx, dx), _mm512_mul_ps(dy, dy)),
                                            _mm512_mul_ps(dz, dz));
            const __mmask16 hit = _mm512_mask_cmp_ps_mask(other, d2, _mm512_set1_ps(rs2), _CMP_LT_OQ);
            const __mmask16 sure = _mm512_mask_cmp_ps_mask(hit, d2, _mm512_set1_ps(inside2), _CMP_LT_OQ);
            // Keys (min << 32) | max of the sure hits: interleaving (max, min) gives 64-bit keys
            // of lanes 0, 1, 4, 5, ... (unpacklo) and 2, 3, 6, 7, ... (unpackhi); each half is
            // compressed into the buffer with the matching bits of the mask.
            const __mmask16 below = _mm512_cmplt_epu32_mask(b, va);
            const __m512i lo = _mm512_mask_blend_epi32(below, va, b), hi = _mm512_mask_blend_epi32(below, b, va);
            const __m512i keys_even = _mm512_maskz_unpacklo_epi32(0xffff, hi, lo);
            const __m512i keys_odd = _mm512_maskz_unpackhi_epi32(0xffff, hi, lo);
            const unsigned sure_even = _pext_u32(sure, 0x3333u), sure_odd = _pext_u32(sure, 0xccccu);
            _mm512_storeu_si512(dst, _mm512_maskz_compress_epi64(__mmask8(sure_even), keys_even));
            dst += __builtin_popcount(sure_even);
            _mm512_storeu_si512(dst, _mm512_maskz_compress_epi64(__mmask8(sure_odd), keys_odd));
            dst += __builtin_popcount(sure_odd);
            if (const unsigned shell = unsigned(hit) & ~unsigned(sure)) [[unlikely]] {
                alignas(64) uint32_t ids[16];
                _mm512_store_si512(ids, b);
                for (unsigned m = shell; m; m &= m - 1) {
                    const uint32_t id = ids[__builtin_ctz(m)];
                    if (is_pair(p.point, id)) *dst++ = pair_key(p.point, id);
                }
            }
            if (left <= 16) break;
        }
        out.advance(size_t(dst - first));
    }
#endif

    // Candidates in slots [begin, end) of probe p, with the kernel of path P.
    template <bool IndexRule, SimdPath P>
    void segment(SimdTag<P>, const Probe& p, uint32_t begin, uint32_t end, KeyBuffer& out) const {
#if defined(__x86_64__)
        if constexpr (P == SimdPath::avx512) {
            segment_avx512<IndexRule>(p, begin, end, out);
            return;
        }
#endif
        segment_scalar<IndexRule>(p, begin, end, out); // AVX2 too: the branch-free compress is AVX-512
    }

    // Open space: the half shell of every point of cell c. Its rows are those of
    // grid_rows::rows_around (the own row (cy, cz) and the neighbours toward the point's halves
    // in y and z) from the own row on: the rest of the own row after the point, then (upper half
    // in y) row (cy + 1, cz), then (upper half in z) the two rows at cz + 1. The halves are
    // decided by rows_around's test (in_upper_half); the row bounds are shared by the cell's
    // points.
    template <SimdPath P>
    void half_shell_of_cell(SimdTag<P> simd, int64_t c, KeyBuffer& out) const {
        const uint32_t first = grid.start(c), last = grid.start(c + 1);
        if (first == last) return;
        const int64_t nx = grid.dims[0], nxy = grid.dims[0] * grid.dims[1];
        const int64_t cy = (c / nx) % grid.dims[1], cz = c / nxy;
        auto row_end = [&](int64_t centre) { return grid.start(centre + 2); };
        auto row_begin = [&](int64_t centre) { return grid.start(centre - 1); };
        const uint32_t own_end = row_end(c);
        for (uint32_t s = first; s < last; ++s) {
            const Probe p = probe(s);
            const bool upper_y = grid_rows::in_upper_half(grid, p.y, 1, cy);
            const bool upper_z = grid_rows::in_upper_half(grid, p.z, 2, cz);
            segment<false>(simd, p, s + 1, own_end, out);
            if (upper_y) segment<false>(simd, p, row_begin(c + nx), row_end(c + nx), out);
            if (upper_z) {
                const int64_t low_y = upper_y ? c + nxy : c + nxy - nx;
                segment<false>(simd, p, row_begin(low_y), row_end(low_y), out);
                segment<false>(simd, p, row_begin(low_y + nx), row_end(low_y + nx), out);
            }
        }
    }

    // Periodic: all 4 rows of slot s, with the index rule.
    template <SimdPath P>
    void all_rows_of_slot(SimdTag<P> simd, uint32_t s, KeyBuffer& out) const {
        const Probe p = probe(s);
        const grid_rows::RowRanges rows = grid_rows::rows_around(grid, p.x, p.y, p.z);
        for (int r = 0; r < 4; ++r) segment<true>(simd, p, rows.begin[r], rows.end[r], out);
    }
};

// One bucket's keys (i in [first, first + 1 << bucket_bits)) in (i, j) order into the output:
// a counting sort by i into `sorted` (a few kB: in cache), an insertion sort of the whole
// (then nearly sorted) bucket, whose moves stay inside each i's few pairs, and one sequential
// write of the pairs.
void write_bucket(const uint64_t* keys, size_t count, uint32_t first, int64_t* pairs,
                  std::vector<uint32_t>& cursor, std::vector<uint64_t>& sorted) {
    constexpr uint32_t span = 1u << bucket_bits;
    cursor.assign(span + 1, 0);
    sorted.resize(count);
    for (size_t k = 0; k < count; ++k) ++cursor[uint32_t(keys[k] >> 32) - first + 1];
    for (uint32_t v = 0; v < span; ++v) cursor[v + 1] += cursor[v];
    for (size_t k = 0; k < count; ++k) sorted[cursor[uint32_t(keys[k] >> 32) - first]++] = keys[k];
    for (size_t k = 1; k < count; ++k) {
        const uint64_t key = sorted[k];
        size_t m = k;
        for (; m > 0 && sorted[m - 1] > key; --m) sorted[m] = sorted[m - 1];
        sorted[m] = key;
    }
    for (size_t k = 0; k < count; ++k) {
        pairs[2 * k] = int64_t(sorted[k] >> 32);
        pairs[2 * k + 1] = int64_t(sorted[k] & 0xffffffffu);
    }
}

} // namespace

size_t find_neighbour_pairs_into(const double* points, size_t n, const NeighbourQuery& q,
                                 const PairAllocator& allocate) {
    const double r = q.radius;
    if (!(r > 0.0) || !std::isfinite(r))
        throw std::invalid_argument("radius must be a positive finite number, got " + std::to_string(r));
    // Ghosts at most 7 per point; slots are 32-bit with headroom for 16-wide loops.
    if (n > size_t(std::numeric_limits<uint32_t>::max() / 16))
        throw std::invalid_argument("too many points for 32-bit indices");
    const int threads = q.threads > 0 ? q.threads : omp_get_max_threads();

    const bool periodic = q.box != nullptr;
    double box[3] = {0, 0, 0};
    if (periodic)
        for (int a = 0; a < 3; ++a) {
            box[a] = q.box[a];
            if (!std::isfinite(box[a]) || !(box[a] > 2.0 * r))
                throw std::invalid_argument("box edges must be finite and more than twice the radius (" +
                                            std::to_string(2.0 * r) + "), got " + std::to_string(box[a]));
        }
    // Finite check and bounding box in one pass.
    bool finite = true;
    double lo[3] = {0, 0, 0}, hi[3] = {0, 0, 0};
    if (n > 0)
        for (int a = 0; a < 3; ++a) lo[a] = hi[a] = points[a];
#pragma omp parallel for num_threads(threads) reduction(&& : finite) reduction(min : lo[:3]) reduction(max : hi[:3])
    for (size_t i = 0; i < n; ++i)
        for (int a = 0; a < 3; ++a) {
            const double v = points[3 * i + size_t(a)];
            finite = finite && std::isfinite(v);
            lo[a] = std::min(lo[a], v);
            hi[a] = std::max(hi[a], v);
        }
    if (!finite) throw std::invalid_argument("points must be finite (found NaN or infinity)");

    std::vector<double> wrapped;
    const double* c = points; // coordinates the distances are taken from
    if (periodic) {
        wrapped.resize(3 * n);
#pragma omp parallel for num_threads(threads)
        for (size_t k = 0; k < 3 * n; ++k) {
            const double L = box[k % 3];
            double v = points[k] - L * std::floor(points[k] / L);
            if (!(v < L)) v = 0.0; // rounding of a point just below a multiple of L
            wrapped[k] = v;
        }
        c = wrapped.data();
        for (int a = 0; a < 3; ++a) { lo[a] = 0.0; hi[a] = box[a]; }
    }
    if (n < 2) {
        allocate(0);
        return 0;
    }

    // Bounding box (periodic: the box itself) -> float origin and extent.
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
    NeighbourWorkspace& work = thread_workspace();
    std::vector<uint32_t>& body = work.body;
    body.resize(n);
    if (q.groups) {
        std::vector<int64_t> ids(q.groups, q.groups + n);
        std::sort(ids.begin(), ids.end());
        ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
#pragma omp parallel for num_threads(threads)
        for (size_t i = 0; i < n; ++i)
            body[i] = uint32_t(std::lower_bound(ids.begin(), ids.end(), q.groups[i]) - ids.begin());
    }

    // Float positions of the points (and the body ids without groups), then the ghosts (periodic).
    // Few parallel loops: each ends on a barrier, which costs a time slice when the machine is
    // oversubscribed and a thread of the team was descheduled.
    std::vector<float>& fx = work.fx;
    std::vector<float>& fy = work.fy;
    std::vector<float>& fz = work.fz;
    fx.resize(n); fy.resize(n); fz.resize(n);
    const bool own_bodies = q.groups == nullptr;
#pragma omp parallel for num_threads(threads)
    for (size_t i = 0; i < n; ++i) {
        if (own_bodies) body[i] = uint32_t(i);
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
    // Point index per slot (open space: the grid's own slot -> input element map).
    const uint32_t* point_of_slot = grid.sorted_atom.data();
    if (periodic) {
        std::vector<uint32_t>& ghost_point = work.point_of_slot;
        ghost_point.resize(total);
#pragma omp parallel for num_threads(threads)
        for (size_t s = 0; s < total; ++s) {
            const uint32_t e = grid.sorted_atom[s];
            ghost_point[s] = e < n ? e : ghost_of[e - n];
        }
        point_of_slot = ghost_point.data();
    }
    const double r2 = r * r;
    // Candidates whose float distance is below r - margin are pairs; those between r - margin
    // and rs are decided in double precision (a thin shell: few of them).
    const double margin = rs - r;
    const float inside2 = r > 2.0 * margin ? float((r - 2.0 * margin) * (r - 2.0 * margin)) : 0.0f;
    auto exact_d2 = [&](uint32_t i, uint32_t j) { // double precision, minimum image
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
    auto is_pair = [&](uint32_t i, uint32_t j) { return exact_d2(i, j) < r2; };
    const PairScan<decltype(is_pair)> scan{grid, point_of_slot, rs_float * rs_float, inside2, is_pair};

    std::vector<KeyBuffer>& found = work.found;
    if (found.size() < size_t(threads)) found.resize(size_t(threads));
    const size_t buckets = ((n - 1) >> bucket_bits) + 1;
    std::vector<uint64_t>& bucket_start = work.bucket_start; // [bucket * team + thread]
    KeyBuffer& all_keys = work.bucketed; // (a thread_local: bound here, on the calling thread)
    const size_t T = size_t(threads); // a smaller team leaves its missing threads' counts at 0
    bucket_start.assign(buckets * T + 1, 0);
    const SimdPath simd_choice = simd_path(); // the pass's one SIMD dispatch (simd.hpp)
#pragma omp parallel num_threads(threads)
    {
        const size_t t = size_t(omp_get_thread_num());
        // Cells (periodic: slots) are handed out in chunks as threads get to them: a thread that
        // shares its core with another process does less. The keys' order in the buffers does
        // not matter (sorted below).
        KeyBuffer& mine = found[t];
        mine.clear();
        with_simd_path(simd_choice, [&](auto simd) {
            if (periodic) {
#pragma omp for schedule(dynamic, 1024) nowait
                for (size_t s = 0; s < total; ++s)
                    if (grid.sorted_atom[s] < n) scan.all_rows_of_slot(simd, uint32_t(s), mine); // ghosts are only found
            } else {
#pragma omp for schedule(dynamic, 256) nowait
                for (int64_t c = 0; c < grid.cell_count(); ++c) scan.half_shell_of_cell(simd, c, mine);
            }
        });
        // Keys per bucket counted in the thread's own array, then published once per bucket.
        std::vector<uint64_t> cursor(buckets, 0);
        for (size_t k = 0; k < mine.size(); ++k) ++cursor[mine.data()[k] >> (32 + bucket_bits)];
        for (size_t b = 0; b < buckets; ++b) bucket_start[b * T + t + 1] = cursor[b];
#pragma omp barrier
#pragma omp single
        {
            for (size_t k = 1; k < bucket_start.size(); ++k) bucket_start[k] += bucket_start[k - 1];
            all_keys.clear();
            all_keys.room(bucket_start.back());
            all_keys.advance(bucket_start.back());
        }
        // Stable scatter into buckets (bucket, then thread).
        uint64_t* bucketed = all_keys.data();
        for (size_t b = 0; b < buckets; ++b) cursor[b] = bucket_start[b * T + t];
        for (size_t k = 0; k < mine.size(); ++k) {
            const uint64_t key = mine.data()[k];
            bucketed[cursor[key >> (32 + bucket_bits)]++] = key;
        }
    }
    const size_t pair_count = all_keys.size();
    const PairArrays into = allocate(pair_count);
    const uint64_t* bucketed = all_keys.data();
#pragma omp parallel num_threads(threads)
    {
        std::vector<uint32_t> cursor;
        std::vector<uint64_t> sorted;
#pragma omp for schedule(dynamic, 16) nowait
        for (size_t b = 0; b < buckets; ++b) {
            const uint64_t first = bucket_start[b * T], last = bucket_start[(b + 1) * T];
            write_bucket(bucketed + first, last - first, uint32_t(b << bucket_bits), into.pairs + 2 * first, cursor, sorted);
            if (into.distance)
                for (uint64_t k = first; k < last; ++k)
                    into.distance[k] = std::sqrt(exact_d2(uint32_t(into.pairs[2 * k]), uint32_t(into.pairs[2 * k + 1])));
        }
    }
    return pair_count;
}

NeighbourPairs find_neighbour_pairs(const double* points, size_t n, const NeighbourQuery& q) {
    NeighbourPairs out;
    find_neighbour_pairs_into(points, n, q, [&](size_t count) {
        out.pairs.resize(2 * count);
        if (q.distances) out.distance.resize(count);
        return PairArrays{out.pairs.data(), q.distances ? out.distance.data() : nullptr};
    });
    return out;
}

void release_neighbour_workspace() { thread_workspace() = NeighbourWorkspace{}; }

} // namespace declash
