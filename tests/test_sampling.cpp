// Sphere sampling: the inversion method (Alg. 4.2) is uniform over equal-area bands, the naive
// polar method (Alg. 4.1) is not. Bands of equal z-width have equal area (Archimedes).
#include <algorithm>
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

// The largest miss, over `caps` caps of random axis and height, between the points a cap holds
// and what its area holds (Archimedes: a cap above height h holds (1 - h) / 2 of the sphere).
double worst_cap_miss(const std::vector<Vec3>& points, int caps, uint64_t seed) {
    Random rng(seed);
    double worst = 0;
    for (int c = 0; c < caps; ++c) {
        const Vec3 axis = sample_sphere_inversion(rng.uniform(), rng.uniform());
        const float h = float(2.0 * rng.uniform() - 1.0);
        size_t inside = 0;
        for (const Vec3& p : points) inside += glm::dot(p, axis) > h;
        worst = std::max(worst, std::fabs(double(inside) - double(points.size()) * (1.0 - h) / 2.0));
    }
    return worst;
}

TEST(Sampling, TheSpiralHoldsTheSameDensityAtEveryScale) {
    const size_t n = 20000;
    Random turns(3);
    const std::vector<Vec3> spiral = spiral_on_sphere(n, uniform_rotation(turns));
    ASSERT_EQ(spiral.size(), n);
    for (const Vec3& p : spiral) EXPECT_NEAR(glm::length(p), 1.0f, 1e-5f);
    // Independent samples, spread as the random placement spreads them.
    Random rng(3);
    std::vector<Vec3> samples(n);
    for (Vec3& p : samples) {
        const double a = rng.uniform(), b = rng.uniform();
        p = sample_sphere_inversion(a, b);
    }
    spread_on_sphere(samples, 30, 2);
    const double spiral_miss = worst_cap_miss(spiral, 300, 9), sample_miss = worst_cap_miss(samples, 300, 9);
    // Independent samples miss by about sqrt(n) (here ~141 at most); spreading evens only the
    // short scales. The spiral misses by a few points along the cap's rim.
    EXPECT_LT(spiral_miss, 40.0) << "spread samples: " << sample_miss;
    EXPECT_GT(sample_miss, 4.0 * spiral_miss);
    // Each turn gives another spiral; the same turn the same one.
    Random again(3);
    EXPECT_EQ(spiral_on_sphere(n, uniform_rotation(again))[17], spiral[17]);
    EXPECT_NE(spiral_on_sphere(n, uniform_rotation(turns))[17], spiral[17]);
    EXPECT_TRUE(spiral_on_sphere(0, Quat(1, 0, 0, 0)).empty());
    EXPECT_NEAR(spiral_on_sphere(1, Quat(1, 0, 0, 0))[0].z, 0.0f, 1e-6f);
}

TEST(Sampling, UniformRotationsTurnAnAxisUniformly) {
    // The z axis turned by uniform rotations is uniform over the sphere: equal-area bands.
    Random rng(11);
    std::vector<int> counts(20, 0);
    const int n = 100000;
    for (int i = 0; i < n; ++i) {
        const Vec3 p = uniform_rotation(rng) * Vec3(0, 0, 1);
        ++counts[size_t(std::min(19, int((p.z + 1.0f) / 2.0f * 20)))];
    }
    double chi = 0;
    for (int c : counts) chi += (c - n / 20.0) * (c - n / 20.0) / (n / 20.0);
    EXPECT_LT(chi, 43.8); // 19 degrees of freedom, P = 0.001
}

} // namespace
} // namespace declash::test
