// Warping functions produce the densities they report (chi-square goodness of fit).

#include "runtime/core/microfacet.h"
#include "runtime/core/rng.h"
#include "runtime/core/sampling.h"
#include "tests/runtime/core/stat_test_support.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace kiln {
namespace {

using test::chi_square;
using test::DirectionHistogram;
using test::test_uniform;

constexpr double kSignificance = 1e-4;
constexpr int kSamples = 200000;

TEST(Rng, CounterBasedAndReproducible) {
    const RngKey a{7u, 123u, 5u};
    EXPECT_EQ(rng_uniform(a, 3u), rng_uniform(RngKey{7u, 123u, 5u}, 3u));
    // Every coordinate of the key and the dimension changes the value.
    EXPECT_NE(rng_uniform(a, 3u), rng_uniform(a, 4u));
    EXPECT_NE(rng_uniform(a, 3u), rng_uniform(RngKey{8u, 123u, 5u}, 3u));
    EXPECT_NE(rng_uniform(a, 3u), rng_uniform(RngKey{7u, 124u, 5u}, 3u));
    EXPECT_NE(rng_uniform(a, 3u), rng_uniform(RngKey{7u, 123u, 6u}, 3u));
}

TEST(Rng, UniformInUnitInterval) {
    // Chi-square of 1D uniformity over 256 bins, across pixels, samples and dimensions.
    std::vector<double> observed(256, 0.0);
    int n = 0;
    for (uint32_t pixel = 0; pixel < 64; ++pixel) {
        for (uint32_t s = 0; s < 64; ++s) {
            for (uint32_t d = 0; d < 16; ++d) {
                const float u = rng_uniform(RngKey{1u, pixel, s}, d);
                ASSERT_GE(u, 0.0f);
                ASSERT_LT(u, 1.0f);
                observed[static_cast<size_t>(u * 256.0f)] += 1.0;
                ++n;
            }
        }
    }
    const std::vector<double> expected(256, n / 256.0);
    const auto r = chi_square(observed, expected);
    EXPECT_GT(r.p_value, kSignificance) << "statistic " << r.statistic << " dof " << r.dof;
}

TEST(Sampling, ConcentricDiskIsUniform) {
    // Cells of equal area: r^2 in 16 slices times phi in 32 slices; density 1/pi everywhere.
    const int rb = 16, pb = 32;
    std::vector<double> observed(rb * pb, 0.0);
    for (int i = 0; i < kSamples; ++i) {
        const Vec2 p = sample_concentric_disk(test_uniform(1, i, 0), test_uniform(1, i, 1));
        const double px = p.x, py = p.y;
        const double r2 = px * px + py * py;
        ASSERT_LE(r2, 1.0 + 1e-6);
        EXPECT_FLOAT_EQ(concentric_disk_pdf(p), kInvPi);
        double phi = std::atan2(py, px);
        if (phi < 0.0) phi += 2.0 * test::kPiDouble;
        const int ir = std::min(rb - 1, static_cast<int>(r2 * rb));
        const int ip = std::min(pb - 1, static_cast<int>(phi / (2.0 * test::kPiDouble) * pb));
        observed[static_cast<size_t>(ir * pb + ip)] += 1.0;
    }
    // Integral of 1/pi over a cell: (1/pi) * (1/2) d(r^2) dphi.
    const double cell = (1.0 / test::kPiDouble) * 0.5 * (1.0 / rb) * (2.0 * test::kPiDouble / pb);
    const std::vector<double> expected(rb * pb, kSamples * cell);
    const auto r = chi_square(observed, expected);
    EXPECT_GT(r.p_value, kSignificance) << "statistic " << r.statistic << " dof " << r.dof;
}

TEST(Sampling, CosineHemisphereMatchesPdf) {
    DirectionHistogram h(32, 64, -1.0);
    for (int i = 0; i < kSamples; ++i) {
        const Vec3 w = sample_cosine_hemisphere(test_uniform(2, i, 0), test_uniform(2, i, 1));
        ASSERT_NEAR(length(w), 1.0f, 1e-5f);
        h.add(w);
    }
    const auto e = h.expected([](Vec3 w) { return double(cosine_hemisphere_pdf(w.z)); }, kSamples, 8);
    const auto r = chi_square(h.counts(), e);
    EXPECT_GT(r.p_value, kSignificance) << "statistic " << r.statistic << " dof " << r.dof;
}

TEST(Sampling, ChiSquareRejectsAWrongPdf) {
    // The test machinery must be able to fail: cosine samples against a uniform-hemisphere density.
    DirectionHistogram h(32, 64, -1.0);
    for (int i = 0; i < kSamples; ++i) {
        h.add(sample_cosine_hemisphere(test_uniform(3, i, 0), test_uniform(3, i, 1)));
    }
    const auto e = h.expected([](Vec3 w) { return w.z > 0.0f ? 1.0 / (2.0 * test::kPiDouble) : 0.0; },
                              kSamples, 8);
    EXPECT_LT(chi_square(h.counts(), e).p_value, kSignificance);
}

TEST(Sampling, UniformSphereMatchesPdf) {
    DirectionHistogram h(32, 64, -1.0);
    for (int i = 0; i < kSamples; ++i) {
        h.add(sample_uniform_sphere(test_uniform(4, i, 0), test_uniform(4, i, 1)));
    }
    const auto e = h.expected([](Vec3) { return double(uniform_sphere_pdf()); }, kSamples, 2);
    const auto r = chi_square(h.counts(), e);
    EXPECT_GT(r.p_value, kSignificance) << "statistic " << r.statistic << " dof " << r.dof;
}

TEST(Microfacet, GgxDistributionIsNormalised) {
    // Projected-area normalisation: integral of D(h) cos(theta_h) over the hemisphere is 1.
    for (float alpha : {0.2f, 0.5f, 1.0f}) {
        DirectionHistogram grid(256, 16, 0.0);
        const auto e = grid.expected(
            [alpha](Vec3 h) { return double(ggx_d(h, alpha) * h.z); }, 1.0, 8);
        double total = 0.0;
        for (double v : e) total += v;
        EXPECT_NEAR(total, 1.0, 2e-3) << "alpha " << alpha;
    }
}

class GgxVndf : public ::testing::TestWithParam<std::tuple<float, float>> {};

TEST_P(GgxVndf, SamplesMatchPdf) {
    const float alpha = std::get<0>(GetParam());
    const float theta_o = std::get<1>(GetParam());
    const Vec3 wo = test::direction_at(theta_o);
    DirectionHistogram h(48, 64, 0.0);
    for (int i = 0; i < kSamples; ++i) {
        const Vec3 m = sample_ggx_vndf(wo, alpha, test_uniform(5, i, 0), test_uniform(5, i, 1));
        ASSERT_TRUE(std::isfinite(m.x) && std::isfinite(m.y) && std::isfinite(m.z));
        ASSERT_GE(dot(m, wo), -1e-5f); // only visible normals
        h.add(m);
    }
    const auto e = h.expected(
        [&](Vec3 m) { return double(ggx_vndf_pdf(wo, normalize(m), alpha)); }, kSamples, 12);
    double total = 0.0;
    for (double v : e) total += v;
    EXPECT_NEAR(total / kSamples, 1.0, 5e-3) << "the visible-normal density integrates to 1";
    const auto r = chi_square(h.counts(), e);
    EXPECT_GT(r.p_value, kSignificance)
        << "alpha " << alpha << " theta_o " << theta_o << " statistic " << r.statistic << " dof "
        << r.dof;
}

INSTANTIATE_TEST_SUITE_P(AlphaAndAngle, GgxVndf,
                         ::testing::Combine(::testing::Values(0.2f, 0.5f, 1.0f),
                                            ::testing::Values(0.0f, 0.7f, 1.4f)));

} // namespace
} // namespace kiln
