#pragma once
/// \file
/// A small two-level scene (format 1.5) written by hand on top of the tiny scene: the tiny
/// scene's world part (floor, sphere, box), two Blas (an emissive unit quad of 2 triangles, one
/// triangle) and three instances (the quad moved up, the quad mirrored in x, the triangle scaled by
/// 2), with the tree in all three layouts and two lights per quad placement. Used by the
/// instancing validation tests, the golden file tests/data/golden_instanced.kiln and kiln-dump's
/// two-level tests.
///
/// Node arrays (world tree first, then each Blas's, indices absolute):
///   BvhNodes      0 root, 1 padding, 2 floor leaf, 3 interior, 4 sphere+box leaf, 5 instance leaf
///                 [0, 3); Blas 0: 6 root, 7 padding, 8 leaf tri 2, 9 leaf tri 3; Blas 1: 10 leaf
///                 tri 4, 11 padding.
///   TraceBvhNodes 0, 1 world; 2 Blas 0; 3 Blas 1 (a single leaf and an empty child).
///   WideBvhNodes  0 root (floor leaf, two interior slots), 1 analytic leaf, 2 instance leaf;
///                 3 Blas 0; 4 Blas 1.

#include "format/bvh_stats.h"
#include "tests/format/tiny_scene.h"

#include <algorithm>
#include <cstring>
#include <limits>
#include <vector>

