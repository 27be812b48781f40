#pragma once
/// \file
/// Warping functions from [0, 1)^2 to disks and hemispheres, each with the density it produces.
/// Densities are with respect to area (disk) or solid angle (directions); directions are in a local
/// frame whose +z axis is the surface normal.

#include "format/platform.h"
#include "runtime/core/math.h"

namespace kiln {

/// Shirley and Chiu, "A Low Distortion Map Between Disk and Square" (JGT 1997), in the branch form
/// of pbrt (Pharr, Jakob, Humphreys, "Physically Based Rendering", 4th ed., sec. A.5.1). Maps the
/// unit square to the unit disk with uniform density 1/pi.
KILN_HD KILN_INLINE Vec2 sample_concentric_disk(float u0, float u1) {
    const float ox = 2.0f * u0 - 1.0f;
    const float oy = 2.0f * u1 - 1.0f;
    if (ox == 0.0f && oy == 0.0f) return {0.0f, 0.0f};
    float r, theta;
    if (fabsf(ox) > fabsf(oy)) {
        r = ox;
        theta = (kPi / 4.0f) * (oy / ox);
    } else {
        r = oy;
        theta = (kPi / 2.0f) - (kPi / 4.0f) * (ox / oy);
    }
    return {r * cosf(theta), r * sinf(theta)};
}

/// Density of sample_concentric_disk with respect to area: 1/pi inside the unit disk.
KILN_HD KILN_INLINE float concentric_disk_pdf(Vec2 p) {
    return (p.x * p.x + p.y * p.y <= 1.0f) ? kInvPi : 0.0f;
}

/// Cosine-weighted hemisphere by Malley's method: a uniform disk point lifted to the hemisphere.
/// The returned direction has z >= 0; its density is cos(theta)/pi.
KILN_HD KILN_INLINE Vec3 sample_cosine_hemisphere(float u0, float u1) {
    const Vec2 d = sample_concentric_disk(u0, u1);
    const float z = safe_sqrt(1.0f - d.x * d.x - d.y * d.y);
    return {d.x, d.y, z};
}

/// Density of sample_cosine_hemisphere with respect to solid angle.
KILN_HD KILN_INLINE float cosine_hemisphere_pdf(float cos_theta) {
    return cos_theta > 0.0f ? cos_theta * kInvPi : 0.0f;
}

/// Uniform direction on the unit sphere (density 1/(4 pi)).
KILN_HD KILN_INLINE Vec3 sample_uniform_sphere(float u0, float u1) {
    const float z = 1.0f - 2.0f * u0;
    const float r = safe_sqrt(1.0f - z * z);
    const float phi = kTwoPi * u1;
    return {r * cosf(phi), r * sinf(phi), z};
}

KILN_HD KILN_INLINE float uniform_sphere_pdf() { return 1.0f / (4.0f * kPi); }

} // namespace kiln
