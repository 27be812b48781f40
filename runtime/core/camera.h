#pragma once
/// \file
/// The pinhole / thin-lens camera of the CIS 565 base code. FOVY is the *half* vertical angle: the
/// top image edge is at tan(FOVY) on the plane one unit in front of the eye, the horizontal extent
/// is that times width / height. Pixel (x, y) is in saved-image order (row 0 = top, column 0 = left);
/// `right = forward x up`, so world -X appears on the left for a camera looking down -Z with +Y up.

#include "format/kiln_format.h"
#include "format/platform.h"
#include "runtime/core/math.h"
#include "runtime/core/ray.h"
#include "runtime/core/sampling.h"

#include <cstdint>

namespace kiln {

/// A pinhole or thin-lens camera built from SceneSettings.
struct Camera {
    Vec3 position;
    Vec3 forward; ///< unit view direction
    Vec3 right;   ///< unit, forward x up: image columns grow along it
    Vec3 up;      ///< unit, orthogonal to forward and right: image rows grow against it
    float tan_half_fovy = 1.0f;
    float aspect = 1.0f; ///< width / height
    float lens_radius = 0.0f;
    float focal_distance = 1.0f;
    /// Angle one pixel subtends at the image centre: the spread of the camera's ray cones
    /// (runtime/core/shading.h).
    float pixel_spread = 0.0f;
    uint32_t width = 0;
    uint32_t height = 0;
};

/// Builds the camera for an image of width x height (which may differ from the scene's RES).
KILN_HD inline Camera make_camera(const format::SceneSettings& settings, uint32_t width,
                                  uint32_t height) {
    Camera c;
    c.position = make_vec3(settings.eye);
    c.forward = normalize(make_vec3(settings.lookat) - c.position);
    c.right = normalize(cross(c.forward, make_vec3(settings.up)));
    c.up = cross(c.right, c.forward);
    c.tan_half_fovy = tanf(settings.fovy_degrees * (kPi / 180.0f));
    c.aspect = height > 0 ? static_cast<float>(width) / static_cast<float>(height) : 1.0f;
    c.lens_radius = settings.lens_radius > 0.0f ? settings.lens_radius : 0.0f;
    c.focal_distance = settings.focal_distance > 0.0f ? settings.focal_distance : 1.0f;
    c.width = width;
    c.height = height;
    c.pixel_spread = height > 0 ? atanf(2.0f * c.tan_half_fovy / static_cast<float>(height)) : 0.0f;
    return c;
}

/// The primary ray through image position (x + jitter_x, y + jitter_y), jitter in [0, 1). With a
/// lens, (lens_u0, lens_u1) pick the aperture point by concentric disk sampling and the ray passes
/// through the pinhole ray's point on the plane of focus (at focal_distance along `forward`), as in
/// pbrt's PerspectiveCamera. The direction is unit length.
KILN_HD KILN_INLINE Ray camera_ray(const Camera& c, uint32_t x, uint32_t y, float jitter_x,
                                   float jitter_y, float lens_u0, float lens_u1) {
    const float ndc_x = 2.0f * (static_cast<float>(x) + jitter_x) / static_cast<float>(c.width) - 1.0f;
    const float ndc_y = 1.0f - 2.0f * (static_cast<float>(y) + jitter_y) / static_cast<float>(c.height);
    const Vec3 d = c.forward + c.right * (ndc_x * c.tan_half_fovy * c.aspect) +
                   c.up * (ndc_y * c.tan_half_fovy);
    Ray ray;
    if (c.lens_radius > 0.0f) {
        const Vec2 lens = sample_concentric_disk(lens_u0, lens_u1);
        const Vec3 focus = c.position + d * c.focal_distance;
        ray.origin = c.position + (c.right * lens.x + c.up * lens.y) * c.lens_radius;
        ray.direction = normalize(focus - ray.origin);
    } else {
        ray.origin = c.position;
        ray.direction = normalize(d);
    }
    ray.t_max = kInfinity;
    return ray;
}

} // namespace kiln
