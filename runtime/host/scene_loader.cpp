#include "runtime/host/scene_loader.h"

#include <cstring>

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

uint32_t scene_view_flags(const SceneView& v) {
    uint32_t flags = 0;
    for (uint32_t i = 0; i < v.material_count; ++i) {
        if (v.materials[i].alpha_mode != static_cast<uint32_t>(format::AlphaMode::Opaque)) flags |= kSceneAlphaTested;
    }
    return flags;
}

Status make_scene_view(const format::KilnFile& file, SceneView& out) {
    // A KilnFile exists only once validate_layout and validate_contents passed: required sections,
    // strides, counts and every index are already checked there, so this only points at them.
    using format::SectionKind;
    SceneView v;
    uint32_t settings_count = 0, attribute_count = 0;
    KILN_TRY(get_section(file, SectionKind::SceneSettings, true, v.settings, settings_count));
    KILN_TRY(get_section(file, SectionKind::Materials, true, v.materials, v.material_count));
    KILN_TRY(get_section(file, SectionKind::BvhNodes, true, v.nodes, v.node_count));
    KILN_TRY(get_section(file, SectionKind::WideBvhNodes, false, v.wide_nodes, v.wide_node_count));
    KILN_TRY(get_section(file, SectionKind::TraceBvhNodes, false, v.trace_nodes, v.trace_node_count));
    // The stack depth validate_trace_bvh checked the trace tree against (format::trace_depth_limit).
    const std::span<const uint8_t> info = file.section_bytes(SectionKind::BvhInfo);
    if (info.size() == sizeof(format::BvhInfo)) {
        format::BvhInfo bvh_info;
        std::memcpy(&bvh_info, info.data(), sizeof(bvh_info));
        if (bvh_info.depth != 0 && bvh_info.depth <= format::kMaxBvhDepth) v.trace_depth = bvh_info.depth;
    }
    KILN_TRY(get_section(file, SectionKind::TrianglePositions, false, v.triangle_positions, v.triangle_count));
    KILN_TRY(get_section(file, SectionKind::TriangleAttributes, false, v.triangle_attributes, attribute_count));
    KILN_TRY(get_section(file, SectionKind::AnalyticPrimitives, false, v.analytics, v.analytic_count));
    KILN_TRY(get_section(file, SectionKind::Lights, false, v.lights, v.light_count));
    uint32_t alias_count = 0;
    KILN_TRY(get_section(file, SectionKind::LightSampling, false, v.light_alias, alias_count));
    if (alias_count != v.light_count) v.light_alias = nullptr; // validated equal when present
    KILN_TRY(get_section(file, SectionKind::Environments, false, v.environments, v.environment_count));
    const std::span<const uint8_t> env_data = file.section_bytes(SectionKind::EnvironmentData);
    v.environment_data = env_data.data();
    v.environment_data_size = env_data.size();
    if (v.environment_data == nullptr) v.environment_count = 0; // no texels: no maps to render
    for (uint32_t i = 0; i < v.environment_count; ++i) {
        if ((v.environments[i].flags & format::kEnvironmentDefault) != 0) v.default_environment = i;
    }
    KILN_TRY(get_section(file, SectionKind::Textures, false, v.textures.infos, v.textures.count));
    const std::span<const uint8_t> pixels = file.section_bytes(SectionKind::TexturePixels);
    v.textures.pixels = pixels.data();
    v.textures.pixel_bytes = pixels.size();
    uint32_t tangent_count = 0, color_count = 0;
    KILN_TRY(get_section(file, SectionKind::TriangleTangents, false, v.triangle_tangents, tangent_count));
    KILN_TRY(get_section(file, SectionKind::TriangleColors, false, v.triangle_colors, color_count));
    uint32_t uv1_count = 0;
    KILN_TRY(get_section(file, SectionKind::TriangleUvSet1, false, v.triangle_uv1, uv1_count));
    KILN_TRY(get_section(file, SectionKind::Instances, false, v.instances, v.instance_count));
    KILN_TRY(get_section(file, SectionKind::Blas, false, v.blases, v.blas_count));
    v.flags = scene_view_flags(v);
    out = v;
    return Status::success();
}

uint64_t scene_view_bytes(const SceneView& v) {
    return (v.settings ? sizeof(format::SceneSettings) : 0) +
           uint64_t{v.material_count} * sizeof(format::Material) +
           uint64_t{v.node_count} * sizeof(format::BvhNode) +
           uint64_t{v.wide_node_count} * sizeof(format::WideBvhNode) +
           uint64_t{v.trace_node_count} * sizeof(format::TraceNode) +
           uint64_t{v.triangle_count} *
               (sizeof(format::TrianglePositions) + sizeof(format::TriangleAttributes)) +
           uint64_t{v.analytic_count} * sizeof(format::AnalyticPrimitive) +
           uint64_t{v.light_count} * sizeof(format::Light) +
           (v.light_alias ? uint64_t{v.light_count} * sizeof(format::LightAlias) : 0) +
           uint64_t{v.environment_count} * sizeof(format::EnvironmentMap) + v.environment_data_size +
           uint64_t{v.textures.count} * sizeof(format::TextureInfo) + v.textures.pixel_bytes +
           (v.triangle_tangents ? uint64_t{v.triangle_count} * sizeof(format::TriangleTangents) : 0) +
           (v.triangle_colors ? uint64_t{v.triangle_count} * sizeof(format::TriangleColors) : 0) +
           (v.triangle_uv1 ? uint64_t{v.triangle_count} * sizeof(format::TriangleUvSet1) : 0) +
           uint64_t{v.instance_count} * sizeof(format::Instance) + uint64_t{v.blas_count} * sizeof(format::Blas);
}

} // namespace kiln::host
