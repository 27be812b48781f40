/// \file
/// Validation of the TraceBvhNodes section (format::TraceNode): child indices and leaf ranges in
/// bounds, a tree reaching every node exactly once from node 0 no deeper than BvhInfo::depth (the
/// runtime sizes its traversal stack by it), finite boxes, every primitive in exactly one leaf.

#include "format/validate_support.h"

#include <cmath>
#include <vector>

namespace kiln::format {

namespace {

bool empty_box(const float* lo, const float* hi) {
    for (int k = 0; k < 3; ++k) {
        if (!(std::isinf(lo[k]) && lo[k] > 0.0f && std::isinf(hi[k]) && hi[k] < 0.0f)) return false;
    }
    return true;
}

} // namespace

uint32_t trace_depth_limit(const SectionViews& views) {
    const auto info = typed<BvhInfo>(views.find(SectionKind::BvhInfo));
    if (info.size() == 1 && info[0].depth != 0 && info[0].depth <= kMaxBvhDepth) return info[0].depth;
    return kMaxBvhDepth;
}

namespace {

/// One child slot of trace node `node` of tree `tree`: an empty child, an interior child (queued
/// when it is inside the tree's range, after its parent, not reached before and within the depth
/// limit) or a leaf (marked in `leaves`).
Status check_trace_child(const Checker& c, const TraceNode& n, uint32_t node, int s, const TreeScope& tree,
                         uint32_t max_level, std::vector<uint8_t>& level, std::vector<uint8_t>& seen,
                         std::vector<uint32_t>& queue, LeafCoverage& leaves) {
    const auto slot = [&] {
        return "TraceBvhNodes[" + std::to_string(node) + "].child[" + std::to_string(s) + "]" +
               (tree.bottom_level ? " (" + tree.label + ")" : "");
    };
    const bool leaf = (n.child[s] & kTraceLeafBit) != 0;
    const uint32_t index = n.child[s] & kTraceIndexMask;
    if (leaf && n.count[s] == 0) { // an empty child: no ray may enter it
        if (!empty_box(n.child_min[s], n.child_max[s])) return c.fail(slot(), "empty child without the empty box");
        return Status::success();
    }
    if (!finite_all(n.child_min[s], 3) || !finite_all(n.child_max[s], 3)) return c.fail(slot(), "non-finite box");
    for (int k = 0; k < 3; ++k) {
        if (n.child_min[s][k] > n.child_max[s][k]) return c.fail(slot(), "inverted box");
    }
    if (!leaf) {
        if (n.count[s] != 0) return c.fail(slot(), "interior child with a primitive count");
        if (index <= node || index >= tree.node_end) {
            return c.fail(slot(), "child index " + std::to_string(index) + " not after the node or out of range");
        }
        if (seen[index] != 0) return c.fail(slot(), "node " + std::to_string(index) + " reached twice");
        if (level[node] + 1u >= max_level) {
            return c.fail(slot(), "deeper than the tree depth " + std::to_string(max_level) + " (BvhInfo)");
        }
        seen[index] = 1;
        level[index] = static_cast<uint8_t>(level[node] + 1u);
        queue.push_back(index);
        return Status::success();
    }
    LeafKind kind;
    if (!leaf_kind_of((n.count[s] & kLeafAnalyticBit) != 0, (n.count[s] & kLeafInstanceBit) != 0, kind)) {
        return c.fail(slot(), "leaf flagged both analytic and instance");
    }
    return leaves.mark(c, tree, slot, kind, index, n.count[s] & kLeafCountMask);
}

} // namespace

Status check_trace_trees(const Checker& c, const SectionViews& views, const TreeLayout& layout) {
    const auto* bytes = views.find(SectionKind::TraceBvhNodes);
    if (bytes == nullptr) return Status::success();
    const auto nodes = typed<TraceNode>(bytes);
    if (nodes.empty()) return c.fail("TraceBvhNodes", "empty");
    if (nodes.size() > kTraceIndexMask) return c.fail("TraceBvhNodes", "more than 2^31 - 1 nodes");
    const auto info = typed<BvhInfo>(views.find(SectionKind::BvhInfo));
    if (info.size() == 1 && info[0].depth > kMaxBvhDepth) {
        return c.fail("BvhInfo", "depth " + std::to_string(info[0].depth) + " above " + std::to_string(kMaxBvhDepth));
    }
    // A recorded depth of 0 is a single-leaf tree in a minor-4 file, or unknown (before minor 4);
    // both bound the trace tree's levels by kMaxBvhDepth here, since the runtime then assumes it.
    const uint32_t max_level = trace_depth_limit(views);
    std::vector<uint8_t> level(nodes.size(), 0), seen(nodes.size(), 0);
    LeafCoverage leaves("TraceBvhNodes", typed<TrianglePositions>(views.find(SectionKind::TrianglePositions)).size(),
                        typed<AnalyticPrimitive>(views.find(SectionKind::AnalyticPrimitives)).size(),
                        typed<Instance>(views.find(SectionKind::Instances)).size());
    std::vector<uint32_t> queue;
    queue.reserve(nodes.size());
    for (const TreeScope& tree : layout.trace) {
        const size_t first = queue.size();
        queue.push_back(tree.root);
        seen[tree.root] = 1;
        for (size_t q = first; q < queue.size(); ++q) {
            for (int s = 0; s < 2; ++s) {
                KILN_TRY(check_trace_child(c, nodes[queue[q]], queue[q], s, tree, max_level, level, seen, queue, leaves));
            }
        }
        const uint64_t size = tree.node_end - tree.root;
        if (queue.size() - first != size) {
            return c.fail(tree.bottom_level ? "TraceBvhNodes (" + tree.label + ")" : std::string("TraceBvhNodes"),
                          std::to_string(size - (queue.size() - first)) + " nodes unreachable from the root");
        }
    }
    return leaves.check_complete(c);
}

Status validate_trace_bvh(const SectionViews& views, const std::string& name) {
    if (views.find(SectionKind::TraceBvhNodes) == nullptr) return Status::success();
    const auto* strings = views.find(SectionKind::StringTable);
    const Checker c{name, strings != nullptr ? *strings : std::span<const uint8_t>{}};
    TreeLayout layout;
    KILN_TRY(plan_trees(c, views, layout));
    return check_trace_trees(c, views, layout);
}

} // namespace kiln::format
