#pragma once
/// \file
/// The course dialect's object transform and conversions to the file's 3x4 row-major matrices.
/// Convention (CIS 565 base code, `utilityCore::buildTransformationMatrix`): glm column vectors,
/// M = T * Rx * Ry * Rz * S with the rotation angles in degrees.

#include <glm/glm.hpp>
#include <glm/gtc/matrix_transform.hpp>

#include <cmath>

namespace kiln::compiler {

/// M = T * Rx * Ry * Rz * S; `rotation_degrees` are the ROTAT / Rot angles about x, y, z.
inline glm::mat4 make_world_from_object(const glm::vec3& translation, const glm::vec3& rotation_degrees,
                                        const glm::vec3& scale) {
    const glm::mat4 identity(1.0f);
    const glm::mat4 t = glm::translate(identity, translation);
    glm::mat4 r = glm::rotate(identity, glm::radians(rotation_degrees.x), glm::vec3(1.0f, 0.0f, 0.0f));
    r = r * glm::rotate(identity, glm::radians(rotation_degrees.y), glm::vec3(0.0f, 1.0f, 0.0f));
    r = r * glm::rotate(identity, glm::radians(rotation_degrees.z), glm::vec3(0.0f, 0.0f, 1.0f));
    const glm::mat4 s = glm::scale(identity, scale);
    return t * r * s;
}

/// Writes the affine part of `m` as 3x4 row-major: out[r * 4 + c] = m[c][r] (glm is column-major).
inline void to_affine_3x4(const glm::mat4& m, float out[12]) {
    for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 4; ++c) out[r * 4 + c] = m[c][r];
}

/// World bounds of the unit cube [-0.5, 0.5]^3 under `m` (exact: the extent of the 8 corners).
inline void box_world_bounds(const glm::mat4& m, float lo[3], float hi[3]) {
    for (int r = 0; r < 3; ++r) {
        const float half = 0.5f * (std::fabs(m[0][r]) + std::fabs(m[1][r]) + std::fabs(m[2][r]));
        lo[r] = m[3][r] - half;
        hi[r] = m[3][r] + half;
    }
}

/// Tight world bounds of the sphere of radius 0.5 under `m`: an ellipsoid whose half-extent along
/// world axis r is 0.5 * |row r of the linear part|.
inline void sphere_world_bounds(const glm::mat4& m, float lo[3], float hi[3]) {
    for (int r = 0; r < 3; ++r) {
        const float len = std::sqrt(m[0][r] * m[0][r] + m[1][r] * m[1][r] + m[2][r] * m[2][r]);
        const float half = 0.5f * len;
        lo[r] = m[3][r] - half;
        hi[r] = m[3][r] + half;
    }
}

/// The matrix that takes object-space normals to world space: the inverse transpose of the linear part.
inline glm::mat3 normal_matrix(const glm::mat4& world_from_object) {
    return glm::transpose(glm::inverse(glm::mat3(world_from_object)));
}

} // namespace kiln::compiler
