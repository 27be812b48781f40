#include "compiler/emit_instances.h"

#include "compiler/bvh_trace_layout.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <string>
#include <thread>

namespace kiln::compiler {

namespace {

/// Appends part[order[i]] for each i to `all` (`order` may repeat indices: SBVH copies): the
/// mesh's rows in leaf order, gathered straight into the scene's array (no reordered copy first).
template <class T>
void append_gathered(std::vector<T>& all, const std::vector<T>& part, const std::vector<uint32_t>& order) {
    for (uint32_t t : order) all.push_back(part[t]);
}

/// append_gathered for an optional array: `all` and a `part` without rows are padded with `fill`
/// to their triangle counts, so arrays parallel to the triangles stay parallel to all of them.
template <class T>
void append_parallel(std::vector<T>& all, size_t all_triangles, const std::vector<T>& part,
                     const std::vector<uint32_t>& order, bool keep, const T& fill) {
    if (!keep) return;
    all.resize(all_triangles, fill);
    if (part.empty()) all.resize(all_triangles + order.size(), fill);
    else append_gathered(all, part, order);
}

format::TriangleColors white() {
    format::TriangleColors c{};
    for (float* row : {c.c0, c.c1, c.c2}) std::fill(row, row + 4, 1.0f);
    return c;
}

void transform_point(const float* m, const float* p, float* out) {
    for (int r = 0; r < 3; ++r) out[r] = m[4 * r] * p[0] + m[4 * r + 1] * p[1] + m[4 * r + 2] * p[2] + m[4 * r + 3];
}

} // namespace

Status build_blas_trees(const SceneIR& scene, const BvhBuildConfig& config, std::vector<BvhBuildResult>& trees,
                        const std::vector<uint8_t>* have) {
    const size_t n = scene.meshes.size();
    std::vector<size_t> todo;
    for (size_t i = 0; i < n; ++i)
        if (have == nullptr || (*have)[i] == 0) todo.push_back(i);
    if (have == nullptr) trees.assign(n, BvhBuildResult{});
    if (todo.size() == 1) return build_bvh(scene.meshes[todo[0]].triangles.positions, {}, config, trees[todo[0]]);
    uint32_t threads = config.threads != 0 ? config.threads : std::thread::hardware_concurrency();
    threads = std::clamp<uint32_t>(threads, 1u, static_cast<uint32_t>(std::max<size_t>(todo.size(), 1)));
    std::vector<std::string> errors(n);
    std::atomic<size_t> next{0};
    auto work = [&] {
        BvhBuildConfig one = config;
        one.threads = 1; // meshes in parallel, each on one thread
        for (size_t j = next++; j < todo.size(); j = next++) {
            const size_t i = todo[j];
            const Status s = build_bvh(scene.meshes[i].triangles.positions, {}, one, trees[i]);
            if (!s.ok()) errors[i] = s.message();
        }
    };
    std::vector<std::thread> pool;
    for (uint32_t t = 1; t < threads; ++t) pool.emplace_back(work);
    work();
    for (std::thread& t : pool) t.join();
    for (size_t i = 0; i < n; ++i)
        if (!errors[i].empty()) return Status::error(scene.meshes[i].name + ": " + errors[i]);
    return Status::success();
}

void append_blas_triangles(SceneIR& scene, const std::vector<BvhBuildResult>& trees, bool uses_uv1,
                           std::vector<format::Blas>& blas, std::vector<uint8_t>& first_copy) {
    bool tangents = !scene.triangle_tangents.empty(), colors = !scene.triangle_colors.empty();
    for (const MeshIR& m : scene.meshes) {
        tangents |= !m.triangles.tangents.empty();
        colors |= !m.triangles.colors.empty();
    }
    blas.assign(scene.meshes.size(), format::Blas{});
    first_copy.clear();
    size_t total = scene.triangle_positions.size(); // one reserve for all the meshes' rows
    for (const BvhBuildResult& tree : trees) total += tree.triangle_order.size();
    scene.triangle_positions.reserve(total);
    scene.triangle_attributes.reserve(total);
    for (size_t k = 0; k < scene.meshes.size(); ++k) {
        TriangleArrays& mesh = scene.meshes[k].triangles;
        const std::vector<uint32_t>& order = trees[k].triangle_order;
        const size_t mesh_triangles = mesh.positions.size();
        std::vector<uint8_t> seen(mesh_triangles, 0);
        for (uint32_t t : order) {
            first_copy.push_back(seen[t] == 0 ? 1 : 0);
            seen[t] = 1;
        }
        const size_t world = scene.triangle_positions.size();
        format::Blas& b = blas[k];
        b.first_triangle = static_cast<uint32_t>(world);
        b.triangle_count = static_cast<uint32_t>(order.size());
        b.depth = trees[k].info.depth;
        const format::BvhNode& root = trees[k].nodes[0];
        for (int a = 0; a < 3; ++a) {
            b.bounds_min[a] = root.bounds_min[a];
            b.bounds_max[a] = root.bounds_max[a];
        }
        append_parallel(scene.triangle_tangents, world, mesh.tangents, order, tangents, format::TriangleTangents{});
        append_parallel(scene.triangle_colors, world, mesh.colors, order, colors, white());
        append_parallel(scene.triangle_uv1, world, mesh.uv1, order, uses_uv1, format::TriangleUvSet1{});
        append_gathered(scene.triangle_positions, mesh.positions, order);
        append_gathered(scene.triangle_attributes, mesh.attributes, order);
        mesh = TriangleArrays{};
    }
}

std::vector<format::BvhNode> combine_bvh_nodes(const BvhBuildResult& world, const std::vector<BvhBuildResult>& trees,
                                               std::vector<format::Blas>& blas) {
    std::vector<format::BvhNode> out = world.nodes;
    for (size_t k = 0; k < trees.size(); ++k) {
        const uint32_t base = static_cast<uint32_t>(out.size()); // even: every tree has an even node count
        blas[k].node_root = base;
        blas[k].node_count = static_cast<uint32_t>(trees[k].nodes.size());
        for (size_t i = 0; i < trees[k].nodes.size(); ++i) {
            format::BvhNode n = trees[k].nodes[i];
            if (i != 1) n.first += n.count == 0 ? base : blas[k].first_triangle; // node 1 stays the padding
            out.push_back(n);
        }
    }
    return out;
}

TreeLayouts tree_layouts(const BvhBuildResult& tree, const WideBvhConfig& config, bool wide) {
    TreeLayouts out;
    out.trace = build_trace_nodes(tree.nodes);
    if (wide) {
        const Status s = build_wide_bvh(tree.nodes, config, out.wide);
        if (!s.ok()) {
            out.wide = WideBvhResult{};
            out.wide_error = s.message();
        }
    }
    return out;
}

std::vector<format::TraceNode> combine_trace_nodes(std::span<const TreeLayouts> layouts, std::vector<format::Blas>& blas) {
    std::vector<format::TraceNode> out = layouts[0].trace;
    for (size_t k = 0; k < blas.size(); ++k) {
        const uint32_t base = static_cast<uint32_t>(out.size());
        std::vector<format::TraceNode> local = layouts[k + 1].trace;
        blas[k].trace_root = base;
        blas[k].trace_node_count = static_cast<uint32_t>(local.size());
        for (format::TraceNode& n : local) {
            for (int s = 0; s < 2; ++s) {
                if ((n.child[s] & format::kTraceLeafBit) == 0) n.child[s] += base;
                else if (n.count[s] != 0) n.child[s] += blas[k].first_triangle;
            }
        }
        out.insert(out.end(), local.begin(), local.end());
    }
    return out;
}

Status combine_wide_nodes(std::span<const TreeLayouts> layouts, std::vector<format::Blas>& blas, WideBvhResult& out) {
    for (format::Blas& b : blas) {
        b.wide_root = format::kNone;
        b.wide_node_count = 0;
    }
    for (const TreeLayouts& l : layouts)
        if (!l.wide_error.empty()) return Status::error(l.wide_error);
    out = layouts[0].wide;
    std::vector<uint32_t> roots;
    for (size_t k = 0; k < blas.size(); ++k) {
        WideBvhResult local = layouts[k + 1].wide;
        const uint32_t base = static_cast<uint32_t>(out.nodes.size());
        roots.push_back(base);
        for (format::WideBvhNode& n : local.nodes) {
            if (n.imask != 0) n.child_base += base;
            bool has_leaf = false;
            for (uint32_t s = 0; s < format::kWideBvhWidth; ++s) has_leaf |= n.meta[s] != 0 && (n.imask >> s & 1u) == 0;
            if (has_leaf) n.primitive_base += blas[k].first_triangle;
        }
        out.nodes.insert(out.nodes.end(), local.nodes.begin(), local.nodes.end());
        out.wrapper_nodes += local.wrapper_nodes;
        out.leaves += local.leaves;
        out.depth = std::max(out.depth, local.depth);
    }
    for (size_t k = 0; k < blas.size(); ++k) {
        blas[k].wide_root = roots[k];
        blas[k].wide_node_count =
            static_cast<uint32_t>((k + 1 < roots.size() ? roots[k + 1] : out.nodes.size()) - roots[k]);
    }
    return Status::success();
}

float instance_triangle_area(const format::Instance& instance, const format::TrianglePositions& t) {
    float p[3][3];
    transform_point(instance.world_from_object, t.p0, p[0]);
    transform_point(instance.world_from_object, t.p1, p[1]);
    transform_point(instance.world_from_object, t.p2, p[2]);
    float e1[3], e2[3];
    for (int k = 0; k < 3; ++k) {
        e1[k] = p[1][k] - p[0][k];
        e2[k] = p[2][k] - p[0][k];
    }
    const float c[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]};
    return 0.5f * std::sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]);
}

} // namespace kiln::compiler
