#pragma once
/// \file
/// A format::Material filled in for BSDF tests: the fields the lobes read, everything else zero.

#include "format/kiln_format.h"
#include "runtime/core/math.h"

namespace kiln::test {

/// A material of `type` with base colour `color` (odds -1: the type's own lobe choice).
inline format::Material make_material(format::MaterialType type, Vec3 color, float roughness = 0.0f,
                                      float metallic = 0.0f, float ior = 1.5f, float odds = -1.0f) {
    format::Material m{};
    m.type = static_cast<uint32_t>(type);
    m.base_color[0] = color.x;
    m.base_color[1] = color.y;
    m.base_color[2] = color.z;
    m.roughness = roughness;
    m.metallic = metallic;
    m.ior = ior;
    m.reflection_odds = odds;
    return m;
}

} // namespace kiln::test
