// Contact pass: for every atom, every atom of another molecule within the contact distance, and
// the force law's per-atom force and torque (thesis Alg. 4.4 and eq. 4.1 for the `thesis` model).
//
// Each atom accumulates only its own force (the "full shell": every pair is visited from both
// sides). That keeps writes private to the atom, so no atomics are needed and the result does not
// depend on the thread count. Newton's third-law half shell was measured slower once vectorised
// (shared/DESIGN.md). The force law is a template parameter and each contact goes through
// add_contact, so the grid and brute-force passes differ only in how they find candidates.
#include "declash/contacts.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>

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

struct Accumulator {
    float sum[3] = {0, 0, 0};   // law-specific weighted direction sum
    float dirs[3] = {0, 0, 0};  // sum of unit directions
    uint32_t contacts = 0;
    float overlap2 = 0;         // sum of squared overlaps
};

// Thesis eq. 4.1: strength = 1 / (d^2 + |local|^2); force += dir * strength * k_force;
// torque += cross(local, dir) * k_torque (summed per contact = cross(local, sum of dirs)).
struct ThesisLaw {
    float k_force, k_torque;
    void pair(Accumulator& acc, float local2, const float dir[3], const float centre_dir[3], float d,
              float d2, float threshold) const {
        (void)d; (void)centre_dir; (void)threshold;
        const float strength = 1.0f / (d2 + local2);
        for (int k = 0; k < 3; ++k) {
            acc.sum[k] += dir[k] * strength;
            acc.dirs[k] += dir[k];
        }
        ++acc.contacts;
    }
    void finish(const Accumulator& acc, const float local[3], AtomContact& out) const {
        float t[3];
        cross(local, acc.dirs, t);
        for (int k = 0; k < 3; ++k) {
            out.force[k] = acc.sum[k] * k_force;
            out.torque[k] = t[k] * k_torque;
        }
        out.contacts = acc.contacts;
        out.overlap2 = acc.overlap2;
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
        for (int k = 0; k < 3; ++k) acc.sum[k] += dir[k] * a + centre_dir[k] * c;
        ++acc.contacts;
    }
    void finish(const Accumulator& acc, const float local[3], AtomContact& out) const {
        float t[3];
        cross(local, acc.sum, t);
        for (int k = 0; k < 3; ++k) {
            out.force[k] = acc.sum[k];
            out.torque[k] = t[k];
        }
        out.contacts = acc.contacts;
        out.overlap2 = acc.overlap2;
    }
};

// Unit vector from the centre of molecule j to that of molecule i (the atom direction when the
// centres coincide).
inline void centre_direction(const ContactInput& in, uint32_t body_i, uint32_t body_j,
                             const float atom_dir[3], float out[3]) {
    const Vec3 d = in.centres[body_i] - in.centres[body_j];
    const float len2 = d.x * d.x + d.y * d.y + d.z * d.z;
    if (len2 > 1e-12f) {
        const float inv = 1.0f / std::sqrt(len2);
        out[0] = d.x * inv; out[1] = d.y * inv; out[2] = d.z * inv;
    } else {
        out[0] = atom_dir[0]; out[1] = atom_dir[1]; out[2] = atom_dir[2];
    }
}

inline void local_of(const ContactInput& in, uint32_t atom, float local[3]) {
    const Vec3& c = in.centres[in.body[atom]];
    local[0] = in.x[atom] - c.x;
    local[1] = in.y[atom] - c.y;
    local[2] = in.z[atom] - c.z;
}

// The contact distance of the pair of input atoms (i, j): the one place it is defined, used by
// the grid and the brute-force pass. Uniform: the thesis's contact distance; per-atom radii:
// r_i + r_j - tolerance (a pair whose threshold is not positive is never in contact).
struct PairThreshold {
    const float* radius; // per input atom, or null
    float uniform;       // Å
    float tolerance;     // Å
    float operator()(uint32_t i, uint32_t j) const {
        return radius ? radius[i] + radius[j] - tolerance : uniform;
    }
    // The largest threshold over all pairs (the search distance of the grid).
    float max(size_t atoms) const {
        if (!radius) return uniform;
        float r = 0.0f;
        for (size_t i = 0; i < atoms; ++i) r = std::max(r, radius[i]);
        return 2.0f * r - tolerance;
    }
};

PairThreshold pair_threshold(const ContactInput& in, const SolverSettings& s) {
    return {in.radius, s.contact_distance, s.radii.tolerance};
}

