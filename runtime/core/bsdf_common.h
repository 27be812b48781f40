#pragma once
/// \file
/// What every BSDF returns. All BSDF functions work in the local shading frame (+z = shading normal)
/// and take `wo` (towards the previous vertex) and `wi` (towards the next vertex), both pointing away
/// from the surface. Opaque BSDFs expect the frame flipped so that wo.z > 0; dielectric BSDFs take the
/// outward frame and read the side from the sign of wo.z.
///
/// `eval` returns f(wo, wi) |cos theta_i| and `pdf` the solid-angle density of `sample`; delta lobes
/// are never returned by eval/pdf (they are zero there), only by sample with is_delta set.

#include "format/platform.h"
#include "runtime/core/math.h"

namespace kiln {

/// Random numbers one BSDF sample consumes: `lobe` picks a lobe, (u0, u1) warp a direction.
struct BsdfRandom {
    float lobe = 0.0f;
    float u0 = 0.0f;
    float u1 = 0.0f;
};

/// One sampled direction.
struct BsdfSample {
    Vec3 wi;               ///< local frame, unit length
    Vec3 weight;           ///< f |cos theta_i| / pdf (for delta lobes: the lobe's weight / its odds)
    float pdf = 0.0f;      ///< solid-angle density; for delta lobes the probability of the lobe
    bool is_delta = false; ///< a specular (Dirac) lobe was sampled
    bool valid = false;    ///< false: no direction (the path ends)
};

/// Mirror reflection about the local +z axis.
KILN_HD KILN_INLINE Vec3 reflect_local(Vec3 w) { return {-w.x, -w.y, w.z}; }

/// Builds a delta-lobe sample.
KILN_HD KILN_INLINE BsdfSample make_delta_sample(Vec3 wi, Vec3 weight, float odds) {
    BsdfSample s;
    s.wi = wi;
    s.weight = weight;
    s.pdf = odds;
    s.is_delta = true;
    s.valid = true;
    return s;
}

} // namespace kiln
