#pragma once
/// \file
/// Collapses the emitted binary BVH (format::BvhNode[]) into the 8-wide compressed layout
/// (format::WideBvhNode[]) of Ylitie, Karras and Laine, "Efficient Incoherent Ray Traversal on GPUs
/// Through Compressed Wide BVHs", HPG 2017. The wide leaves are the binary leaves, primitive ranges
/// unchanged, so both trees index the same leaf-ordered primitive arrays. docs/bvh.md ("Wide BVH").

#include "format/kiln_format.h"
#include "format/status.h"

#include <cstdint>
#include <span>
#include <vector>

namespace kiln::compiler {

/// How binary nodes are grouped into wide nodes.
enum class WideCollapse : uint32_t {
    Sah = 0,    ///< the paper's dynamic program: minimum SAH cost over all collapses
    Greedy = 1, ///< open the largest-area interior child until 8 children (for comparison)
};

struct WideBvhConfig {
    WideCollapse collapse = WideCollapse::Sah;
    float traversal_cost = 1.0f;    ///< SAH constant per wide node visited
    float intersection_cost = 1.0f; ///< SAH constant per primitive tested
};

struct WideBvhResult {
    std::vector<format::WideBvhNode> nodes; ///< node 0 the root
    /// SAH cost of the collapse (wide nodes and leaves, relative to the root's area, before
    /// wrapper nodes), with the config's constants.
    float sah_cost = 0.0f;
    /// Single-leaf nodes added for leaf children that could not share their parent's primitive
    /// base (other primitive kind, or outside its 32-primitive window).
    uint32_t wrapper_nodes = 0;
    uint32_t leaves = 0; ///< leaf slots (= binary leaves)
    uint32_t depth = 0;  ///< interior levels below the root
};

/// Builds the wide tree over `binary` (node 0 the root, node 1 padding, children after their
/// parent, as build_bvh emits). Fails when a binary leaf holds more than
/// format::kWideMaxLeafPrimitives primitives or the wide tree would be deeper than kMaxBvhDepth.
Status build_wide_bvh(std::span<const format::BvhNode> binary, const WideBvhConfig& config, WideBvhResult& out);

/// The decoded box of slot `slot` of `node` (what traversal tests).
void wide_slot_box(const format::WideBvhNode& node, uint32_t slot, float lo[3], float hi[3]);

} // namespace kiln::compiler
