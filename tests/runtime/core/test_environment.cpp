// Environment maps: the baked distribution reproduces the map's luminance * sin(theta) histogram,
// the sampled pdf equals the evaluated pdf and integrates to 1, rotation rotates lookups, and the
// mip chain keeps the mean.

#include "runtime/core/environment.h"
#include "runtime/core/sampling.h"
#include "tests/runtime/core/stat_test_support.h"
#include "tests/runtime/env_test_support.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace kiln {
namespace {

using test::chi_square;
using test::MeanEstimator;
using test::test_uniform;

/// A w x h map with texel values from a fixed pseudo-random pattern and one bright spot.
compiler::EnvironmentIR synthetic_map(uint32_t w, uint32_t h, uint32_t seed) {
    compiler::EnvironmentIR env;
    env.name = "synthetic";
    env.source_file = "synthetic";
    env.width = w;
    env.height = h;
    env.texels.resize(size_t{w} * h * 3);
    for (size_t i = 0; i < size_t{w} * h; ++i) {
        for (int c = 0; c < 3; ++c) env.texels[i * 3 + c] = 0.05f + test_uniform(seed, uint32_t(i), uint32_t(c));
    }
    const size_t spot = (size_t{h} / 3) * w + w / 4;
    for (int c = 0; c < 3; ++c) env.texels[spot * 3 + c] = 40.0f;
    return env;
}

TEST(Environment, SamplesFollowTheLuminanceTimesSinThetaHistogram) {
    const uint32_t w = 32, h = 16;
    test::BakedMapScene s;
    test::bake_into_view(synthetic_map(w, h, 3), s);
    ASSERT_NE(s.view.environments, nullptr);
    const format::EnvironmentMap& env = s.view.environments[0];
    // Expected cell probabilities straight from the texels (double precision, independent of the
    // baked tables).
    std::vector<double> weight(size_t{w} * h);
    double total = 0.0;
    const compiler::EnvironmentIR ir = synthetic_map(w, h, 3);
    for (uint32_t y = 0; y < h; ++y) {
        for (uint32_t x = 0; x < w; ++x) {
            const float* c = &ir.texels[(size_t{y} * w + x) * 3];
            const double lum = 0.2126 * double(c[0]) + 0.7152 * double(c[1]) + 0.0722 * double(c[2]);
            weight[size_t{y} * w + x] = lum * std::sin(test::kPiDouble * (y + 0.5) / h);
            total += weight[size_t{y} * w + x];
        }
    }
    const int n = 400000;
    std::vector<double> observed(weight.size(), 0.0), expected(weight.size());
    for (size_t i = 0; i < weight.size(); ++i) expected[i] = n * weight[i] / total;
    for (int i = 0; i < n; ++i) {
        const EnvironmentSample es = environment_sample(s.view, env, test_uniform(7, i, 0), test_uniform(7, i, 1));
        ASSERT_TRUE(es.valid);
        const Vec2 uv = environment_uv(environment_from_world(env, es.wi));
        const uint32_t x = std::min(w - 1, uint32_t(uv.x * w)), y = std::min(h - 1, uint32_t(uv.y * h));
        observed[size_t{y} * w + x] += 1.0;
    }
    const auto r = chi_square(observed, expected);
    EXPECT_GT(r.p_value, 1e-4) << "chi2 " << r.statistic << " dof " << r.dof;
}

TEST(Environment, SampledPdfEqualsEvaluatedPdfAndIntegratesToOne) {
    test::BakedMapScene s;
    compiler::EnvironmentIR ir = synthetic_map(24, 12, 5);
    compiler::environment_rotation(20.0f, 35.0f, -10.0f, ir.world_from_env);
    test::bake_into_view(ir, s);
    const format::EnvironmentMap& env = s.view.environments[0];
    for (int i = 0; i < 20000; ++i) {
        const EnvironmentSample es = environment_sample(s.view, env, test_uniform(9, i, 0), test_uniform(9, i, 1));
        ASSERT_TRUE(es.valid);
        EXPECT_NEAR(length(es.wi), 1.0f, 1e-5f);
        const float pdf = environment_pdf(s.view, env, es.wi);
        ASSERT_NEAR(es.pdf, pdf, 1e-5f * pdf) << "sample " << i;
    }
    // Integral of the pdf over the sphere by uniform sampling: E[pdf / (1 / 4 pi)] = 1.
    MeanEstimator m;
    for (int i = 0; i < 400000; ++i) {
        const Vec3 w = sample_uniform_sphere(test_uniform(11, i, 0), test_uniform(11, i, 1));
        m.add(double(environment_pdf(s.view, env, w)) * 4.0 * test::kPiDouble);
    }
    EXPECT_NEAR(m.mean(), 1.0, 5.0 * m.standard_error() + 1e-3);
}

TEST(Environment, RotationRotatesLookups) {
    compiler::EnvironmentIR ir = synthetic_map(64, 32, 13);
    test::BakedMapScene plain, rotated;
    test::bake_into_view(ir, plain);
    compiler::environment_rotation(0.0f, 90.0f, 0.0f, ir.world_from_env);
    test::bake_into_view(ir, rotated);
    const format::EnvironmentMap& a = plain.view.environments[0];
    const format::EnvironmentMap& b = rotated.view.environments[0];
    for (int i = 0; i < 2000; ++i) {
        const Vec3 d = sample_uniform_sphere(test_uniform(17, i, 0), test_uniform(17, i, 1));
        // Ry(90): (x, y, z) -> (z, y, -x). The rotated map seen along Ry d is the plain map along d.
        const Vec3 rd{d.z, d.y, -d.x};
        const Vec3 ca = environment_radiance(plain.view, a, d);
        const Vec3 cb = environment_radiance(rotated.view, b, rd);
        for (int k = 0; k < 3; ++k) ASSERT_NEAR(ca[k], cb[k], 1e-3f * (1.0f + ca[k])) << "direction " << i;
        EXPECT_NEAR(environment_pdf(plain.view, a, d), environment_pdf(rotated.view, b, rd),
                    1e-3f * environment_pdf(plain.view, a, d));
    }
    // And it is not the identity: the map is not rotation invariant.
    double diff = 0.0;
    for (int i = 0; i < 200; ++i) {
        const Vec3 d = sample_uniform_sphere(test_uniform(19, i, 0), test_uniform(19, i, 1));
        diff += double(std::fabs(environment_radiance(plain.view, a, d).x - environment_radiance(rotated.view, b, d).x));
    }
    EXPECT_GT(diff, 1.0);
}

TEST(Environment, MipChainKeepsTheMeanAndEndsAtOneTexel) {
    test::BakedMapScene s;
    const compiler::EnvironmentIR ir = synthetic_map(64, 32, 21);
    test::bake_into_view(ir, s);
    const format::EnvironmentMap& env = s.view.environments[0];
    ASSERT_EQ(env.mip_count, 7u);
    double mean = 0.0;
    for (float v : ir.texels) mean += double(v);
    mean /= double(ir.texels.size());
    const Vec3 top = environment_texel(s.view, env, env.mip_count - 1, 0, 0);
    EXPECT_NEAR(double(top.x + top.y + top.z) / 3.0, mean, 1e-4 * mean);
    // A very coarse footprint reads the last level everywhere.
    const Vec3 far = environment_radiance(s.view, env, Vec3{0.3f, 0.8f, 0.52f}, 100.0f);
    EXPECT_NEAR(far.x, top.x, 1e-5f);
}

TEST(Environment, ConstantMapHasUniformPdf) {
    compiler::EnvironmentIR ir;
    ir.width = 8;
    ir.height = 4;
    ir.texels.assign(8 * 4 * 3, 2.0f);
    test::BakedMapScene s;
    test::bake_into_view(ir, s);
    const format::EnvironmentMap& env = s.view.environments[0];
    // Cells are equal in (u, v); the density over the sphere is then proportional to
    // sin(theta_centre) / sin(theta), 1 / (4 pi) on average: check a few exact cell values.
    for (int i = 0; i < 100; ++i) {
        const Vec3 d = sample_uniform_sphere(test_uniform(23, i, 0), test_uniform(23, i, 1));
        const Vec2 uv = environment_uv(d);
        const uint32_t row = std::min(3u, uint32_t(uv.y * 4));
        double sum = 0.0;
        for (uint32_t y = 0; y < 4; ++y) sum += std::sin(test::kPiDouble * (y + 0.5) / 4);
        const double p_uv = std::sin(test::kPiDouble * (row + 0.5) / 4) / sum * 4.0;
        const double sin_theta = std::sqrt(double(d.x) * double(d.x) + double(d.z) * double(d.z));
        const double expected = p_uv / (2.0 * test::kPiDouble * test::kPiDouble * sin_theta);
        EXPECT_NEAR(environment_pdf(s.view, env, d), expected, 1e-4 * expected);
    }
    // The baked integral is the midpoint rule over the cells: 2 * sum of cell solid angles.
    double cells = 0.0;
    for (uint32_t y = 0; y < 4; ++y) cells += 8.0 * std::sin(test::kPiDouble * (y + 0.5) / 4);
    const double integral = 2.0 * cells * (2.0 * test::kPiDouble / 8.0) * (test::kPiDouble / 4.0);
    EXPECT_NEAR(env.luminance_integral, integral, 1e-4 * integral);
    EXPECT_NEAR(integral, 2.0 * 4.0 * test::kPiDouble, 0.05 * integral); // close to 4 pi L
}

} // namespace
} // namespace kiln
