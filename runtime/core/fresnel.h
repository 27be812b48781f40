#pragma once
/// \file
/// Fresnel reflectance and Snell refraction. `eta` is always the relative index of refraction
/// eta_inside / eta_outside of the surface; a cosine below zero means the direction is inside.

#include "format/platform.h"
#include "runtime/core/math.h"

namespace kiln {

/// Schlick's approximation, "An Inexpensive BRDF Model for Physically-based Rendering" (Computer
/// Graphics Forum 1994): F = F0 + (1 - F0) (1 - cos)^5, per colour channel.
KILN_HD KILN_INLINE Vec3 fresnel_schlick(Vec3 f0, float cos_theta) {
    const float m = saturate(1.0f - cos_theta);
    const float m2 = m * m;
    const float m5 = m2 * m2 * m;
    return f0 + (Vec3{1.0f, 1.0f, 1.0f} - f0) * m5;
}

/// Normal-incidence reflectance of a dielectric of index `ior` against air, ((ior - 1) / (ior + 1))^2
/// (the KHR_materials_ior F0). Computed as (ior - 1)^2 / (ior + 1)^2 so that ior 1.5 gives exactly
/// 0.04f (0.25f / 6.25f, both exact, rounds to the float nearest 0.04).
KILN_HD KILN_INLINE float dielectric_f0(float ior) {
    const float a = ior - 1.0f;
    const float b = ior + 1.0f;
    return (a * a) / (b * b);
}

/// Unpolarised Fresnel reflectance of a smooth dielectric interface (pbrt 4th ed., sec. 9.3.1).
/// `cos_theta_i` is the cosine between the incident direction and the outward normal; a negative
/// value means the ray arrives from inside. Returns 1 under total internal reflection.
KILN_HD KILN_INLINE float fresnel_dielectric(float cos_theta_i, float eta) {
    cos_theta_i = clampf(cos_theta_i, -1.0f, 1.0f);
    if (cos_theta_i < 0.0f) {
        eta = 1.0f / eta;
        cos_theta_i = -cos_theta_i;
    }
    const float sin2_theta_i = 1.0f - cos_theta_i * cos_theta_i;
    const float sin2_theta_t = sin2_theta_i / (eta * eta);
    if (sin2_theta_t >= 1.0f) return 1.0f;
    const float cos_theta_t = safe_sqrt(1.0f - sin2_theta_t);
    const float r_parallel = (eta * cos_theta_i - cos_theta_t) / (eta * cos_theta_i + cos_theta_t);
    const float r_perpendicular = (cos_theta_i - eta * cos_theta_t) / (cos_theta_i + eta * cos_theta_t);
    return 0.5f * (r_parallel * r_parallel + r_perpendicular * r_perpendicular);
}

/// Result of refract(): the transmitted direction and the relative IOR across the crossing
/// (eta_transmitted_side / eta_incident_side).
struct Refraction {
    Vec3 wt;
    float eta = 1.0f;
    bool valid = false; ///< false under total internal reflection
};

/// Snell refraction in the local frame (+z = outward normal). `wi` points away from the surface on
/// the incident side; the result points away on the other side.
KILN_HD KILN_INLINE Refraction refract_local(Vec3 wi, float eta) {
    float cos_i = wi.z;
    float n_sign = 1.0f;
    if (cos_i < 0.0f) {
        eta = 1.0f / eta;
        cos_i = -cos_i;
        n_sign = -1.0f;
    }
    const float sin2_i = maxf(0.0f, 1.0f - cos_i * cos_i);
    const float sin2_t = sin2_i / (eta * eta);
    Refraction r;
    r.eta = eta;
    if (sin2_t >= 1.0f) return r;
    const float cos_t = safe_sqrt(1.0f - sin2_t);
    r.wt = Vec3{-wi.x / eta, -wi.y / eta, -n_sign * cos_t};
    r.valid = true;
    return r;
}

} // namespace kiln
