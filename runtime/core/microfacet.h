#pragma once
/// \file
/// The isotropic GGX / Trowbridge-Reitz microfacet distribution in the local frame (+z = normal):
/// normal distribution D, Smith masking (Lambda, G1) and height-correlated masking-shadowing G2
/// (Heitz, "Understanding the Masking-Shadowing Function in Microfacet-Based BRDFs", JCGT 2014),
/// and sampling of the distribution of visible normals (Heitz, "Sampling the GGX Distribution of
/// Visible Normals", JCGT 2018).
///
/// Formulas are written with tangent-plane components (x^2 + y^2) instead of 1 - cos^2 so they
/// stay accurate for alpha down to kMinAlpha, where the lobe is a mirror for all practical purposes.

#include "format/platform.h"
#include "runtime/core/math.h"

namespace kiln {

/// Floor on alpha, only to keep divisions finite at roughness 0 (it does not change the look).
inline constexpr float kMinAlpha = 1.0e-4f;

/// alpha = roughness^2 (the perceptual mapping of Burley, "Physically-Based Shading at Disney",
/// 2012), floored at kMinAlpha.
KILN_HD KILN_INLINE float roughness_to_alpha(float roughness) {
    return maxf(roughness * roughness, kMinAlpha);
}

/// GGX normal distribution D(h) for a unit half vector h in the local frame (0 below the surface).
/// D = alpha^2 / (pi (sin^2 + alpha^2 cos^2)^2).
KILN_HD KILN_INLINE float ggx_d(Vec3 h, float alpha) {
    if (h.z <= 0.0f) return 0.0f;
    const float a2 = alpha * alpha;
    const float t = (h.x * h.x + h.y * h.y) + a2 * h.z * h.z;
    return a2 / (kPi * t * t);
}

/// Smith Lambda for GGX: (-1 + sqrt(1 + alpha^2 tan^2(theta))) / 2. Infinite at grazing angles.
KILN_HD KILN_INLINE float ggx_lambda(Vec3 w, float alpha) {
    const float z2 = w.z * w.z;
    if (z2 == 0.0f) return kInfinity;
    const float a2_tan2 = alpha * alpha * (w.x * w.x + w.y * w.y) / z2;
    // (-1 + sqrt(1 + x)) / 2 written as x / (2 (1 + sqrt(1 + x))) to avoid cancellation.
    return a2_tan2 / (2.0f * (1.0f + sqrtf(1.0f + a2_tan2)));
}

/// Smith masking G1(w) = 1 / (1 + Lambda(w)).
KILN_HD KILN_INLINE float ggx_g1(Vec3 w, float alpha) { return 1.0f / (1.0f + ggx_lambda(w, alpha)); }

/// Height-correlated Smith masking-shadowing G2(wo, wi) = 1 / (1 + Lambda(wo) + Lambda(wi)).
KILN_HD KILN_INLINE float ggx_g2(Vec3 wo, Vec3 wi, float alpha) {
    return 1.0f / (1.0f + ggx_lambda(wo, alpha) + ggx_lambda(wi, alpha));
}

/// Density of visible normals D_wo(h) = G1(wo) max(0, wo.h) D(h) / wo.z, for wo.z > 0.
KILN_HD KILN_INLINE float ggx_vndf_pdf(Vec3 wo, Vec3 h, float alpha) {
    if (wo.z <= 0.0f) return 0.0f;
    const float wo_dot_h = dot(wo, h);
    if (wo_dot_h <= 0.0f) return 0.0f;
    return ggx_g1(wo, alpha) * wo_dot_h * ggx_d(h, alpha) / wo.z;
}

/// Samples a visible normal for wo (wo.z > 0) with density ggx_vndf_pdf (Heitz 2018, listing 1).
/// Returns a unit h with h.z >= 0; h.z == 0 only in degenerate float cases (callers reject it).
KILN_HD KILN_INLINE Vec3 sample_ggx_vndf(Vec3 wo, float alpha, float u0, float u1) {
    // Stretch the view direction to the hemisphere configuration of alpha = 1.
    const Vec3 vh = normalize(Vec3{alpha * wo.x, alpha * wo.y, wo.z});
    const float len2 = vh.x * vh.x + vh.y * vh.y;
    const Vec3 t1 = len2 > 0.0f ? Vec3{-vh.y, vh.x, 0.0f} * (1.0f / sqrtf(len2))
                                : Vec3{1.0f, 0.0f, 0.0f};
    const Vec3 t2 = cross(vh, t1);
    // Uniform point on the projected disk, squeezed onto the visible half.
    const float r = sqrtf(u0);
    const float phi = kTwoPi * u1;
    const float p1 = r * cosf(phi);
    float p2 = r * sinf(phi);
    const float s = 0.5f * (1.0f + vh.z);
    p2 = (1.0f - s) * safe_sqrt(1.0f - p1 * p1) + s * p2;
    const Vec3 nh = t1 * p1 + t2 * p2 + vh * safe_sqrt(1.0f - p1 * p1 - p2 * p2);
    // Unstretch back to the ellipsoid configuration.
    return normalize(Vec3{alpha * nh.x, alpha * nh.y, maxf(0.0f, nh.z)});
}

} // namespace kiln
