#pragma once
/// \file
/// A perfect mirror tinted by base_color (course "Specular").

#include "format/kiln_format.h"
#include "format/platform.h"
#include "runtime/core/bsdf_common.h"
#include "runtime/core/math.h"

namespace kiln {

KILN_HD KILN_INLINE BsdfSample specular_sample(const format::Material& m, Vec3 wo, BsdfRandom) {
    if (wo.z <= 0.0f) return {};
    return make_delta_sample(reflect_local(wo), make_vec3(m.base_color), 1.0f);
}

} // namespace kiln