namespace kiln::test {

struct InstancedScene {
    TinyScene base; ///< every single-level section; its arrays hold the Blas parts too
    std::vector<format::Instance> instances;
    std::vector<format::Blas> blases;
    std::vector<format::WideBvhNode> wide_nodes; ///< written when non-empty
};

/// One affine placement: `linear` 3x3 row-major, then the translation.
inline format::Instance place(const float linear[9], const float translation[3], uint32_t blas,
                              uint32_t object, const format::Blas& b) {
    format::Instance v{};
    for (int r = 0; r < 3; ++r) {
        for (int k = 0; k < 3; ++k) v.world_from_object[r * 4 + k] = linear[r * 3 + k];
        v.world_from_object[r * 4 + 3] = translation[r];
    }
    // The linear parts in these scenes are diagonal: the inverse is the reciprocal diagonal.
    for (int r = 0; r < 3; ++r) {
        const float d = 1.0f / linear[r * 3 + r];
        v.object_from_world[r * 4 + r] = d;
        v.object_from_world[r * 4 + 3] = -d * translation[r];
    }
    for (int k = 0; k < 3; ++k) {
        const float a = linear[k * 3 + k] * b.bounds_min[k] + translation[k];
        const float c = linear[k * 3 + k] * b.bounds_max[k] + translation[k];
        v.bounds_min[k] = std::min(a, c);
        v.bounds_max[k] = std::max(a, c);
    }
    v.blas = blas;
    v.flags = linear[0] * linear[4] * linear[8] < 0.0f ? format::kInstanceMirrored : 0u;
    v.material = format::kNone;
    v.object = object;
    return v;
}

/// The boxes of BvhNode `b` as child `s` of trace node `n`.
inline void set_trace_child(format::TraceNode& n, int s, const format::BvhNode& b, uint32_t child, uint32_t count) {
    for (int k = 0; k < 3; ++k) {
        n.child_min[s][k] = b.bounds_min[k];
        n.child_max[s][k] = b.bounds_max[k];
    }
    n.child[s] = child;
    n.count[s] = count;
}

/// Appends the trace layout of the BvhNodes tree rooted at `root` to `out` (one TraceNode per
/// interior node, depth first; a single-leaf tree holds the leaf in child 0 and an empty child 1).
inline void append_trace_tree(const std::vector<format::BvhNode>& nodes, uint32_t root,
                              std::vector<format::TraceNode>& out) {
    const uint32_t self = static_cast<uint32_t>(out.size());
    out.emplace_back();
    const format::BvhNode& r = nodes[root];
    if (r.count != 0) {
        const float inf = std::numeric_limits<float>::infinity();
        set_trace_child(out[self], 0, r, format::kTraceLeafBit | r.first, r.count);
        format::BvhNode empty = node(inf, inf, inf, -inf, -inf, -inf, 0, 0);
        set_trace_child(out[self], 1, empty, format::kTraceLeafBit, 0);
        return;
    }
    for (int s = 0; s < 2; ++s) {
        const format::BvhNode& c = nodes[r.first + s];
        if (c.count != 0) {
            set_trace_child(out[self], s, c, format::kTraceLeafBit | c.first, c.count);
            continue;
        }
        set_trace_child(out[self], s, c, static_cast<uint32_t>(out.size()), 0);
        append_trace_tree(nodes, r.first + s, out);
    }
}

/// A wide node whose slots are leaves (count, offset) or interior (count 0) in slot order.
inline format::WideBvhNode wide_node(uint32_t child_base, uint32_t primitive_base,
                                     std::initializer_list<std::pair<uint32_t, uint32_t>> slots) {
    format::WideBvhNode w{};
    w.child_base = child_base;
    w.primitive_base = primitive_base;
    uint32_t i = 0;
    for (const auto& [count, offset] : slots) {
        w.meta[i] = static_cast<uint8_t>(count == 0 ? 0x20u | (24u + i) : (count << 5) | offset);
        if (count == 0) w.imask = static_cast<uint8_t>(w.imask | (1u << i));
        w.q_hi_x[i] = w.q_hi_y[i] = w.q_hi_z[i] = 255;
        ++i;
    }
    return w;
}

inline format::TrianglePositions triangle(float x0, float y0, float x1, float y1, float x2, float y2) {
    format::TrianglePositions t{};
    set3(t.p0, x0, y0, 0.0f);
    set3(t.p1, x1, y1, 0.0f);
    set3(t.p2, x2, y2, 0.0f);
    return t;
}

inline InstancedScene make_instanced_scene() {
    using namespace format;
    InstancedScene s;
    TinyScene& t = s.base;
    t = make_tiny_scene();
    // The Blas and object names go after the tiny scene's strings (each id follows a NUL).
    const auto add_string = [&](const char* text) {
        const uint32_t id = static_cast<uint32_t>(t.strings.size());
        t.strings.insert(t.strings.end(), text, text + std::strlen(text) + 1);
        return id;
    };

    // Blas 0: a unit quad in z = 0, emissive (material 1); Blas 1: one triangle (material 0).
    t.tri_positions.push_back(triangle(-0.5f, -0.5f, 0.5f, -0.5f, 0.5f, 0.5f));
    t.tri_positions.push_back(triangle(-0.5f, -0.5f, 0.5f, 0.5f, -0.5f, 0.5f));
    t.tri_positions.push_back(triangle(0.0f, 0.0f, 1.0f, 0.0f, 0.0f, 1.0f));
    for (uint32_t material : {1u, 1u, 0u}) {
        TriangleAttributes a = t.tri_attributes[0];
        set3(a.n0, 0, 0, 1);
        set3(a.n1, 0, 0, 1);
        set3(a.n2, 0, 0, 1);
        a.material = material;
        t.tri_attributes.push_back(a);
    }
    Blas quad{}, tri{};
    set3(quad.bounds_min, -0.5f, -0.5f, 0.0f);
    set3(quad.bounds_max, 0.5f, 0.5f, 0.0f);
    quad.node_root = 6;
    quad.node_count = 4;
    quad.first_triangle = 2;
    quad.triangle_count = 2;
    quad.trace_root = 2;
    quad.trace_node_count = 1;
    quad.wide_root = 3;
    quad.wide_node_count = 1;
    quad.depth = 1;
    quad.name = add_string("quad.obj");
    set3(tri.bounds_min, 0.0f, 0.0f, 0.0f);
    set3(tri.bounds_max, 1.0f, 1.0f, 0.0f);
    tri.node_root = 10;
    tri.node_count = 2;
    tri.first_triangle = 4;
    tri.triangle_count = 1;
    tri.trace_root = 3;
    tri.trace_node_count = 1;
    tri.wide_root = 4;
    tri.wide_node_count = 1;
    tri.depth = 0;
    tri.name = add_string("triangle.ply");
    s.blases = {quad, tri};

    const float up[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1}, mirror[9] = {-1, 0, 0, 0, 1, 0, 0, 0, 1};
    const float twice[9] = {2, 0, 0, 0, 2, 0, 0, 0, 2};
    const float at_up[3] = {0, 2, 0}, at_side[3] = {1.5f, 2, 0}, at_front[3] = {0, 0, 1};
    s.instances = {place(up, at_up, 0, 3, quad), place(mirror, at_side, 0, 4, quad), place(twice, at_front, 1, 5, tri)};
    for (uint32_t i = 0; i < 3; ++i) {
        ObjectInfo o{};
        o.kind = static_cast<uint32_t>(ObjectKind::Mesh);
        o.name = add_string(i == 0 ? "Objects/3" : i == 1 ? "Objects/4" : "Objects/5");
        o.source_file = i < 2 ? quad.name : tri.name;
        o.material = kNone;
        o.triangle_count = i < 2 ? 2 : 1;
        t.objects.push_back(o);
    }

    // World tree: node 3 now holds the analytic pair (node 4) and the instance leaf (node 5).
    t.nodes[3] = node(-1.5f, 0, -0.5f, 2, 2.5f, 1, 4, 0);
    t.nodes[4] = node(-1.5f, 0.5f, -0.5f, 1.5f, 1.5f, 0.5f, 0, 2 | kLeafAnalyticBit);
    t.nodes[5] = node(-0.5f, 0, 0, 2, 2.5f, 1, 0, 3 | kLeafInstanceBit);
    t.nodes[0] = node(-2, 0, -2, 2, 2.5f, 2, 2, 0);
    t.nodes.push_back(node(-0.5f, -0.5f, 0, 0.5f, 0.5f, 0, 8, 0));      // 6: Blas 0 root
    t.nodes.push_back(node(0, 0, 0, 0, 0, 0, 0, 0));                    // 7: padding
    t.nodes.push_back(node(-0.5f, -0.5f, 0, 0.5f, 0.5f, 0, 2, 1));      // 8
    t.nodes.push_back(node(-0.5f, -0.5f, 0, 0.5f, 0.5f, 0, 3, 1));      // 9
    t.nodes.push_back(node(0, 0, 0, 1, 1, 0, 4, 1));                    // 10: Blas 1, one leaf
    t.nodes.push_back(node(0, 0, 0, 0, 0, 0, 0, 0));                    // 11: padding
    for (uint32_t root : {0u, 6u, 10u}) append_trace_tree(t.nodes, root, t.trace_nodes);

    s.wide_nodes = {
        wide_node(1, 0, {{2, 0}, {0, 0}, {0, 0}}),              // 0: floor leaf, nodes 1 and 2
        wide_node(0, kWideLeafAnalyticBit, {{2, 0}}),           // 1: sphere and box
        wide_node(0, kWideLeafInstanceBit, {{3, 0}}),           // 2: the three instances
        wide_node(0, 2, {{1, 0}, {1, 1}}),                      // 3: Blas 0
        wide_node(0, 4, {{1, 0}}),                              // 4: Blas 1
    };

    // Each placement of the emissive quad is its own light: sorted by (kind word, index).
    for (uint32_t instance : {0u, 1u}) {
        for (uint32_t index : {2u, 3u}) t.lights.push_back(Light{instance_light_kind(instance), index, 1.0f, 0.5f});
    }
    t.info.sah_cost = static_cast<float>(bvh_sah_cost(t.nodes, t.info.traversal_cost, t.info.intersection_cost));
    t.info.depth = 2;
    t.info.triangle_refs = 5;
    t.info.unique_triangles = 5;
    set3(t.settings.bounds_max, 2.0f, 2.5f, 2.0f);
    return s;
}

/// A writer holding every section of `s` (the two-level ones flagged required, as kiln-compile does).
inline format::KilnWriter make_instanced_writer(const InstancedScene& s) {
    using format::SectionKind;
    format::KilnWriter w = make_writer(s.base);
    w.add(SectionKind::Instances, std::span<const format::Instance>(s.instances));
    w.add(SectionKind::Blas, std::span<const format::Blas>(s.blases));
    if (!s.wide_nodes.empty()) w.add(SectionKind::WideBvhNodes, std::span<const format::WideBvhNode>(s.wide_nodes), 0);
    return w;
}

inline std::vector<uint8_t> to_bytes(const InstancedScene& s) {
    std::vector<uint8_t> out;
    const Status st = make_instanced_writer(s).to_bytes(out);
    EXPECT_TRUE(st.ok()) << st.message();
    return out;
}

} // namespace kiln::test
