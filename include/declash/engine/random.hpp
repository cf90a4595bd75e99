// Seeded, portable random numbers: the same seed gives the same scene on every platform
// (std::uniform_real_distribution is implementation-defined, so it is not used).
#pragma once

#include <cstdint>

namespace declash {

// xoshiro256** seeded through SplitMix64 (public-domain algorithms by Blackman and Vigna).
class Random {
public:
    explicit Random(uint64_t seed);
    uint64_t next_u64();
    double uniform();                   // [0, 1), 53 random bits
    uint64_t below(uint64_t bound);     // [0, bound), bound > 0, unbiased

private:
    uint64_t s_[4];
};

} // namespace declash
