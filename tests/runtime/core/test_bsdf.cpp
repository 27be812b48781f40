// BSDF consistency: sampled directions follow pdf(), sample() agrees with eval()/pdf(), albedo,
// reciprocity, finite values at the roughness extremes, and the delta lobes of the dielectrics.

#include "runtime/core/bsdf.h"
#include "runtime/core/fresnel.h"
#include "tests/runtime/core/bsdf_test_support.h"
#include "tests/runtime/core/material_test_support.h"
#include "tests/runtime/core/stat_test_support.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

namespace kiln {
namespace {

using test::make_material;
using test::random_triple;
using test::DirectionHistogram;
using test::MeanEstimator;
using test::test_uniform;

constexpr double kSignificance = 1e-4;

std::string describe(const format::Material& m, float theta) {
    return "type " + std::to_string(m.type) + " roughness " + std::to_string(m.roughness) +
           " metallic " + std::to_string(m.metallic) + " theta_o " + std::to_string(theta);
}

/// The non-delta materials under test, with base colours that make the lobe choice non-trivial.
std::vector<format::Material> glossy_materials() {
    std::vector<format::Material> ms;
    ms.push_back(make_material(format::MaterialType::Diffuse, {0.8f, 0.5f, 0.2f}));
    for (float r : {0.5f, 0.75f, 1.0f}) {
        for (float metal : {0.0f, 0.5f, 1.0f}) {
            ms.push_back(make_material(format::MaterialType::Pbr, {0.9f, 0.6f, 0.3f}, r, metal));
        }
    }
    return ms;
}

TEST(Bsdf, SampledDirectionsFollowPdf) {
    // The fraction of valid samples (GGX loses some below the horizon) is binomial with the pdf's
    // mass as its mean; 1e-3 allows for the quadrature error of the mass.
    uint32_t seed = 10;
    for (const format::Material& m : glossy_materials()) {
        for (float theta : {0.2f, 0.9f, 1.4f}) {
            test::expect_samples_follow_pdf(m, test::direction_at(theta), 200000, ++seed, 12, 1e-3, kSignificance,
                                            describe(m, theta));
        }
    }
}

/// Materials for the pointwise checks, including the roughness and metallic extremes.
std::vector<format::Material> all_nondelta_materials() {
    std::vector<format::Material> ms = glossy_materials();
    for (float r : {0.0f, 0.02f, 0.1f, 1.0f}) {
        for (float metal : {0.0f, 1.0f}) {
            ms.push_back(make_material(format::MaterialType::Pbr, {1.0f, 1.0f, 1.0f}, r, metal));
            ms.push_back(make_material(format::MaterialType::Pbr, {0.0f, 0.0f, 0.0f}, r, metal));
        }
    }
    return ms;
}

TEST(Bsdf, SampleAgreesWithPdfAndEval) {
    for (const format::Material& m : all_nondelta_materials()) {
        for (float theta : {0.0f, 0.5f, 1.2f, 1.55f}) {
            const Vec3 wo = test::direction_at(theta);
            for (int i = 0; i < 2000; ++i) {
                const BsdfSample s = bsdf_sample(m, wo, random_triple(20, i));
                if (!s.valid) continue;
                ASSERT_FALSE(s.is_delta);
                const float pdf = bsdf_pdf(m, wo, s.wi);
                ASSERT_NEAR(s.pdf, pdf, 1e-5f * pdf) << describe(m, theta);
                const Vec3 expected = bsdf_eval(m, wo, s.wi) / pdf;
                for (int c = 0; c < 3; ++c) {
                    ASSERT_NEAR(s.weight[c], expected[c], 1e-5f * fmaxf(1.0f, expected[c]))
                        << describe(m, theta);
                }
            }
        }
    }
}

TEST(Bsdf, FiniteAtRoughnessExtremesAndGrazingAngles) {
    for (float r : {0.0f, 1.0f}) {
        for (float metal : {0.0f, 1.0f}) {
            const auto m = make_material(format::MaterialType::Pbr, {1.0f, 0.5f, 0.0f}, r, metal);
            for (float z : {1.0f, 0.5f, 1e-2f, 1e-4f, 1e-6f}) {
                const Vec3 wo = normalize(Vec3{safe_sqrt(1.0f - z * z), 0.0f, z});
                for (int i = 0; i < 5000; ++i) {
                    const BsdfSample s = bsdf_sample(m, wo, random_triple(30, i));
                    if (!s.valid) continue;
                    ASSERT_TRUE(is_finite(s.weight) && std::isfinite(s.pdf))
                        << "roughness " << r << " metallic " << metal << " wo.z " << z;
                    ASSERT_TRUE(is_finite(bsdf_eval(m, wo, s.wi)));
                    ASSERT_GE(min_component(s.weight), 0.0f);
                }
                const Vec3 wi = normalize(Vec3{-wo.x, 0.0f, wo.z}); // the mirror direction
                ASSERT_TRUE(is_finite(bsdf_eval(m, wo, wi)));
                ASSERT_TRUE(std::isfinite(bsdf_pdf(m, wo, wi)));
            }
        }
    }
}

TEST(Bsdf, Reciprocity) {
    for (const format::Material& m : all_nondelta_materials()) {
        for (int i = 0; i < 500; ++i) {
            const Vec3 a = sample_uniform_sphere(test_uniform(40, i, 0), test_uniform(40, i, 1));
            const Vec3 b = sample_uniform_sphere(test_uniform(40, i, 2), test_uniform(40, i, 3));
            const Vec3 wo{a.x, a.y, fabsf(a.z)};
            const Vec3 wi{b.x, b.y, fabsf(b.z)};
            if (wo.z < 1e-3f || wi.z < 1e-3f) continue;
            const Vec3 f_ab = bsdf_eval(m, wo, wi) / wi.z;
            const Vec3 f_ba = bsdf_eval(m, wi, wo) / wo.z;
            for (int c = 0; c < 3; ++c) {
                ASSERT_NEAR(f_ab[c], f_ba[c], 1e-4f * fmaxf(1.0f, f_ab[c])) << describe(m, 0.0f);
            }
        }
    }
}

TEST(Bsdf, AlbedoAtMostOne) {
    // White materials: the directional albedo E[weight] must not exceed 1 (5 standard errors).
    std::vector<format::Material> ms;
    ms.push_back(make_material(format::MaterialType::Diffuse, {1.0f, 1.0f, 1.0f}));
    for (float r : {0.0f, 0.1f, 0.3f, 0.5f, 0.8f, 1.0f}) {
        for (float metal : {0.0f, 0.5f, 1.0f}) {
            ms.push_back(make_material(format::MaterialType::Pbr, {1.0f, 1.0f, 1.0f}, r, metal));
        }
    }
    for (const format::Material& m : ms) {
        for (float theta : {0.0f, 0.6f, 1.2f, 1.5f}) {
            const Vec3 wo = test::direction_at(theta);
            MeanEstimator albedo;
            for (int i = 0; i < 40000; ++i) {
                const BsdfSample s = bsdf_sample(m, wo, random_triple(50, i));
                albedo.add(s.valid ? double(max_component(s.weight)) : 0.0);
            }
            EXPECT_LE(albedo.mean(), 1.0 + 5.0 * albedo.standard_error() + 1e-6)
                << describe(m, theta) << " albedo " << albedo.mean();
        }
    }
}

TEST(Bsdf, WhiteDiffuseAlbedoIsExactlyOne) {
    const auto m = make_material(format::MaterialType::Diffuse, {1.0f, 1.0f, 1.0f});
    for (int i = 0; i < 1000; ++i) {
        const BsdfSample s = bsdf_sample(m, test::direction_at(0.7), random_triple(60, i));
        if (!s.valid) continue;
        EXPECT_EQ(s.weight.x, 1.0f);
    }
}

TEST(Bsdf, MonteCarloAlbedoMatchesQuadratureOfEval) {
    // E[weight] (importance sampling) must equal the integral of eval over the sphere: this ties the
    // sample weights to eval() independently of pdf() being right.
    for (const format::Material& m : glossy_materials()) {
        for (float theta : {0.3f, 1.1f}) {
            const Vec3 wo = test::direction_at(theta);
            MeanEstimator mc;
            for (int i = 0; i < 100000; ++i) {
                const BsdfSample s = bsdf_sample(m, wo, random_triple(70, i));
                mc.add(s.valid ? double(s.weight.y) : 0.0);
            }
            DirectionHistogram grid(256, 128, 0.0);
            const auto e = grid.expected([&](Vec3 wi) { return double(bsdf_eval(m, wo, wi).y); },
                                         1.0, 6);
            double quadrature = 0.0;
            for (double v : e) quadrature += v;
            EXPECT_NEAR(mc.mean(), quadrature, 5.0 * mc.standard_error() + 2e-3 * quadrature)
                << describe(m, theta);
        }
    }
}

TEST(Bsdf, RoughnessZeroPbrMetalIsAMirror) {
    const auto m = make_material(format::MaterialType::Pbr, {1.0f, 1.0f, 1.0f}, 0.0f, 1.0f);
    for (float theta : {0.0f, 0.5f, 1.2f}) {
        const Vec3 wo = test::direction_at(theta);
        const Vec3 mirror = reflect_local(wo);
        for (int i = 0; i < 1000; ++i) {
            const BsdfSample s = bsdf_sample(m, wo, random_triple(80, i));
            ASSERT_TRUE(s.valid);
            EXPECT_GT(dot(s.wi, mirror), 1.0f - 1e-5f);
            EXPECT_NEAR(s.weight.x, 1.0f, 1e-3f); // F0 = 1 and G2/G1 = 1 for alpha -> 0
        }
    }
}

TEST(Dielectric, DeltaLobesFollowSnellAndFresnel) {
    const float eta = 1.5f;
    const auto dielectric =
        make_material(format::MaterialType::Dielectric, {1.0f, 1.0f, 1.0f}, 0.0f, 0.0f, eta);
    const auto transmissive =
        make_material(format::MaterialType::Transmissive, {1.0f, 1.0f, 1.0f}, 0.0f, 0.0f, eta);
    for (float theta : {0.0f, 0.4f, 0.8f, 1.2f, 1.5f}) {
        for (float side : {1.0f, -1.0f}) {
            Vec3 wo = test::direction_at(theta);
            wo.z *= side;
            const float eta_rel = side > 0.0f ? eta : 1.0f / eta; // transmitted / incident
            const float sin_o = sqrtf(wo.x * wo.x + wo.y * wo.y);
            const bool tir = sin_o / eta_rel >= 1.0f;
            const float fresnel = fresnel_dielectric(wo.z, eta);
            for (const auto& m : {dielectric, transmissive}) {
                EXPECT_TRUE(is_black(bsdf_eval(m, wo, reflect_local(wo))));
                EXPECT_EQ(bsdf_pdf(m, wo, reflect_local(wo)), 0.0f);
                for (int i = 0; i < 200; ++i) {
                    const BsdfSample s = bsdf_sample(m, wo, random_triple(90, i));
                    ASSERT_TRUE(s.valid && s.is_delta);
                    ASSERT_NEAR(length(s.wi), 1.0f, 1e-5f);
                    if (s.wi.z * wo.z > 0.0f) { // reflection
                        EXPECT_NEAR(dot(s.wi, reflect_local(wo)), 1.0f, 1e-5f);
                        if (m.type == dielectric.type && !tir) {
                            EXPECT_NEAR(s.weight.x, fresnel / s.pdf, 1e-5f);
                        }
                        if (tir) {
                            EXPECT_FLOAT_EQ(s.weight.x, 1.0f);
                        }
                    } else { // refraction: Snell's law and the 1/eta^2 radiance scale
                        ASSERT_FALSE(tir);
                        const float sin_i = sqrtf(s.wi.x * s.wi.x + s.wi.y * s.wi.y);
                        EXPECT_NEAR(sin_i * eta_rel, sin_o, 1e-5f);
                        EXPECT_LT(dot(Vec3{s.wi.x, s.wi.y, 0.0f}, Vec3{wo.x, wo.y, 0.0f}), 1e-6f);
                        const float lobe = m.type == dielectric.type ? (1.0f - fresnel) / s.pdf : 1.0f;
                        EXPECT_NEAR(s.weight.x * eta_rel * eta_rel, lobe, 1e-5f);
                    }
                }
            }
        }
    }
}

TEST(Dielectric, ReflectionOddsKeepTheExpectation) {
    // reflection_odds 0.5 and Fresnel selection are two estimators of the same integral: their mean
    // weights (and the mean of each lobe's share) agree within 4 standard errors.
    const float eta = 1.5f;
    const auto fresnel_pick =
        make_material(format::MaterialType::Dielectric, {1.0f, 1.0f, 1.0f}, 0.0f, 0.0f, eta, -1.0f);
    const auto half_pick =
        make_material(format::MaterialType::Dielectric, {1.0f, 1.0f, 1.0f}, 0.0f, 0.0f, eta, 0.5f);
    for (float theta : {0.1f, 0.7f, 1.3f}) {
        for (float side : {1.0f, -1.0f}) {
            Vec3 wo = test::direction_at(theta);
            wo.z *= side;
            MeanEstimator total[2], reflected[2];
            const format::Material* ms[2] = {&fresnel_pick, &half_pick};
            for (int k = 0; k < 2; ++k) {
                for (int i = 0; i < 100000; ++i) {
                    const BsdfSample s = bsdf_sample(*ms[k], wo, random_triple(100 + k, i));
                    ASSERT_TRUE(s.valid);
                    const bool refl = s.wi.z * wo.z > 0.0f;
                    total[k].add(s.weight.x);
                    reflected[k].add(refl ? double(s.weight.x) : 0.0);
                }
            }
            const auto close = [](const MeanEstimator& a, const MeanEstimator& b) {
                const double se = std::sqrt(a.standard_error() * a.standard_error() +
                                            b.standard_error() * b.standard_error());
                return std::fabs(a.mean() - b.mean()) <= 4.0 * se + 1e-7;
            };
            EXPECT_TRUE(close(total[0], total[1]))
                << "theta " << theta << " side " << side << ": " << total[0].mean() << " vs "
                << total[1].mean();
            EXPECT_TRUE(close(reflected[0], reflected[1]))
                << "theta " << theta << " side " << side << ": " << reflected[0].mean() << " vs "
                << reflected[1].mean();
        }
    }
}

TEST(Dielectric, LosslessInterfaceConservesEnergy) {
    // Undoing the 1/eta^2 radiance scale, reflected plus transmitted energy is exactly 1.
    const float eta = 1.5f;
    for (float odds : {-1.0f, 0.5f, 0.1f}) {
        const auto m =
            make_material(format::MaterialType::Dielectric, {1.0f, 1.0f, 1.0f}, 0.0f, 0.0f, eta, odds);
        for (float theta : {0.2f, 0.9f, 1.4f}) {
            for (float side : {1.0f, -1.0f}) {
                Vec3 wo = test::direction_at(theta);
                wo.z *= side;
                MeanEstimator energy;
                for (int i = 0; i < 50000; ++i) {
                    const BsdfSample s = bsdf_sample(m, wo, random_triple(110, i));
                    ASSERT_TRUE(s.valid);
                    const bool refl = s.wi.z * wo.z > 0.0f;
                    const float eta_rel = side > 0.0f ? eta : 1.0f / eta;
                    energy.add(double(refl ? s.weight.x : s.weight.x * eta_rel * eta_rel));
                }
                EXPECT_NEAR(energy.mean(), 1.0, 5.0 * energy.standard_error() + 1e-6)
                    << "odds " << odds << " theta " << theta << " side " << side;
            }
        }
    }
}

TEST(Specular, MirrorTintedByBaseColor) {
    const auto m = make_material(format::MaterialType::Specular, {0.9f, 0.5f, 0.1f});
    const Vec3 wo = test::direction_at(0.8);
    const BsdfSample s = bsdf_sample(m, wo, random_triple(120, 0));
    ASSERT_TRUE(s.valid && s.is_delta);
    EXPECT_NEAR(dot(s.wi, reflect_local(wo)), 1.0f, 1e-6f);
    EXPECT_FLOAT_EQ(s.weight.y, 0.5f);
    EXPECT_TRUE(is_black(bsdf_eval(m, wo, s.wi)));
}

} // namespace
} // namespace kiln
