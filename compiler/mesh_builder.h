#pragma once
/// \file
/// Shared back half of the mesh importers: object-space indexed triangles in, world-space
/// TrianglePositions / TriangleAttributes out. Internal to compiler/mesh_*.cpp.

#include "compiler/mesh_import.h"
#include "compiler/scene_ir.h"
#include "format/status.h"

#include <glm/glm.hpp>

#include <cstdint>
#include <string>
#include <vector>

namespace kiln::compiler {

/// One batch of object-space triangles. Vectors are reused between batches (clear() keeps capacity),
/// so importing allocates per batch at most, never per triangle.
struct MeshData {
    std::vector<glm::vec3> positions;
    std::vector<uint32_t> indices; ///< 3 per triangle, each < positions.size()

    /// Shading normals (object space). With `normal_indices` empty they are per vertex (indexed by
    /// `indices`); otherwise `normal_indices` has 3 per triangle and kNone asks for a computed normal.
    std::vector<glm::vec3> normals;
    std::vector<uint32_t> normal_indices;

    /// Texture coordinates, indexed like the normals; kNone (or none at all) gives (0, 0).
    std::vector<glm::vec2> uvs;
    std::vector<uint32_t> uv_indices;

    /// One material per triangle, or empty to use the batch's material.
    std::vector<uint32_t> materials;

    /// Per-vertex tangents (object space xyz, bitangent sign w; glTF TANGENT), indexed like
    /// positions; empty = none given.
    std::vector<glm::vec4> tangents;
    /// Per-vertex linear RGBA colours (glTF COLOR_0), indexed like positions; empty = white.
    std::vector<glm::vec4> colors;
    /// Per-vertex second uv set (glTF TEXCOORD_1), indexed like positions. With `want_uv1` the
    /// triangles get TriangleUvSet1 rows (zeros when this is empty).
    std::vector<glm::vec2> uvs1;
    bool want_uv1 = false;
    /// Generated tangents follow the uv set the normal texture reads (0 = `uvs`, 1 = `uvs1`).
    uint32_t tangent_uv_set = 0;
    /// The material is normal-mapped: generate tangents (mesh_tangents.h) when none are given and
    /// per-vertex uvs exist.
    bool want_tangents = false;

    void clear() {
        positions.clear();
        indices.clear();
        normals.clear();
        normal_indices.clear();
        uvs.clear();
        uv_indices.clear();
        materials.clear();
        tangents.clear();
        colors.clear();
        uvs1.clear();
        want_uv1 = false;
        tangent_uv_set = 0;
        want_tangents = false;
    }
};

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
/// stays outward. Missing normals are computed as angle-weighted vertex normals in world space
/// (G. Thuermer and C. A. Wuethrich, "Computing Vertex Normals from Polygonal Facets", 1998).
/// Given normals go through the inverse transpose and are renormalised. Tangents (given, or
/// generated when `mesh.want_tangents`), colours and second uvs go to out.triangle_tangents /
/// triangle_colors / triangle_uv1, which are kept either empty or parallel to the triangles
/// (earlier triangles get the defaults: no tangent frame, white, zero uvs). Indices must already
/// be validated by the caller.
AppendResult append_mesh(const MeshData& mesh, const glm::mat4& world_from_object, uint32_t material,
                         MeshScratch& scratch, SceneIR& out);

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

/// Records the single object an OBJ or PLY file yields (named `part` within the file) and warns
/// when it kept no triangle. `format_name` ("OBJ", "PLY") is used in the warning.
void add_file_object(const std::string& path, const std::string& object_name, const std::string& part,
                     uint32_t material, const AppendResult& result, const char* format_name, SceneIR& out);

/// Format-specific importers behind import_mesh; same contract.
Status import_gltf(const std::string& path, const glm::mat4& world_from_object, uint32_t material_override,
                   const std::string& object_name, SceneIR& out, GltfNodes nodes);
Status import_obj(const std::string& path, const glm::mat4& world_from_object, uint32_t material_override,
                  const std::string& object_name, SceneIR& out);
Status import_ply(const std::string& path, const glm::mat4& world_from_object, uint32_t material_override,
                  const std::string& object_name, SceneIR& out);

} // namespace kiln::compiler
