// greedy_removal (see runs/greedy_removal.hpp): a lazy max-heap of scores.
#include "declash/runs/greedy_removal.hpp"

#include <algorithm>

namespace declash {

std::vector<uint8_t> greedy_removal(std::vector<uint32_t> score, const std::vector<std::pair<uint32_t, uint32_t>>& pairs,
                                    const std::vector<uint8_t>& fixed) {
    const size_t molecules = score.size();
    std::vector<std::vector<uint32_t>> partners(molecules);
    for (const auto& [a, b] : pairs) {
        partners[a].push_back(b);
        partners[b].push_back(a);
    }
    std::vector<uint8_t> gone(molecules, 0);
    std::vector<std::pair<uint32_t, uint32_t>> heap; // (score, -index) max-heap, lazy
    auto key = [&](uint32_t m) { return std::make_pair(score[m], uint32_t(molecules - 1 - m)); };
    for (uint32_t m = 0; m < molecules; ++m)
        if (score[m] > 0 && !fixed[m]) heap.push_back(key(m));
    std::make_heap(heap.begin(), heap.end());
    while (!heap.empty()) {
        std::pop_heap(heap.begin(), heap.end());
        const auto top = heap.back();
        heap.pop_back();
        const uint32_t m = uint32_t(molecules - 1 - top.second);
        if (gone[m] || score[m] != top.first || score[m] == 0) continue; // stale
        gone[m] = 1;
        for (uint32_t p : partners[m])
            if (!gone[p] && score[p] > 0) {
                --score[p];
                if (!fixed[p] && score[p] > 0) {
                    heap.push_back(key(p));
                    std::push_heap(heap.begin(), heap.end());
                }
            }
        score[m] = 0;
    }
    return gone;
}

} // namespace declash
