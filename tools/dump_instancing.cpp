#include "tools/dump_instancing.h"

#include "format/bvh_stats.h"

#include <algorithm>
#include <cstdio>
#include <numeric>
#include <string>
#include <vector>

namespace kiln {

using Json = nlohmann::ordered_json;
using format::SectionKind;

namespace {

/// One Blas: its ranges, how many instances place it, and its tree's statistics.
Json blas_row(const format::KilnFile& file, size_t index, const format::Blas& b, uint64_t placements,
              const BvhStats& st) {
    return {{"index", index},
            {"name", b.name == format::kNone ? Json(nullptr) : Json(file.string(b.name))},
            {"triangles", b.triangle_count},
            {"instances", placements},
            {"nodes", st.reachable_nodes},
            {"leaves", st.leaf_nodes},
            {"depth", b.depth},
            {"sah", st.sah_cost},
            {"trace_nodes", b.trace_node_count},
            {"wide_nodes", b.wide_node_count}};
}

} // namespace

uint64_t world_triangle_count(const format::KilnFile& file) {
    const auto blases = file.section<format::Blas>(SectionKind::Blas);
    if (!blases.empty()) return blases[0].first_triangle;
    return file.section<format::TrianglePositions>(SectionKind::TrianglePositions).size();
}

Json instancing_block(const format::KilnFile& file, float traversal_cost, float intersection_cost, size_t largest) {
    const auto instances = file.section<format::Instance>(SectionKind::Instances);
    const auto blases = file.section<format::Blas>(SectionKind::Blas);
    if (instances.empty() && blases.empty()) return nullptr;
    const auto nodes = file.section<format::BvhNode>(SectionKind::BvhNodes);
    std::vector<uint64_t> placements(blases.size(), 0);
    uint64_t mirrored = 0, placed_triangles = 0;
    for (const format::Instance& inst : instances) {
        ++placements[inst.blas]; // validated: a Blas id
        placed_triangles += blases[inst.blas].triangle_count;
        if ((inst.flags & format::kInstanceMirrored) != 0) ++mirrored;
    }
    const uint64_t stored = file.section<format::TrianglePositions>(SectionKind::TrianglePositions).size();
    const uint64_t world = world_triangle_count(file);

    std::vector<Json> rows(blases.size());
    uint64_t total_nodes = 0, total_trace = 0, total_wide = 0;
    uint32_t max_depth = 0;
    for (size_t i = 0; i < blases.size(); ++i) {
        BvhStats st;
        if (!compute_bvh_stats(nodes, blases[i].node_root, traversal_cost, intersection_cost, st).ok()) st = BvhStats{};
        rows[i] = blas_row(file, i, blases[i], placements[i], st);
        total_nodes += st.reachable_nodes;
        total_trace += blases[i].trace_node_count;
        total_wide += blases[i].wide_node_count;
        max_depth = std::max(max_depth, blases[i].depth);
    }
    std::vector<size_t> order(blases.size());
    std::iota(order.begin(), order.end(), size_t{0});
    std::stable_sort(order.begin(), order.end(),
                     [&](size_t a, size_t b) { return blases[a].triangle_count > blases[b].triangle_count; });
    Json listed = Json::array();
    for (size_t k = 0; k < order.size() && k < largest; ++k) listed.push_back(rows[order[k]]);

    Json b;
    b["instances"] = instances.size();
    b["mirrored_instances"] = mirrored;
    b["unique_meshes"] = blases.size();
    b["stored_triangles"] = stored;
    b["world_triangles"] = world;
    b["blas_triangles"] = stored - world;
    b["effective_triangles"] = world + placed_triangles;
    b["blas_totals"] = {{"nodes", total_nodes},
                        {"trace_nodes", total_trace},
                        {"wide_nodes", total_wide},
                        {"max_depth", max_depth}};
    b["largest_blas"] = std::move(listed);
    return b;
}

void render_instancing_text(std::ostream& o, const Json& r) {
    if (!r.contains("instancing") || r["instancing"].is_null()) return;
    const Json& b = r["instancing"];
    const auto n = [](const Json& v) { return std::to_string(v.get<uint64_t>()); };
    const auto count = [&](const Json& v, const char* noun) { // "1 triangle", "2 triangles"
        return n(v) + ' ' + noun + (v.get<uint64_t>() == 1 ? "" : "s");
    };
    const auto line = [&](const std::string& label, const std::string& value) {
        o << "  " << label << std::string(label.size() < 22 ? 22 - label.size() : 0, ' ') << value << '\n';
    };
    o << "\nInstancing\n";
    line("instances", n(b["instances"]) + " (" + n(b["mirrored_instances"]) + " mirrored)");
    line("unique meshes", n(b["unique_meshes"]) + " (Blas)");
    line("triangles", n(b["stored_triangles"]) + " stored (" + n(b["world_triangles"]) + " world, " +
                          n(b["blas_triangles"]) + " in Blas), " + n(b["effective_triangles"]) +
                          " effective (world + each instance's Blas)");
    const Json& t = b["blas_totals"];
    line("Blas trees", n(t["nodes"]) + " BvhNodes, " + n(t["trace_nodes"]) + " trace nodes, " + n(t["wide_nodes"]) +
                           " wide nodes; depth max " + n(t["max_depth"]));
    o << "  largest Blas (of " << n(b["unique_meshes"]) << ")\n";
    for (const Json& row : b["largest_blas"]) {
        char sah[32];
        std::snprintf(sah, sizeof(sah), "%.7g", row["sah"].get<double>());
        o << "    [" << n(row["index"]) << "] " << (row["name"].is_null() ? "-" : row["name"].get<std::string>()) << ": "
          << count(row["triangles"], "triangle") << ", " << count(row["instances"], "instance") << ", "
          << count(row["nodes"], "node") << ", depth " << n(row["depth"]) << ", SAH " << sah << '\n';
    }
}

} // namespace kiln
