// Sphere sampling: the inversion method (Alg. 4.2) is uniform over equal-area bands, the naive
// polar method (Alg. 4.1) is not. Bands of equal z-width have equal area (Archimedes).
#include <cmath>
#include <vector>

#include "declash/engine/random.hpp"
#include "declash/builders/vesicle.hpp"
#include "test_util.hpp"

namespace declash::test {
namespace {

// Pearson chi-square of z over `bands` equal-area bands.
template <class Sampler>
double chi_square(Sampler sample, int n, int bands, uint64_t seed) {
    Random rng(seed);
    std::vector<int> counts(size_t(bands), 0);
    for (int i = 0; i < n; ++i) {
        const double r1 = rng.uniform(), r2 = rng.uniform();
        const Vec3 p = sample(r1, r2);
        EXPECT_NEAR(glm::length(p), 1.0f, 1e-5f);
        const int b = std::min(bands - 1, int((p.z + 1.0) / 2.0 * bands));
        ++counts[size_t(b)];
    }
    const double expected = double(n) / bands;
    double chi = 0;
    for (int c : counts) chi += (c - expected) * (c - expected) / expected;
    return chi;
}

TEST(Sampling, InversionIsUniformOverEqualAreaBands) {
    // 19 degrees of freedom: P(chi^2 > 43.8) = 0.001.
    for (uint64_t seed : {1, 2, 3})
        EXPECT_LT(chi_square(sample_sphere_inversion, 100000, 20, seed), 43.8);
}

TEST(Sampling, NaivePolarSamplingIsNot) {
    for (uint64_t seed : {1, 2, 3})
        EXPECT_GT(chi_square(sample_sphere_naive, 100000, 20, seed), 1000.0);
}

TEST(Sampling, SpreadKeepsPointsOnTheSphereAndSeparatesThem) {
    Random rng(5);
    std::vector<Vec3> pts(2000);
    for (Vec3& p : pts) {
        const double a = rng.uniform(), b = rng.uniform();
        p = sample_sphere_inversion(a, b);
    }
    auto closest = [](const std::vector<Vec3>& v) {
        float best = 10;
        for (size_t i = 0; i < v.size(); ++i)
            for (size_t j = i + 1; j < v.size(); ++j) best = std::min(best, glm::length(v[i] - v[j]));
        return best;
    };
    const float before = closest(pts);
    spread_on_sphere(pts, 30, 2);
    for (const Vec3& p : pts) EXPECT_NEAR(glm::length(p), 1.0f, 1e-5f);
    EXPECT_GT(closest(pts), 5.0f * before);
    // Still uniform over equal-area bands after spreading.
    std::vector<int> counts(10, 0);
    for (const Vec3& p : pts) ++counts[size_t(std::min(9, int((p.z + 1.0f) / 2.0f * 10)))];
    for (int c : counts) EXPECT_NEAR(c, 200, 30);
}

} // namespace
} // namespace declash::test
