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

/// Which builder makes the tree (BvhInfo::builder records it; `kiln-compile --bvh`).
enum class BvhBuilder : uint32_t {
    Binned = 0, ///< binned SAH (the default: fast, within ~1 % of the sweep)
    Sweep = 1,  ///< full-sweep SAH over sorted centroids (the quality reference; slower)
    Sbvh = 2,   ///< spatial splits (Stich et al. 2009): duplicates triangle references
};

/// "binned", "sweep", "sbvh"; "unknown" otherwise.
const char* bvh_builder_name(uint32_t builder);

/// Builder parameters. The defaults were chosen by measurement on the shared meshes (docs/bvh.md).
struct BvhBuildConfig {
    BvhBuilder builder = BvhBuilder::Binned;
    /// SAH bins per axis (clamped to [2, 256]).
    uint32_t bin_count = 16;
    /// Hard cap on primitives per leaf (clamped to [1, 1024]); leaves may be smaller where the SAH
    /// says so.
    uint32_t max_leaf_size = 4;
    /// SAH constant C_t: cost of visiting one interior node (two child box tests).
    float traversal_cost = 1.0f;
    /// SAH constant C_i: cost of one primitive test (triangles and analytics alike).
    float intersection_cost = 1.0f;
    /// Worker threads; 0 = std::thread::hardware_concurrency(). The tree does not depend on it.
    uint32_t threads = 0;
    /// SBVH: spatial splits are tried only where the object split's children overlap by more
    /// than this fraction of the root's surface area (Stich et al.'s alpha).
    float sbvh_alpha = 1e-5f;
    /// SBVH: at most this many extra references per input primitive (0.5 = 50 % more).
    float sbvh_max_duplication = 0.5f;
};

/// What build_bvh produces.
struct BvhBuildResult {
    /// Traversal layout: node 0 the root, node 1 padding, sibling pairs at (2,3), (4,5), ... in
    /// depth-first order (see format::BvhNode and docs/bvh.md).
    std::vector<format::BvhNode> nodes;
    /// The i-th triangle in leaf order is input triangle triangle_order[i]. A permutation, except
    /// for SBVH trees, where a triangle may appear more than once (one copy per leaf).
    std::vector<uint32_t> triangle_order;
    /// The i-th analytic primitive in leaf order is input analytic analytic_order[i].
    std::vector<uint32_t> analytic_order;
    /// The i-th instance in leaf order is input instance instance_order[i] (world tree only).
    std::vector<uint32_t> instance_order;
    /// Build parameters actually used (after clamping), SAH cost and build time (conversion,
    /// build and emission; the cost metrics after it are not counted).
    format::BvhInfo info{};
};

/// Builds a BVH with config.builder over `triangles` and `analytics` (their world bounds): binned
/// SAH (Wald, "On fast Construction of SAH-based Bounding Volume Hierarchies", 2007), full-sweep
/// SAH, or SBVH (Stich, Friedrich and Dietrich, "Spatial Splits in Bounding Volume Hierarchies",
/// 2009). Triangles may be referenced by several leaves only with SBVH; analytic primitives are
/// never duplicated. Leaves never mix
/// triangles and analytic primitives and index the reordered arrays directly. Fails on an empty
/// scene, non-finite input or more than 2^31 - 1 primitives of one kind.
Status build_bvh(std::span<const format::TrianglePositions> triangles,
                 std::span<const format::AnalyticPrimitive> analytics, const BvhBuildConfig& config,
                 BvhBuildResult& out);

/// The world tree of an instanced scene: as above, with `instances` (their world bounds) as a third
/// kind of primitive, built like analytic ones (never split or duplicated). Their leaves carry
/// format::kLeafInstanceBit and index the instances in out.instance_order; leaves never mix kinds.
Status build_bvh(std::span<const format::TrianglePositions> triangles,
                 std::span<const format::AnalyticPrimitive> analytics, std::span<const format::Instance> instances,
                 const BvhBuildConfig& config, BvhBuildResult& out);

/// Fills out.info.epo_cost (and kBvhInfoHasEpo) from kiln::compute_bvh_epo over the input-order
/// `triangles` the tree was built from.
Status add_bvh_epo(std::span<const format::TrianglePositions> triangles, uint32_t threads, BvhBuildResult& out);

/// The SAH cost of the result is kiln::bvh_sah_cost (format/bvh_stats.h), shared with kiln-dump.

/// Number of edges on the longest root-to-leaf path of a node array (0 for a single leaf).
uint32_t bvh_depth(std::span<const format::BvhNode> nodes);

} // namespace kiln::compiler
