#pragma once
/// \file
/// Tangent frames for normal mapping. glTF asks for MikkTSpace tangents when a normal-mapped mesh
/// has no TANGENT attribute (M. Mikkelsen, "Simulation of Wrinkled Surfaces Revisited", 2008): per
/// corner, the tangent and bitangent of the triangle's uv parameterisation, weighted by the corner
/// angle, summed over the corners of each vertex, then made orthogonal to the vertex normal, with
/// the bitangent's handedness kept as a sign. Kiln sums per vertex of the indexed mesh (MikkTSpace
/// additionally splits vertices whose corners disagree in handedness; mirrored uv islands in glTF
/// exports are already split into separate vertices by the exporter). Internal to compiler/.

#include <glm/glm.hpp>

#include <cstdint>
#include <vector>

namespace kiln::compiler {

/// Angle-weighted sums of the uv tangent (along +u) and bitangent (along +v) of every vertex.
struct TangentSums {
    std::vector<glm::vec3> tangent;
    std::vector<glm::vec3> bitangent;
};

/// Accumulates the triangles `indices` (3 per triangle) of vertices `positions` with texture
/// coordinates `uvs` (both per vertex) into `sums`, resized to positions.size(). Triangles with a
/// degenerate uv mapping or zero area add nothing.
void accumulate_tangents(const std::vector<glm::vec3>& positions, const std::vector<glm::vec2>& uvs,
                         const std::vector<uint32_t>& indices, TangentSums& sums);

/// The unit tangent orthogonal to the unit normal `n` and the bitangent sign (w = +-1, bitangent =
/// w * cross(n, tangent)) from one vertex's sums; all zero when the sums give no direction.
glm::vec4 finish_tangent(const glm::vec3& tangent_sum, const glm::vec3& bitangent_sum, const glm::vec3& n);

} // namespace kiln::compiler
