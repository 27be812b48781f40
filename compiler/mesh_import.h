#pragma once
/// \file
/// Mesh front ends: glTF 2.0 (.gltf / .glb), Wavefront OBJ and PLY, imported as world-space
/// triangles into a SceneIR. `docs/scene-format.md` lists what each importer accepts.

#include "compiler/scene_ir.h"
#include "format/status.h"

#include <glm/glm.hpp>

#include <cstdint>
#include <string>

namespace kiln::compiler {

/// How import_mesh places the meshes of a glTF file (see import_mesh).
enum class GltfNodes { Hierarchy, MeshesOnly };

/// Imports a glTF (.gltf/.glb), OBJ or PLY file (picked by extension, case-insensitive), transforming
/// it by `world_from_object` (glm column-vector convention), appending triangles, objects and
/// materials to `out`.
///
/// `material_override` != kNone forces every triangle to that material. Otherwise glTF materials
/// become Pbr MaterialIRs, OBJ .mtl materials become Diffuse ones, and triangles without a material
/// (PLY, OBJ without .mtl) use a default white diffuse material added once per scene.
///
/// Objects: one ObjectIR (kind Mesh) per glTF node instance of a mesh, or one per OBJ / PLY file.
/// Named `object_name` when the file yields one object, `<object_name>#<node or mesh name>` when it
/// yields several; with an empty `object_name`, `<file name>#<node or mesh name>`.
/// Degenerate triangles (zero area or non-finite) are dropped and counted per object.
/// Texture coordinates are stored in the glTF convention (origin at the top-left of the image):
/// OBJ and PLY `v` is flipped to `1 - v`.
///
/// `nodes` picks how a glTF file is placed: Hierarchy (the glTF 2.0 rule: the default scene's node
/// tree with TRS/matrix transforms and instancing) or MeshesOnly (every mesh once, node transforms
/// ignored: what the CIS 565 seed's loader did, so its course-dialect `GLTF` entries keep the
/// placement their authors tuned `Rot`/`Trans`/`Scale` for; see docs/scene-format.md).
Status import_mesh(const std::string& path, const glm::mat4& world_from_object, uint32_t material_override,
                   const std::string& object_name, SceneIR& out, GltfNodes nodes = GltfNodes::Hierarchy);

/// The mesh formats import_mesh knows, by extension.
enum class MeshFormat { Unknown, Gltf, Obj, Ply };

/// The format of `path` from its extension (case-insensitive): .gltf/.glb, .obj, .ply.
MeshFormat mesh_format_from_path(const std::string& path);

} // namespace kiln::compiler
