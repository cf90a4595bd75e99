// The run-time choice of the kernels' SIMD path (engine/simd.hpp).
#include "declash/engine/simd.hpp"

#include <atomic>
#include <cstdlib>
#include <stdexcept>
#include <string>

namespace declash {

const char* to_string(SimdPath path) {
    switch (path) {
    case SimdPath::avx512: return "avx512";
    case SimdPath::avx2: return "avx2";
    case SimdPath::scalar: break;
    }
    return "scalar";
}

std::optional<SimdPath> parse_simd_path(std::string_view name) {
    for (SimdPath p : {SimdPath::scalar, SimdPath::avx2, SimdPath::avx512})
        if (name == to_string(p)) return p;
    return std::nullopt;
}

bool cpu_supports(SimdPath path) {
#if defined(__x86_64__) || defined(__i386__)
    __builtin_cpu_init();
    switch (path) {
    case SimdPath::avx512:
        return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq") &&
               __builtin_cpu_supports("bmi2");
    case SimdPath::avx2: return __builtin_cpu_supports("avx2");
    case SimdPath::scalar: return true;
    }
    return false;
#else
    return path == SimdPath::scalar;
#endif
}

SimdPath best_simd_path() {
    if (cpu_supports(SimdPath::avx512)) return SimdPath::avx512;
    if (cpu_supports(SimdPath::avx2)) return SimdPath::avx2;
    return SimdPath::scalar;
}

namespace {

// DECLASH_SIMD's path, or the best one when it is unset or empty.
SimdPath path_from_environment() {
    const char* value = std::getenv("DECLASH_SIMD");
    if (!value || !*value) return best_simd_path();
    const std::optional<SimdPath> path = parse_simd_path(value);
    if (!path)
        throw std::runtime_error(std::string("DECLASH_SIMD=") + value +
                                 ": unknown SIMD path (scalar, avx2 or avx512; unset: the best "
                                 "this CPU supports, here " + to_string(best_simd_path()) + ")");
    if (!cpu_supports(*path))
        throw std::runtime_error(std::string("DECLASH_SIMD=") + value +
                                 ": this CPU cannot run that path (it supports up to " +
                                 to_string(best_simd_path()) + ")");
    return *path;
}

// 0: not chosen yet, else 1 + the path.
std::atomic<uint8_t> chosen{0};

} // namespace

SimdPath simd_path() {
    const uint8_t c = chosen.load(std::memory_order_acquire);
    if (c != 0) return SimdPath(c - 1);
    const SimdPath path = path_from_environment(); // throws before anything is stored
    chosen.store(uint8_t(uint8_t(path) + 1), std::memory_order_release);
    return path;
}

void select_simd_path(SimdPath path) {
    if (!cpu_supports(path))
        throw std::runtime_error(std::string("SIMD path ") + to_string(path) +
                                 ": this CPU cannot run it (it supports up to " +
                                 to_string(best_simd_path()) + ")");
    chosen.store(uint8_t(uint8_t(path) + 1), std::memory_order_release);
}

} // namespace declash
