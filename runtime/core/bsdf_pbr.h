#pragma once
/// \file
/// glTF-style metal-roughness BRDF: a GGX specular lobe plus a Lambertian lobe.
///
///   f_spec = D(h) G2(wo, wi) F(wo.h) / (4 cos_o cos_i)
///            Walter, Marschner, Li, Torrance, "Microfacet Models for Refraction through Rough
///            Surfaces" (EGSR 2007); G2 height-correlated Smith (Heitz 2014).
///   f_diff = (1 - metallic) base_color / pi * (1 - F(cos_o)) (1 - F(cos_i))
///   F      = Schlick with F0 = mix(((ior - 1) / (ior + 1))^2, base_color, metallic)
///            (KHR_materials_ior; the default ior 1.5 gives the glTF core F0 of 0.04)
///
/// The (1 - F) factor on both directions keeps the sum reciprocal and below one: light that the
/// specular coat would reflect does not also reach the diffuse base. alpha = roughness^2 floored at
/// kMinAlpha, so roughness 0 is a mirror. Sampling: the specular lobe through the visible-normal
/// distribution, the diffuse lobe by cosine; the lobe is picked with probability proportional to the
/// luminance of its Fresnel-weighted colour at wo and the density is the mixture of both, so the
/// weight eval/pdf is the same whichever lobe produced the direction.

#include "format/kiln_format.h"
#include "format/platform.h"
#include "runtime/core/bsdf_common.h"
#include "runtime/core/fresnel.h"
#include "runtime/core/math.h"
#include "runtime/core/microfacet.h"
#include "runtime/core/sampling.h"

namespace kiln {

/// The per-evaluation constants of one Pbr material.
struct PbrParams {
    float alpha;
    Vec3 f0;
    Vec3 diffuse; ///< (1 - metallic) base_color
};

KILN_HD KILN_INLINE PbrParams pbr_params(const format::Material& m) {
    const float metallic = saturate(m.metallic);
    const Vec3 base = make_vec3(m.base_color);
    PbrParams p;
    p.alpha = roughness_to_alpha(saturate(m.roughness));
    const float f0 = dielectric_f0(m.ior);
    p.f0 = lerp(Vec3{f0, f0, f0}, base, metallic);
    p.diffuse = base * (1.0f - metallic);
    return p;
}

/// Probability of sampling the specular lobe for this wo.
KILN_HD KILN_INLINE float pbr_specular_odds(const PbrParams& p, Vec3 wo) {
    const Vec3 fo = fresnel_schlick(p.f0, wo.z);
    const float ws = luminance(fo);
    const float wd = luminance(p.diffuse * (Vec3{1.0f, 1.0f, 1.0f} - fo));
    return (ws + wd > 0.0f) ? ws / (ws + wd) : 1.0f;
}

KILN_HD KILN_INLINE Vec3 pbr_eval(const format::Material& m, Vec3 wo, Vec3 wi) {
    if (wo.z <= 0.0f || wi.z <= 0.0f) return {};
    const PbrParams p = pbr_params(m);
    const Vec3 one{1.0f, 1.0f, 1.0f};
    const Vec3 h = normalize(wo + wi);
    const Vec3 f = fresnel_schlick(p.f0, dot(wo, h));
    const float spec = ggx_d(h, p.alpha) * ggx_g2(wo, wi, p.alpha) / (4.0f * wo.z);
    const Vec3 diff = p.diffuse * (one - fresnel_schlick(p.f0, wo.z)) *
                      (one - fresnel_schlick(p.f0, wi.z)) * (wi.z * kInvPi);
    return f * spec + diff;
}

KILN_HD KILN_INLINE float pbr_pdf(const format::Material& m, Vec3 wo, Vec3 wi) {
    if (wo.z <= 0.0f || wi.z <= 0.0f) return 0.0f;
    const PbrParams p = pbr_params(m);
    const float p_spec = pbr_specular_odds(p, wo);
    const Vec3 h = normalize(wo + wi);
    const float wo_dot_h = dot(wo, h);
    const float spec = wo_dot_h > 0.0f ? ggx_vndf_pdf(wo, h, p.alpha) / (4.0f * wo_dot_h) : 0.0f;
    return p_spec * spec + (1.0f - p_spec) * cosine_hemisphere_pdf(wi.z);
}

KILN_HD KILN_INLINE BsdfSample pbr_sample(const format::Material& m, Vec3 wo, BsdfRandom u) {
    BsdfSample s;
    if (wo.z <= 0.0f) return s;
    const PbrParams p = pbr_params(m);
    const float p_spec = pbr_specular_odds(p, wo);
    if (u.lobe < p_spec) {
        const Vec3 h = sample_ggx_vndf(wo, p.alpha, u.u0, u.u1);
        if (h.z <= 0.0f) return s;
        s.wi = normalize(reflect(wo, h));
    } else {
        s.wi = sample_cosine_hemisphere(u.u0, u.u1);
    }
    // Microfacet reflections below the horizon are the single-scattering energy loss.
    if (s.wi.z <= 0.0f) return s;
    s.pdf = pbr_pdf(m, wo, s.wi);
    if (!(s.pdf > 0.0f)) return s;
    s.weight = pbr_eval(m, wo, s.wi) / s.pdf;
    s.valid = true;
    return s;
}

} // namespace kiln
