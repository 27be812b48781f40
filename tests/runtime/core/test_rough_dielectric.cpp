// The rough (GGX microfacet) dielectric: sampled directions follow pdf() on the whole sphere,
// sample() agrees with eval()/pdf(), importance sampling and quadrature of eval() give the same
// albedo, energy is conserved up to the single-scattering loss, and as roughness goes to zero the
// lobes tend to the smooth interface's Fresnel split, Snell direction and 1/eta^2 scale.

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
constexpr float kEta = 1.5f;

format::Material rough_glass(float roughness, Vec3 tint = {1.0f, 1.0f, 1.0f}, float odds = -1.0f) {
    return make_material(format::MaterialType::Dielectric, tint, roughness, 0.0f, kEta, odds);
}

/// wo at polar angle theta above (side +1, outside) or below (side -1, inside) the surface.
Vec3 wo_at(float theta, float side) {
    Vec3 wo = test::direction_at(theta);
    wo.z *= side;
    return wo;
}

std::string describe(const format::Material& m, float theta, float side) {
    return "roughness " + std::to_string(m.roughness) + " odds " + std::to_string(m.reflection_odds) +
           " theta_o " + std::to_string(theta) + (side > 0.0f ? " outside" : " inside");
}

/// Relative IOR of a crossing from wo's side (transmitted / incident).
float eta_across(float side) { return side > 0.0f ? kEta : 1.0f / kEta; }

std::vector<format::Material> rough_materials() {
    return {rough_glass(0.3f, {0.9f, 0.7f, 0.5f}), rough_glass(0.5f), rough_glass(1.0f),
            rough_glass(0.4f, {1.0f, 1.0f, 1.0f}, 0.5f)};
}

TEST(RoughDielectric, IsNotDeltaAboveTheRoughnessFloor) {
    EXPECT_TRUE(material_is_delta(rough_glass(0.0f)));
    EXPECT_TRUE(material_is_delta(rough_glass(kMinRoughDielectric)));
    EXPECT_FALSE(material_is_delta(rough_glass(0.02f)));
    // An index-matched interface (ior 1, TransmissionRoughnessTest's "Air" row) stays smooth: the
    // refraction half vector is degenerate there, and light passes straight through.
    auto air = make_material(format::MaterialType::Dielectric, {1.0f, 1.0f, 1.0f}, 0.8f, 0.0f, 1.0f);
    EXPECT_TRUE(material_is_delta(air));
    const BsdfSample through = bsdf_sample(air, wo_at(0.7f, 1.0f), random_triple(2, 0));
    ASSERT_TRUE(through.valid && through.is_delta);
    EXPECT_NEAR(dot(through.wi, -wo_at(0.7f, 1.0f)), 1.0f, 1e-6f);
    EXPECT_TRUE(material_is_two_sided_dielectric(rough_glass(0.5f)));
    EXPECT_FLOAT_EQ(material_lobe_alpha(rough_glass(0.5f)), 0.25f);
    const BsdfSample s = bsdf_sample(rough_glass(0.5f), wo_at(0.5f, 1.0f), random_triple(1, 0));
    EXPECT_TRUE(s.valid);
    EXPECT_FALSE(s.is_delta);
}

TEST(RoughDielectric, SampledDirectionsFollowPdf) {
    // Polar angles away from the pole: cells uniform in cos theta are ~17 degrees wide there, too
    // coarse for the quadrature of the expected counts of a lobe of alpha 0.09 (the pointwise and
    // albedo tests below cover normal incidence). 24x24 quadrature points per cell.
    uint32_t seed = 200;
    for (const format::Material& m : rough_materials()) {
        for (float theta : {0.5f, 0.9f, 1.4f}) {
            for (float side : {1.0f, -1.0f}) {
                test::expect_samples_follow_pdf(m, wo_at(theta, side), 200000, ++seed, 24, 2e-3, kSignificance,
                                                describe(m, theta, side));
            }
        }
    }
}

TEST(RoughDielectric, SampleAgreesWithPdfAndEval) {
    std::vector<format::Material> ms = rough_materials();
    ms.push_back(rough_glass(0.02f));
    for (const format::Material& m : ms) {
        for (float theta : {0.0f, 0.5f, 1.2f, 1.55f}) {
            for (float side : {1.0f, -1.0f}) {
                const Vec3 wo = wo_at(theta, side);
                int valid = 0;
                for (int i = 0; i < 2000; ++i) {
                    const BsdfSample s = bsdf_sample(m, wo, random_triple(210, i));
                    if (!s.valid) continue;
                    ++valid;
                    ASSERT_FALSE(s.is_delta);
                    ASSERT_TRUE(is_finite(s.weight) && std::isfinite(s.pdf)) << describe(m, theta, side);
                    const float pdf = bsdf_pdf(m, wo, s.wi);
                    ASSERT_NEAR(s.pdf, pdf, 1e-5f * pdf) << describe(m, theta, side);
                    const Vec3 expected = bsdf_eval(m, wo, s.wi) / pdf;
                    for (int c = 0; c < 3; ++c) {
                        ASSERT_NEAR(s.weight[c], expected[c], 1e-4f * fmaxf(1.0f, expected[c]))
                            << describe(m, theta, side);
                    }
                }
                EXPECT_GT(valid, 500) << describe(m, theta, side);
            }
        }
    }
}

