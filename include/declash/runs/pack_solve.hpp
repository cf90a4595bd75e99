// The pack run loop and --remove-unresolved: what run_pack_job and the bilayer run call after
// the scene is built.
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include "declash/engine/solver.hpp"
#include "declash/io/pack_input.hpp"

namespace declash {

// Runs the solver until the packing rests, the iteration cap, or no progress: the count of
// molecules in clash or out of their regions has not reached a new low for `stall_iterations`.
// With `passes_test` given, also until it returns true: it is asked after steps that found no
// collision but molecules out of place (the solver's test of a region is stricter than Packmol's,
// which passes an atom whose penalty is below precision), at the 1st, 2nd, 4th, 8th and 16th such step
// and every 16th after, so it costs a few checks in a tail of such steps.
struct PackRunResult {
    RunResult run;
    bool stalled = false;      // stopped for lack of progress
    bool passed_test = false;  // stopped because passes_test returned true
    uint32_t best_unresolved = 0; // lowest count of colliding + out-of-region molecules seen
};
PackRunResult run_pack(StepSolver& solver, uint32_t stall_iterations,
                       const std::function<void(const StepStatus&, double seconds)>& progress,
                       const std::function<bool()>& passes_test = {});

// Removes the molecules with gone[m] != 0 from pack (and from the per-atom x, y, z if given).
void remove_molecules(PackScene& pack, const std::vector<uint8_t>& gone, std::vector<float>* x = nullptr,
                      std::vector<float>* y = nullptr, std::vector<float>* z = nullptr);

// --remove-unresolved: removes free molecules, the most violating first, until no violation is
// left (fixed molecules are never removed). Returns the removed molecules' indices (ascending,
// in the scene as it was); pack and x, y, z (per atom) lose them.
std::vector<uint32_t> remove_unresolved(const PackInput& input, PackScene& pack,
                                        std::vector<float>& x, std::vector<float>& y,
                                        std::vector<float>& z, int threads);

} // namespace declash
