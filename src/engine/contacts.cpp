// Contact pass: for every atom, every atom of another molecule within the contact distance, and
// the force law's per-atom force and torque (thesis Alg. 4.4 and eq. 4.1 for the `thesis` model),
// summed per molecule in the same pass (thesis: a separate "sum forces" shader with atomics).
//
// Hot path: the largest stage of an iteration. The pass walks molecules (Morton-sorted, so
// neighbouring molecules are near in memory), and within each molecule its atoms in order; each
// atom finds its candidates in the 2 x 2 x-rows of the grid around it (cell_grid.hpp). The per-molecule sum
// is a plain sequential sum over the molecule's atoms: no atomics, nothing stored per atom.
//
// Each atom accumulates only its own force (the "full shell": every pair is visited from both
// sides). That keeps writes private to the atom, so no atomics are needed and the result does not
// depend on the thread count. Newton's third-law half shell was measured slower once vectorised
// (shared/DESIGN.md). The force law is a template parameter and each contact goes through
// add_contact, so the grid and brute-force passes differ only in how they find candidates.
//
// Periodic boxes: the grid pass reads candidates from a periodic grid (ghost images in its
// padding, cell_grid.hpp), so dx is already the minimum-image difference; the brute force takes
// d = r_i - r_j - L round((r_i - r_j) / L). Lever arms come from the real (unwrapped) positions
// and the overlap law's centre direction is taken to the same image of the other molecule as
// the atom pair (the integer image counts of the two slots; -round(...) in the brute force), so
// molecules larger than half the box are still pushed consistently. The open-space passes are
// separate instantiations (template bool), unchanged.
#include "declash/engine/contacts.hpp"
#include "declash/engine/unit_cell.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <stdexcept>
#include <vector>

