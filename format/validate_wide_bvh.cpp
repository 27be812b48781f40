/// \file
/// Validation of the WideBvhNodes section (format::WideBvhNode): indices, leaf ranges and the shape of
/// the world tree and every Blas tree, so traversal can follow every link without bounds checks.

#include "format/validate_support.h"

#include <bit>
#include <vector>

namespace kiln::format {

namespace {

Status check_wide_node(const Checker& c, const WideBvhNode& n, size_t index, size_t node_count, size_t triangles,
                       size_t analytics, size_t instances) {
    const auto where = [&] { return std::string("WideBvhNodes[" + std::to_string(index) + "]"); };
    if (!finite_all(n.origin, 3)) return c.fail(where(), "non-finite origin");
    for (int k = 0; k < 3; ++k) {
        if (n.exponent[k] < -126) return c.fail(where(), "exponent below -126");
    }
    const size_t interior = static_cast<size_t>(std::popcount(static_cast<unsigned>(n.imask)));
    if (interior > 0 && (n.child_base == 0 || n.child_base >= node_count || node_count - n.child_base < interior)) {
        return c.fail(where(), "child index " + std::to_string(n.child_base) + " out of range");
    }
    LeafKind kind;
    if (!leaf_kind_of((n.primitive_base & kWideLeafAnalyticBit) != 0, (n.primitive_base & kWideLeafInstanceBit) != 0,
                      kind)) {
        return c.fail(where(), "primitive_base flagged both analytic and instance");
    }
    const uint64_t base = n.primitive_base & kWidePrimitiveBaseMask;
    const size_t limit = kind == LeafKind::Analytic ? analytics : kind == LeafKind::Instance ? instances : triangles;
    const uint8_t* lo[3] = {n.q_lo_x, n.q_lo_y, n.q_lo_z};
    const uint8_t* hi[3] = {n.q_hi_x, n.q_hi_y, n.q_hi_z};
    for (uint32_t i = 0; i < kWideBvhWidth; ++i) {
        const auto slot = [&] { return std::string(where() + ": slot " + std::to_string(i)); };
        const bool is_interior = (n.imask >> i & 1u) != 0;
        if (n.meta[i] == 0) {
            if (is_interior) return c.fail(slot(), "interior slot with meta 0");
            continue;
        }
        for (int k = 0; k < 3; ++k) {
            if (lo[k][i] > hi[k][i]) return c.fail(slot(), "inverted box");
        }
        if (is_interior) continue;
        const uint32_t count = n.meta[i] >> 5;
        const uint32_t offset = n.meta[i] & 31u;
        if (count == 0 || offset + count > kWidePrimitiveWindow) return c.fail(slot(), "bad leaf meta");
        if (base + offset + count > limit) {
            return c.fail(slot(), "primitive range [" + std::to_string(base + offset) + ", " +
                                    std::to_string(base + offset + count) + ") out of range");
        }
    }
    return Status::success();
}

/// Tree `tree` of WideBvhNodes from its root: interior children inside its node range, reached
/// once (`seen`, shared by the trees), within kMaxBvhDepth levels; leaves marked in `leaves`.
Status check_wide_tree(const Checker& c, std::span<const WideBvhNode> nodes, const TreeScope& tree,
                       std::vector<uint8_t>& depth, std::vector<uint8_t>& seen, LeafCoverage& leaves) {
    const std::string suffix = tree.bottom_level ? " (" + tree.label + ")" : "";
    std::vector<uint32_t> queue{tree.root};
    seen[tree.root] = 1;
    for (size_t q = 0; q < queue.size(); ++q) {
        const uint32_t i = queue[q];
        const WideBvhNode& n = nodes[i];
        const auto where = [&] { return "WideBvhNodes[" + std::to_string(i) + "]" + suffix; };
        const LeafKind kind = (n.primitive_base & kWideLeafAnalyticBit) != 0   ? LeafKind::Analytic
                              : (n.primitive_base & kWideLeafInstanceBit) != 0 ? LeafKind::Instance
                                                                               : LeafKind::Triangle;
        const uint32_t base = n.primitive_base & kWidePrimitiveBaseMask;
        uint32_t rank = 0;
        for (uint32_t s = 0; s < kWideBvhWidth; ++s) {
            if (n.meta[s] == 0) continue;
            if ((n.imask >> s & 1u) != 0) {
                const uint64_t child = uint64_t{n.child_base} + rank++;
                if (child <= tree.root || child >= tree.node_end) {
                    return c.fail(where(), "child " + std::to_string(child) + " outside the tree's nodes [" +
                                               std::to_string(tree.root) + ", " + std::to_string(tree.node_end) + ")");
                }
                if (seen[child] != 0) return c.fail(where(), "node " + std::to_string(child) + " reached twice");
                if (depth[i] + 1u > kMaxBvhDepth) return c.fail(where(), "deeper than kMaxBvhDepth");
                seen[child] = 1;
                depth[child] = static_cast<uint8_t>(depth[i] + 1u);
                queue.push_back(static_cast<uint32_t>(child));
                continue;
            }
            const auto slot = [&] { return where() + ": slot " + std::to_string(s); };
            KILN_TRY(leaves.mark(c, tree, slot, kind, base + (n.meta[s] & 31u), n.meta[s] >> 5));
        }
    }
    if (queue.size() != tree.node_end - tree.root) return c.fail("WideBvhNodes" + suffix, "unreachable nodes");
    return Status::success();
}

} // namespace

Status check_wide_trees(const Checker& c, const SectionViews& views, const TreeLayout& layout) {
    const auto* bytes = views.find(SectionKind::WideBvhNodes);
    if (bytes == nullptr) return Status::success();
    const auto nodes = typed<WideBvhNode>(bytes);
    const size_t triangles = typed<TrianglePositions>(views.find(SectionKind::TrianglePositions)).size();
    const size_t analytics = typed<AnalyticPrimitive>(views.find(SectionKind::AnalyticPrimitives)).size();
    const size_t instances = typed<Instance>(views.find(SectionKind::Instances)).size();
    if (nodes.empty()) return c.fail("WideBvhNodes", "empty");
    if (nodes.size() > 0x7fffffffu) return c.fail("WideBvhNodes", "more than 2^31 nodes");
    for (size_t i = 0; i < nodes.size(); ++i) {
        KILN_TRY(check_wide_node(c, nodes[i], i, nodes.size(), triangles, analytics, instances));
    }
    // The graph: from each tree's root, every node reached exactly once, within kMaxBvhDepth
    // levels; every primitive in exactly one leaf.
    std::vector<uint8_t> depth(nodes.size(), 0), seen(nodes.size(), 0);
    LeafCoverage leaves("WideBvhNodes", triangles, analytics, instances);
    for (const TreeScope& tree : layout.wide) KILN_TRY(check_wide_tree(c, nodes, tree, depth, seen, leaves));
    return leaves.check_complete(c);
}

Status validate_wide_bvh(const SectionViews& views, const std::string& name) {
    if (views.find(SectionKind::WideBvhNodes) == nullptr) return Status::success();
    const auto* strings = views.find(SectionKind::StringTable);
    const Checker c{name, strings != nullptr ? *strings : std::span<const uint8_t>{}};
    TreeLayout layout;
    KILN_TRY(plan_trees(c, views, layout));
    return check_wide_trees(c, views, layout);
}

} // namespace kiln::format
