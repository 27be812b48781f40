#pragma once
/// \file
/// Lambertian reflection f = base_color / pi, sampled with the cosine-weighted hemisphere, so the
/// sample weight is exactly base_color.

#include "format/kiln_format.h"
#include "format/platform.h"
#include "runtime/core/bsdf_common.h"
#include "runtime/core/math.h"
#include "runtime/core/sampling.h"

namespace kiln {

KILN_HD KILN_INLINE Vec3 diffuse_eval(const format::Material& m, Vec3 wo, Vec3 wi) {
    if (wo.z <= 0.0f || wi.z <= 0.0f) return {};
    return make_vec3(m.base_color) * (wi.z * kInvPi);
}

KILN_HD KILN_INLINE float diffuse_pdf(const format::Material&, Vec3 wo, Vec3 wi) {
    if (wo.z <= 0.0f) return 0.0f;
    return cosine_hemisphere_pdf(wi.z);
}

KILN_HD KILN_INLINE BsdfSample diffuse_sample(const format::Material& m, Vec3 wo, BsdfRandom u) {
    BsdfSample s;
    if (wo.z <= 0.0f) return s;
    s.wi = sample_cosine_hemisphere(u.u0, u.u1);
    s.pdf = cosine_hemisphere_pdf(s.wi.z);
    if (s.pdf <= 0.0f) return s; // measure-zero: a direction exactly in the tangent plane
    s.weight = make_vec3(m.base_color);
    s.valid = true;
    return s;
}

} // namespace kiln
