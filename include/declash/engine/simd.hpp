// Which SIMD path the neighbour-search kernels run (the row scan of cell_grid.hpp), chosen at run
// time: the environment variable DECLASH_SIMD = scalar | avx2 | avx512 forces one, unset (or
// empty) picks the best the CPU supports (__builtin_cpu_supports). Every path finds the same hits
// in the same order with the same float arithmetic (the build has -ffp-contract=off), so the
// choice changes speed only, never a bit of the output (tests/test_simd.cpp).
//
// Dispatch is once per pass: a pass reads simd_path() and calls with_simd_path, which hands a
// SimdTag to a generic lambda; the kernels under it are then chosen at compile time. The AVX
// kernels carry GCC target attributes (cell_grid.hpp) instead of per-file -m flags, so every
// header's inline functions are compiled once, for the build's baseline CPU, and no AVX code can
// leak into a shared out-of-line copy (the ODR hazard of per-file flags).
#pragma once

#include <cstdint>
#include <optional>
#include <string_view>

namespace declash {

enum class SimdPath : uint8_t { scalar, avx2, avx512 };

// "scalar", "avx2", "avx512".
const char* to_string(SimdPath path);
// The path named `name`, or nullopt for any other text.
std::optional<SimdPath> parse_simd_path(std::string_view name);
// Whether this CPU (and its OS) can run the path: scalar always; avx2: AVX2; avx512: AVX-512F,
// AVX-512DQ (the pose trials' float -> int64 conversion) and BMI2 (the kernel's tail mask).
bool cpu_supports(SimdPath path);
// The best path this CPU supports.
SimdPath best_simd_path();

// The path the passes run: the one select_simd_path set, else DECLASH_SIMD, else the best.
// Reads the environment once. Throws std::runtime_error naming the variable and its value when
// DECLASH_SIMD is not one of the three names or names a path this CPU cannot run.
SimdPath simd_path();
// Makes every later pass run `path` (tests, the Python module). Throws std::runtime_error when
// the CPU cannot run it. Not to be called while a pass runs on another thread.
void select_simd_path(SimdPath path);

template <SimdPath P>
struct SimdTag {
    static constexpr SimdPath path = P;
};

// f(SimdTag<path>{}): the one switch of a pass, outside its loops.
template <class F>
decltype(auto) with_simd_path(SimdPath path, F&& f) {
    switch (path) {
    case SimdPath::avx512: return f(SimdTag<SimdPath::avx512>{});
    case SimdPath::avx2: return f(SimdTag<SimdPath::avx2>{});
    case SimdPath::scalar: break;
    }
    return f(SimdTag<SimdPath::scalar>{});
}

} // namespace declash
