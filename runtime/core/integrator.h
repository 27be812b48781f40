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
    Vec3 albedo;         ///< base_color at the first hit (emission for Emitting), 0 on a miss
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
    out.albedo = static_cast<format::MaterialType>(m.type) == format::MaterialType::Emitting
                     ? make_vec3(m.emission)
                     : make_vec3(m.base_color);
    out.metallic = m.metallic;
    out.roughness = m.roughness;
}

/// Traces one path for pixel (x, y) (row 0 = top of the saved image) and sample `sample_index`.
/// The result depends only on (scene, camera, settings, x, y, sample_index).
KILN_HD inline PixelSample render_pixel_sample(const SceneView& scene, const Camera& camera,
                                               const RenderSettings& settings, uint32_t x,
                                               uint32_t y, uint32_t sample_index) {
    PixelSample out;
    PathState state = path_begin(camera, settings, x, y, sample_index);
    if (state.active()) {
        // The camera ray, traced here rather than in path_step to keep its first-hit channels.
        TraversalStats stats;
        Hit hit;
        const bool found = path_intersect(scene, state, hit, &stats);
        out.ray_count = 1;
        out.bvh_nodes = static_cast<float>(stats.nodes_visited);
        if (found) {
            const SurfacePoint sp = surface_point(scene, state.ray, hit);
            if (sp.material < scene.material_count) { // always, in a validated file
                const ShadingPoint shading = shading_point(scene, state, sp);
                write_first_hit_aovs(state.ray, hit.t, sp, shading, out);
                path_shade_at(scene, settings, state, sp, shading);
            } else {
                path_end(state, kPathAbsorbed);
            }
        } else {
            path_miss(scene, settings, state);
        }
        while (state.active()) {
            path_step(scene, settings, state);
            out.ray_count += 1;
        }
    }
    out.radiance = state.radiance;
    out.path_flags = state.flags;
    out.path_depth = state.depth;
    return out;
}

} // namespace kiln
