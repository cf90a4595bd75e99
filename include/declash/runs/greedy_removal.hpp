// The last step of --remove-unresolved (pack, bilayer and resolve): which molecules to remove so
// that no violation is left among the rest.
#pragma once

#include <cstdint>
#include <utility>
#include <vector>

namespace declash {

// score[m]: the violations of molecule m (the violating pairs it is in, plus any of its own, such
// as atoms outside its region); pairs: the violating pairs of molecules, one entry per atom pair
// (so repeats), each counted in both molecules' scores. Greedy: removes the molecule of the
// highest score (the lowest index among equals) that is not fixed, takes its pairs off its
// partners' scores, and repeats until no molecule that may be removed has a score left. Returns
// gone (1: removed); fixed[m] != 0 is never removed (pairs of two fixed molecules stay).
std::vector<uint8_t> greedy_removal(std::vector<uint32_t> score, const std::vector<std::pair<uint32_t, uint32_t>>& pairs,
                                    const std::vector<uint8_t>& fixed);

} // namespace declash
