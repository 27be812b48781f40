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

Status validate_trace_bvh(const SectionViews& views, const std::string& name) {
    const auto* bytes = views.find(SectionKind::TraceBvhNodes);
    if (bytes == nullptr) return Status::success();
    const auto* strings = views.find(SectionKind::StringTable);
    const Checker c{name, strings != nullptr ? *strings : std::span<const uint8_t>{}};
    const auto nodes = typed<TraceNode>(bytes);
    const size_t triangles = typed<TrianglePositions>(views.find(SectionKind::TrianglePositions)).size();
    const size_t analytics = typed<AnalyticPrimitive>(views.find(SectionKind::AnalyticPrimitives)).size();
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
    std::vector<uint8_t> covered_tri(triangles, 0), covered_an(analytics, 0);
    std::vector<uint32_t> queue;
    queue.reserve(nodes.size());
    queue.push_back(0);
    seen[0] = 1;
    for (size_t q = 0; q < queue.size(); ++q) {
        const uint32_t i = queue[q];
        const TraceNode& n = nodes[i];
        const auto where = [&] { return std::string("TraceBvhNodes[" + std::to_string(i) + "]"); };
        for (int s = 0; s < 2; ++s) {
            const auto slot = [&] { return std::string(where() + ".child[" + std::to_string(s) + "]"); };
            const bool leaf = (n.child[s] & kTraceLeafBit) != 0;
            const uint32_t index = n.child[s] & kTraceIndexMask;
            if (leaf && n.count[s] == 0) { // an empty child: no ray may enter it
                if (!empty_box(n.child_min[s], n.child_max[s])) return c.fail(slot(), "empty child without the empty box");
                continue;
            }
            if (!finite_all(n.child_min[s], 3) || !finite_all(n.child_max[s], 3)) return c.fail(slot(), "non-finite box");
            for (int k = 0; k < 3; ++k) {
                if (n.child_min[s][k] > n.child_max[s][k]) return c.fail(slot(), "inverted box");
            }
            if (!leaf) {
                if (n.count[s] != 0) return c.fail(slot(), "interior child with a primitive count");
                if (index <= i || index >= nodes.size()) {
                    return c.fail(slot(), "child index " + std::to_string(index) + " not after the node or out of range");
                }
                if (seen[index] != 0) return c.fail(slot(), "node " + std::to_string(index) + " reached twice");
                if (level[i] + 1u >= max_level) {
                    return c.fail(slot(), "deeper than the tree depth " + std::to_string(max_level) + " (BvhInfo)");
                }
                seen[index] = 1;
                level[index] = static_cast<uint8_t>(level[i] + 1u);
                queue.push_back(index);
                continue;
            }
            const bool analytic = (n.count[s] & kLeafAnalyticBit) != 0;
            const uint64_t count = n.count[s] & kLeafCountMask;
            const size_t limit = analytic ? analytics : triangles;
            if (uint64_t{index} + count > limit) {
                return c.fail(slot(), "leaf range [" + std::to_string(index) + ", " + std::to_string(index + count) +
                                        ") outside the " + std::to_string(limit) +
                                        (analytic ? " analytic primitives" : " triangles"));
            }
            std::vector<uint8_t>& covered = analytic ? covered_an : covered_tri;
            for (uint64_t p = index; p < index + count; ++p) {
                if (covered[p] != 0) return c.fail(slot(), "primitive " + std::to_string(p) + " in two leaves");
                covered[p] = 1;
            }
        }
    }
    if (queue.size() != nodes.size()) {
        return c.fail("TraceBvhNodes", std::to_string(nodes.size() - queue.size()) + " nodes unreachable from the root");
    }
    return check_all_covered(c, "TraceBvhNodes", covered_tri, covered_an);
}

} // namespace kiln::format
