#pragma once
/// \file
/// The material at a surface point: a file Material with its textures applied (base colour x
/// COLOR_0, metal-roughness, emission) and the shading normal after normal mapping, at the level of
/// detail of the path's ray cone. The BSDFs only ever see the result, so every backend and both
/// integrators share one definition of a textured material. Conventions: docs/textures.md.

#include "format/kiln_format.h"
#include "format/platform.h"
#include "runtime/core/math.h"
#include "runtime/core/scene_view.h"
#include "runtime/core/surface.h"
#include "runtime/core/texture.h"

#include <cstdint>

namespace kiln {

/// A ray cone (Akenine-Möller et al., "Texture Level of Detail Strategies for Real-Time Ray
/// Tracing", Ray Tracing Gems 2019): width at the ray origin and spread angle in radians.
struct RayCone {
    float width = 0.0f;
    float spread = 0.0f;
};

/// Angle a non-delta bounce adds to the cone per unit of GGX alpha (1 for diffuse): rough lobes
/// scatter a pixel's footprint over a wide solid angle, so textures seen through them are
/// looked up at a coarser level. A deliberately simple stand-in for the roughness-based spread of
/// Akenine-Möller et al., "Improved Shader and Texture Level of Detail Using Ray Cones" (JCGT 2021).
inline constexpr float kConeRoughSpread = 1.0f;

/// The cone after a bounce at a surface `distance` along it: the width grows by the spread; a
/// delta lobe keeps the spread (planar mirrors and glass), a rough one widens it by alpha.
KILN_HD KILN_INLINE RayCone cone_after_bounce(RayCone cone, float distance, bool delta, float alpha) {
    RayCone c;
    c.width = cone.width + cone.spread * distance;
    c.spread = delta ? cone.spread : cone.spread + kConeRoughSpread * alpha;
    return c;
}

/// The texture-independent level of detail of a hit: lod_uv + log2(cone width at the hit) -
/// log2|cos| of the ray against the geometric normal. Add texture_lod_bias per texture.
KILN_HD KILN_INLINE float cone_lod(const SurfacePoint& sp, RayCone cone, float distance, Vec3 unit_direction) {
    const float width = maxf(cone.width + cone.spread * distance, 1.0e-30f);
    const float cos_theta = maxf(fabsf(dot(unit_direction, sp.geometric_normal)), 1.0e-4f);
    return sp.lod_uv + log2f(width) - log2f(cos_theta);
}

/// The uv a texture slot reads: the second set when `m.uv_sets` has the slot's bit `slot_bit`
/// (format::MaterialUvSetBits), else the first.
KILN_HD KILN_INLINE Vec2 slot_uv(const SurfacePoint& sp, const format::Material& m, uint32_t slot_bit) {
    return (m.uv_sets & slot_bit) != 0u ? sp.uv1 : sp.uv;
}

/// The level of detail of a texture slot: `lod` is cone_lod (built on the first set's lod_uv); a
/// slot reading the second set swaps in that set's uv footprint, lod_uv1.
KILN_HD KILN_INLINE float slot_lod(const SurfacePoint& sp, const format::Material& m, uint32_t slot_bit, float lod) {
    return (m.uv_sets & slot_bit) != 0u ? lod - sp.lod_uv + sp.lod_uv1 : lod;
}

/// Coverage alpha of a material at a point: base_alpha x base-colour texture alpha x COLOR_0 alpha.
/// `uv` is the base-colour slot's uv (slot_uv with format::kUvSet1BaseColor).
KILN_HD KILN_INLINE float material_alpha(const TextureSet& textures, const format::Material& m, Vec2 uv,
                                         float vertex_alpha, float lod) {
    float a = m.base_alpha * vertex_alpha;
    if (m.base_color_texture < textures.count) {
        a *= sample_texture(textures, m.base_color_texture, uv,
                            lod + texture_lod_bias(textures.infos[m.base_color_texture]))
                 .a;
    }
    return a;
}

/// The material at `sp` with its textures applied at level of detail `lod` (cone_lod), and the
/// normal-mapped shading normal (outward, unit) in `shading_normal`. `m` is scene.materials[id].
/// Each slot reads the uv set `m.uv_sets` names for it (slot_uv, slot_lod).
KILN_HD KILN_INLINE format::Material textured_material(const SceneView& scene, const format::Material& m,
                                                       const SurfacePoint& sp, float lod, Vec3& shading_normal) {
    format::Material out = m;
    shading_normal = sp.shading_normal;
    const TextureSet& tex = scene.textures;
    for (int k = 0; k < 3; ++k) out.base_color[k] *= sp.color[k];
    if (m.base_color_texture < tex.count) {
        const Rgba c = sample_texture(tex, m.base_color_texture, slot_uv(sp, m, format::kUvSet1BaseColor),
                                      slot_lod(sp, m, format::kUvSet1BaseColor, lod) +
                                          texture_lod_bias(tex.infos[m.base_color_texture]));
        out.base_color[0] *= c.r;
        out.base_color[1] *= c.g;
        out.base_color[2] *= c.b;
    }
    if (m.metal_rough_texture < tex.count) {
        // glTF: green = roughness, blue = metalness, both linear.
        const Rgba c = sample_texture(tex, m.metal_rough_texture, slot_uv(sp, m, format::kUvSet1MetalRough),
                                      slot_lod(sp, m, format::kUvSet1MetalRough, lod) +
                                          texture_lod_bias(tex.infos[m.metal_rough_texture]));
        out.roughness = saturate(out.roughness * c.g);
        out.metallic = saturate(out.metallic * c.b);
    }
    if (m.emission_texture < tex.count) {
        const Rgba c = sample_texture(tex, m.emission_texture, slot_uv(sp, m, format::kUvSet1Emission),
                                      slot_lod(sp, m, format::kUvSet1Emission, lod) +
                                          texture_lod_bias(tex.infos[m.emission_texture]));
        out.emission[0] *= c.r;
        out.emission[1] *= c.g;
        out.emission[2] *= c.b;
    }
    if (m.normal_texture < tex.count && sp.tangent_sign != 0.0f) {
        const Rgba c = sample_texture(tex, m.normal_texture, slot_uv(sp, m, format::kUvSet1Normal),
                                      slot_lod(sp, m, format::kUvSet1Normal, lod) +
                                          texture_lod_bias(tex.infos[m.normal_texture]));
        const Vec3 n = sp.shading_normal;
        // Gram-Schmidt against the interpolated normal, as MikkTSpace-baked maps expect.
        const Vec3 t_raw = sp.tangent - n * dot(n, sp.tangent);
        const float t_len2 = length_squared(t_raw);
        if (t_len2 > 1.0e-12f) {
            const Vec3 t = t_raw * (1.0f / sqrtf(t_len2));
            const Vec3 b = cross(n, t) * sp.tangent_sign;
            const float x = (2.0f * c.r - 1.0f) * m.normal_scale;
            const float y = (2.0f * c.g - 1.0f) * m.normal_scale;
            const float z = 2.0f * c.b - 1.0f;
            const Vec3 mapped = t * x + b * y + n * z;
            const float len2 = length_squared(mapped);
            if (len2 > 0.0f && isfinite(len2)) shading_normal = mapped * (1.0f / sqrtf(len2));
        }
    }
    return out;
}

} // namespace kiln
