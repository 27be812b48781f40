#pragma once
/// \file
/// Read-only views of a loaded scene's sections: plain pointers and counts over memory that lives
/// elsewhere (a file mapping on the CPU, device buffers on the GPU). Built once at startup.

#include "format/kiln_format.h"
#include "format/platform.h"

#include <cstdint>

namespace kiln {

struct SceneView {
    const format::SceneSettings* settings = nullptr;
    const format::Material* materials = nullptr;
    uint32_t material_count = 0;
    const format::BvhNode* nodes = nullptr;
    uint32_t node_count = 0;
    const format::TrianglePositions* triangle_positions = nullptr;
    const format::TriangleAttributes* triangle_attributes = nullptr;
    uint32_t triangle_count = 0;
    const format::AnalyticPrimitive* analytics = nullptr;
    uint32_t analytic_count = 0;
    const format::Light* lights = nullptr;
    uint32_t light_count = 0;
};

} // namespace kiln