namespace declash {

namespace {

// Unit vector from atom j to atom i. Coincident atoms (d = 0) get a direction that depends only
// on which molecule has the lower index, so the two molecules are still pushed apart.
inline void contact_direction(float dx, float dy, float dz, float d, uint32_t body_i,
                              uint32_t body_j, float dir[3]) {
    if (d > 1e-6f) {
        const float inv = 1.0f / d;
        dir[0] = dx * inv; dir[1] = dy * inv; dir[2] = dz * inv;
    } else {
        dir[0] = body_i < body_j ? -1.0f : 1.0f; dir[1] = 0.0f; dir[2] = 0.0f;
    }
}

inline void cross(const float a[3], const float b[3], float out[3]) {
    out[0] = a[1] * b[2] - a[2] * b[1];
    out[1] = a[2] * b[0] - a[0] * b[2];
    out[2] = a[0] * b[1] - a[1] * b[0];
}

// An atom's per-contact terms are summed in 64-bit fixed point (2^-32 Å, or Å^2), so its sums
// do not depend on the order its candidates come in: a full grid pass, an active-set pass and
// (in open space) the brute force give the same bits, and so would any split of the atoms
// between processes. Each term is truncated toward zero to the unit (a float times 2^32 is
// exact). Every term is bounded by the settings' ranges (settings.cpp): pushes and overlaps by
// the contact distance (<= 20 Å, radii <= 3x van der Waals), unit directions by 1, and the
// thesis law's strength is capped at 2^20 below; so no term nears 2^31 and no sum of a
// realistic atom's contacts can overflow.
inline int64_t to_fixed(float v) { return int64_t(v * 0x1p32f); }
inline float from_fixed(int64_t v) { return float(double(v) * 0x1p-32); }

struct Accumulator {
    int64_t sum[3] = {0, 0, 0};   // law-specific weighted direction sum (fixed point)
    int64_t dirs[3] = {0, 0, 0};  // sum of unit directions (fixed point)
    uint32_t contacts = 0;
    int64_t overlap2 = 0;         // sum of squared overlaps (fixed point)
};

// Thesis eq. 4.1: strength = 1 / (d^2 + |local|^2); force += dir * strength * k_force;
// torque += cross(local, dir) * k_torque (summed per contact = cross(local, sum of dirs)).
struct ThesisLaw {
    float k_force, k_torque;
    void pair(Accumulator& acc, float local2, const float dir[3], const float centre_dir[3], float d,
              float d2, float threshold) const {
        (void)d; (void)centre_dir; (void)threshold;
        const float strength = std::min(1.0f / (d2 + local2), 0x1p20f);
        for (int k = 0; k < 3; ++k) {
            acc.sum[k] += to_fixed(dir[k] * strength);
            acc.dirs[k] += to_fixed(dir[k]);
        }
        ++acc.contacts;
    }
    void finish(const Accumulator& acc, const float local[3], AtomContact& out) const {
        const float dirs[3] = {from_fixed(acc.dirs[0]), from_fixed(acc.dirs[1]), from_fixed(acc.dirs[2])};
        float t[3];
        cross(local, dirs, t);
        for (int k = 0; k < 3; ++k) {
            out.force[k] = from_fixed(acc.sum[k]) * k_force;
            out.torque[k] = t[k] * k_torque;
        }
        out.contacts = acc.contacts;
        out.overlap2 = from_fixed(acc.overlap2);
    }
};

// Overlap model: each atom of a pair moves half the way out of the overlap (plus a skin), along
// a blend of the atom-atom direction and the direction between the molecules' centres. The
// centre term matters for entangled molecules (tails crossing): there the atom directions of
// the many contacts cancel and pure atom pushes leave both molecules stuck, while every contact
// between two molecules agrees on the centre direction.
struct OverlapLaw {
    float skin;        // Å, the push aims at the pair's contact distance + skin
    float centre_part; // weight of the centre-centre direction in [0, 1]
    void pair(Accumulator& acc, float local2, const float dir[3], const float centre_dir[3], float d,
              float d2, float threshold) const {
        (void)local2; (void)d2;
        const float push = 0.5f * (threshold + skin - d);
        const float a = push * (1.0f - centre_part), c = push * centre_part;
        for (int k = 0; k < 3; ++k) acc.sum[k] += to_fixed(dir[k] * a + centre_dir[k] * c);
        ++acc.contacts;
    }
    void finish(const Accumulator& acc, const float local[3], AtomContact& out) const {
        const float sum[3] = {from_fixed(acc.sum[0]), from_fixed(acc.sum[1]), from_fixed(acc.sum[2])};
        float t[3];
        cross(local, sum, t);
        for (int k = 0; k < 3; ++k) {
            out.force[k] = sum[k];
            out.torque[k] = t[k];
        }
        out.contacts = acc.contacts;
        out.overlap2 = from_fixed(acc.overlap2);
    }
};

// Unit vector from the centre of molecule j to that of molecule i (the atom direction when the
// centres coincide). Periodic: j's centre at the image of the pair, shift = c_j - that image.
template <bool Periodic>
inline void centre_direction(const ContactInput& in, uint32_t body_i, uint32_t body_j,
                             const float shift[3], const float atom_dir[3], float out[3]) {
    Vec3 d = in.centres[body_i] - in.centres[body_j];
    if constexpr (Periodic) {
        d.x += shift[0]; d.y += shift[1]; d.z += shift[2];
    } else {
        (void)shift;
    }
    const float len2 = d.x * d.x + d.y * d.y + d.z * d.z;
    if (len2 > 1e-12f) {
        const float inv = 1.0f / std::sqrt(len2);
        out[0] = d.x * inv; out[1] = d.y * inv; out[2] = d.z * inv;
    } else {
        out[0] = atom_dir[0]; out[1] = atom_dir[1]; out[2] = atom_dir[2];
    }
}

// The contact distance of the pair of atoms (i, j): the one place it is defined, used by the
// grid and the brute-force pass. Uniform: the thesis's contact distance; per-atom radii:
// max(r_i + r_j - tolerance, floor) (a pair whose threshold is not positive is never in contact).
struct PairThreshold {
    const float* radius; // per atom, or null
    float max_radius;    // Å, the largest of radius[]
    float uniform;       // Å
    float tolerance;     // Å
    float floor;         // Å, the least threshold with radii (0: none)
    float operator()(uint32_t i, uint32_t j) const {
        return radius ? std::max(radius[i] + radius[j] - tolerance, floor) : uniform;
    }
    // The largest threshold over all pairs (the search distance of the grid).
    float max() const { return radius ? std::max(2.0f * max_radius - tolerance, floor) : uniform; }
};

PairThreshold pair_threshold(const ContactInput& in, const SolverSettings& s) {
    return {in.radius, in.max_radius, s.contact_distance, s.radii.tolerance, s.radii.floor};
}

// Whether a pair at squared distance d2 with this threshold is a contact.
inline bool in_contact(float d2, float threshold) {
    return threshold > 0.0f && d2 < threshold * threshold;
}

// One contact (in_contact is true) of atom i (of body_i) with an atom of body_j at offset
// (dx, dy, dz) = pi - pj (periodic: pj at the minimum image, shift as for centre_direction).
template <bool Periodic, class Law>
inline void add_contact(const ContactInput& in, const Law& law, Accumulator& acc, float local2,
                        uint32_t body_i, uint32_t body_j, float dx, float dy, float dz, float d2,
                        float threshold, const float shift[3]) {
    const float d = std::sqrt(d2);
    float dir[3], cdir[3];
    contact_direction(dx, dy, dz, d, body_i, body_j, dir);
    centre_direction<Periodic>(in, body_i, body_j, shift, dir, cdir);
    law.pair(acc, local2, dir, cdir, d, d2, threshold);
    acc.overlap2 += to_fixed((threshold - d) * (threshold - d));
}

// Every molecule of `subset`: for each of its atoms, position_of(atom, p) gives its position and
// for_candidates(atom, visit) calls visit(atom_j, body_j, dx, dy, dz, d2, shift) for every atom
// within the largest threshold (its own molecule's may be included; periodic: at its minimum
// image, shift[3] = the centre shift of centre_direction, else unused); pairs within their own
// threshold are contacts, which the law turns into the atom's force and torque, summed into the
// molecule's result.
template <bool Periodic, class Law, class Position, class Candidates>
void molecule_pass(const ContactInput& in, const MoleculeSubset& subset,
                   const PairThreshold& threshold, const Law& law, const ContactOutput& out,
                   int threads, Position&& position_of, Candidates&& for_candidates) {
    const int64_t count = int64_t(subset.count);
#pragma omp parallel for num_threads(threads) schedule(dynamic, 8)
    for (int64_t k = 0; k < count; ++k) {
        const uint32_t body_i = subset.molecules[k];
        const Vec3 centre = in.centres[body_i];
        MoleculeContact sum;
        for (uint32_t i = in.first_atom[body_i]; i < in.first_atom[body_i + 1]; ++i) {
            float p[3];
            position_of(i, p);
            const float local[3] = {p[0] - centre.x, p[1] - centre.y, p[2] - centre.z};
            const float local2 = local[0] * local[0] + local[1] * local[1] + local[2] * local[2];
            Accumulator acc;
            for_candidates(i, [&](uint32_t j, uint32_t body_j, float dx, float dy, float dz, float d2,
                                  const float* shift) {
                if (body_j == body_i) return;
                const float t = threshold(i, j);
                if (in.radius && !in_contact(d2, t)) return; // beyond its own threshold
                if (subset.touched && !subset.evaluated[body_j])
                    std::atomic_ref<uint8_t>(subset.touched[body_j]).store(1, std::memory_order_relaxed);
                add_contact<Periodic>(in, law, acc, local2, body_i, body_j, dx, dy, dz, d2, t, shift);
            });
            AtomContact atom{};
            if (acc.contacts > 0) {
                law.finish(acc, local, atom);
                for (int a = 0; a < 3; ++a) {
                    sum.force[a] += atom.force[a];
                    sum.torque[a] += atom.torque[a];
                }
                sum.lever2 += double(local[0]) * local[0] + double(local[1]) * local[1] +
                              double(local[2]) * local[2];
                sum.overlap2 += atom.overlap2;
                ++sum.touching;
                sum.contacts += atom.contacts;
            }
            if (out.atoms) out.atoms[i] = atom;
        }
        out.molecules[body_i] = sum;
    }
}

template <class Tag, class Law>
void grid_pass(Tag simd, const CellGrid& g, const ContactInput& in, const MoleculeSubset& subset,
               const PairThreshold& threshold, const Law& law, const ContactOutput& out,
               int threads) {
    const float radius = threshold.max(); // search distance
    if (!g.periodic) {
        molecule_pass<false>(
            in, subset, threshold, law, out, threads,
            [&](uint32_t i, float p[3]) {
                const uint32_t s = g.atom_slot[i];
                p[0] = g.x[s]; p[1] = g.y[s]; p[2] = g.z[s];
            },
            [&](uint32_t i, auto&& visit) {
                for_each_neighbour(simd, g, g.atom_slot[i], radius,
                                   [&](uint32_t j, float dx, float dy, float dz, float d2) {
                                       visit(g.sorted_atom[j], g.body[j], dx, dy, dz, d2, nullptr);
                                   });
            });
        return;
    }
    // Periodic: the grid holds wrapped images (ghosts in the padding); lever arms come from the
    // real positions, the centre shift from the two slots' image counts.
    if (g.triclinic) {
        const int32_t* image = g.image.data();
        molecule_pass<true>(
            in, subset, threshold, law, out, threads,
            [&](uint32_t i, float p[3]) { p[0] = in.x[i]; p[1] = in.y[i]; p[2] = in.z[i]; },
            [&](uint32_t i, auto&& visit) {
                const uint32_t si = g.atom_slot[i];
                for_each_neighbour(simd, g, si, radius, [&](uint32_t j, float dx, float dy, float dz, float d2) {
                    int32_t dk[3];
                    for (int a = 0; a < 3; ++a)
                        dk[a] = image[3 * size_t(si) + size_t(a)] - image[3 * size_t(j) + size_t(a)];
                    float shift[3];
                    g.image_shift(dk, shift);
                    visit(g.sorted_atom[j], g.body[j], dx, dy, dz, d2, shift);
                });
            });
        return;
    }
    const Vec3 length = in.periodic->length();
    const float L[3] = {length.x, length.y, length.z};
    const int32_t* image = g.image.data();
    molecule_pass<true>(
        in, subset, threshold, law, out, threads,
        [&](uint32_t i, float p[3]) { p[0] = in.x[i]; p[1] = in.y[i]; p[2] = in.z[i]; },
        [&](uint32_t i, auto&& visit) {
            const uint32_t si = g.atom_slot[i];
            for_each_neighbour(simd, g, si, radius, [&](uint32_t j, float dx, float dy, float dz, float d2) {
                float shift[3];
                for (int a = 0; a < 3; ++a)
                    shift[a] = float(image[3 * size_t(si) + size_t(a)] - image[3 * size_t(j) + size_t(a)]) * L[a];
                visit(g.sorted_atom[j], g.body[j], dx, dy, dz, d2, shift);
            });
        });
}

// Both grids of an active-set step, queried at each atom's real position: the resting grid
// (removed entries have NaN coordinates and never pass the distance test), then the active one.
// Periodic: for_each_atom_near moves the point to its image in the box with the formula the
// scatter stores slots with, so dx and the shift (the point's image count minus the slot's) are
// those of the full pass.
template <class Tag, class Law>
void active_set_pass(Tag simd, const ActiveSetGrids& grids, const ContactInput& in,
                     const MoleculeSubset& subset, const PairThreshold& threshold, const Law& law,
                     const ContactOutput& out, int threads) {
    const float radius = threshold.max();
    const CellGrid& rest = *grids.resting;
    const CellGrid& act = *grids.active;
    auto position = [&](uint32_t i, float p[3]) { p[0] = in.x[i]; p[1] = in.y[i]; p[2] = in.z[i]; };
    if (!rest.periodic) {
        molecule_pass<false>(in, subset, threshold, law, out, threads, position,
                             [&](uint32_t i, auto&& visit) {
            const uint32_t body = in.body[i];
            for_each_atom_near(simd, rest, in.x[i], in.y[i], in.z[i], radius, body,
                               [&](uint32_t j, float dx, float dy, float dz, float d2) {
                                   visit(rest.sorted_atom[j], rest.body[j], dx, dy, dz, d2, nullptr);
                               });
            for_each_atom_near(simd, act, in.x[i], in.y[i], in.z[i], radius, body,
                               [&](uint32_t j, float dx, float dy, float dz, float d2) {
                                   visit(grids.active_atom[act.sorted_atom[j]], act.body[j], dx, dy, dz, d2, nullptr);
                               });
        });
        return;
    }
    if (rest.triclinic) {
        molecule_pass<true>(in, subset, threshold, law, out, threads, position,
                            [&](uint32_t i, auto&& visit) {
            const uint32_t body = in.body[i];
            int32_t k[3];
            rest.wrap_counts(in.x[i], in.y[i], in.z[i], k);
            auto scan = [&](const CellGrid& g, auto&& atom_of) {
                const int32_t* image = g.image.data();
                for_each_atom_near(simd, g, in.x[i], in.y[i], in.z[i], radius, body,
                                   [&](uint32_t j, float dx, float dy, float dz, float d2) {
                    int32_t dk[3];
                    for (int a = 0; a < 3; ++a) dk[a] = k[a] - image[3 * size_t(j) + size_t(a)];
                    float shift[3];
                    g.image_shift(dk, shift);
                    visit(atom_of(g.sorted_atom[j]), g.body[j], dx, dy, dz, d2, shift);
                });
            };
            scan(rest, [](uint32_t atom) { return atom; });
            scan(act, [&](uint32_t element) { return grids.active_atom[element]; });
        });
        return;
    }
    const Vec3 length = in.periodic->length();
    const float L[3] = {length.x, length.y, length.z};
    molecule_pass<true>(in, subset, threshold, law, out, threads, position,
                        [&](uint32_t i, auto&& visit) {
        const uint32_t body = in.body[i];
        const int32_t k[3] = {rest.wrap_count(in.x[i], 0), rest.wrap_count(in.y[i], 1),
                              rest.wrap_count(in.z[i], 2)};
        auto scan = [&](const CellGrid& g, auto&& atom_of) {
            const int32_t* image = g.image.data();
            for_each_atom_near(simd, g, in.x[i], in.y[i], in.z[i], radius, body,
                               [&](uint32_t j, float dx, float dy, float dz, float d2) {
                float shift[3];
                for (int a = 0; a < 3; ++a)
                    shift[a] = float(k[a] - image[3 * size_t(j) + size_t(a)]) * L[a];
                visit(atom_of(g.sorted_atom[j]), g.body[j], dx, dy, dz, d2, shift);
            });
        };
        scan(rest, [](uint32_t atom) { return atom; });
        scan(act, [&](uint32_t element) { return grids.active_atom[element]; });
    });
}

template <class Law>
void brute_pass(const ContactInput& in, const PairThreshold& threshold, const Law& law,
                const ContactOutput& out, int threads) {
    const int64_t n = int64_t(in.first_atom[in.molecules]);
    const float radius = threshold.max();
    const float r2 = radius * radius;
    std::vector<uint32_t> all(in.molecules);
    for (size_t m = 0; m < in.molecules; ++m) all[m] = uint32_t(m);
    const MoleculeSubset subset{all.data(), all.size()};
    auto position = [&](uint32_t i, float p[3]) { p[0] = in.x[i]; p[1] = in.y[i]; p[2] = in.z[i]; };
    if (!(in.periodic && in.periodic->enabled())) {
        molecule_pass<false>(in, subset, threshold, law, out, threads, position,
                             [&](uint32_t i, auto&& visit) {
            const float xi = in.x[i], yi = in.y[i], zi = in.z[i];
            for (int64_t j = 0; j < n; ++j) {
                const float dx = xi - in.x[j], dy = yi - in.y[j], dz = zi - in.z[j];
                const float d2 = dx * dx + dy * dy + dz * dz;
                if (d2 < r2 && j != i) visit(uint32_t(j), in.body[j], dx, dy, dz, d2, nullptr);
            }
        });
        return;
    }
    if (in.periodic->triclinic) {
        // Non-orthogonal cell: the shortest image in double precision (unit_cell.hpp).
        const PeriodicBox& box = *in.periodic;
        molecule_pass<true>(in, subset, threshold, law, out, threads, position,
                            [&](uint32_t i, auto&& visit) {
            for (int64_t j = 0; j < n; ++j) {
                double d[3] = {double(in.x[i]) - in.x[j], double(in.y[i]) - in.y[j], double(in.z[i]) - in.z[j]};
                const double raw[3] = {d[0], d[1], d[2]};
                int m[3];
                minimum_image(box, d, m);
                const float f[3] = {float(d[0]), float(d[1]), float(d[2])};
                const float shift[3] = {float(d[0] - raw[0]), float(d[1] - raw[1]), float(d[2] - raw[2])};
                const float d2 = f[0] * f[0] + f[1] * f[1] + f[2] * f[2];
                if (d2 < r2 && j != i) visit(uint32_t(j), in.body[j], f[0], f[1], f[2], d2, shift);
            }
        });
        return;
    }
    // Minimum image, the formula of PeriodicBox: d = r_i - r_j - L * round((r_i - r_j) / L).
    const Vec3 length = in.periodic->length();
    const float L[3] = {length.x, length.y, length.z};
    molecule_pass<true>(in, subset, threshold, law, out, threads, position,
                        [&](uint32_t i, auto&& visit) {
        const float pi[3] = {in.x[i], in.y[i], in.z[i]};
        for (int64_t j = 0; j < n; ++j) {
            const float pj[3] = {in.x[j], in.y[j], in.z[j]};
            float d[3], shift[3];
            for (int a = 0; a < 3; ++a) {
                const float raw = pi[a] - pj[a];
                const float q = std::round(raw / L[a]);
                d[a] = raw - q * L[a];
                shift[a] = -q * L[a];
            }
            const float d2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
            if (d2 < r2 && j != i) visit(uint32_t(j), in.body[j], d[0], d[1], d[2], d2, shift);
        }
    });
}

template <class Pass>
void with_law(const SolverSettings& s, Pass&& pass) {
    if (s.force_model == ForceModel::thesis)
        pass(ThesisLaw{s.thesis.k_force, s.thesis.k_torque});
    else
        pass(OverlapLaw{s.overlap.skin, s.overlap.centre_push});
}

} // namespace

float max_contact_distance(const ContactInput& in, const SolverSettings& settings) {
    return pair_threshold(in, settings).max();
}

void contacts_grid(const CellGrid& grid, const ContactInput& in, const MoleculeSubset& subset,
                   const SolverSettings& settings, const ContactOutput& out, int threads) {
    const bool boxed = in.periodic && in.periodic->enabled();
    if (grid.periodic != boxed || (boxed && (!in.x || !in.y || !in.z)) ||
        (boxed && grid.triclinic != in.periodic->triclinic))
        throw std::invalid_argument(
            "a periodic contact pass needs a periodic grid, the box and the atoms' real positions");
    // The one SIMD dispatch of the pass (simd.hpp): the kernel is fixed at compile time below.
    with_simd_path(simd_path(), [&](auto simd) {
        with_law(settings, [&](const auto& law) {
            grid_pass(simd, grid, in, subset, pair_threshold(in, settings), law, out, threads);
        });
    });
}

void contacts_active_set(const ActiveSetGrids& grids, const ContactInput& in,
                         const MoleculeSubset& subset, const SolverSettings& settings,
                         const ContactOutput& out, int threads) {
    const bool boxed = in.periodic && in.periodic->enabled();
    if (grids.resting->periodic != boxed || grids.active->periodic != boxed || !in.x || !in.y ||
        !in.z || !in.body ||
        (boxed && (grids.resting->triclinic != in.periodic->triclinic ||
                   grids.active->triclinic != in.periodic->triclinic)))
        throw std::invalid_argument(
            "an active-set contact pass needs two grids of the scene's kind and the atoms' real positions");
    with_simd_path(simd_path(), [&](auto simd) {
        with_law(settings, [&](const auto& law) {
            active_set_pass(simd, grids, in, subset, pair_threshold(in, settings), law, out, threads);
        });
    });
}

void contacts_brute_force(const ContactInput& in, const SolverSettings& settings,
                          const ContactOutput& out, int threads) {
    with_law(settings, [&](const auto& law) {
        brute_pass(in, pair_threshold(in, settings), law, out, threads);
    });
}

} // namespace declash
