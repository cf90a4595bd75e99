// Hand-made number formatting of the structure writers (see number_text.hpp), exact against the
// formatting each copies. The exact decimal value of a float is an integer times a power of two:
// v = m * 2^(e2 - 23) with m < 2^24, so v * 10^p = m * 5^p * 2^(e2 - 23 + p) is computed exactly
// in 128-bit integers and cut by a shift. Where the result could depend on how the copied
// formatting approximates it (within a few units of a rounding boundary or of a power of ten),
// the copied formatting is called instead: about 1 value in 2,000, the exact ties.
#include "declash/io/number_text.hpp"

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>

#include <fmt/format.h>
#include <gemmi/sprintf.hpp> // gstb_sprintf, compiled in mmcif_write.cpp (GEMMI_WRITE_IMPLEMENTATION)

namespace declash {

namespace {

constexpr uint64_t pow10_u64[20] = {1ull,
                                    10ull,
                                    100ull,
                                    1000ull,
                                    10000ull,
                                    100000ull,
                                    1000000ull,
                                    10000000ull,
                                    100000000ull,
                                    1000000000ull,
                                    10000000000ull,
                                    100000000000ull,
                                    1000000000000ull,
                                    10000000000000ull,
                                    100000000000000ull,
                                    1000000000000000ull,
                                    10000000000000000ull,
                                    100000000000000000ull,
                                    1000000000000000000ull,
                                    10000000000000000000ull};

constexpr uint64_t pow5(int p) {
    uint64_t v = 1;
    for (int i = 0; i < p; ++i) v *= 5;
    return v;
}

constexpr char digit_pairs[] =
    "00010203040506070809101112131415161718192021222324252627282930313233343536373839"
    "40414243444546474849505152535455565758596061626364656667686970717273747576777879"
    "8081828384858687888990919293949596979899";


char* put_cif_float_reference(char* out, float v) {
    const int n = gstb_sprintf(out, "%.9g", double(v));
    return out + (n > 0 ? n : 0);
}

} // namespace

char* put_uint(char* out, uint64_t v) {
    char tmp[20];
    int n = 0;
    do {
        tmp[n++] = char('0' + v % 10);
        v /= 10;
    } while (v > 0);
    while (n > 0) *out++ = tmp[--n];
    return out;
}

// stb_sprintf's %.9g (v1.10, stbsp__real_to_str and the 'g' case): tens = its estimate of the
// decimal exponent from the binary one; bits = v * 10^(18 - tens) as an integer (18 digits, or
// 19 when the estimate was one short: tens + 1); bits + 10^e / 2 cut to 9 digits (e = digits - 9:
// half up on the approximation, not on v); trailing zeros dropped; then %f's layout, since
// 2^-10 <= |v| < 2^17 has a decimal exponent in -3..6 (never %e's).
char* put_cif_float(char* out, float v) {
    uint32_t bits;
    std::memcpy(&bits, &v, sizeof bits);
    const int e2 = int((bits >> 23) & 0xff) - 127;
    if (e2 < -10 || e2 >= 17) return put_cif_float_reference(out, v);
    const uint64_t m = (bits & 0x7fffff) | 0x800000;
    int tens = e2 < 0 ? (e2 * 617) / 2048 : (e2 * 1233) / 4096 + 1; // C division, as stb's
    const int p = 18 - tens;                                          // 13 .. 21
    const int shift = e2 - 23 + p;
    static constexpr uint64_t pow5_table[22] = {
        pow5(0),  pow5(1),  pow5(2),  pow5(3),  pow5(4),  pow5(5),  pow5(6),  pow5(7),
        pow5(8),  pow5(9),  pow5(10), pow5(11), pow5(12), pow5(13), pow5(14), pow5(15),
        pow5(16), pow5(17), pow5(18), pow5(19), pow5(20), pow5(21)};
    const unsigned __int128 exact = static_cast<unsigned __int128>(m) * pow5_table[p];
    const uint64_t b = shift >= 0 ? uint64_t(exact << shift) : uint64_t(exact >> -shift); // floor
    // stb's integer comes from double-double arithmetic and may be a unit or two off this one:
    // leave to stb whatever such a difference could change.
    constexpr uint64_t margin = 64;
    // b has 17 to 19 digits (stb's estimate is never more than one short); the divisions are by
    // constants.
    uint64_t q, rest, half;
    if (b >= pow10_u64[18]) { // 19 digits: the estimate was one short
        if (pow10_u64[19] - b <= margin || b - pow10_u64[18] < margin) return put_cif_float_reference(out, v);
        ++tens;
        q = b / pow10_u64[10], rest = b % pow10_u64[10], half = pow10_u64[10] / 2;
    } else if (b >= pow10_u64[17]) {
        if (pow10_u64[18] - b <= margin || b - pow10_u64[17] < margin) return put_cif_float_reference(out, v);
        q = b / pow10_u64[9], rest = b % pow10_u64[9], half = pow10_u64[9] / 2;
    } else {
        return put_cif_float_reference(out, v);
    }
    if (rest + margin >= half && rest <= half + margin) return put_cif_float_reference(out, v);
    q += rest >= half ? 1 : 0;
    // q has 9 digits, or is 10^9 when the rounding carried into one more digit. The copies
    // below are of fixed sizes (inlined), which may leave scratch past the returned end.
    char digits[17] = {};
    int l = 9;
    if (q == pow10_u64[9]) {
        digits[0] = '1';
        l = 1;
        ++tens;
    } else {
        uint32_t n = uint32_t(q);
        digits[8] = char('0' + n % 10);
        n /= 10;
        for (int i = 6; i >= 0; i -= 2, n /= 100) std::memcpy(digits + i, digit_pairs + 2 * (n % 100), 2);
        while (digits[l - 1] == '0') --l; // digits[0] is not 0
    }
    const int dp = tens; // -3 .. 6
    if (bits >> 31) *out++ = '-';
    if (dp <= 0) {
        std::memcpy(out, "0.000", 5);
        out += 2 - dp;
        std::memcpy(out, digits, 9);
        return out + l;
    }
    if (dp >= l) { // no decimals: the digits, then zeros up to the point
        std::memcpy(out, digits, 9);
        std::memcpy(out + l, "000000000", 8);
        return out + dp;
    }
    std::memcpy(out, digits, 8);
    std::memcpy(out + dp + 1, digits + dp, 8);
    out[dp] = '.';
    return out + l + 1;
}

// fmt's fixed format is correctly rounded: v * 10^6 exactly, to the nearest integer; exact ties
// (whose rounding rule is fmt's business) go to fmt.
char* put_fixed6_w14(char* out, double v) {
    const float f = float(v);
    uint32_t bits;
    std::memcpy(&bits, &f, sizeof bits);
    const int e2 = int((bits >> 23) & 0xff) - 127;
    if (double(f) != v || e2 < -10 || e2 >= 17) return fmt::format_to(out, "{:14.6f}", v);
    const uint64_t m = (bits & 0x7fffff) | 0x800000;
    const int shift = 17 - e2; // v * 10^6 = m * 5^6 * 2^(e2 - 17), a right shift of 1 .. 27
    const uint64_t exact = m * 15625;
    const uint64_t whole = exact >> shift, rest = exact & ((uint64_t(1) << shift) - 1);
    const uint64_t half = uint64_t(1) << (shift - 1);
    if (rest == half) return fmt::format_to(out, "{:14.6f}", v);
    const uint64_t n = whole + (rest > half ? 1 : 0);
    char text[32];
    int len = 0;
    if (bits >> 31) text[len++] = '-';
    len = int(put_uint(text + len, n / 1000000) - text);
    text[len++] = '.';
    uint64_t frac = n % 1000000;
    for (int i = 5; i >= 0; --i, frac /= 10) text[len + i] = char('0' + frac % 10);
    len += 6;
    for (int i = len; i < 14; ++i) *out++ = ' ';
    std::memcpy(out, text, size_t(len));
    return out + len;
}

// glibc's printf is exact: when v * 1000 (in double, off by at most 1e-7 below 10^9) is within
// 0.49 of an integer n, the exact product rounds to n too. Its sign is v's, even for -0.000.
char* put_fixed3_w8(char* out, double v) {
    const double t = v * 1000.0;
    const double n = std::nearbyint(t);
    if (!(std::fabs(v) < 1e6) || std::fabs(t - n) > 0.49) {
        char text[400]; // %f of the largest double: 309 digits, the point, 3 decimals, the sign
        const int len = std::snprintf(text, sizeof text, "%8.3f", v);
        std::memcpy(out, text, size_t(len));
        return out + len;
    }
    const uint64_t k = uint64_t(std::fabs(n));
    char text[32];
    int len = 0;
    if (std::signbit(v)) text[len++] = '-';
    len = int(put_uint(text + len, k / 1000) - text);
    text[len++] = '.';
    text[len++] = char('0' + k / 100 % 10);
    text[len++] = char('0' + k / 10 % 10);
    text[len++] = char('0' + k % 10);
    for (int i = len; i < 8; ++i) *out++ = ' ';
    std::memcpy(out, text, size_t(len));
    return out + len;
}

} // namespace declash
