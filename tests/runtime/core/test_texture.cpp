/// Texture sampling, textured materials and alpha coverage (runtime/core/texture.h, shading.h,
/// alpha.h) on hand-built textures: exact expectations derived from the definitions, not from the
/// code under test.

#include "runtime/core/alpha.h"
#include "runtime/core/shading.h"
#include "runtime/core/texture.h"
#include "runtime/core/traverse.h"

#include "tests/runtime/core/triangle_scene_support.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <vector>

namespace kiln {
namespace {

/// A texture with its full mip chain, each level given texel by texel (RGBA8).
struct TestTexture {
    format::TextureInfo info{};
    std::vector<uint8_t> pixels;

    TestTexture(uint32_t w, uint32_t h, format::TextureFormat f, const std::vector<std::vector<uint32_t>>& levels) {
        info.width = w;
        info.height = h;
        info.format = static_cast<uint32_t>(f);
        info.mip_count = static_cast<uint32_t>(levels.size());
        for (uint32_t l = 0; l < levels.size(); ++l) {
            while (pixels.size() % format::kMipAlignment != 0) pixels.push_back(0);
            info.mip_offsets[l] = pixels.size();
            EXPECT_EQ(levels[l].size(), size_t{format::mip_extent(w, l)} * format::mip_extent(h, l));
            for (uint32_t rgba : levels[l]) {
                for (int k = 0; k < 4; ++k) pixels.push_back(static_cast<uint8_t>(rgba >> (8 * k)));
            }
        }
    }
    TextureSet set() const { return {&info, 1, pixels.data(), pixels.size(), nullptr}; }
};

/// RGBA8 packed as the file stores it: R in the low byte.
constexpr uint32_t rgba(uint32_t r, uint32_t g, uint32_t b, uint32_t a) { return r | g << 8 | b << 16 | a << 24; }

TEST(Texture, SrgbDecodesExactly) {
    // IEC 61966-2-1: ((128/255 + 0.055) / 1.055)^2.4 = 0.21586.
    EXPECT_NEAR(srgb_to_linear(128.0f / 255.0f), 0.21586f, 1e-5f);
    EXPECT_EQ(srgb_to_linear(0.0f), 0.0f);
    EXPECT_NEAR(srgb_to_linear(1.0f), 1.0f, 1e-6f);
    EXPECT_NEAR(srgb_to_linear(0.04f), 0.04f / 12.92f, 1e-7f); // linear segment
    // A colour texture decodes RGB but not alpha; a data texture decodes nothing.
    TestTexture srgb(1, 1, format::TextureFormat::Rgba8Srgb, {{rgba(128, 128, 128, 128)}});
    const Rgba c = sample_texture(srgb.set(), 0, {0.5f, 0.5f}, 0.0f);
    EXPECT_NEAR(c.r, 0.21586f, 1e-5f);
    EXPECT_NEAR(c.a, 128.0f / 255.0f, 1e-6f);
    TestTexture linear(1, 1, format::TextureFormat::Rgba8Linear, {{rgba(128, 128, 128, 128)}});
    EXPECT_NEAR(sample_texture(linear.set(), 0, {0.5f, 0.5f}, 0.0f).r, 128.0f / 255.0f, 1e-6f);
}

TEST(Texture, WrapModes) {
    using format::TextureWrap;
    const auto repeat = static_cast<uint32_t>(TextureWrap::Repeat);
    const auto mirror = static_cast<uint32_t>(TextureWrap::MirroredRepeat);
    const auto clamp = static_cast<uint32_t>(TextureWrap::ClampToEdge);
    // n = 3: repeat ... 1 2 | 0 1 2 | 0 1; mirror ... 1 0 | 0 1 2 | 2 1 0 | 0; clamp 0 | 0 1 2 | 2.
    const int repeat_expect[] = {0, 1, 2, 0, 1, 2, 0, 1, 2};
    const int mirror_expect[] = {2, 1, 0, 0, 1, 2, 2, 1, 0};
    const int clamp_expect[] = {0, 0, 0, 0, 1, 2, 2, 2, 2};
    for (int i = -3; i < 6; ++i) {
        EXPECT_EQ(wrap_texel(i, 3, repeat), repeat_expect[i + 3]) << i;
        EXPECT_EQ(wrap_texel(i, 3, mirror), mirror_expect[i + 3]) << i;
        EXPECT_EQ(wrap_texel(i, 3, clamp), clamp_expect[i + 3]) << i;
    }
    EXPECT_EQ(wrap_texel(-1000003, 3, repeat), 2); // -1000003 = 3 * -333335 + 2
}

TEST(Texture, BilinearHitsTexelCentresAndBlendsBetween) {
    // 2x1 data texture: left texel 0, right texel 200 (red channel).
    TestTexture t(2, 1, format::TextureFormat::Rgba8Linear,
                  {{rgba(0, 0, 0, 255), rgba(200, 0, 0, 255)}, {rgba(100, 0, 0, 255)}});
    t.info.wrap_s = static_cast<uint32_t>(format::TextureWrap::ClampToEdge);
    const TextureSet s = t.set();
    EXPECT_NEAR(sample_texture(s, 0, {0.25f, 0.5f}, 0.0f).r, 0.0f, 1e-6f);           // centre of texel 0
    EXPECT_NEAR(sample_texture(s, 0, {0.75f, 0.5f}, 0.0f).r, 200.0f / 255.0f, 1e-6f); // centre of texel 1
    EXPECT_NEAR(sample_texture(s, 0, {0.5f, 0.5f}, 0.0f).r, 100.0f / 255.0f, 1e-6f);  // halfway
    EXPECT_NEAR(sample_texture(s, 0, {0.0f, 0.5f}, 0.0f).r, 0.0f, 1e-6f);            // clamped edge
    // Repeat: u = 0 is halfway between the last and the first texel.
    t.info.wrap_s = static_cast<uint32_t>(format::TextureWrap::Repeat);
    EXPECT_NEAR(sample_texture(t.set(), 0, {0.0f, 0.5f}, 0.0f).r, 100.0f / 255.0f, 1e-6f);
}

TEST(Texture, TrilinearBlendsLevelsAndClampsTheLevel) {
    // Level 0 all 0, level 1 (1x1) 255: lod l gives l * 255 for l in [0, 1], clamped outside.
    TestTexture t(2, 2, format::TextureFormat::Rgba8Linear,
                  {{rgba(0, 0, 0, 0), rgba(0, 0, 0, 0), rgba(0, 0, 0, 0), rgba(0, 0, 0, 0)}, {rgba(255, 0, 0, 0)}});
    const TextureSet s = t.set();
    EXPECT_NEAR(sample_texture(s, 0, {0.3f, 0.6f}, 0.25f).r, 0.25f, 1e-6f);
    EXPECT_NEAR(sample_texture(s, 0, {0.3f, 0.6f}, -5.0f).r, 0.0f, 1e-6f);
    EXPECT_NEAR(sample_texture(s, 0, {0.3f, 0.6f}, 7.0f).r, 1.0f, 1e-6f);
    EXPECT_NEAR(sample_texture(s, 0, {0.3f, 0.6f}, INFINITY).r, 1.0f, 1e-6f);
    EXPECT_NEAR(sample_texture(s, 0, {0.3f, 0.6f}, -INFINITY).r, 0.0f, 1e-6f);
    EXPECT_NEAR(sample_texture(s, 0, {0.3f, 0.6f}, NAN).r, 0.0f, 1e-6f);
}

TEST(Texture, TextureTransformMapsUvBeforeTheLookup) {
    // 2x1 clamped texture, texel 0 = 0, texel 1 = 255. The transform u' = 0.5 u + 0.5 (scale 0.5,
    // offset 0.5) sends every u in [0, 1] to the right half, so u = 0.5 -> u' = 0.75, texel 1's centre.
    TestTexture t(2, 1, format::TextureFormat::Rgba8Linear, {{rgba(0, 0, 0, 0), rgba(255, 0, 0, 0)}, {rgba(0, 0, 0, 0)}});
    t.info.wrap_s = static_cast<uint32_t>(format::TextureWrap::ClampToEdge);
    const float m[6] = {0.5f, 0.0f, 0.5f, 0.0f, 1.0f, 0.0f};
    std::memcpy(t.info.uv_transform, m, sizeof(m));
    EXPECT_NEAR(sample_texture(t.set(), 0, {0.5f, 0.5f}, 0.0f).r, 0.0f + 0.5f, 0.01f); // no flag: u = 0.5, halfway
    t.info.flags = format::kTextureTransformed;
    EXPECT_NEAR(sample_texture(t.set(), 0, {0.5f, 0.5f}, 0.0f).r, 1.0f, 1e-6f);
    EXPECT_NEAR(texture_uv(t.info, {0.0f, 0.25f}).x, 0.5f, 1e-7f);
    EXPECT_NEAR(texture_uv(t.info, {0.0f, 0.25f}).y, 0.25f, 1e-7f);
}

TEST(Texture, RayConeLodGrowsWithDistanceAndGrazingAngle) {
    SurfacePoint sp;
    sp.geometric_normal = {0.0f, 0.0f, 1.0f};
    sp.lod_uv = 0.0f;
    const RayCone cone{0.0f, 0.01f};
    const Vec3 head_on{0.0f, 0.0f, -1.0f};
    const float near_lod = cone_lod(sp, cone, 1.0f, head_on);
    EXPECT_NEAR(near_lod, std::log2(0.01f), 1e-5f);
    EXPECT_NEAR(cone_lod(sp, cone, 4.0f, head_on) - near_lod, 2.0f, 1e-5f); // 4x the width: 2 levels
    const Vec3 grazing = normalize(Vec3{std::sqrt(3.0f), 0.0f, -1.0f});     // cos = 1/2: one level
    EXPECT_NEAR(cone_lod(sp, cone, 1.0f, grazing) - near_lod, 1.0f, 1e-4f);
    // A 1024^2 texture adds 10 levels; a mirror keeps the spread, a rough bounce widens it.
    format::TextureInfo big{};
    big.width = big.height = 1024;
    EXPECT_FLOAT_EQ(texture_lod_bias(big), 10.0f);
    EXPECT_FLOAT_EQ(cone_after_bounce(cone, 2.0f, true, 1.0f).spread, 0.01f);
    EXPECT_FLOAT_EQ(cone_after_bounce(cone, 2.0f, true, 1.0f).width, 0.02f);
    EXPECT_GT(cone_after_bounce(cone, 2.0f, false, 0.5f).spread, 0.01f);
}

using test::OneTriangleScene;

TEST(AlphaCoverage, MaskCutsOutBelowTheCutoffInClosestAndAnyHit) {
    OneTriangleScene s;
    Hit hit;
    s.set_alpha(format::AlphaMode::Mask, 0.4f, 0.5f);
    EXPECT_FALSE(intersect_closest(s.view, s.ray(0.2f, 0.2f), hit));
    EXPECT_FALSE(intersect_any(s.view, s.ray(0.2f, 0.2f)));
    s.set_alpha(format::AlphaMode::Mask, 0.6f, 0.5f);
    EXPECT_TRUE(intersect_closest(s.view, s.ray(0.2f, 0.2f), hit));
    EXPECT_TRUE(intersect_any(s.view, s.ray(0.2f, 0.2f)));
    // Opaque ignores alpha entirely.
    s.set_alpha(format::AlphaMode::Opaque, 0.0f);
    EXPECT_TRUE(intersect_closest(s.view, s.ray(0.2f, 0.2f), hit));
}

TEST(AlphaCoverage, MaskFollowsTheTextureAlpha) {
    // 2x1 base-colour texture: alpha 0 on the left half (u < 0.5), 255 on the right.
    TestTexture t(2, 1, format::TextureFormat::Rgba8Srgb,
                  {{rgba(255, 255, 255, 0), rgba(255, 255, 255, 255)}, {rgba(255, 255, 255, 128)}});
    t.info.wrap_s = static_cast<uint32_t>(format::TextureWrap::ClampToEdge);
    OneTriangleScene s;
    s.view.textures = t.set();
    s.material.base_color_texture = 0;
    s.set_alpha(format::AlphaMode::Mask, 1.0f, 0.5f);
    Hit hit;
    EXPECT_FALSE(intersect_closest(s.view, s.ray(0.1f, 0.1f), hit)); // alpha 0
    EXPECT_TRUE(intersect_closest(s.view, s.ray(0.8f, 0.1f), hit));  // alpha 1
    EXPECT_FALSE(intersect_any(s.view, s.ray(0.1f, 0.1f)));
    EXPECT_TRUE(intersect_any(s.view, s.ray(0.8f, 0.1f)));
}

TEST(AlphaCoverage, BlendKeepsHitsWithProbabilityAlpha) {
    OneTriangleScene s;
    s.set_alpha(format::AlphaMode::Blend, 0.3f);
    const int n = 20000;
    int hits = 0, agree = 0;
    for (int i = 0; i < n; ++i) {
        const uint32_t seed = hash4(static_cast<uint32_t>(i), 1u, 2u, 3u);
        Hit hit;
        const bool closest = intersect_closest(s.view, s.ray(0.2f, 0.2f, seed), hit);
        hits += closest ? 1 : 0;
        agree += closest == intersect_any(s.view, s.ray(0.2f, 0.2f, seed)) ? 1 : 0;
    }
    // Binomial: mean 0.3, sigma sqrt(0.3 * 0.7 / n) = 0.0032; 5 sigma.
    const double p = static_cast<double>(hits) / n;
    EXPECT_NEAR(p, 0.3, 5.0 * std::sqrt(0.3 * 0.7 / n));
    EXPECT_EQ(agree, n); // shadow rays see exactly the camera ray's surfaces
}

TEST(TexturedMaterial, FactorsTimesTexturesAndVertexColours) {
    // Base colour texture sRGB 128 everywhere; metal-rough texture G = 128 (roughness), B = 255.
    TestTexture base(1, 1, format::TextureFormat::Rgba8Srgb, {{rgba(128, 128, 128, 255)}});
    TestTexture mr(1, 1, format::TextureFormat::Rgba8Linear, {{rgba(0, 128, 255, 255)}});
    std::vector<format::TextureInfo> infos = {base.info, mr.info};
    std::vector<uint8_t> pixels = base.pixels;
    while (pixels.size() % format::kMipAlignment) pixels.push_back(0);
    infos[1].mip_offsets[0] = pixels.size();
    pixels.insert(pixels.end(), mr.pixels.begin(), mr.pixels.end());
    SceneView view;
    view.textures = {infos.data(), 2, pixels.data(), pixels.size(), nullptr};
    format::Material m{};
    m.base_color[0] = 0.5f;
    m.base_color[1] = m.base_color[2] = 1.0f;
    m.roughness = 0.8f;
    m.metallic = 0.5f;
    m.base_color_texture = 0;
    m.metal_rough_texture = 1;
    m.normal_texture = m.emission_texture = format::kNone;
    SurfacePoint sp;
    sp.shading_normal = sp.geometric_normal = {0.0f, 0.0f, 1.0f};
    sp.color[1] = 0.5f;
    Vec3 ns;
    const format::Material out = textured_material(view, m, sp, 0.0f, ns);
    EXPECT_NEAR(out.base_color[0], 0.5f * 0.21586f, 1e-5f);
    EXPECT_NEAR(out.base_color[1], 0.5f * 0.21586f, 1e-5f); // COLOR_0 green 0.5
    EXPECT_NEAR(out.base_color[2], 0.21586f, 1e-5f);
    EXPECT_NEAR(out.roughness, 0.8f * 128.0f / 255.0f, 1e-6f);
    EXPECT_NEAR(out.metallic, 0.5f, 1e-6f);
    EXPECT_FLOAT_EQ(ns.z, 1.0f);
}

TEST(TexturedMaterial, NormalMapTiltsAlongTheTangentFrame) {
    // Flat map (128, 128, 255) keeps the normal; (255, 128, 128) ~ +tangent; bitangent sign flips y.
    auto mapped = [](uint32_t texel, float sign) {
        TestTexture t(1, 1, format::TextureFormat::Rgba8Linear, {{texel}});
        SceneView view;
        view.textures = t.set();
        format::Material m{};
        m.base_color_texture = m.metal_rough_texture = m.emission_texture = format::kNone;
        m.normal_texture = 0;
        m.normal_scale = 1.0f;
        SurfacePoint sp;
        sp.shading_normal = sp.geometric_normal = {0.0f, 0.0f, 1.0f};
        sp.tangent = {2.0f, 0.0f, 0.3f}; // not unit, not orthogonal: Gram-Schmidt gives +x
        sp.tangent_sign = sign;
        Vec3 ns;
        textured_material(view, m, sp, 0.0f, ns);
        return ns;
    };
    const Vec3 flat = mapped(rgba(128, 128, 255, 255), 1.0f);
    EXPECT_NEAR(flat.z, 1.0f, 1e-4f);
    const Vec3 along_t = mapped(rgba(255, 128, 128, 255), 1.0f);
    EXPECT_GT(along_t.x, 0.99f);
    const Vec3 along_b = mapped(rgba(128, 255, 128, 255), 1.0f); // bitangent = cross(n, t) = +y
    EXPECT_GT(along_b.y, 0.99f);
    const Vec3 flipped = mapped(rgba(128, 255, 128, 255), -1.0f);
    EXPECT_LT(flipped.y, -0.99f);
}

} // namespace
} // namespace kiln