// Whether a pair at squared distance d2 with this threshold is a contact.
inline bool in_contact(float d2, float threshold) {
    return threshold > 0.0f && d2 < threshold * threshold;
}

// One contact (in_contact is true) of atom i (of body_i) with an atom of body_j at offset
// (dx, dy, dz) = pi - pj.
template <class Law>
inline void add_contact(const ContactInput& in, const Law& law, Accumulator& acc, float local2,
                        uint32_t body_i, uint32_t body_j, float dx, float dy, float dz, float d2,
                        float threshold) {
    const float d = std::sqrt(d2);
    float dir[3], cdir[3];
    contact_direction(dx, dy, dz, d, body_i, body_j, dir);
    centre_direction(in, body_i, body_j, dir, cdir);
    law.pair(acc, local2, dir, cdir, d, d2, threshold);
    acc.overlap2 += (threshold - d) * (threshold - d);
}

template <class Law>
void grid_pass(const CellGrid& g, const ContactInput& in, const MoleculeSubset& subset,
               const PairThreshold& threshold, const Law& law, AtomContact* out, int threads) {
    const float radius = threshold.max(in.atoms); // search distance: the largest threshold
    const int64_t count = int64_t(subset.count);
#pragma omp parallel for num_threads(threads) schedule(dynamic, 8)
    for (int64_t k = 0; k < count; ++k) {
        const uint32_t body_i = subset.molecules[k];
        for (uint32_t i = subset.first_atom[body_i]; i < subset.first_atom[body_i + 1]; ++i) {
            const uint32_t s = g.atom_slot[i];
            float local[3];
            local_of(in, i, local);
            const float local2 = local[0] * local[0] + local[1] * local[1] + local[2] * local[2];
            Accumulator acc;
            for_each_neighbour(g, s, radius, [&](uint32_t j, float dx, float dy, float dz, float d2) {
                const uint32_t body_j = g.body[j];
                if (body_j == body_i) return;
                // The search used the largest threshold: keep the pairs within their own.
                const float t = in.radius ? threshold(i, g.sorted_atom[j]) : radius;
                if (in.radius && !in_contact(d2, t)) return;
                if (subset.touched && !subset.evaluated[body_j])
                    std::atomic_ref<uint8_t>(subset.touched[body_j]).store(1, std::memory_order_relaxed);
                add_contact(in, law, acc, local2, body_i, body_j, dx, dy, dz, d2, t);
            });
            law.finish(acc, local, out[i]);
        }
    }
}

template <class Law>
void brute_pass(const ContactInput& in, const PairThreshold& threshold, const Law& law,
                AtomContact* out, int threads) {
    const int64_t n = int64_t(in.atoms);
    const float radius = threshold.max(in.atoms);
    const float r2 = radius * radius;
#pragma omp parallel for num_threads(threads) schedule(dynamic, 64)
    for (int64_t i = 0; i < n; ++i) {
        const uint32_t body_i = in.body[i];
        float local[3];
        local_of(in, uint32_t(i), local);
        const float local2 = local[0] * local[0] + local[1] * local[1] + local[2] * local[2];
        const float xi = in.x[i], yi = in.y[i], zi = in.z[i];
        Accumulator acc;
        for (int64_t j = 0; j < n; ++j) {
            const float dx = xi - in.x[j], dy = yi - in.y[j], dz = zi - in.z[j];
            const float d2 = dx * dx + dy * dy + dz * dz;
            if (d2 >= r2 || in.body[j] == body_i) continue;
            const float t = threshold(uint32_t(i), uint32_t(j));
            if (in.radius && !in_contact(d2, t)) continue;
            add_contact(in, law, acc, local2, body_i, in.body[j], dx, dy, dz, d2, t);
        }
        law.finish(acc, local, out[i]);
    }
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
    return pair_threshold(in, settings).max(in.atoms);
}

void contacts_grid(const CellGrid& grid, const ContactInput& in, const MoleculeSubset& subset,
                   const SolverSettings& settings, AtomContact* out, int threads) {
    with_law(settings, [&](const auto& law) {
        grid_pass(grid, in, subset, pair_threshold(in, settings), law, out, threads);
    });
}

void contacts_brute_force(const ContactInput& in, const SolverSettings& settings, AtomContact* out,
                          int threads) {
    with_law(settings, [&](const auto& law) {
        brute_pass(in, pair_threshold(in, settings), law, out, threads);
    });
}

} // namespace declash
