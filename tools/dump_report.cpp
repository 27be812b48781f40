#include "tools/dump_report.h"

#include "format/checksum.h"
#include "format/bvh_stats.h"
#include "tools/dump_environment.h"
#include "tools/dump_instancing.h"

#include <array>
#include <charconv>
#include <cstdlib>
#include <span>
#include <string>
#include <utility>
#include <vector>

namespace kiln {

namespace {

using Json = nlohmann::ordered_json;
using format::SectionKind;

/// A float as the double with the same shortest decimal form, so 0.1f prints as 0.1 (not
/// 0.10000000149011612). Non-finite values become null.
Json fnum(float f) {
    char buf[32];
    const auto res = std::to_chars(buf, buf + sizeof(buf) - 1, f);
    *res.ptr = 0;
    return Json(std::strtod(buf, nullptr));
}

Json vec3(const float v[3]) { return Json::array({fnum(v[0]), fnum(v[1]), fnum(v[2])}); }

std::string hex64(uint64_t v) {
    static constexpr char kDigits[] = "0123456789abcdef";
    std::string s = "0x0000000000000000";
    for (int i = 0; i < 16; ++i) s[17 - static_cast<size_t>(i)] = kDigits[(v >> (4 * i)) & 0xfu];
    return s;
}

std::string compression_name(uint32_t c) {
    switch (static_cast<format::Compression>(c)) {
    case format::Compression::None: return "none";
    case format::Compression::Zstd: return "zstd";
    }
    return "unknown(" + std::to_string(c) + ")";
}

bool known_kind(uint32_t kind) {
    return format::is_known_section_kind(kind);
}

std::string material_type_name(uint32_t t) {
    static constexpr std::array<const char*, format::kMaterialTypeCount> kNames = {
        "diffuse", "emitting", "specular", "transmissive", "dielectric", "pbr"};
    return t < kNames.size() ? kNames[t] : "unknown(" + std::to_string(t) + ")";
}

std::string object_kind_name(uint32_t k) {
    switch (static_cast<format::ObjectKind>(k)) {
    case format::ObjectKind::Sphere: return "sphere";
    case format::ObjectKind::Box: return "box";
    case format::ObjectKind::Mesh: return "mesh";
    }
    return "unknown(" + std::to_string(k) + ")";
}

/// The section table, every checksum recomputed (unknown optional rows were not checked by the
/// reader; a row whose bytes lie outside the file reports checksum_ok false).
Json section_table(const format::KilnFile& file) {
    Json rows = Json::array();
    const std::span<const uint8_t> bytes = file.file_bytes();
    const auto table = file.sections();
    for (size_t i = 0; i < table.size(); ++i) {
        const format::SectionEntry& e = table[i];
        const bool in_file = e.offset <= bytes.size() && e.stored_size <= bytes.size() - e.offset;
        const bool checksum_ok =
            in_file && format::xxhash64(bytes.data() + e.offset, e.stored_size) == e.checksum;
        Json row;
        row["index"] = i;
        row["kind"] = format::section_kind_name(e.kind);
        row["kind_id"] = e.kind;
        row["known"] = known_kind(e.kind);
        row["required"] = (e.flags & format::kSectionRequired) != 0;
        row["flags"] = e.flags;
        row["offset"] = e.offset;
        row["alignment"] = e.alignment;
        row["stored_size"] = e.stored_size;
        row["uncompressed_size"] = e.uncompressed_size;
        row["compression"] = compression_name(e.compression);
        row["element_count"] = e.element_count;
        row["element_stride"] = e.element_stride;
        row["checksum"] = hex64(e.checksum);
        row["checksum_ok"] = checksum_ok;
        rows.push_back(std::move(row));
    }
    return rows;
}

Json camera(const format::KilnFile& file) {
    const format::SceneSettings& s = file.settings();
    Json c;
    c["eye"] = vec3(s.eye);
    c["lookat"] = vec3(s.lookat);
    c["up"] = vec3(s.up);
    c["fovy_degrees"] = fnum(s.fovy_degrees);
    c["lens_radius"] = fnum(s.lens_radius);
    c["focal_distance"] = fnum(s.focal_distance);
    c["width"] = s.width;
    c["height"] = s.height;
    c["samples_per_pixel"] = s.samples_per_pixel;
    c["max_depth"] = s.max_depth;
    c["output_name"] = file.string(s.output_name);
    return c;
}

/// BvhInfo::builder as kiln-compile's `--bvh` names it.
std::string builder_name(uint32_t builder) {
    switch (builder) {
    case 0: return "binned-sah";
    case 1: return "sweep-sah";
    case 2: return "sbvh";
    default: return "unknown(" + std::to_string(builder) + ")";
    }
}

/// Bytes of one traversal layout: its node section plus the TrianglePositions it indexes.
Json layout_json(uint64_t node_bytes, uint64_t node_count, uint64_t triangle_bytes, uint64_t triangles) {
    const auto per = [&](uint64_t bytes) {
        return triangles == 0 ? Json(nullptr) : Json(static_cast<double>(bytes) / static_cast<double>(triangles));
    };
    return {{"nodes", node_count},
            {"node_bytes", node_bytes},
            {"triangle_bytes", triangle_bytes},
            {"bytes_per_triangle", per(node_bytes + triangle_bytes)},
            {"node_bytes_per_triangle", per(node_bytes)}};
}

/// The statistics added in format 1.2's BVH work (issue 7): depth histogram, per-level nodes and
/// surface area, End-Point Overlap and bytes per triangle per layout. Appended after the older keys.
void add_bvh_details(const format::KilnFile& file, const BvhStats& st, const Json& epo, float ct, float ci,
                     Json& b) {
    Json depth_histogram = Json::array();
    Json levels = Json::array();
    for (uint32_t d = 0; d <= st.max_depth && d < st.level_nodes.size(); ++d) {
        if (st.depth_histogram[d] != 0) depth_histogram.push_back({{"depth", d}, {"leaves", st.depth_histogram[d]}});
        levels.push_back({{"depth", d},
                          {"nodes", st.level_nodes[d]},
                          {"leaves", st.depth_histogram[d]},
                          {"relative_area", st.level_area[d]},
                          {"area_share", st.total_area > 0.0 ? st.level_area[d] / st.total_area : 0.0}});
    }
    b["depth_histogram"] = std::move(depth_histogram);
    b["levels"] = std::move(levels);
    b["epo"] = epo;
    if (!b["epo"].is_null()) {
        b["epo"]["traversal_cost"] = fnum(ct);
        b["epo"]["intersection_cost"] = fnum(ci);
    }
    const uint64_t triangles = file.section<format::TrianglePositions>(SectionKind::TrianglePositions).size();
    const uint64_t triangle_bytes = file.section_bytes(SectionKind::TrianglePositions).size();
    Json layouts;
    layouts["binary"] = layout_json(file.section_bytes(SectionKind::BvhNodes).size(),
                                    file.section<format::BvhNode>(SectionKind::BvhNodes).size(), triangle_bytes,
                                    triangles);
    const uint64_t wide_bytes = file.section_bytes(SectionKind::WideBvhNodes).size();
    layouts["wide"] = wide_bytes == 0 ? Json(nullptr)
                                      : layout_json(wide_bytes, wide_bytes / sizeof(format::WideBvhNode),
                                                    triangle_bytes, triangles);
    const uint64_t trace_bytes = file.section_bytes(SectionKind::TraceBvhNodes).size();
    layouts["trace"] = trace_bytes == 0 ? Json(nullptr)
                                        : layout_json(trace_bytes, trace_bytes / sizeof(format::TraceNode),
                                                      triangle_bytes, triangles);
    b["layouts"] = std::move(layouts);
}

/// End-Point Overlap: BvhInfo's stored value and, when `recompute`, kiln::compute_bvh_epo over
/// the file's triangles (copies of one triangle recognised by identical positions).
Json epo_json(const format::KilnFile& file, std::span<const format::BvhNode> nodes, float ct, float ci,
              bool recompute) {
    const auto info = file.section<format::BvhInfo>(SectionKind::BvhInfo);
    Json e;
    const bool has_stored = !info.empty() && (info[0].flags & format::kBvhInfoHasEpo) != 0;
    e["stored"] = has_stored ? fnum(info[0].epo_cost) : Json(nullptr);
    e["recomputed"] = nullptr;
    if (recompute) {
        // The world tree's surfaces only: Blas triangles are in object space (format 1.5).
        const auto tris = file.section<format::TrianglePositions>(SectionKind::TrianglePositions)
                              .first(world_triangle_count(file));
        const std::vector<uint32_t> ids = triangle_ids_by_position(tris);
        BvhEpo epo;
        if (compute_bvh_epo(nodes, tris, ids, ct, ci, 0, epo).ok()) {
            e["recomputed"] = epo.epo_cost;
            e["interior_term"] = epo.interior_term;
            e["leaf_term"] = epo.leaf_term;
            e["scene_area"] = epo.scene_area;
            e["unique_triangles"] = epo.unique_triangles;
        }
    }
    return e;
}

/// The SAH constants C_t and C_i of BvhInfo; without a BvhInfo section C_t = C_i = 1.
std::pair<float, float> sah_constants(const format::KilnFile& file) {
    const auto info = file.section<format::BvhInfo>(SectionKind::BvhInfo);
    if (info.empty()) return {1.0f, 1.0f};
    return {info[0].traversal_cost, info[0].intersection_cost};
}

/// The tree at node 0: the whole BVH, or in a two-level file the world tree (the TLAS).
Json bvh_block(const format::KilnFile& file, bool recompute_epo) {
    const auto nodes = file.section<format::BvhNode>(SectionKind::BvhNodes);
    const auto info = file.section<format::BvhInfo>(SectionKind::BvhInfo);
    const auto [ct, ci] = sah_constants(file);
    BvhStats st;
    const Status status = compute_bvh_stats(nodes, ct, ci, st);
    Json b;
    if (!status.ok()) {
        b["error"] = status.message();
        return b;
    }
    const Json epo = epo_json(file, nodes, ct, ci, recompute_epo);
    b["node_array_size"] = st.node_array_size;
    b["nodes"] = st.reachable_nodes;
    b["interior_nodes"] = st.interior_nodes;
    b["leaf_nodes"] = st.leaf_nodes;
    b["triangle_leaves"] = st.triangle_leaves;
    b["analytic_leaves"] = st.analytic_leaves;
    b["instance_leaves"] = st.instance_leaves;
    b["depth"] = {{"max", st.max_depth},
                  {"mean_over_leaves", st.mean_leaf_depth},
                  {"mean_over_primitives", st.mean_primitive_depth}};
    b["primitives_per_leaf"] = {{"mean", st.mean_leaf_size}, {"max", st.max_leaf_size}};
    Json histogram = Json::array();
    for (uint32_t k = 0; k < kLeafHistogramBins; ++k) {
        if (st.leaf_size_histogram[k] == 0) continue;
        histogram.push_back({{"size", k},
                             {"or_more", k == kLeafHistogramBins - 1},
                             {"leaves", st.leaf_size_histogram[k]}});
    }
    b["leaf_size_histogram"] = std::move(histogram);
    Json sah;
    sah["traversal_cost"] = fnum(ct);
    sah["intersection_cost"] = fnum(ci);
    sah["constants_from"] = info.empty() ? "default" : "BvhInfo";
    sah["recomputed"] = st.sah_cost;
    sah["stored"] = info.empty() ? Json(nullptr) : fnum(info[0].sah_cost);
    sah["interior_term"] = st.sah_interior_term;
    sah["leaf_term"] = st.sah_leaf_term;
    b["sah"] = std::move(sah);
    if (!info.empty()) {
        b["build"] = {{"builder", builder_name(info[0].builder)},
                      {"bin_count", info[0].bin_count},
                      {"max_leaf_size", info[0].max_leaf_size},
                      {"build_seconds", fnum(info[0].build_seconds)},
                      {"triangle_refs", info[0].triangle_refs},
                      {"unique_triangles", info[0].unique_triangles}};
    } else {
        b["build"] = nullptr;
    }
    const auto triangle_span = file.section<format::TrianglePositions>(SectionKind::TrianglePositions);
    const uint64_t triangles = triangle_span.size();
    const uint64_t hot = file.section_bytes(SectionKind::BvhNodes).size() +
                         file.section_bytes(SectionKind::TrianglePositions).size();
    b["bytes_per_triangle"] =
        triangles == 0 ? Json(nullptr) : Json(static_cast<double>(hot) / static_cast<double>(triangles));
    add_bvh_details(file, st, epo, ct, ci, b);
    return b;
}

Json memory_block(const format::KilnFile& file) {
    Json m;
    const uint64_t file_size = file.file_bytes().size();
    uint64_t stored = 0, uncompressed = 0;
    Json rows = Json::array();
    for (const format::SectionEntry& e : file.sections()) {
        stored += e.stored_size;
        uncompressed += e.uncompressed_size;
        rows.push_back({{"kind", format::section_kind_name(e.kind)},
                        {"stored_bytes", e.stored_size},
                        {"uncompressed_bytes", e.uncompressed_size},
                        {"percent_of_file", file_size == 0 ? 0.0
                                                           : 100.0 * static_cast<double>(e.stored_size) /
                                                                 static_cast<double>(file_size)}});
    }
    m["file_bytes"] = file_size;
    m["section_bytes_stored"] = stored;
    m["section_bytes_uncompressed"] = uncompressed;
    m["overhead_bytes"] = file_size - stored;
    m["per_section"] = std::move(rows);
    return m;
}

Json texture_id(uint32_t id) { return id == format::kNone ? Json(nullptr) : Json(id); }

Json materials_block(const format::KilnFile& file) {
    Json rows = Json::array();
    const auto materials = file.section<format::Material>(SectionKind::Materials);
    for (size_t i = 0; i < materials.size(); ++i) {
        const format::Material& m = materials[i];
        rows.push_back({{"index", i},
                        {"name", file.string(m.name)},
                        {"type", material_type_name(m.type)},
                        {"base_color", vec3(m.base_color)},
                        {"emission", vec3(m.emission)},
                        {"ior", fnum(m.ior)},
                        {"roughness", fnum(m.roughness)},
                        {"metallic", fnum(m.metallic)},
                        {"reflection_odds", fnum(m.reflection_odds)},
                        {"transmission", fnum(m.transmission)},
                        {"double_sided", (m.flags & format::kMaterialDoubleSided) != 0},
                        {"textures",
                         {{"base_color", texture_id(m.base_color_texture)},
                          {"metal_rough", texture_id(m.metal_rough_texture)},
                          {"normal", texture_id(m.normal_texture)},
                          {"emission", texture_id(m.emission_texture)}}}});
    }
    return rows;
}

const char* wrap_name(uint32_t w) {
    switch (static_cast<format::TextureWrap>(w)) {
    case format::TextureWrap::Repeat: return "repeat";
    case format::TextureWrap::MirroredRepeat: return "mirrored_repeat";
    case format::TextureWrap::ClampToEdge: return "clamp_to_edge";
    }
    return "unknown";
}

/// Every texture: size, levels, format, wrap modes and the bytes its levels occupy.
Json textures_block(const format::KilnFile& file) {
    Json rows = Json::array();
    const auto textures = file.section<format::TextureInfo>(SectionKind::Textures);
    for (size_t i = 0; i < textures.size(); ++i) {
        const format::TextureInfo& t = textures[i];
        uint64_t bytes = 0;
        for (uint32_t l = 0; l < t.mip_count; ++l)
            bytes += uint64_t{format::mip_extent(t.width, l)} * format::mip_extent(t.height, l) * 4u;
        rows.push_back({{"index", i},
                        {"name", file.string(t.name)},
                        {"source_file", t.source_file == format::kNone ? Json(nullptr) : Json(file.string(t.source_file))},
                        {"width", t.width},
                        {"height", t.height},
                        {"mip_count", t.mip_count},
                        {"format", t.format == static_cast<uint32_t>(format::TextureFormat::Rgba8Srgb) ? "rgba8_srgb"
                                                                                                        : "rgba8_linear"},
                        {"wrap_s", wrap_name(t.wrap_s)},
                        {"wrap_t", wrap_name(t.wrap_t)},
                        {"bytes", bytes}});
    }
    return rows;
}

Json objects_block(const format::KilnFile& file) {
    Json rows = Json::array();
    const auto objects = file.section<format::ObjectInfo>(SectionKind::Objects);
    for (size_t i = 0; i < objects.size(); ++i) {
        const format::ObjectInfo& o = objects[i];
        rows.push_back({{"index", i},
                        {"name", file.string(o.name)},
                        {"kind", object_kind_name(o.kind)},
                        {"source_file", o.source_file == format::kNone ? Json(nullptr) : Json(file.string(o.source_file))},
                        {"material", o.material == format::kNone ? Json(nullptr) : Json(o.material)},
                        {"triangles", o.triangle_count},
                        {"dropped_triangles", o.dropped_triangles}});
    }
    return rows;
}

} // namespace

Json build_dump_report(const format::KilnFile& file, const DumpOptions& options) {
    const format::FileHeader& h = file.header();
    const format::SceneSettings& s = file.settings();
    Json r;
    r["schema"] = "kiln-dump/1";
    r["file"] = file.path();
    r["file_size"] = h.file_size;
    r["format_version"] = {{"major", h.version_major}, {"minor", h.version_minor}};
    r["reader_version"] = {{"major", format::kVersionMajor}, {"minor", format::kVersionMinor}};
    r["generator"] = file.string(s.generator);
    r["source_file"] = file.string(s.source_file);
    r["sections"] = section_table(file);
    if (!options.sections_only) {
        const auto analytics = file.section<format::AnalyticPrimitive>(SectionKind::AnalyticPrimitives);
        uint64_t spheres = 0, boxes = 0;
        for (const format::AnalyticPrimitive& a : analytics) {
            (a.type == static_cast<uint32_t>(format::AnalyticType::Sphere) ? spheres : boxes) += 1;
        }
        r["counts"] = {
            {"triangles", file.section<format::TrianglePositions>(SectionKind::TrianglePositions).size()},
            {"analytic_primitives", analytics.size()},
            {"spheres", spheres},
            {"boxes", boxes},
            {"materials", file.section<format::Material>(SectionKind::Materials).size()},
            {"lights", file.section<format::Light>(SectionKind::Lights).size()},
            {"textures", file.section<format::TextureInfo>(SectionKind::Textures).size()},
            {"objects", file.section<format::ObjectInfo>(SectionKind::Objects).size()}};
        r["bounds"] = {{"min", vec3(s.bounds_min)}, {"max", vec3(s.bounds_max)}};
        r["camera"] = camera(file);
        r["bvh"] = bvh_block(file, options.epo);
        const auto [ct, ci] = sah_constants(file);
        r["instancing"] = instancing_block(file, ct, ci);
        r["memory"] = memory_block(file);
        r["textures"] = textures_block(file);
        r["environments"] = environments_block(file);
        r["light_sampling"] = light_sampling_block(file);
    }
    if (options.materials) r["materials"] = materials_block(file);
    if (options.objects) r["objects"] = objects_block(file);
    return r;
}

} // namespace kiln
