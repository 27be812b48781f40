#pragma once
/// \file
/// MeshData: one batch of parsed object-space triangles, what the mesh importers read and
/// append_mesh places (compiler/mesh_builder.h). Its own header so that the scene IR can keep
/// parsed meshes for instancing (compiler/instancing.h) without the importers' declarations.

#include <glm/glm.hpp>

#include <cstdint>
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

} // namespace kiln::compiler
