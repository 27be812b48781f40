#include "compiler/mesh_tangents.h"

#include <algorithm>
#include <cmath>

namespace kiln::compiler {

namespace {

/// Interior angle at corner `a` of triangle (a, b, c).
float corner_angle(const glm::vec3& a, const glm::vec3& b, const glm::vec3& c) {
    const glm::vec3 u = b - a, v = c - a;
    const float lu = glm::length(u), lv = glm::length(v);
    if (!(lu > 0.0f) || !(lv > 0.0f)) return 0.0f;
    return std::acos(std::clamp(glm::dot(u, v) / (lu * lv), -1.0f, 1.0f));
}

} // namespace

void accumulate_tangents(const std::vector<glm::vec3>& positions, const std::vector<glm::vec2>& uvs,
                         const std::vector<uint32_t>& indices, TangentSums& sums) {
    sums.tangent.assign(positions.size(), glm::vec3(0.0f));
    sums.bitangent.assign(positions.size(), glm::vec3(0.0f));
    for (size_t t = 0; t + 2 < indices.size(); t += 3) {
        const uint32_t i[3] = {indices[t], indices[t + 1], indices[t + 2]};
        const glm::vec3 e1 = positions[i[1]] - positions[i[0]];
        const glm::vec3 e2 = positions[i[2]] - positions[i[0]];
        const glm::vec2 d1 = uvs[i[1]] - uvs[i[0]];
        const glm::vec2 d2 = uvs[i[2]] - uvs[i[0]];
        const float det = d1.x * d2.y - d2.x * d1.y;
        if (!(std::fabs(det) > 0.0f) || !std::isfinite(det)) continue;
        // dp/du and dp/dv of the triangle's linear parameterisation.
        const glm::vec3 tangent = (e1 * d2.y - e2 * d1.y) / det;
        const glm::vec3 bitangent = (e2 * d1.x - e1 * d2.x) / det;
        if (!std::isfinite(glm::dot(tangent, tangent)) || !std::isfinite(glm::dot(bitangent, bitangent))) continue;
        const glm::vec3 tn = glm::length(tangent) > 0.0f ? glm::normalize(tangent) : glm::vec3(0.0f);
        const glm::vec3 bn = glm::length(bitangent) > 0.0f ? glm::normalize(bitangent) : glm::vec3(0.0f);
        for (int k = 0; k < 3; ++k) {
            const float w = corner_angle(positions[i[k]], positions[i[(k + 1) % 3]], positions[i[(k + 2) % 3]]);
            sums.tangent[i[k]] += tn * w;
            sums.bitangent[i[k]] += bn * w;
        }
    }
}

glm::vec4 finish_tangent(const glm::vec3& tangent_sum, const glm::vec3& bitangent_sum, const glm::vec3& n) {
    const glm::vec3 t = tangent_sum - n * glm::dot(n, tangent_sum);
    const float len = glm::length(t);
    if (!(len > 1e-12f) || !std::isfinite(len)) return glm::vec4(0.0f);
    const glm::vec3 tu = t / len;
    const float sign = glm::dot(glm::cross(n, tu), bitangent_sum) < 0.0f ? -1.0f : 1.0f;
    return glm::vec4(tu, sign);
}

} // namespace kiln::compiler
