#include "compiler/bvh_builder.h"

#include "compiler/bvh_binned_sah.h"
#include "format/bvh_stats.h"
#include "compiler/bvh_build_types.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>
#include <thread>
#include <utility>
#include <vector>

namespace kiln::compiler {
namespace {

using format::BvhNode;
using format::kLeafAnalyticBit;
using format::kMaxBvhDepth;

using bvh::BuildNode;
using bvh::PrimRef;

/// Emits the traversal layout depth-first: a pair is allocated, then the left child's subtree is
/// emitted, then the right's. Leaves are met in PrimRef order, which becomes the leaf order.
struct Emitter {
    const BuildNode* build;
    const std::vector<PrimRef>& refs;
    BvhBuildResult& out;

    void emit(uint32_t from, uint32_t to) {
        const BuildNode& b = build[from];
        BvhNode node{};
        for (int k = 0; k < 3; ++k) {
            node.bounds_min[k] = b.lo[k];
            node.bounds_max[k] = b.hi[k];
        }
        if (b.count != 0) {
            const bool analytic = (b.count & kLeafAnalyticBit) != 0;
            std::vector<uint32_t>& order = analytic ? out.analytic_order : out.triangle_order;
            node.first = static_cast<uint32_t>(order.size());
            node.count = b.count;
            const uint32_t n = b.count & format::kLeafCountMask;
            for (uint32_t i = b.first; i < b.first + n; ++i) order.push_back(refs[i].id());
            out.nodes[to] = node;
            return;
        }
        const uint32_t pair = static_cast<uint32_t>(out.nodes.size());
        out.nodes.resize(out.nodes.size() + 2);
        node.first = pair;
        node.count = 0;
        out.nodes[to] = node;
        emit(b.first, pair);
        emit(b.first + 1, pair + 1);
    }
};

bool finite3(const float* p) { return std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2]); }

} // namespace

Status build_bvh(std::span<const format::TrianglePositions> triangles,
                 std::span<const format::AnalyticPrimitive> analytics, const BvhBuildConfig& config,
                 BvhBuildResult& out) {
    const auto start = std::chrono::steady_clock::now();
    out = BvhBuildResult{};
    if (triangles.empty() && analytics.empty()) return Status::error("BVH build: the scene has no primitives");
    constexpr size_t kMaxPrims = format::kLeafCountMask;
    if (triangles.size() + analytics.size() > kMaxPrims) {
        return Status::error("BVH build: more than " + std::to_string(kMaxPrims) + " primitives");
    }
    const uint32_t bins = std::clamp<uint32_t>(config.bin_count, 2, bvh::kMaxBins);
    const uint32_t leaf_size = std::clamp<uint32_t>(config.max_leaf_size, 1, 1024);
    if (!(config.traversal_cost >= 0.0f) || !(config.intersection_cost > 0.0f) ||
        !std::isfinite(config.traversal_cost) || !std::isfinite(config.intersection_cost)) {
        return Status::error("BVH build: SAH costs must be finite, C_t >= 0 and C_i > 0");
    }

    std::vector<PrimRef> refs(triangles.size() + analytics.size());
    for (size_t i = 0; i < triangles.size(); ++i) {
        const format::TrianglePositions& t = triangles[i];
        if (!finite3(t.p0) || !finite3(t.p1) || !finite3(t.p2)) {
            return Status::error("BVH build: triangle " + std::to_string(i) + " has a non-finite vertex");
        }
        float lo[3], hi[3];
        for (int k = 0; k < 3; ++k) {
            lo[k] = std::min({t.p0[k], t.p1[k], t.p2[k]});
            hi[k] = std::max({t.p0[k], t.p1[k], t.p2[k]});
        }
        refs[i] = PrimRef::make(lo, hi, static_cast<uint32_t>(i), false);
    }
    for (size_t i = 0; i < analytics.size(); ++i) {
        const format::AnalyticPrimitive& a = analytics[i];
        if (!finite3(a.bounds_min) || !finite3(a.bounds_max) || a.bounds_min[0] > a.bounds_max[0] ||
            a.bounds_min[1] > a.bounds_max[1] || a.bounds_min[2] > a.bounds_max[2]) {
            return Status::error("BVH build: analytic primitive " + std::to_string(i) +
                                 " has non-finite or inverted bounds");
        }
        refs[triangles.size() + i] = PrimRef::make(a.bounds_min, a.bounds_max, static_cast<uint32_t>(i), true);
    }

    uint32_t threads = config.threads != 0 ? config.threads : std::thread::hardware_concurrency();
    threads = std::max(threads, 1u);
    bvh::BinnedSahBuilder builder(refs, bins, leaf_size, config.traversal_cost, config.intersection_cost);
    builder.build(threads);

    out.nodes.reserve(builder.node_count());
    out.nodes.resize(2); // root and the zeroed padding node
    out.triangle_order.reserve(triangles.size());
    out.analytic_order.reserve(analytics.size());
    Emitter{builder.nodes(), refs, out}.emit(0, 0);

    format::BvhInfo& info = out.info;
    info.builder = 0;
    info.bin_count = bins;
    info.max_leaf_size = leaf_size;
    info.traversal_cost = config.traversal_cost;
    info.intersection_cost = config.intersection_cost;
    info.sah_cost = static_cast<float>(
        kiln::bvh_sah_cost(out.nodes, config.traversal_cost, config.intersection_cost));
    info.build_seconds =
        std::chrono::duration<float>(std::chrono::steady_clock::now() - start).count();
    return Status::success();
}

uint32_t bvh_depth(std::span<const format::BvhNode> nodes) {
    if (nodes.empty()) return 0;
    uint32_t deepest = 0;
    std::vector<std::pair<uint32_t, uint32_t>> stack{{0u, 0u}};
    size_t visited = 0;
    while (!stack.empty() && visited++ <= nodes.size()) {
        const auto [index, depth] = stack.back();
        stack.pop_back();
        deepest = std::max(deepest, depth);
        const BvhNode& n = nodes[index];
        if (n.count == 0 && size_t{n.first} + 1 < nodes.size()) {
            stack.push_back({n.first, depth + 1});
            stack.push_back({n.first + 1, depth + 1});
        }
    }
    return deepest;
}

} // namespace kiln::compiler
