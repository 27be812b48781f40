#pragma once
/// \file
/// The body of the mesh fuzz targets (glTF, OBJ, PLY): the importers read by path, so the input is
/// written to a scratch file with the right extension, then imported into a SceneIR.

#include "compiler/mesh_import.h"
#include "format/kiln_format.h"
#include "tests/fuzz/fuzz_support.h"

#include <cstring>

namespace kiln::fuzz {

inline int fuzz_mesh(const uint8_t* data, size_t size, const char* extension) {
    const std::string path = write_scratch(std::string("mesh") + extension, data, size);
    if (path.empty()) return 0;
    compiler::SceneIR scene;
    const glm::mat4 world_from_object(1.0f);
    if (!compiler::import_mesh(path, world_from_object, format::kNone, "fuzz", scene).ok()) return 0;
    // Every triangle the importer keeps must name a material it added.
    for (const format::TriangleAttributes& t : scene.triangle_attributes) {
        if (t.material >= scene.materials.size()) finding("triangle material out of range");
    }
    if (scene.triangle_positions.size() != scene.triangle_attributes.size()) {
        finding("triangle positions and attributes differ in count");
    }
    return 0;
}

} // namespace kiln::fuzz
