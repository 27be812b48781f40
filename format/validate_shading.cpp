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
    return Status::success();
}

} // namespace kiln::format