TEST(RoughDielectric, MonteCarloAlbedoMatchesQuadratureOfEval) {
    // E[weight] must equal the integral of eval over the whole sphere (reflection + transmission):
    // ties the sample weights to eval() independently of pdf() being right. Roughness 0.5 and
    // above, where a 256x256 grid resolves the lobes.
    for (const format::Material& m : {rough_glass(0.5f, {0.9f, 0.7f, 0.5f}), rough_glass(1.0f)}) {
        for (float theta : {0.3f, 1.1f}) {
            for (float side : {1.0f, -1.0f}) {
                const Vec3 wo = wo_at(theta, side);
                MeanEstimator mc;
                for (int i = 0; i < 100000; ++i) {
                    const BsdfSample s = bsdf_sample(m, wo, random_triple(220, i));
                    mc.add(s.valid ? double(s.weight.y) : 0.0);
                }
                DirectionHistogram grid(256, 256, -1.0);
                const auto e = grid.expected([&](Vec3 wi) { return double(bsdf_eval(m, wo, wi).y); }, 1.0, 6);
                double quadrature = 0.0;
                for (double v : e) quadrature += v;
                EXPECT_NEAR(mc.mean(), quadrature, 5.0 * mc.standard_error() + 3e-3 * quadrature)
                    << describe(m, theta, side);
            }
        }
    }
}

TEST(RoughDielectric, EnergyIsConservedUpToTheSingleScatteringLoss) {
    // With the 1/eta^2 radiance scale undone, reflected plus transmitted energy of a white
    // interface is at most 1 (5 standard errors), and close to 1 where the microfacets are nearly
    // flat. GGX single scattering loses what would bounce between microfacets: measured (2e5
    // samples) 0.9990-1.0000 at roughness 0.1, 0.973-0.992 from outside at roughness 0.5 below
    // 0.9 rad, down to 0.42 from inside at roughness 1 (mostly total internal reflection at the
    // microfacets, whose reflections go below the surface). docs/integrator.md has the table.
    for (float roughness : {0.1f, 0.5f, 1.0f}) {
        for (float odds : {-1.0f, 0.5f}) {
            const auto m = rough_glass(roughness, {1.0f, 1.0f, 1.0f}, odds);
            for (float theta : {0.2f, 0.9f, 1.4f}) {
                for (float side : {1.0f, -1.0f}) {
                    const Vec3 wo = wo_at(theta, side);
                    const float e = eta_across(side);
                    MeanEstimator energy;
                    for (int i = 0; i < 50000; ++i) {
                        const BsdfSample s = bsdf_sample(m, wo, random_triple(230, i));
                        if (!s.valid) {
                            energy.add(0.0);
                            continue;
                        }
                        const bool refl = s.wi.z * wo.z > 0.0f;
                        energy.add(double(refl ? s.weight.x : s.weight.x * e * e));
                    }
                    EXPECT_LE(energy.mean(), 1.0 + 5.0 * energy.standard_error()) << describe(m, theta, side);
                    if (roughness <= 0.1f && theta < 1.0f) {
                        EXPECT_GT(energy.mean(), 0.995) << describe(m, theta, side);
                    }
                    if (roughness <= 0.5f && theta < 1.0f && side > 0.0f) {
                        EXPECT_GT(energy.mean(), 0.96) << describe(m, theta, side);
                    }
                }
            }
        }
    }
}

