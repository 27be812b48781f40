#pragma once
/// \file
/// The binned-SAH BVH builder: world-space triangles and analytic primitives in, the traversal
/// layout (format::BvhNode[]) and the leaf order of both primitive arrays out. docs/bvh.md
/// describes the algorithm, the constants and the node order.

#include "format/kiln_format.h"
#include "format/status.h"

#include <cstdint>
#include <span>
#include <vector>

namespace kiln::compiler {

/// Builder parameters. The defaults were chosen by measurement on the shared meshes (docs/bvh.md).
struct BvhBuildConfig {
    /// SAH bins per axis (clamped to [2, 256]).
    uint32_t bin_count = 16;
    /// Hard cap on primitives per leaf (clamped to [1, 1024]); leaves may be smaller where the SAH
    /// says so.
    uint32_t max_leaf_size = 4;
    /// SAH constant C_t: cost of visiting one interior node (two child box tests).
    float traversal_cost = 1.0f;
    /// SAH constant C_i: cost of one primitive test (triangles and analytics alike).
    float intersection_cost = 1.0f;
    /// Worker threads; 0 = std::thread::hardware_concurrency().
    uint32_t threads = 0;
};

/// What build_bvh produces.
struct BvhBuildResult {
    /// Traversal layout: node 0 the root, node 1 padding, sibling pairs at (2,3), (4,5), ... in
    /// depth-first order (see format::BvhNode and docs/bvh.md).
    std::vector<format::BvhNode> nodes;
    /// The i-th triangle in leaf order is input triangle triangle_order[i].
    std::vector<uint32_t> triangle_order;
    /// The i-th analytic primitive in leaf order is input analytic analytic_order[i].
    std::vector<uint32_t> analytic_order;
    /// Build parameters actually used (after clamping), SAH cost and build time.
    format::BvhInfo info{};
};

/// Builds a binned-SAH BVH (Wald, "On fast Construction of SAH-based Bounding Volume
/// Hierarchies", 2007) over `triangles` and `analytics` (their world bounds). Leaves never mix
/// triangles and analytic primitives and index the reordered arrays directly. Fails on an empty
/// scene, non-finite input or more than 2^31 - 1 primitives of one kind.
Status build_bvh(std::span<const format::TrianglePositions> triangles,
                 std::span<const format::AnalyticPrimitive> analytics, const BvhBuildConfig& config,
                 BvhBuildResult& out);

/// The SAH cost of the result is kiln::bvh_sah_cost (format/bvh_stats.h), shared with kiln-dump.

/// Number of edges on the longest root-to-leaf path of a node array (0 for a single leaf).
uint32_t bvh_depth(std::span<const format::BvhNode> nodes);

} // namespace kiln::compiler
