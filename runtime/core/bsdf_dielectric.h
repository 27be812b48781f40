#pragma once
/// \file
/// Interfaces against air: "Transmissive" (always refract, mirror under total internal reflection)
/// and "Dielectric" (Fresnel-weighted choice between reflection and refraction). Both are tinted by
/// base_color and take the *outward* local frame: wo.z < 0 means the ray arrives from inside the
/// object, which inverts the relative index of refraction.
///
/// A Dielectric with roughness above kMinRoughDielectric is a rough interface: GGX microfacets that
/// reflect and refract (Walter, Marschner, Li, Torrance, "Microfacet Models for Refraction through
/// Rough Surfaces", EGSR 2007, eqs. 20-21), height-correlated Smith G2 for both lobes (as pbrt-v3
/// does; Heitz 2014 gives a slightly different exact form for transmission), sampled through the
/// visible normals of wo. Below it the smooth (delta) interface is used: at alpha = kMinAlpha the
/// lobes are mirrors for all practical purposes.
///
/// Refracted radiance is scaled by 1/eta^2 (eta = eta_transmitted / eta_incident along the camera
/// path), the non-symmetric scattering correction of Veach's thesis, "Robust Monte Carlo Methods
/// for Light Transport Simulation" (1997), sec. 5.2; it cancels for paths that leave the object again.
/// Walter's eq. 21 is already that radiance form, so the rough lobe tends to the smooth one as
/// alpha -> 0 (tested).

#include "format/kiln_format.h"
#include "format/platform.h"
#include "runtime/core/bsdf_common.h"
#include "runtime/core/fresnel.h"
#include "runtime/core/math.h"
#include "runtime/core/microfacet.h"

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

/// Roughness above which a Dielectric is the rough (microfacet) interface; roughness^2 = kMinAlpha.
inline constexpr float kMinRoughDielectric = 0.01f;

/// Relative IOR within this of 1 keeps the smooth interface whatever the roughness: at eta = 1 the
/// refraction half vector wo + eta wi vanishes for the straight-through direction (Walter's model
/// degenerates to a delta), and an index-matched interface does not bend light anyway.
inline constexpr float kMinRoughDielectricIorGap = 1.0e-2f;

/// True for a Dielectric rough enough for the microfacet interface (false for NaN).
KILN_HD KILN_INLINE bool dielectric_is_rough(const format::Material& m) {
    return m.roughness > kMinRoughDielectric && fabsf(material_eta(m) - 1.0f) > kMinRoughDielectricIorGap;
}

/// wo and wi of a rough interface mirrored (z only) so that wo is above the surface, and the
/// relative IOR from wo's side to the other side.
struct RoughInterface {
    Vec3 wo, wi;
    float eta;   ///< n_other_side / n_wo_side
    float alpha;
};

KILN_HD KILN_INLINE RoughInterface rough_interface(const format::Material& m, Vec3 wo, Vec3 wi) {
    const float flip = wo.z < 0.0f ? -1.0f : 1.0f;
    const float eta = material_eta(m);
    return {Vec3{wo.x, wo.y, wo.z * flip}, Vec3{wi.x, wi.y, wi.z * flip}, flip > 0.0f ? eta : 1.0f / eta,
            roughness_to_alpha(saturate(m.roughness))};
}

/// Probability of sampling reflection at a microfacet with Fresnel reflectance F: 1 under total
/// internal reflection, else dielectric_reflect_odds.
KILN_HD KILN_INLINE float rough_reflect_odds(const format::Material& m, float fresnel) {
    return fresnel >= 1.0f ? 1.0f : dielectric_reflect_odds(m, fresnel);
}

/// The generalised half vector of refraction from wo into wi (Walter eq. 16), oriented to +z.
KILN_HD KILN_INLINE Vec3 refraction_half_vector(const RoughInterface& r) {
    const Vec3 h = normalize(r.wo + r.wi * r.eta);
    return h.z < 0.0f ? -h : h;
}