TEST(RoughDielectric, NearlySmoothInterfaceGivesFresnelSnellAndTheRadianceScale) {
    // Roughness 0.02 (alpha 4e-4): the reflected share is the Fresnel reflectance of the smooth
    // interface, refracted directions obey Snell's law, and the mean transmitted weight is
    // (1 - F) / eta^2 as for the smooth Dielectric.
    const auto m = rough_glass(0.02f);
    for (float theta : {0.1f, 0.6f, 1.0f}) {
        for (float side : {1.0f, -1.0f}) {
            const Vec3 wo = wo_at(theta, side);
            const float e = eta_across(side);
            const float sin_o = sqrtf(wo.x * wo.x + wo.y * wo.y);
            if (sin_o / e >= 0.95f) continue; // near or past total internal reflection
            const double fresnel = fresnel_dielectric(wo.z, kEta);
            MeanEstimator reflected_share, transmitted;
            int refracted = 0, off_snell = 0;
            const int n = 40000;
            for (int i = 0; i < n; ++i) {
                const BsdfSample s = bsdf_sample(m, wo, random_triple(240, i));
                ASSERT_TRUE(s.valid) << describe(m, theta, side);
                const bool refl = s.wi.z * wo.z > 0.0f;
                reflected_share.add(refl ? 1.0 : 0.0);
                transmitted.add(refl ? 0.0 : double(s.weight.x));
                if (!refl) {
                    // GGX has long tails: P(tan theta_h > t) ~ alpha^2 / t^2, 0.6 % beyond 5e-3.
                    const float sin_i = sqrtf(s.wi.x * s.wi.x + s.wi.y * s.wi.y);
                    ++refracted;
                    off_snell += fabsf(sin_i * e - sin_o) > 1e-2f ? 1 : 0;
                }
            }
            EXPECT_LT(off_snell, refracted / 100) << describe(m, theta, side);
            const double binomial = std::sqrt(fresnel * (1.0 - fresnel) / n);
            EXPECT_NEAR(reflected_share.mean(), fresnel, 5.0 * binomial + 1e-3) << describe(m, theta, side);
            EXPECT_NEAR(transmitted.mean(), (1.0 - fresnel) / double(e * e),
                        5.0 * transmitted.standard_error() + 5e-3 * (1.0 - fresnel) / double(e * e))
                << describe(m, theta, side);
        }
    }
}

TEST(RoughDielectric, ReflectionIsReciprocal) {
    // The reflection lobe f_r(wo, wi) = f_r(wi, wo) on either side of the interface.
    const auto m = rough_glass(0.4f, {0.8f, 0.6f, 0.4f});
    for (int i = 0; i < 500; ++i) {
        const Vec3 a = sample_uniform_sphere(test_uniform(250, i, 0), test_uniform(250, i, 1));
        const Vec3 b = sample_uniform_sphere(test_uniform(250, i, 2), test_uniform(250, i, 3));
        const float side = i % 2 == 0 ? 1.0f : -1.0f;
        const Vec3 wo{a.x, a.y, side * fabsf(a.z)};
        const Vec3 wi{b.x, b.y, side * fabsf(b.z)};
        if (fabsf(wo.z) < 1e-3f || fabsf(wi.z) < 1e-3f) continue;
        const Vec3 f_ab = bsdf_eval(m, wo, wi) / fabsf(wi.z);
        const Vec3 f_ba = bsdf_eval(m, wi, wo) / fabsf(wo.z);
        for (int c = 0; c < 3; ++c) ASSERT_NEAR(f_ab[c], f_ba[c], 1e-4f * fmaxf(1.0f, f_ab[c]));
    }
}

TEST(RoughDielectric, RefractionObeysGeneralisedReciprocity) {
    // Walter's eq. 21 in radiance form, with e = n_wi / n_wo: swapping wo and wi inverts e, keeps h,
    // F and D G, and scales the denominator (o.h + e i.h)^2 by 1/e^2, so f(wi, wo) = e^2 f(wo, wi)
    // (Veach 1997, eq. 5.14: f(wo, wi) / n_wi^2 = f(wi, wo) / n_wo^2 for the radiance BTDF).
    const auto m = rough_glass(0.4f);
    int checked = 0;
    for (int i = 0; i < 2000; ++i) {
        const Vec3 a = sample_uniform_sphere(test_uniform(260, i, 0), test_uniform(260, i, 1));
        const Vec3 b = sample_uniform_sphere(test_uniform(260, i, 2), test_uniform(260, i, 3));
        const Vec3 wo{a.x, a.y, fabsf(a.z)};  // outside (n = 1)
        const Vec3 wi{b.x, b.y, -fabsf(b.z)}; // inside (n = kEta)
        if (wo.z < 1e-3f || -wi.z < 1e-3f) continue;
        const Vec3 f_ab = bsdf_eval(m, wo, wi) / fabsf(wi.z);
        const Vec3 f_ba = bsdf_eval(m, wi, wo) / fabsf(wo.z);
        EXPECT_EQ(f_ab.x == 0.0f, f_ba.x == 0.0f) << "sample " << i;
        if (f_ab.x == 0.0f) continue;
        ++checked;
        ASSERT_NEAR(f_ba.x, f_ab.x * kEta * kEta, 1e-4f * fmaxf(1.0f, f_ba.x)) << "sample " << i;
    }
    EXPECT_GT(checked, 200);
}

} // namespace
} // namespace kiln
