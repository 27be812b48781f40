#pragma once
/// \file
/// Smooth interfaces against air: "Transmissive" (always refract, mirror under total internal
/// reflection) and "Dielectric" (Fresnel-weighted choice between mirror reflection and refraction).
/// Both are tinted by base_color and take the *outward* local frame: wo.z < 0 means the ray arrives
/// from inside the object, which inverts the relative index of refraction.
///
/// Refracted radiance is scaled by 1/eta^2 (eta = eta_transmitted / eta_incident along the camera
/// path), the non-symmetric scattering correction of Veach's thesis, "Robust Monte Carlo Methods
/// for Light Transport Simulation" (1997), sec. 5.2; it cancels for paths that leave the object again.

#include "format/kiln_format.h"
#include "format/platform.h"
#include "runtime/core/bsdf_common.h"
#include "runtime/core/fresnel.h"
#include "runtime/core/math.h"

namespace kiln {

/// Relative IOR inside / outside, guarded against non-positive values in a damaged material.
KILN_HD KILN_INLINE float material_eta(const format::Material& m) {
    return m.ior > 0.0f ? m.ior : 1.0f;
}

/// Transmissive: Snell refraction with probability 1; total internal reflection becomes a mirror.
KILN_HD KILN_INLINE BsdfSample transmissive_sample(const format::Material& m, Vec3 wo, BsdfRandom) {
    const Vec3 tint = make_vec3(m.base_color);
    if (wo.z == 0.0f) return {};
    const Refraction r = refract_local(wo, material_eta(m));
    if (!r.valid) return make_delta_sample(reflect_local(wo), tint, 1.0f);
    return make_delta_sample(r.wt, tint * (1.0f / (r.eta * r.eta)), 1.0f);
}

/// Probability of picking the reflection lobe: reflection_odds when >= 0 (clamped to [0, 1]),
/// otherwise the Fresnel reflectance itself.
KILN_HD KILN_INLINE float dielectric_reflect_odds(const format::Material& m, float fresnel) {
    return m.reflection_odds >= 0.0f ? saturate(m.reflection_odds) : fresnel;
}

/// Dielectric: reflection with Fresnel weight F, refraction with 1 - F. The lobe is picked with
/// probability p (dielectric_reflect_odds) and the weight divided by it, so the estimator has the
/// same expectation for every p in (0, 1). Under total internal reflection F = 1 and the mirror is
/// taken with probability 1 (same expectation, no wasted samples).
KILN_HD KILN_INLINE BsdfSample dielectric_sample(const format::Material& m, Vec3 wo, BsdfRandom u) {
    const Vec3 tint = make_vec3(m.base_color);
    if (wo.z == 0.0f) return {};
    const float eta = material_eta(m);
    const float fresnel = fresnel_dielectric(wo.z, eta);
    const Refraction r = refract_local(wo, eta);
    if (!r.valid || fresnel >= 1.0f) return make_delta_sample(reflect_local(wo), tint, 1.0f);
    const float p_reflect = dielectric_reflect_odds(m, fresnel);
    if (u.lobe < p_reflect) {
        return make_delta_sample(reflect_local(wo), tint * (fresnel / p_reflect), p_reflect);
    }
    // u.lobe >= p_reflect, so 1 - p_reflect > 0 here.
    const float p_refract = 1.0f - p_reflect;
    const float scale = (1.0f - fresnel) / (p_refract * r.eta * r.eta);
    return make_delta_sample(r.wt, tint * scale, p_refract);
}

} // namespace kiln
