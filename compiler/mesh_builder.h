#pragma once
/// \file
/// Shared back half of the mesh importers: object-space indexed triangles in, world-space
/// TrianglePositions / TriangleAttributes out. Internal to compiler/mesh_*.cpp.

#include "compiler/mesh_data.h"
#include "compiler/mesh_import.h"
#include "compiler/scene_ir.h"
#include "format/status.h"

#include <glm/glm.hpp>

#include <cstdint>
#include <string>
#include <vector>

namespace kiln::compiler {

/// Scratch space append_mesh reuses between calls.
struct MeshScratch {
    std::vector<glm::vec3> world_positions;
    std::vector<glm::vec3> computed_normals;
    std::vector<glm::vec3> world_tangents;   ///< per vertex: given (transformed) or summed tangents
    std::vector<glm::vec3> world_bitangents; ///< per vertex, generated tangents only: summed bitangents
    std::vector<float> tangent_signs;        ///< per vertex, given tangents only: bitangent sign
};

/// What append_mesh added.
struct AppendResult {
    uint32_t triangles = 0;
    uint32_t dropped = 0;
};

/// Transforms `mesh` by world_from_object and appends its triangles to out.triangle_positions /
/// triangle_attributes. A negative-determinant transform flips the winding so the geometric normal
/// stays outward. Missing normals are computed as angle-weighted vertex normals of the object-space
/// mesh (G. Thuermer and C. A. Wuethrich, "Computing Vertex Normals from Polygonal Facets", 1998)
/// and, like given normals, go through the inverse transpose and are renormalised; generated
/// tangents are summed in object space too. A mesh thus shades the same flattened and instanced. Tangents (given, or
/// generated when `mesh.want_tangents`), colours and second uvs go to out.triangle_tangents /
/// triangle_colors / triangle_uv1, which are kept either empty or parallel to the triangles
/// (earlier triangles get the defaults: no tangent frame, white, zero uvs). Indices must already
/// be validated by the caller.
AppendResult append_mesh(const MeshData& mesh, const glm::mat4& world_from_object, uint32_t material,
                         MeshScratch& scratch, SceneIR& out);

/// Where append_mesh writes: the scene's world triangles, or a unique mesh's object-space ones.
struct TriangleSink {
    std::vector<format::TrianglePositions>& positions;
    std::vector<format::TriangleAttributes>& attributes;
    std::vector<format::TriangleTangents>& tangents;
    std::vector<format::TriangleColors>& colors;
    std::vector<format::TriangleUvSet1>& uv1;
};
inline TriangleSink world_triangles(SceneIR& s) {
    return {s.triangle_positions, s.triangle_attributes, s.triangle_tangents, s.triangle_colors, s.triangle_uv1};
}
inline TriangleSink mesh_triangles(TriangleArrays& a) { return {a.positions, a.attributes, a.tangents, a.colors, a.uv1}; }

/// append_mesh into any sink (the SceneIR overload writes the world triangles).
AppendResult append_mesh(const MeshData& mesh, const glm::mat4& world_from_object, uint32_t material,
                         MeshScratch& scratch, TriangleSink out);

/// Whether append_mesh would keep at least one triangle of `mesh` placed at world_from_object
/// (stops at the first; a first placement's warning and emptiness without flattening it).
bool keeps_a_triangle(const MeshData& mesh, const glm::mat4& world_from_object);

/// The colour row of a triangle without vertex colours (white), as append_mesh writes it.
format::TriangleColors white_triangle();

/// A Material of `type` with Kiln's defaults: ior 1.5, roughness 0, metallic 0, reflection_odds -1
/// (Fresnel), no transmission, no emission, no textures, normal_scale 1, opaque (base_alpha 1).
format::Material make_material(format::MaterialType type, const glm::vec3& base_color);

/// Index of the default white diffuse material ("kiln/default_diffuse"), added once per scene.
uint32_t default_diffuse_material(SceneIR& out);

/// The file name part of a path, for object names.
std::string file_name_of(const std::string& path);

/// Object name rule of import_mesh (see mesh_import.h).
std::string mesh_object_name(const std::string& path, const std::string& object_name,
                             const std::string& part, bool single);

/// Records the single object an OBJ or PLY file yields (named `part` within the file, its counts
/// `result`) and warns when it keeps no triangle (`empty`: PlaceResult::empty). `format_name`
/// ("OBJ", "PLY") is used in the warning.
void add_file_object(const std::string& path, const std::string& object_name, const std::string& part,
                     uint32_t material, const AppendResult& result, const char* format_name, SceneIR& out,
                     bool empty);

/// The mesh source key of an OBJ or PLY file read with `material_override` (what makes two reads
/// of it the same: compiler/instancing.h).
std::string file_mesh_key(const std::string& path, uint32_t material_override);

/// Keeps the parsed OBJ or PLY mesh `md` (its triangles' default material `material`; its objects'
/// ObjectIR::material `object_material`) as a mesh source; returns its index.
uint32_t add_file_mesh_source(const std::string& path, uint32_t material_override, const std::string& part,
                              uint32_t material, MeshData&& md, SceneIR& out);

/// Places mesh source `source` of the OBJ or PLY file `path` and records its object (add_file_object's
/// name and warning; a deferred instance's counts are set later by resolve_instancing). `material`
/// != kNone: the material of all its triangles (a PLY file placed again with another MATERIAL).
void place_file_mesh(uint32_t source, const glm::mat4& world_from_object, const std::string& path,
                     const std::string& object_name, const char* format_name, SceneIR& out,
                     uint32_t material = format::kNone);

/// Reads the PLY file at `path` into `md` (object space, triangulated; indices checked) and counts
/// the faces of fewer than 3 vertices it skipped: import_ply's parse, which the compile cache
/// keeps (cached_parse_ply).
Status parse_ply(const std::string& path, MeshData& md, uint32_t& small_polygons);

/// Format-specific importers behind import_mesh; same contract.
Status import_gltf(const std::string& path, const glm::mat4& world_from_object, uint32_t material_override,
                   const std::string& object_name, SceneIR& out, GltfNodes nodes);
Status import_obj(const std::string& path, const glm::mat4& world_from_object, uint32_t material_override,
                  const std::string& object_name, SceneIR& out);
Status import_ply(const std::string& path, const glm::mat4& world_from_object, uint32_t material_override,
                  const std::string& object_name, SceneIR& out);

} // namespace kiln::compiler
