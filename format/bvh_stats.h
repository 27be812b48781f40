#pragma once
/// \file
/// Statistics of a finished BVH node array (format::BvhNode, the traversal layout): node, interior
/// and leaf counts, depth, leaf-size histogram and the surface area heuristic cost. One
/// implementation for kiln-dump, the tests and the compiler's BvhInfo.
///
/// The SAH cost follows Goldsmith and Salmon, "Automatic Creation of Object Hierarchies for Ray
/// Tracing" (1987) and MacDonald and Booth, "Heuristics for Ray Tracing Using Space Subdivision"
/// (1990): C_t per interior node plus C_i per primitive of each leaf, each weighted by the node's
/// surface area relative to the root's (weight 1 for every node when the root has zero area).

#include "format/kiln_format.h"
#include "format/status.h"

#include <cstdint>
#include <span>
#include <vector>

namespace kiln {

/// Leaves of kLeafHistogramBins - 1 or more primitives share the last histogram bin.
inline constexpr uint32_t kLeafHistogramBins = 33;

/// What compute_bvh_stats measures. Only nodes reachable from the root count; the padding node
/// after the root and anything unreachable are left out (in a two-level file, the other trees).
struct BvhStats {
    uint64_t node_array_size = 0;   ///< elements of the node array, padding included
    uint64_t reachable_nodes = 0;   ///< interior + leaves
    uint64_t interior_nodes = 0;
    uint64_t leaf_nodes = 0;
    uint64_t triangle_leaves = 0;   ///< leaves over TrianglePositions
    uint64_t analytic_leaves = 0;   ///< leaves over AnalyticPrimitives (kLeafAnalyticBit)
    uint64_t triangle_refs = 0;     ///< triangles referenced by leaves
    uint64_t analytic_refs = 0;     ///< analytic primitives referenced by leaves
    uint64_t instance_leaves = 0;   ///< world-tree leaves over Instances (kLeafInstanceBit, format 1.5)
    uint64_t instance_refs = 0;     ///< instances referenced by leaves
    uint32_t max_depth = 0;         ///< edges on the longest root-to-leaf path (0: root is a leaf)
    double mean_leaf_depth = 0.0;   ///< mean depth over leaves, every leaf weighted 1
    /// Mean depth over primitives: each leaf weighted by its primitive count (the depth a random
    /// primitive sits at).
    double mean_primitive_depth = 0.0;
    uint32_t max_leaf_size = 0;     ///< primitives in the largest leaf
    double mean_leaf_size = 0.0;    ///< primitives per leaf
    /// leaf_size_histogram[k]: leaves holding k primitives (k < kLeafHistogramBins - 1); the last
    /// bin counts leaves of kLeafHistogramBins - 1 or more. Bin 0 stays 0 in a valid tree.
    std::vector<uint64_t> leaf_size_histogram = std::vector<uint64_t>(kLeafHistogramBins, 0);
    double root_surface_area = 0.0;
    float traversal_cost = 0.0f;    ///< C_t used for sah_cost
    float intersection_cost = 0.0f; ///< C_i used for sah_cost
    /// SAH cost relative to the root area (see the file comment); the expected cost of a ray that
    /// hits the root box, in units of the constants.
    double sah_cost = 0.0;
    /// depth_histogram[d]: leaves at depth d (d <= kMaxBvhDepth). Sums to leaf_nodes.
    std::vector<uint64_t> depth_histogram = std::vector<uint64_t>(format::kMaxBvhDepth + 1, 0);
    /// level_nodes[d]: nodes (interior and leaf) at depth d. Sums to reachable_nodes.
    std::vector<uint64_t> level_nodes = std::vector<uint64_t>(format::kMaxBvhDepth + 1, 0);
    /// level_area[d]: summed surface area of the nodes at depth d over the root's (level 0 is 1;
    /// the share of level d is level_area[d] / total_area).
    std::vector<double> level_area = std::vector<double>(format::kMaxBvhDepth + 1, 0.0);
    double total_area = 0.0; ///< sum of level_area
    /// Interior node visits over primitive tests in the SAH (sum of interior A / root A); the SAH
    /// cost is traversal_cost * this + intersection_cost * sah_leaf_term.
    double sah_interior_term = 0.0;
    double sah_leaf_term = 0.0; ///< sum over leaves of count * A / root A
};

/// End-Point Overlap (Aila, Karras and Laine, "On Quality Metrics of Bounding Volume
/// Hierarchies", HPG 2013): the expected cost a ray pays for nodes whose boxes it enters at a
/// surface point that is not in their subtree,
///
///     EPO = sum over nodes n of C(n) * A((S \ Q(n)) ∩ box(n)) / A(S)
///
/// with S every triangle's surface, Q(n) the triangles referenced under n, A surface area and
/// C(n) = C_t for interior nodes, C_i * count for leaves (Kiln's SAH leaf cost). Analytic
/// primitives are not surfaces here (their leaves still count as nodes containing nothing).
struct BvhEpo {
    double epo_cost = 0.0;
    double interior_term = 0.0;   ///< the C_t part divided by C_t
    double leaf_term = 0.0;       ///< the C_i part divided by C_i
    double scene_area = 0.0;      ///< A(S), each real triangle once
    uint64_t unique_triangles = 0;
};

/// Computes EPO of a tree whose i-th leaf-order triangle is triangles[leaf_triangle[i]] (empty
/// leaf_triangle: triangles is in leaf order). Analytic and instance leaves contain no surface of S.
/// Only the tree at node 0 is walked: for a two-level file pass the world triangles alone (the
/// Blas triangles are in object space). Entries of leaf_triangle that are equal are copies
/// of one real triangle (SBVH). Work is split into fixed chunks on `threads` threads and summed in
/// chunk order, so the result does not depend on the thread count. O(sum over triangles of the
/// nodes overlapping their bounds).
Status compute_bvh_epo(std::span<const format::BvhNode> nodes,
                       std::span<const format::TrianglePositions> triangles,
                       std::span<const uint32_t> leaf_triangle, float traversal_cost, float intersection_cost,
                       uint32_t threads, BvhEpo& out);

/// leaf_triangle for compute_bvh_epo from leaf-ordered positions alone: each copy maps to the
/// first of the copies with bit-identical vertices. For files, where the compiler's order is gone.
std::vector<uint32_t> triangle_ids_by_position(std::span<const format::TrianglePositions> triangles);

/// Surface area of an axis-aligned box given by min/max corners (0 for inverted or flat boxes'
/// missing faces; never negative).
double box_surface_area(const float bounds_min[3], const float bounds_max[3]);

/// Walks `nodes` from the root and fills `out`. Safe on any input: child and leaf indices are
/// bounds-checked and the walk stops below format::kMaxBvhDepth; an out-of-range child, a node
/// reached twice or too deep a tree returns an error (validated files never do).
Status compute_bvh_stats(std::span<const format::BvhNode> nodes, float traversal_cost,
                         float intersection_cost, BvhStats& out);

/// The same for the tree rooted at `root` (even; its padding node is root + 1): in a two-level
/// file (format 1.5) the world tree is at 0 and each Blas's at Blas::node_root, indices absolute.
/// Instance leaves count as leaves of their instance count (the world tree's view of the scene).
Status compute_bvh_stats(std::span<const format::BvhNode> nodes, uint32_t root, float traversal_cost,
                         float intersection_cost, BvhStats& out);

/// Just the SAH cost (compute_bvh_stats(...).sah_cost), 0 on a malformed tree. The compiler
/// stores this value in BvhInfo.
double bvh_sah_cost(std::span<const format::BvhNode> nodes, float traversal_cost,
                    float intersection_cost);

} // namespace kiln
