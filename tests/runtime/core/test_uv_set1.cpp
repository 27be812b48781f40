/// The second uv set (TriangleUvSet1, glTF TEXCOORD_1): surface points interpolate it, each
/// texture slot of a material reads the set Material::uv_sets names, at the level of detail of that
/// set's uv footprint, and alpha coverage reads the base-colour slot's set.

#include "runtime/core/alpha.h"
#include "runtime/core/shading.h"
#include "runtime/core/surface.h"
#include "runtime/core/traverse.h"

#include "tests/runtime/core/triangle_scene_support.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace kiln {
namespace {

constexpr uint32_t rgba(uint32_t r, uint32_t g, uint32_t b, uint32_t a) { return r | g << 8 | b << 16 | a << 24; }

/// A linear texture, clamped, with the given levels (texel lists, R in the low byte).
struct LevelTexture {
    format::TextureInfo info{};
    std::vector<uint8_t> pixels;

    LevelTexture(uint32_t w, uint32_t h, const std::vector<std::vector<uint32_t>>& levels) {
        info.width = w;
        info.height = h;
        info.format = static_cast<uint32_t>(format::TextureFormat::Rgba8Linear);
        info.wrap_s = info.wrap_t = static_cast<uint32_t>(format::TextureWrap::ClampToEdge);
        info.mip_count = static_cast<uint32_t>(levels.size());
        for (uint32_t l = 0; l < levels.size(); ++l) {
            while (pixels.size() % format::kMipAlignment != 0) pixels.push_back(0);
            info.mip_offsets[l] = pixels.size();
            for (uint32_t texel : levels[l])
                for (int k = 0; k < 4; ++k) pixels.push_back(static_cast<uint8_t>(texel >> (8 * k)));
        }
    }
    TextureSet set() const { return {&info, 1, pixels.data(), pixels.size(), nullptr}; }
};

/// One triangle (0,0,0), (1,0,0), (0,1,0) facing +z: first-set uvs span [0, 1]^2 / 2, the second
/// set a quarter of that, shifted.
struct TwoSetTriangle : test::OneTriangleScene {
    format::TriangleUvSet1 uv1{{0.5f, 0.5f}, {0.75f, 0.5f}, {0.5f, 0.75f}};

