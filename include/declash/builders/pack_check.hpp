// Packmol's success test on given coordinates (e.g. as written, rounded), and the molecules
// that fail it.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "declash/io/pack_input.hpp"

namespace declash {

// Packmol's success test on per-atom coordinates in molecule order.
struct PackViolation {
    std::string what;  // "distance" or "constraint"
    uint32_t molecule_a = 0, atom_a = 0; // 0-based molecule index and atom within it
    uint32_t molecule_b = 0, atom_b = 0; // distance only
    double value = 0;  // distance (Å) or penalty
    std::string constraint; // constraint only: its text
};
struct PackCheck {
    bool passed = false;
    uint64_t distance_violations = 0;   // pairs with tol^2 - d^2 >= precision (minimum image)
    uint64_t constraint_violations = 0; // atoms with penalty >= precision
    double min_distance = -1;           // Å, closest pair of different molecules (-1: none near)
    double max_distance_measure = 0;    // max(tol^2 - d^2, 0) over pairs
    double max_penalty = 0;             // largest per-atom penalty
    std::vector<PackViolation> worst;   // a few of the worst, distances first
};
PackCheck check_packing(const PackInput& input, const PackScene& pack, const float* x,
                        const float* y, const float* z, int threads);

// Molecules in violation: per molecule, the pairs (too close to another molecule) and atoms
// (outside a region) it takes part in, by Packmol's measures, from all violating pairs.
struct PackUnresolved {
    std::vector<uint32_t> score; // per molecule: violating pairs + atoms outside
    std::vector<std::pair<uint32_t, uint32_t>> pairs; // violating molecule pairs (with repeats)
    std::vector<uint64_t> per_structure; // molecules with a violation, per structure
};
PackUnresolved find_unresolved(const PackInput& input, const PackScene& pack, const float* x,
                               const float* y, const float* z, int threads);

} // namespace declash