/// f(wo, wi) |cos theta_i| of the rough interface (reflection when wi is on wo's side).
KILN_HD KILN_INLINE Vec3 rough_dielectric_eval(const format::Material& m, Vec3 wo, Vec3 wi) {
    if (wo.z == 0.0f || wi.z == 0.0f) return {};
    const RoughInterface r = rough_interface(m, wo, wi);
    const Vec3 tint = make_vec3(m.base_color);
    if (r.wi.z > 0.0f) {
        const Vec3 h = normalize(r.wo + r.wi);
        const float cos_oh = dot(r.wo, h);
        if (!(cos_oh > 0.0f)) return {};
        const float fresnel = fresnel_dielectric(cos_oh, r.eta);
        return tint * (fresnel * ggx_d(h, r.alpha) * ggx_g2(r.wo, r.wi, r.alpha) / (4.0f * r.wo.z));
    }
    const Vec3 h = refraction_half_vector(r);
    const float cos_oh = dot(r.wo, h);
    const float cos_ih = dot(r.wi, h);
    // Refraction needs wo above and wi below the microfacet.
    if (!(cos_oh > 0.0f) || !(cos_ih < 0.0f)) return {};
    const float fresnel = fresnel_dielectric(cos_oh, r.eta);
    const float denom = cos_oh + r.eta * cos_ih;
    if (denom == 0.0f) return {};
    const float f = (1.0f - fresnel) * ggx_d(h, r.alpha) * ggx_g2(r.wo, r.wi, r.alpha) * cos_oh * -cos_ih /
                    (r.wo.z * denom * denom);
    return isfinite(f) ? tint * f : Vec3{};
}

/// Solid-angle density of rough_dielectric_sample.
KILN_HD KILN_INLINE float rough_dielectric_pdf(const format::Material& m, Vec3 wo, Vec3 wi) {
    if (wo.z == 0.0f || wi.z == 0.0f) return 0.0f;
    const RoughInterface r = rough_interface(m, wo, wi);
    if (r.wi.z > 0.0f) {
        const Vec3 h = normalize(r.wo + r.wi);
        const float cos_oh = dot(r.wo, h);
        if (!(cos_oh > 0.0f)) return 0.0f;
        const float odds = rough_reflect_odds(m, fresnel_dielectric(cos_oh, r.eta));
        return odds * ggx_vndf_pdf(r.wo, h, r.alpha) / (4.0f * cos_oh);
    }
    const Vec3 h = refraction_half_vector(r);
    const float cos_oh = dot(r.wo, h);
    const float cos_ih = dot(r.wi, h);
    if (!(cos_oh > 0.0f) || !(cos_ih < 0.0f)) return 0.0f;
    const float odds = rough_reflect_odds(m, fresnel_dielectric(cos_oh, r.eta));
    const float denom = cos_oh + r.eta * cos_ih;
    if (denom == 0.0f) return 0.0f;
    // dh/dwi of refraction (Walter eq. 17).
    const float jacobian = r.eta * r.eta * -cos_ih / (denom * denom);
    const float pdf = (1.0f - odds) * ggx_vndf_pdf(r.wo, h, r.alpha) * jacobian;
    return isfinite(pdf) ? pdf : 0.0f;
}

/// Picks a visible microfacet normal of wo, then reflection (odds rough_reflect_odds) or refraction
/// through it. Directions that end on the wrong side of the macro surface are the single-scattering
/// energy loss (invalid sample). The weight is eval / pdf of the returned direction.
KILN_HD KILN_INLINE BsdfSample rough_dielectric_sample(const format::Material& m, Vec3 wo, BsdfRandom u) {
    BsdfSample s;
    if (wo.z == 0.0f) return s;
    const RoughInterface r = rough_interface(m, wo, wo);
    const Vec3 h = sample_ggx_vndf(r.wo, r.alpha, u.u0, u.u1);
    if (!(h.z > 0.0f)) return s;
    const float cos_oh = dot(r.wo, h);
    if (!(cos_oh > 0.0f)) return s;
    const float fresnel = fresnel_dielectric(cos_oh, r.eta);
    Vec3 wi;
    if (u.lobe < rough_reflect_odds(m, fresnel)) {
        wi = normalize(reflect(r.wo, h));
        if (!(wi.z > 0.0f)) return s;
    } else {
        // Snell at the microfacet: sin_t = sin_o / eta; not total internal reflection here (F < 1).
        const float sin2_t = maxf(0.0f, 1.0f - cos_oh * cos_oh) / (r.eta * r.eta);
        if (sin2_t >= 1.0f) return s;
        const float cos_t = safe_sqrt(1.0f - sin2_t);
        wi = normalize(r.wo * (-1.0f / r.eta) + h * (cos_oh / r.eta - cos_t));
        if (!(wi.z < 0.0f)) return s;
    }
    if (wo.z < 0.0f) wi.z = -wi.z;
    s.wi = wi;
    s.pdf = rough_dielectric_pdf(m, wo, wi);
    if (!(s.pdf > 0.0f) || !isfinite(s.pdf)) return s;
    s.weight = rough_dielectric_eval(m, wo, wi) / s.pdf;
    s.valid = is_finite(s.weight);
    return s;
}

} // namespace kiln
