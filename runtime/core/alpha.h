#pragma once
/// \file
/// Coverage of alpha-tested triangles during traversal (glTF alphaMode): a MASK surface is absent
/// where its alpha is below alpha_cutoff; a BLEND surface is present with probability alpha
/// (stochastic opacity: unbiased in expectation, no sorting of transparent layers). Both the
/// closest-hit and the any-hit query call this, so shadow rays see the same cut-outs as camera rays.

#include "format/kiln_format.h"
#include "format/platform.h"
#include "runtime/core/instance.h"
#include "runtime/core/math.h"
#include "runtime/core/rng.h"
#include "runtime/core/scene_view.h"
#include "runtime/core/shading.h"

#include <cstdint>

namespace kiln {

/// Level of detail used for coverage: the finest level (traversal has no ray cone; cut-out edges
/// then match what the base-colour texture shows up close).
inline constexpr float kCoverageLod = -64.0f;

/// Whether triangle `prim`, placed by `instance` (kNoInstance: a world triangle), is hit at
/// barycentrics (u, v) by a ray with `alpha_seed`. Each placement draws its own blend coverage.
KILN_HD KILN_INLINE bool triangle_covers(const SceneView& scene, uint32_t prim, float u, float v,
                                         uint32_t alpha_seed, uint32_t instance = kNoInstance) {
    const format::TriangleAttributes& at = scene.triangle_attributes[prim];
    const uint32_t material = placed_material(scene, instance, at.material);
    if (material >= scene.material_count) return true;
    const format::Material& m = scene.materials[material];
    const auto mode = static_cast<format::AlphaMode>(m.alpha_mode);
    if (mode == format::AlphaMode::Opaque) return true;
    const float b0 = 1.0f - u - v;
    // The base-colour slot's uv set (Material::uv_sets); TriangleUvSet1 is validated present when used.
    const bool set1 = (m.uv_sets & format::kUvSet1BaseColor) != 0u && scene.triangle_uv1 != nullptr;
    const float* uv0 = set1 ? scene.triangle_uv1[prim].uv0 : at.uv0;
    const float* uv1 = set1 ? scene.triangle_uv1[prim].uv1 : at.uv1;
    const float* uv2 = set1 ? scene.triangle_uv1[prim].uv2 : at.uv2;
    const Vec2 uv{uv0[0] * b0 + uv1[0] * u + uv2[0] * v, uv0[1] * b0 + uv1[1] * u + uv2[1] * v};
    float vertex_alpha = 1.0f;
    if (scene.triangle_colors != nullptr) {
        const format::TriangleColors& c = scene.triangle_colors[prim];
        vertex_alpha = c.c0[3] * b0 + c.c1[3] * u + c.c2[3] * v;
    }
    const float alpha = material_alpha(scene.textures, m, uv, vertex_alpha, kCoverageLod);
    if (mode == format::AlphaMode::Mask) return alpha >= m.alpha_cutoff;
    // instance + 1 is 0 for world triangles (kNoInstance wraps), their draw of earlier formats.
    return bits_to_unit_float(hash4(alpha_seed, prim, 0x61706861u, instance + 1u)) < alpha;
}

} // namespace kiln
