// Numbers as the structure writers print them, formatted by hand for speed and byte for byte as
// the formatting they replace (src/io/number_text.cpp). Each writes at `out` and returns the end
// of the number; none writes more than 32 characters (the number and scratch after it) for
// |v| < 1e20, NaN or infinities (larger values are written in full, as the copied formatting
// writes them: up to 330 characters).
//
// The fast paths compute the exact decimal value of the number in integers; where the rounding
// of the formatting they copy could depend on more than that value (a tie, a carry into one more
// digit) or the number is out of the range checked, they call that formatting itself. The
// ranges were compared with the reference on every float in them (docs/io.md);
// tests/test_output.cpp compares samples and the edge cases on every build.
#pragma once

#include <cstdint>

namespace declash {

// The decimal digits of v (no sign, no leading zeros) from `out`; returns the end. Serials and
// counts of every writer.
char* put_uint(char* out, uint64_t v);

// gemmi::to_str(double(v)): "%.9g" by gemmi's stb_sprintf (which is not correctly rounded: it
// rounds an 18- or 19-digit approximation half up, so glibc's printf differs on about 1 value in
// 2,000). The mmCIF writers' coordinate format. Fast path: 2^-10 <= |v| < 2^17.
char* put_cif_float(char* out, float v);

// fmt::format("{:14.6f}", v): xyz coordinates. Fast path: v a float value, 2^-10 <= |v| < 2^17.
char* put_fixed6_w14(char* out, double v);

// printf("%8.3f", v) (glibc): PDB coordinates. Fast path: |v| < 10^6 where v * 1000 is not near
// a half (every value rounded to 0.001 first, as the writers do).
char* put_fixed3_w8(char* out, double v);

} // namespace declash
