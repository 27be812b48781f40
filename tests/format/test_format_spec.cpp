/// format/SPEC.md must describe format/kiln_format.h: every field of every struct appears in the
/// struct's byte table with its real offset and size, and every table row is a real field.

#include "format/kiln_format.h"
#include "tests/test_support.h"

#include <gtest/gtest.h>

#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <tuple>

namespace kiln::test {
namespace {

using namespace format;

struct Field {
    std::string type_name;
    std::string field;
    size_t offset;
    size_t size;
};

#define KILN_FIELD(T, f) Field{#T, #f, offsetof(T, f), sizeof(T::f)}

const Field kFields[] = {
    KILN_FIELD(FileHeader, magic),
    KILN_FIELD(FileHeader, version_major),
    KILN_FIELD(FileHeader, version_minor),
    KILN_FIELD(FileHeader, header_size),
    KILN_FIELD(FileHeader, file_size),
    KILN_FIELD(FileHeader, section_count),
    KILN_FIELD(FileHeader, section_entry_size),
    KILN_FIELD(FileHeader, section_table_offset),
    KILN_FIELD(FileHeader, section_table_checksum),
    KILN_FIELD(FileHeader, flags),
    KILN_FIELD(FileHeader, reserved),
    KILN_FIELD(FileHeader, header_checksum),
    KILN_FIELD(SectionEntry, kind),
    KILN_FIELD(SectionEntry, flags),
    KILN_FIELD(SectionEntry, offset),
    KILN_FIELD(SectionEntry, stored_size),
    KILN_FIELD(SectionEntry, uncompressed_size),
    KILN_FIELD(SectionEntry, element_count),
    KILN_FIELD(SectionEntry, element_stride),
    KILN_FIELD(SectionEntry, compression),
    KILN_FIELD(SectionEntry, checksum),
    KILN_FIELD(SectionEntry, alignment),
    KILN_FIELD(SectionEntry, reserved),
    KILN_FIELD(SceneSettings, width),
    KILN_FIELD(SceneSettings, height),
    KILN_FIELD(SceneSettings, samples_per_pixel),
    KILN_FIELD(SceneSettings, max_depth),
    KILN_FIELD(SceneSettings, eye),
    KILN_FIELD(SceneSettings, fovy_degrees),
    KILN_FIELD(SceneSettings, lookat),
    KILN_FIELD(SceneSettings, lens_radius),
    KILN_FIELD(SceneSettings, up),
    KILN_FIELD(SceneSettings, focal_distance),
    KILN_FIELD(SceneSettings, bounds_min),
    KILN_FIELD(SceneSettings, output_name),
    KILN_FIELD(SceneSettings, bounds_max),
    KILN_FIELD(SceneSettings, source_file),
    KILN_FIELD(SceneSettings, generator),
    KILN_FIELD(SceneSettings, flags),
    KILN_FIELD(SceneSettings, reserved),
    KILN_FIELD(Material, type),
    KILN_FIELD(Material, base_color),
    KILN_FIELD(Material, emission),
    KILN_FIELD(Material, ior),
    KILN_FIELD(Material, roughness),
    KILN_FIELD(Material, metallic),
    KILN_FIELD(Material, reflection_odds),
    KILN_FIELD(Material, transmission),
    KILN_FIELD(Material, name),
    KILN_FIELD(Material, flags),
    KILN_FIELD(Material, base_color_texture),
    KILN_FIELD(Material, metal_rough_texture),
    KILN_FIELD(Material, normal_texture),
    KILN_FIELD(Material, emission_texture),
    KILN_FIELD(Material, normal_scale),
    KILN_FIELD(Material, alpha_cutoff),
    KILN_FIELD(Material, alpha_mode),
    KILN_FIELD(Material, base_alpha),
    KILN_FIELD(Material, uv_sets),
    KILN_FIELD(Material, reserved),
    KILN_FIELD(AnalyticPrimitive, world_from_object),
    KILN_FIELD(AnalyticPrimitive, object_from_world),
    KILN_FIELD(AnalyticPrimitive, bounds_min),
    KILN_FIELD(AnalyticPrimitive, type),
    KILN_FIELD(AnalyticPrimitive, bounds_max),
    KILN_FIELD(AnalyticPrimitive, material),
    KILN_FIELD(AnalyticPrimitive, object),
    KILN_FIELD(AnalyticPrimitive, reserved),
    KILN_FIELD(TrianglePositions, p0),
    KILN_FIELD(TrianglePositions, pad0),
    KILN_FIELD(TrianglePositions, p1),
    KILN_FIELD(TrianglePositions, pad1),
    KILN_FIELD(TrianglePositions, p2),
    KILN_FIELD(TrianglePositions, pad2),
    KILN_FIELD(TriangleAttributes, n0),
    KILN_FIELD(TriangleAttributes, n1),
    KILN_FIELD(TriangleAttributes, n2),
    KILN_FIELD(TriangleAttributes, uv0),
    KILN_FIELD(TriangleAttributes, uv1),
    KILN_FIELD(TriangleAttributes, uv2),
    KILN_FIELD(TriangleAttributes, material),
    KILN_FIELD(BvhNode, bounds_min),
    KILN_FIELD(BvhNode, first),
    KILN_FIELD(BvhNode, bounds_max),
    KILN_FIELD(BvhNode, count),
    KILN_FIELD(WideBvhNode, origin),
    KILN_FIELD(WideBvhNode, exponent),
    KILN_FIELD(WideBvhNode, imask),
    KILN_FIELD(WideBvhNode, child_base),
    KILN_FIELD(WideBvhNode, primitive_base),
    KILN_FIELD(WideBvhNode, meta),
    KILN_FIELD(WideBvhNode, q_lo_x),
    KILN_FIELD(WideBvhNode, q_lo_y),
    KILN_FIELD(WideBvhNode, q_lo_z),
    KILN_FIELD(WideBvhNode, q_hi_x),
    KILN_FIELD(WideBvhNode, q_hi_y),
    KILN_FIELD(WideBvhNode, q_hi_z),
    KILN_FIELD(TraceNode, child_min),
    KILN_FIELD(TraceNode, child_max),
    KILN_FIELD(TraceNode, child),
    KILN_FIELD(TraceNode, count),
    KILN_FIELD(BvhInfo, builder),
    KILN_FIELD(BvhInfo, bin_count),
    KILN_FIELD(BvhInfo, max_leaf_size),
    KILN_FIELD(BvhInfo, depth),
    KILN_FIELD(BvhInfo, traversal_cost),
    KILN_FIELD(BvhInfo, intersection_cost),
    KILN_FIELD(BvhInfo, sah_cost),
    KILN_FIELD(BvhInfo, build_seconds),
    KILN_FIELD(BvhInfo, epo_cost),
    KILN_FIELD(BvhInfo, triangle_refs),
    KILN_FIELD(BvhInfo, unique_triangles),
    KILN_FIELD(BvhInfo, flags),
    KILN_FIELD(BvhInfo, reserved),
    KILN_FIELD(ObjectInfo, kind),
    KILN_FIELD(ObjectInfo, name),
    KILN_FIELD(ObjectInfo, source_file),
    KILN_FIELD(ObjectInfo, material),
    KILN_FIELD(ObjectInfo, triangle_count),
    KILN_FIELD(ObjectInfo, dropped_triangles),
    KILN_FIELD(ObjectInfo, reserved),
    KILN_FIELD(Light, kind),
    KILN_FIELD(Light, index),
    KILN_FIELD(Light, power),
    KILN_FIELD(Light, area),
    KILN_FIELD(TextureInfo, width),
    KILN_FIELD(TextureInfo, height),
    KILN_FIELD(TextureInfo, mip_count),
    KILN_FIELD(TextureInfo, format),
    KILN_FIELD(TextureInfo, wrap_s),
    KILN_FIELD(TextureInfo, wrap_t),
    KILN_FIELD(TextureInfo, name),
    KILN_FIELD(TextureInfo, source_file),
    KILN_FIELD(TextureInfo, mip_offsets),
    KILN_FIELD(TextureInfo, uv_transform),
    KILN_FIELD(TextureInfo, flags),
    KILN_FIELD(TextureInfo, reserved),
    KILN_FIELD(EnvironmentMap, width),
    KILN_FIELD(EnvironmentMap, height),
    KILN_FIELD(EnvironmentMap, mip_count),
    KILN_FIELD(EnvironmentMap, flags),
    KILN_FIELD(EnvironmentMap, name),
    KILN_FIELD(EnvironmentMap, source_file),
    KILN_FIELD(EnvironmentMap, intensity),
    KILN_FIELD(EnvironmentMap, select_probability),
    KILN_FIELD(EnvironmentMap, world_from_env),
    KILN_FIELD(EnvironmentMap, luminance_integral),
    KILN_FIELD(EnvironmentMap, marginal_offset),
    KILN_FIELD(EnvironmentMap, conditional_offset),
    KILN_FIELD(EnvironmentMap, mip_offsets),
    KILN_FIELD(EnvironmentMap, reserved),
    KILN_FIELD(LightAlias, threshold),
    KILN_FIELD(LightAlias, alias),
    KILN_FIELD(LightAlias, pmf),
    KILN_FIELD(LightAlias, reserved),
    KILN_FIELD(TriangleTangents, t0),
    KILN_FIELD(TriangleTangents, t1),
    KILN_FIELD(TriangleTangents, t2),
    KILN_FIELD(TriangleColors, c0),
    KILN_FIELD(TriangleColors, c1),
    KILN_FIELD(TriangleColors, c2),
    KILN_FIELD(TriangleUvSet1, uv0),
    KILN_FIELD(TriangleUvSet1, uv1),
    KILN_FIELD(TriangleUvSet1, uv2),
    KILN_FIELD(Instance, world_from_object),
    KILN_FIELD(Instance, object_from_world),
    KILN_FIELD(Instance, bounds_min),
    KILN_FIELD(Instance, blas),
    KILN_FIELD(Instance, bounds_max),
    KILN_FIELD(Instance, flags),
    KILN_FIELD(Instance, material),
    KILN_FIELD(Instance, object),
    KILN_FIELD(Instance, reserved),
    KILN_FIELD(Blas, bounds_min),
    KILN_FIELD(Blas, node_root),
    KILN_FIELD(Blas, bounds_max),
    KILN_FIELD(Blas, node_count),
    KILN_FIELD(Blas, first_triangle),
    KILN_FIELD(Blas, triangle_count),
    KILN_FIELD(Blas, trace_root),
    KILN_FIELD(Blas, trace_node_count),
    KILN_FIELD(Blas, wide_root),
    KILN_FIELD(Blas, wide_node_count),
    KILN_FIELD(Blas, depth),
    KILN_FIELD(Blas, name),
};

const std::map<std::string, size_t> kStructSizes = {
    {"FileHeader", sizeof(FileHeader)},
    {"SectionEntry", sizeof(SectionEntry)},
    {"SceneSettings", sizeof(SceneSettings)},
    {"Material", sizeof(Material)},
    {"AnalyticPrimitive", sizeof(AnalyticPrimitive)},
    {"TrianglePositions", sizeof(TrianglePositions)},
    {"TextureInfo", sizeof(TextureInfo)},
    {"TriangleTangents", sizeof(TriangleTangents)},
    {"TriangleColors", sizeof(TriangleColors)},
    {"TriangleUvSet1", sizeof(TriangleUvSet1)},
    {"TriangleAttributes", sizeof(TriangleAttributes)},
    {"BvhNode", sizeof(BvhNode)},
    {"WideBvhNode", sizeof(WideBvhNode)},
    {"TraceNode", sizeof(TraceNode)},
    {"BvhInfo", sizeof(BvhInfo)},
    {"ObjectInfo", sizeof(ObjectInfo)},
    {"Light", sizeof(Light)},
    {"EnvironmentMap", sizeof(EnvironmentMap)},
    {"LightAlias", sizeof(LightAlias)},
    {"Instance", sizeof(Instance)},
    {"Blas", sizeof(Blas)},
};

/// (struct, field) -> (offset, size) from the "### Struct" tables of SPEC.md, whose rows read
/// "| offset | size | `type` | `field` | meaning |".
std::map<std::pair<std::string, std::string>, std::pair<size_t, size_t>> parse_spec(const std::string& text) {
    std::map<std::pair<std::string, std::string>, std::pair<size_t, size_t>> rows;
    std::istringstream in(text);
    std::string line, current;
    while (std::getline(in, line)) {
        if (line.rfind("### ", 0) == 0) {
            current = line.substr(4);
            continue;
        }
        if (current.empty() || line.rfind("| ", 0) != 0) continue;
        std::vector<std::string> cells;
        std::stringstream ss(line.substr(1));
        std::string cell;
        while (std::getline(ss, cell, '|')) cells.push_back(cell);
        if (cells.size() < 4 || cells[0].find_first_not_of(" 0123456789") != std::string::npos) continue;
        std::string field = cells[3];
        const size_t a = field.find('`'), b = field.rfind('`');
        if (a == std::string::npos || b == a) continue;
        field = field.substr(a + 1, b - a - 1);
        rows[{current, field}] = {std::stoul(cells[0]), std::stoul(cells[1])};
    }
    return rows;
}

TEST(FormatSpec, TablesMatchTheStructs) {
    std::ifstream in(source_dir() / "format" / "SPEC.md");
    ASSERT_TRUE(in) << "format/SPEC.md missing";
    std::stringstream text;
    text << in.rdbuf();
    auto rows = parse_spec(text.str());
    std::map<std::string, size_t> covered;
    for (const Field& f : kFields) {
        const auto it = rows.find({f.type_name, f.field});
        if (it == rows.end()) {
            ADD_FAILURE() << f.type_name << "::" << f.field << " is not in SPEC.md";
            continue;
        }
        EXPECT_EQ(it->second.first, f.offset) << f.type_name << "::" << f.field << " offset";
        EXPECT_EQ(it->second.second, f.size) << f.type_name << "::" << f.field << " size";
        covered[f.type_name] += f.size;
        rows.erase(it);
    }
    for (const auto& [key, value] : rows) ADD_FAILURE() << "SPEC.md row " << key.first << "::" << key.second << " is no field";
    for (const auto& [name, size] : kStructSizes) {
        EXPECT_EQ(covered[name], size) << name << ": the fields listed do not cover the struct";
    }
}

} // namespace
} // namespace kiln::test
