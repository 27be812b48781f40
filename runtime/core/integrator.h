#pragma once
/// \file
/// The unidirectional path tracer shared by the CPU backend and the CUDA kernels: the megakernel
/// form (one call traces one pixel sample to the end) over the stages of path.h. Conventions and
/// formulas: docs/integrator.md.

#include "format/kiln_format.h"
#include "format/platform.h"
#include "runtime/core/camera.h"
#include "runtime/core/math.h"
#include "runtime/core/path.h"
#include "runtime/core/ray.h"
#include "runtime/core/scene_view.h"
#include "runtime/core/surface.h"

#include <cstdint>

namespace kiln {

/// One path's result for one pixel sample, with the camera ray's first-hit debug channels.
struct PixelSample {
    Vec3 radiance;
    Vec3 albedo;         ///< denoiser_albedo at the first hit, in [0, 1]; 0 on a miss
    Vec3 normal;         ///< shading normal at the first hit (world space, outward), 0 on a miss
    float depth = 0.0f;  ///< distance to the first hit, 0 on a miss
    float material_id = -1.0f; ///< -1 on a miss
    float metallic = 0.0f;
    float roughness = 0.0f;
    float bvh_nodes = 0.0f; ///< BVH nodes visited by the camera ray
    uint32_t ray_count = 0; ///< closest-hit rays traced by this path
    uint32_t path_flags = 0; ///< PathFlags at the end of the path (why it ended)
    uint32_t path_depth = 0; ///< intersections of the path
};

/// The albedo AOV in the form denoisers take it (Intel Open Image Denoise, "Albedos" in its API
/// documentation: the surface colour independent of lighting and view, always in [0, 1]): the base
/// colour, clamped, of diffuse, PBR (a metal's base colour is its reflectance at normal incidence),
/// mirror (its tint) and glass surfaces (their tint: 1 for clear glass, OIDN's choice for
/// dielectrics); for an emitter, whose radiance is no albedo, its colour scaled so the largest
/// channel is 1 (a white light reads 1, as OIDN's own renderers write it).
KILN_HD KILN_INLINE Vec3 denoiser_albedo(const format::Material& m) {
    if (static_cast<format::MaterialType>(m.type) == format::MaterialType::Emitting) {
        const Vec3 e = make_vec3(m.emission);
        const float peak = max_component(e);
        return peak > 0.0f ? vmin(e * (1.0f / peak), Vec3{1.0f, 1.0f, 1.0f}) : Vec3{};
    }
    const Vec3 c = make_vec3(m.base_color);
    return {saturate(c.x), saturate(c.y), saturate(c.z)};
}

/// Fills the first-hit AOVs of `out` from the camera ray's surface point.
/// `shading` is the hit's textured material (path.h shading_point), so the albedo, normal and
/// metal-roughness channels show the textures. sp.material is valid.
KILN_HD KILN_INLINE void write_first_hit_aovs(const Ray& ray, float t,
                                              const SurfacePoint& sp, const ShadingPoint& shading,
                                              PixelSample& out) {
    out.normal = shading.shading_normal;
    out.depth = t * length(ray.direction);
    const format::Material& m = shading.material;
    out.material_id = static_cast<float>(sp.material);
    out.albedo = denoiser_albedo(m);
    out.metallic = m.metallic;
    out.roughness = m.roughness;
}

/// One intersection of an active path and the shading event at it (or its miss), counted in
/// `out.ray_count`; at the camera bounce (`first_hit`) also the first-hit channels and the BVH
/// nodes the camera ray visited (counted in `stats` when not null). The body of both render loops.
KILN_HD KILN_INLINE void path_advance(const SceneView& scene, const RenderSettings& settings, PathState& state,
                                      bool first_hit, TraversalStats* stats, PixelSample& out) {
    Hit hit;
    if (stats != nullptr) *stats = TraversalStats{};
    const bool found = path_intersect(scene, state, hit, stats);
    out.ray_count += 1;
    if (first_hit && stats != nullptr) out.bvh_nodes = static_cast<float>(stats->nodes_visited);
    if (!found) {
        path_miss(scene, settings, state);
        return;
    }
    const SurfacePoint sp = surface_point(scene, state.ray, hit);
    if (sp.material >= scene.material_count) { // never, in a validated file
        path_end(state, kPathAbsorbed);
        return;
    }
    const ShadingPoint shading = shading_point(scene, state, sp);
    if (first_hit) write_first_hit_aovs(state.ray, hit.t, sp, shading, out);
    path_shade_at(scene, settings, state, sp, shading);
}

/// The per-path fields of `out` once the path ended.
KILN_HD KILN_INLINE void path_finish(const PathState& state, PixelSample& out) {
    out.radiance = state.radiance;
    out.path_flags = state.flags;
    out.path_depth = state.depth;
}

/// Whether `scene` is alpha-tested: the camera ray's alpha seed is read (path_begin).
KILN_HD KILN_INLINE bool alpha_tested(const SceneView& scene) {
    return (scene.flags & kSceneAlphaTested) != 0u;
}

/// Traces one path for pixel (x, y) (row 0 = top of the saved image) and sample `sample_index`.
/// The result depends only on (scene, camera, settings, x, y, sample_index). `first_hit_channels`
/// false leaves the first-hit channels (albedo to bvh_nodes) at their defaults, for a film that
/// records none of them: the same radiance and counts without their work (and without counting
/// the camera ray's nodes).
KILN_HD inline PixelSample render_pixel_sample(const SceneView& scene, const Camera& camera,
                                               const RenderSettings& settings, uint32_t x,
                                               uint32_t y, uint32_t sample_index,
                                               bool first_hit_channels = true) {
    PixelSample out;
    PathState state = path_begin(camera, settings, x, y, sample_index, alpha_tested(scene));
    TraversalStats stats;
    while (state.active()) {
        const bool first_hit = first_hit_channels && out.ray_count == 0;
        path_advance(scene, settings, state, first_hit, first_hit ? &stats : nullptr, out);
    }
    path_finish(state, out);
    return out;
}

/// Samples [first, end) of pixel (x, y) with path regeneration: one intersection per loop
/// iteration, and when a path ends its sample goes to `sink(sample_index, result)` and the next
/// sample's camera ray starts at the next iteration. SIMT lanes of a warp then run the same loop
/// body side by side instead of waiting, sample after sample, for the longest path of the warp.
/// Every sample, and the order in which one pixel's samples reach the sink, are those of
/// render_pixel_sample. `count_nodes`: count the camera rays' BVH nodes (the bvh_heat AOV); one
/// choice for the whole loop, so one traversal is inlined.
template <class Sink>
KILN_HD inline void render_pixel_samples_regenerated(const SceneView& scene, const Camera& camera,
                                                     const RenderSettings& settings, uint32_t x, uint32_t y,
                                                     uint32_t first, uint32_t end, bool count_nodes, Sink&& sink) {
    if (first >= end) return;
    uint32_t s = first;
    PathState state = path_begin(camera, settings, x, y, s, alpha_tested(scene));
    PixelSample out;
    TraversalStats stats;
    for (;;) {
        if (state.active()) path_advance(scene, settings, state, out.ray_count == 0, count_nodes ? &stats : nullptr, out);
        if (!state.active()) {
            path_finish(state, out);
            sink(s, out);
            if (++s >= end) return;
            state = path_begin(camera, settings, x, y, s, alpha_tested(scene));
            out = PixelSample{};
        }
    }
}

} // namespace kiln
