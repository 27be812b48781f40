#pragma once
/// \file
/// The material dispatch: one switch on format::MaterialType per operation (no virtual calls), over
/// the per-family BSDFs in bsdf_*.h. See bsdf_common.h for the local-frame conventions.

#include "format/kiln_format.h"
#include "format/platform.h"
#include "runtime/core/bsdf_common.h"
#include "runtime/core/bsdf_dielectric.h"
#include "runtime/core/bsdf_diffuse.h"
#include "runtime/core/bsdf_pbr.h"
#include "runtime/core/bsdf_specular.h"
#include "runtime/core/math.h"
#include "runtime/core/microfacet.h"

namespace kiln {

/// Template argument of the dispatch functions meaning "read the type from the material".
/// A kernel that knows every material it shades has one type (the CUDA wavefront after sorting by
/// material class) passes that type instead, so the switch folds at compile time and the kernel
/// holds one BSDF family only; the code path is the same either way.
inline constexpr int kAnyMaterialType = -1;

template <int kType = kAnyMaterialType>
KILN_HD KILN_INLINE format::MaterialType material_type(const format::Material& m) {
    if constexpr (kType >= 0) {
        return static_cast<format::MaterialType>(kType);
    } else {
        return static_cast<format::MaterialType>(m.type);
    }
}

/// True for materials that transmit light: they take the outward frame (wo.z < 0 = inside) and may
/// return directions on the other side of the surface.
template <int kType = kAnyMaterialType>
KILN_HD KILN_INLINE bool material_is_two_sided_dielectric(const format::Material& m) {
    const format::MaterialType t = material_type<kType>(m);
    return t == format::MaterialType::Transmissive || t == format::MaterialType::Dielectric;
}

/// True when every lobe of the material is a Dirac delta (eval and pdf are identically zero).
KILN_HD KILN_INLINE bool material_is_delta(const format::Material& m) {
    const format::MaterialType t = material_type(m);
    return t == format::MaterialType::Specular || t == format::MaterialType::Transmissive ||
           (t == format::MaterialType::Dielectric && !dielectric_is_rough(m));
}

/// GGX alpha of the material's glossy lobe (Pbr, rough Dielectric), 1 for the others: how much a
/// bounce widens the ray cone (shading.h cone_after_bounce).
template <int kType = kAnyMaterialType>
KILN_HD KILN_INLINE float material_lobe_alpha(const format::Material& m) {
    const format::MaterialType t = material_type<kType>(m);
    return t == format::MaterialType::Pbr || t == format::MaterialType::Dielectric
               ? roughness_to_alpha(saturate(m.roughness))
               : 1.0f;
}

/// f(wo, wi) |cos theta_i| of the non-delta lobes.
KILN_HD KILN_INLINE Vec3 bsdf_eval(const format::Material& m, Vec3 wo, Vec3 wi) {
    switch (material_type(m)) {
    case format::MaterialType::Diffuse: return diffuse_eval(m, wo, wi);
    case format::MaterialType::Pbr: return pbr_eval(m, wo, wi);
    case format::MaterialType::Dielectric: return dielectric_is_rough(m) ? rough_dielectric_eval(m, wo, wi) : Vec3{};
    case format::MaterialType::Emitting:
    case format::MaterialType::Specular:
    case format::MaterialType::Transmissive: return {};
    }
    return {};
}

/// Solid-angle density with which bsdf_sample returns wi (non-delta lobes only).
KILN_HD KILN_INLINE float bsdf_pdf(const format::Material& m, Vec3 wo, Vec3 wi) {
    switch (material_type(m)) {
    case format::MaterialType::Diffuse: return diffuse_pdf(m, wo, wi);
    case format::MaterialType::Pbr: return pbr_pdf(m, wo, wi);
    case format::MaterialType::Dielectric: return dielectric_is_rough(m) ? rough_dielectric_pdf(m, wo, wi) : 0.0f;
    case format::MaterialType::Emitting:
    case format::MaterialType::Specular:
    case format::MaterialType::Transmissive: return 0.0f;
    }
    return 0.0f;
}

/// Samples wi for wo. Emitting materials (and unknown types) return an invalid sample.
template <int kType = kAnyMaterialType>
KILN_HD KILN_INLINE BsdfSample bsdf_sample(const format::Material& m, Vec3 wo, BsdfRandom u) {
    switch (material_type<kType>(m)) {
    case format::MaterialType::Diffuse: return diffuse_sample(m, wo, u);
    case format::MaterialType::Pbr: return pbr_sample(m, wo, u);
    case format::MaterialType::Specular: return specular_sample(m, wo, u);
    case format::MaterialType::Transmissive: return transmissive_sample(m, wo, u);
    case format::MaterialType::Dielectric:
        return dielectric_is_rough(m) ? rough_dielectric_sample(m, wo, u) : dielectric_sample(m, wo, u);
    case format::MaterialType::Emitting: return {};
    }
    return {};
}

} // namespace kiln
