#include "runtime/host/scene_loader.h"

#include <limits>
#include <span>
#include <string>

namespace kiln::host {
namespace {

template <class T>
Status get_section(const format::KilnFile& file, format::SectionKind kind, bool required,
                   const T*& data, uint32_t& count) {
    const std::span<const T> s = file.section<T>(kind);
    const std::string name = format::section_kind_name(static_cast<uint32_t>(kind));
    if (s.empty()) {
        data = nullptr;
        count = 0;
        if (required) {
            return Status::error(file.path() + ": section " + name + " is missing or empty");
        }
        return Status::success();
    }
    if (s.size() > std::numeric_limits<uint32_t>::max()) {
        return Status::error(file.path() + ": section " + name + " has too many elements (" +
                             std::to_string(s.size()) + ")");
    }
    data = s.data();
    count = static_cast<uint32_t>(s.size());
    return Status::success();
}

} // namespace

Status make_scene_view(const format::KilnFile& file, SceneView& out) {
    // A KilnFile exists only once validate_layout and validate_contents passed: required sections,
    // strides, counts and every index are already checked there, so this only points at them.
    using format::SectionKind;
    SceneView v;
    uint32_t settings_count = 0, attribute_count = 0;
    KILN_TRY(get_section(file, SectionKind::SceneSettings, true, v.settings, settings_count));
    KILN_TRY(get_section(file, SectionKind::Materials, true, v.materials, v.material_count));
    KILN_TRY(get_section(file, SectionKind::BvhNodes, true, v.nodes, v.node_count));
    KILN_TRY(get_section(file, SectionKind::TrianglePositions, false, v.triangle_positions, v.triangle_count));
    KILN_TRY(get_section(file, SectionKind::TriangleAttributes, false, v.triangle_attributes, attribute_count));
    KILN_TRY(get_section(file, SectionKind::AnalyticPrimitives, false, v.analytics, v.analytic_count));
    KILN_TRY(get_section(file, SectionKind::Lights, false, v.lights, v.light_count));
    out = v;
    return Status::success();
}

uint64_t scene_view_bytes(const SceneView& v) {
    return (v.settings ? sizeof(format::SceneSettings) : 0) +
           uint64_t{v.material_count} * sizeof(format::Material) +
           uint64_t{v.node_count} * sizeof(format::BvhNode) +
           uint64_t{v.triangle_count} *
               (sizeof(format::TrianglePositions) + sizeof(format::TriangleAttributes)) +
           uint64_t{v.analytic_count} * sizeof(format::AnalyticPrimitive) +
           uint64_t{v.light_count} * sizeof(format::Light);
}

} // namespace kiln::host
