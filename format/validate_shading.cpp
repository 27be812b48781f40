#include "format/validate_support.h"

#include <cmath>
#include <string>

namespace kiln::format {

namespace {

/// A tangent row is either all zero (no frame) or a unit xyz with w = +-1.
bool tangent_ok(const float* t) {
    if (t[0] == 0.0f && t[1] == 0.0f && t[2] == 0.0f && t[3] == 0.0f) return true;
    const float len2 = t[0] * t[0] + t[1] * t[1] + t[2] * t[2];
    return std::fabs(len2 - 1.0f) < 1e-3f && (t[3] == 1.0f || t[3] == -1.0f);
}

/// TriangleUvSet1: one row per triangle, finite; Materials' uv_sets name only known slots, and a
/// set bit needs the section.
Status check_uv_set1(const Checker& c, const SectionViews& views, size_t triangle_count) {
    const auto* section = views.find(SectionKind::TriangleUvSet1);
    const auto uvs = typed<TriangleUvSet1>(section);
    if (section != nullptr && uvs.size() != triangle_count) {
        return c.fail("TriangleUvSet1",
                      std::to_string(uvs.size()) + " elements for " + std::to_string(triangle_count) + " triangles");
    }
    for (size_t i = 0; i < uvs.size(); ++i) {
        const TriangleUvSet1& v = uvs[i];
        if (!finite_all(v.uv0, 2) || !finite_all(v.uv1, 2) || !finite_all(v.uv2, 2)) {
            return c.fail("TriangleUvSet1[" + std::to_string(i) + "]", "non-finite uv");
        }
    }
    const auto materials = typed<Material>(views.find(SectionKind::Materials));
    for (size_t i = 0; i < materials.size(); ++i) {
        const uint32_t sets = materials[i].uv_sets;
        const std::string where = "Materials[" + std::to_string(i) + "]";
        if ((sets & ~kUvSet1AllSlots) != 0u) return c.fail(where, "unknown uv_sets bits " + std::to_string(sets));
        if (sets != 0u && section == nullptr) {
            return c.fail(where, "uv_sets names the second uv set but the file has no TriangleUvSet1 section");
        }
    }
    return Status::success();
}

} // namespace

Status check_triangle_shading(const Checker& c, const SectionViews& views, size_t triangle_count) {
    const auto tangents = typed<TriangleTangents>(views.find(SectionKind::TriangleTangents));
    const auto colors = typed<TriangleColors>(views.find(SectionKind::TriangleColors));
    if (views.find(SectionKind::TriangleTangents) != nullptr && tangents.size() != triangle_count) {
        return c.fail("TriangleTangents", std::to_string(tangents.size()) + " elements for " +
                                              std::to_string(triangle_count) + " triangles");
    }
    if (views.find(SectionKind::TriangleColors) != nullptr && colors.size() != triangle_count) {
        return c.fail("TriangleColors", std::to_string(colors.size()) + " elements for " +
                                            std::to_string(triangle_count) + " triangles");
    }
    for (size_t i = 0; i < tangents.size(); ++i) {
        const TriangleTangents& t = tangents[i];
        if (!finite_all(t.t0, 4) || !finite_all(t.t1, 4) || !finite_all(t.t2, 4) || !tangent_ok(t.t0) ||
            !tangent_ok(t.t1) || !tangent_ok(t.t2)) {
            return c.fail("TriangleTangents[" + std::to_string(i) + "]",
                          "not a unit tangent with sign +-1 (or all zero)");
        }
    }
    for (size_t i = 0; i < colors.size(); ++i) {
        const TriangleColors& v = colors[i];
        const float* rows[] = {v.c0, v.c1, v.c2};
        for (const float* r : rows) {
            for (int k = 0; k < 4; ++k) {
                if (!(r[k] >= 0.0f && r[k] <= 1.0f)) {
                    return c.fail("TriangleColors[" + std::to_string(i) + "]", "component outside [0, 1]");
                }
            }
        }
    }
    return check_uv_set1(c, views, triangle_count);
}

} // namespace kiln::format
