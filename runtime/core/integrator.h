#pragma once
/// \file
/// PLACEHOLDER interface, replaced by the real integrator: the CPU backend and the CUDA kernels call
/// these functions.

#include "format/kiln_format.h"
#include "format/platform.h"
#include "runtime/core/math.h"
#include "runtime/core/scene_view.h"

#include <cstdint>

namespace kiln {

/// Per-render parameters (from the scene's defaults and the command line).
struct RenderSettings {
    uint32_t width = 0;
    uint32_t height = 0;
    uint32_t max_depth = 8;      ///< DEPTH: intersections per path, camera hit included
    uint32_t seed = 0;
    uint32_t rr_start_depth = 3; ///< Russian roulette from this many intersections on; 0 = off
};

/// A pinhole or thin-lens camera built from SceneSettings.
struct Camera {
    Vec3 position;
    Vec3 forward; ///< unit view direction
    Vec3 right;   ///< unit, world -X of the image's left edge convention handled here
    Vec3 up;      ///< unit
    float tan_half_fovy = 1.0f;
    float aspect = 1.0f; ///< width / height
    float lens_radius = 0.0f;
    float focal_distance = 1.0f;
    uint32_t width = 0;
    uint32_t height = 0;
};

KILN_HD Camera make_camera(const format::SceneSettings& settings, uint32_t width, uint32_t height);

/// One path's result for one pixel sample, with the camera ray's first-hit debug channels.
struct PixelSample {
    Vec3 radiance;
    Vec3 albedo;
    Vec3 normal;         ///< shading normal at the first hit (world space), 0 on a miss
    float depth = 0.0f;  ///< distance to the first hit, 0 on a miss
    float material_id = -1.0f; ///< -1 on a miss
    float metallic = 0.0f;
    float roughness = 0.0f;
    float bvh_nodes = 0.0f; ///< BVH nodes visited by the camera ray
    uint32_t ray_count = 0; ///< rays traced for this sample (camera, bounce and shadow rays)
};

KILN_HD PixelSample render_pixel_sample(const SceneView& scene, const Camera& camera,
                                        const RenderSettings& settings, uint32_t x, uint32_t y,
                                        uint32_t sample_index);

} // namespace kiln
