/// The Pbr lobe's dielectric reflectance follows Material::ior (KHR_materials_ior):
/// F0 = ((ior - 1) / (ior + 1))^2, so the glTF default ior 1.5 keeps the old fixed F0 of 0.04.

#include "runtime/core/bsdf.h"
#include "runtime/core/bsdf_pbr.h"
#include "runtime/core/fresnel.h"
#include "runtime/core/microfacet.h"
#include "tests/runtime/core/material_test_support.h"
#include "tests/runtime/core/stat_test_support.h"

#include <gtest/gtest.h>

#include <cmath>

namespace kiln {
namespace {

format::Material pbr(Vec3 color, float roughness, float metallic, float ior) {
    return test::make_material(format::MaterialType::Pbr, color, roughness, metallic, ior);
}

/// The Pbr BRDF as it was with the fixed F0 = 0.04 (before KHR_materials_ior was honoured),
/// written out from the formula in bsdf_pbr.h.
Vec3 fixed_f0_eval(const format::Material& m, Vec3 wo, Vec3 wi) {
    if (wo.z <= 0.0f || wi.z <= 0.0f) return {};
    const float metallic = saturate(m.metallic);
    const Vec3 base = make_vec3(m.base_color);
    const float alpha = roughness_to_alpha(saturate(m.roughness));
    const Vec3 f0 = lerp(Vec3{0.04f, 0.04f, 0.04f}, base, metallic);
    const Vec3 diffuse = base * (1.0f - metallic);
    const Vec3 one{1.0f, 1.0f, 1.0f};
    const Vec3 h = normalize(wo + wi);
    const Vec3 f = fresnel_schlick(f0, dot(wo, h));
    const float spec = ggx_d(h, alpha) * ggx_g2(wo, wi, alpha) / (4.0f * wo.z);
    const Vec3 diff = diffuse * (one - fresnel_schlick(f0, wo.z)) * (one - fresnel_schlick(f0, wi.z)) * (wi.z * kInvPi);
    return f * spec + diff;
}

TEST(PbrIor, DefaultIorGivesExactlyTheFixedF0) {
    EXPECT_EQ(dielectric_f0(1.5f), 0.04f); // bit for bit, so ior 1.5 scenes render as before
    for (float metallic : {0.0f, 0.3f, 1.0f}) {
        for (float roughness : {0.05f, 0.5f, 1.0f}) {
            const format::Material m = pbr({0.8f, 0.4f, 0.1f}, roughness, metallic, 1.5f);
            for (uint32_t i = 0; i < 200; ++i) {
                const Vec3 wo = test::direction_at(1.5 * static_cast<double>(test::test_uniform(7, i, 0)),
                                                   6.28 * static_cast<double>(test::test_uniform(7, i, 1)));
                const Vec3 wi = test::direction_at(1.5 * static_cast<double>(test::test_uniform(7, i, 2)),
                                                   6.28 * static_cast<double>(test::test_uniform(7, i, 3)));
                const Vec3 now = bsdf_eval(m, wo, wi);
                const Vec3 old = fixed_f0_eval(m, wo, wi);
                ASSERT_EQ(now.x, old.x) << i;
                ASSERT_EQ(now.y, old.y) << i;
                ASSERT_EQ(now.z, old.z) << i;
            }
        }
    }
}

TEST(PbrIor, NormalIncidenceFresnelOfABlackDielectricIsF0OfTheIor) {
    // Black non-metal: no diffuse lobe, so the BRDF is F * D * G2 / (4 cos_o cos_i) * cos_i. At
    // normal incidence h = n and Schlick's F is exactly F0.
    const Vec3 n{0.0f, 0.0f, 1.0f};
    for (float ior : {1.2f, 1.5f, 2.0f, 2.42f}) {
        const format::Material m = pbr({0.0f, 0.0f, 0.0f}, 0.2f, 0.0f, ior);
        const float alpha = roughness_to_alpha(m.roughness);
        const float microfacet = ggx_d(n, alpha) * ggx_g2(n, n, alpha) / 4.0f;
        const Vec3 f = bsdf_eval(m, n, n);
        const float expected = ((ior - 1.0f) / (ior + 1.0f)) * ((ior - 1.0f) / (ior + 1.0f));
        EXPECT_NEAR(f.x / microfacet, expected, 1e-6f) << ior;
        EXPECT_EQ(f.x, f.y);
        EXPECT_EQ(f.x, f.z);
    }
    // ior 2.0 against 1.5: the BRDF scales by F0 alone, (1/9) / 0.04.
    const Vec3 f2 = bsdf_eval(pbr({0.0f, 0.0f, 0.0f}, 0.2f, 0.0f, 2.0f), n, n);
    const Vec3 f15 = bsdf_eval(pbr({0.0f, 0.0f, 0.0f}, 0.2f, 0.0f, 1.5f), n, n);
    EXPECT_NEAR(f2.x / f15.x, (1.0f / 9.0f) / 0.04f, 1e-5f);
}

TEST(PbrIor, SmoothBlackDielectricReflectsF0AtNormalIncidence) {
    // Roughness 0 is a mirror: every sample reflects with weight F * G2 / G1 = F0 at normal incidence.
    const format::Material m = pbr({0.0f, 0.0f, 0.0f}, 0.0f, 0.0f, 2.0f);
    const Vec3 wo{0.0f, 0.0f, 1.0f};
    for (uint32_t i = 0; i < 256; ++i) {
        const BsdfSample s = bsdf_sample(m, wo, {test::test_uniform(3, i, 0), test::test_uniform(3, i, 1),
                                                 test::test_uniform(3, i, 2)});
        ASSERT_TRUE(s.valid);
        EXPECT_GT(s.wi.z, 0.99f); // alpha = kMinAlpha: a mirror up to the far tail of GGX
        EXPECT_NEAR(s.weight.x, 1.0f / 9.0f, 1e-4f) << i;
    }
}

TEST(PbrIor, MetalsIgnoreTheIor) {
    // metallic 1: F0 is the base colour whatever the ior.
    const Vec3 wo = test::direction_at(0.4, 0.3), wi = test::direction_at(0.7, 2.0);
    const Vec3 a = bsdf_eval(pbr({0.9f, 0.6f, 0.2f}, 0.4f, 1.0f, 1.5f), wo, wi);
    const Vec3 b = bsdf_eval(pbr({0.9f, 0.6f, 0.2f}, 0.4f, 1.0f, 2.5f), wo, wi);
    // lerp(F0, base, 1) is the base colour up to one rounding of F0.
    EXPECT_NEAR(a.x, b.x, 1e-6f * a.x);
    EXPECT_NEAR(a.y, b.y, 1e-6f * a.y);
    EXPECT_NEAR(a.z, b.z, 1e-6f * a.z);
}

} // namespace
} // namespace kiln
