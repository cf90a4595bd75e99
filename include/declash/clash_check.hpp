// Clash check: pairs of atoms of different bodies (molecules or residues) closer than a
// tolerance, the closest of them, and the minimum distance. Used by `declash check` and to
// verify every result the solver writes.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace declash {

struct ClashPair {
    uint32_t atom_a = 0, atom_b = 0; // input atom indices, atom_a < atom_b
    float distance = 0;              // Å
};

struct ClashReport {
    uint64_t atoms = 0;
    uint64_t bodies = 0;            // distinct body ids
    uint64_t clash_pairs = 0;       // unordered pairs closer than the tolerance
    uint64_t bodies_in_clash = 0;   // bodies with at least one clashing atom
    float tolerance = 0;            // Å
    float search_radius = 0;        // Å, min_distance is exact when it is below this
    bool has_min_distance = false;  // false: no two bodies come within search_radius
    float min_distance = 0;         // Å, closest pair of atoms of different bodies
    std::vector<ClashPair> closest; // ascending distance, at most `keep` pairs below the tolerance
};

// body[i] identifies the rigid body of atom i; pairs within one body never count.
ClashReport find_clashes(const float* x, const float* y, const float* z, const uint32_t* body,
                         size_t atoms, float tolerance, size_t keep, int threads);

} // namespace declash