    explicit TwoSetTriangle(const TextureSet& textures) {
        view.triangle_uv1 = &uv1;
        view.textures = textures;
    }
    SurfacePoint at(float u, float v) const {
        Hit hit;
        hit.kind = static_cast<uint32_t>(HitKind::Triangle);
        hit.primitive = 0;
        hit.u = u;
        hit.v = v;
        return triangle_surface_point(view, hit);
    }
};

TEST(TextureUvSet1, SurfacePointInterpolatesTheSecondSetAndItsFootprint) {
    const LevelTexture tex(1, 1, {{rgba(0, 0, 0, 255)}});
    TwoSetTriangle s(tex.set());
    const SurfacePoint sp = s.at(0.2f, 0.6f); // b0 = 0.2
    EXPECT_NEAR(sp.uv.x, 0.2f, 1e-6f);
    EXPECT_NEAR(sp.uv.y, 0.6f, 1e-6f);
    EXPECT_NEAR(sp.uv1.x, 0.5f + 0.25f * 0.2f, 1e-6f);
    EXPECT_NEAR(sp.uv1.y, 0.5f + 0.25f * 0.6f, 1e-6f);
    // uv area / world area: 1 for the first set, 1/16 for the second (-2 levels).
    EXPECT_NEAR(sp.lod_uv, 0.0f, 1e-6f);
    EXPECT_NEAR(sp.lod_uv1, -2.0f, 1e-6f);
    // Without the section the second set is the first.
    s.view.triangle_uv1 = nullptr;
    const SurfacePoint one = s.at(0.2f, 0.6f);
    EXPECT_EQ(one.uv1.x, one.uv.x);
    EXPECT_EQ(one.uv1.y, one.uv.y);
    EXPECT_EQ(one.lod_uv1, one.lod_uv);
}

TEST(TextureUvSet1, EachSlotReadsTheSetItsBitNames) {
    // 2x1 clamped texture: left texel (u < 0.5) R = 255, right texel G = 255 (and B = 255 there).
    const LevelTexture tex(2, 1, {{rgba(255, 0, 0, 255), rgba(0, 255, 255, 255)}, {rgba(128, 128, 128, 255)}});
    TwoSetTriangle s(tex.set());
    s.material.base_color_texture = 0;
    s.material.metal_rough_texture = 0;
    s.material.roughness = 1.0f;
    s.material.metallic = 1.0f;
    SurfacePoint sp = s.at(0.0f, 0.0f);
    sp.uv = {0.25f, 0.5f};  // first set: the left texel's centre
    sp.uv1 = {0.75f, 0.5f}; // second set: the right texel's centre
    Vec3 n;
    const float finest = -64.0f;

    format::Material out = textured_material(s.view, s.material, sp, finest, n);
    EXPECT_FLOAT_EQ(out.base_color[0], 1.0f); // both slots on the first set: left texel
    EXPECT_FLOAT_EQ(out.base_color[1], 0.0f);
    EXPECT_FLOAT_EQ(out.roughness, 0.0f);     // G of the left texel
    s.material.uv_sets = format::kUvSet1BaseColor;
    out = textured_material(s.view, s.material, sp, finest, n);
    EXPECT_FLOAT_EQ(out.base_color[0], 0.0f); // base colour now from the right texel
    EXPECT_FLOAT_EQ(out.base_color[1], 1.0f);
    EXPECT_FLOAT_EQ(out.roughness, 0.0f);     // metal-rough still on the first set
    EXPECT_FLOAT_EQ(out.metallic, 0.0f);
    s.material.uv_sets = format::kUvSet1MetalRough;
    out = textured_material(s.view, s.material, sp, finest, n);
    EXPECT_FLOAT_EQ(out.base_color[0], 1.0f);
    EXPECT_FLOAT_EQ(out.roughness, 1.0f);     // G and B of the right texel
    EXPECT_FLOAT_EQ(out.metallic, 1.0f);
}

TEST(TextureUvSet1, TheSlotsLevelOfDetailUsesItsSetsFootprint) {
    // 2x2 level 0 all red, 1x1 level 1 blue: the level picked shows as the colour.
    const LevelTexture tex(2, 2, {{rgba(255, 0, 0, 255), rgba(255, 0, 0, 255), rgba(255, 0, 0, 255),
                                   rgba(255, 0, 0, 255)},
                                  {rgba(0, 0, 255, 255)}});
    TwoSetTriangle s(tex.set());
    s.material.base_color_texture = 0;
    SurfacePoint sp = s.at(0.25f, 0.25f);
    sp.lod_uv = -20.0f; // the first set is fine: level 0
    sp.lod_uv1 = 20.0f; // the second set is coarse: the last level
    const float lod = sp.lod_uv; // cone_lod with a zero-width cone, head on, is lod_uv + log2(width)
    Vec3 n;
    format::Material out = textured_material(s.view, s.material, sp, lod, n);
    EXPECT_FLOAT_EQ(out.base_color[0], 1.0f);
    EXPECT_FLOAT_EQ(out.base_color[2], 0.0f);
    s.material.uv_sets = format::kUvSet1BaseColor;
    out = textured_material(s.view, s.material, sp, lod, n);
    EXPECT_FLOAT_EQ(out.base_color[0], 0.0f);
    EXPECT_FLOAT_EQ(out.base_color[2], 1.0f);
    EXPECT_FLOAT_EQ(slot_lod(sp, s.material, format::kUvSet1BaseColor, 3.0f), 3.0f + 40.0f);
    EXPECT_FLOAT_EQ(slot_lod(sp, s.material, format::kUvSet1Emission, 3.0f), 3.0f);
}

TEST(TextureUvSet1, AlphaCoverageReadsTheBaseColourSlotsSet) {
    // Alpha 0 left (u < 0.5), 255 right. First-set uvs of the hit lie left, the second set's right.
    const LevelTexture tex(2, 1, {{rgba(255, 255, 255, 0), rgba(255, 255, 255, 255)}, {rgba(255, 255, 255, 128)}});
    TwoSetTriangle s(tex.set());
    s.uv1 = {{0.8f, 0.5f}, {0.9f, 0.5f}, {0.8f, 0.6f}}; // past the right texel's centre: alpha 1
    s.material.base_color_texture = 0;
    s.material.alpha_mode = static_cast<uint32_t>(format::AlphaMode::Mask);
    s.material.alpha_cutoff = 0.5f;
    s.view.flags = kSceneAlphaTested;
    Ray r;
    r.origin = {0.1f, 0.1f, 1.0f};
    r.direction = {0.0f, 0.0f, -1.0f};
    Hit hit;
    EXPECT_FALSE(intersect_closest(s.view, r, hit));
    EXPECT_FALSE(intersect_any(s.view, r));
    s.material.uv_sets = format::kUvSet1BaseColor;
    EXPECT_TRUE(intersect_closest(s.view, r, hit));
    EXPECT_TRUE(intersect_any(s.view, r));
}

} // namespace
} // namespace kiln
