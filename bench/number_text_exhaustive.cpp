// declash_number_text_check: compares the hand-made number formats (number_text.hpp) with the
// formatting each copies on every float of their fast range, 2^-10 <= |x| < 2^17 (both signs,
// 453M values each; about a minute per format on 2 cores), and put_fixed3_w8 with printf on every
// multiple of 0.001 a PDB column holds. docs/io.md quotes its result; the unit tests
// (tests/test_output.cpp) compare samples on every build. Never run by the tests.
//
// usage: declash_number_text_check [cif|fixed6|fixed3|all]
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>

#include <fmt/format.h>
#include <gemmi/sprintf.hpp> // gemmi::to_str

#include "declash/io/number_text.hpp"

using namespace declash;

namespace {

// Every float with exponent in [-10, 17) of both signs through `same`; prints the first few
// that differ and returns their count.
template <class Same>
uint64_t every_float(const char* name, Same&& same) {
    std::atomic<uint64_t> bad{0};
    const int64_t b0 = int64_t(-10 + 127) << 23, b1 = int64_t(17 + 127) << 23;
#pragma omp parallel for schedule(dynamic, 65536)
    for (int64_t b = b0; b < b1; ++b)
        for (uint32_t sign : {0u, 0x80000000u}) {
            const uint32_t bits = uint32_t(b) | sign;
            float v;
            std::memcpy(&v, &bits, 4);
            if (!same(v) && bad.fetch_add(1) < 10) std::printf("%s differs at %.9g (0x%08x)\n", name, double(v), bits);
        }
    std::printf("%s: %lld floats, %llu differ\n", name, (long long)(2 * (b1 - b0)), (unsigned long long)bad.load());
    return bad.load();
}

} // namespace

int main(int argc, char** argv) {
    const std::string which = argc > 1 ? argv[1] : "all";
    uint64_t bad = 0;
    if (which == "cif" || which == "all")
        bad += every_float("put_cif_float vs gemmi::to_str", [](float v) {
            char out[64];
            return std::string(out, put_cif_float(out, v)) == gemmi::to_str(double(v));
        });
    if (which == "fixed6" || which == "all")
        bad += every_float("put_fixed6_w14 vs fmt {:14.6f}", [](float v) {
            char out[64], ref[64];
            char* e = fmt::format_to(ref, "{:14.6f}", double(v));
            return std::string(out, put_fixed6_w14(out, double(v))) == std::string(ref, size_t(e - ref));
        });
    if (which == "fixed3" || which == "all") {
        uint64_t n = 0, differ = 0;
        for (long k = -999999; k <= 9999999; ++k)
            for (double v : {double(k) / 1000.0, std::round(double(k) / 1000.0 * 1000.0) / 1000.0}) {
                char out[64], ref[64];
                std::snprintf(ref, sizeof ref, "%8.3f", v);
                ++n;
                if (std::string(out, put_fixed3_w8(out, v)) != ref && ++differ < 10)
                    std::printf("put_fixed3_w8 differs at %.17g\n", v);
            }
        std::printf("put_fixed3_w8 vs printf %%8.3f: %llu values, %llu differ\n", (unsigned long long)n,
                    (unsigned long long)differ);
        bad += differ;
    }
    return bad == 0 ? 0 : 1;
}
