/// \file
/// Validation of the WideBvhNodes section (format::WideBvhNode): indices, leaf ranges and the tree
/// shape, so traversal can follow every link without bounds checks.

#include "format/validate_support.h"

#include <bit>
#include <vector>

namespace kiln::format {

namespace {

Status check_wide_node(const Checker& c, const WideBvhNode& n, size_t index, size_t node_count, size_t triangles,
                       size_t analytics) {
    const auto where = [&] { return std::string("WideBvhNodes[" + std::to_string(index) + "]"); };
    if (!finite_all(n.origin, 3)) return c.fail(where(), "non-finite origin");
    for (int k = 0; k < 3; ++k) {
        if (n.exponent[k] < -126) return c.fail(where(), "exponent below -126");
    }
    const size_t interior = static_cast<size_t>(std::popcount(static_cast<unsigned>(n.imask)));
    if (interior > 0 && (n.child_base == 0 || n.child_base >= node_count || node_count - n.child_base < interior)) {
        return c.fail(where(), "child index " + std::to_string(n.child_base) + " out of range");
    }
    const bool analytic = (n.primitive_base & kWideLeafAnalyticBit) != 0;
    const uint64_t base = n.primitive_base & kWidePrimitiveBaseMask;
    const size_t limit = analytic ? analytics : triangles;
    const uint8_t* lo[3] = {n.q_lo_x, n.q_lo_y, n.q_lo_z};
    const uint8_t* hi[3] = {n.q_hi_x, n.q_hi_y, n.q_hi_z};
    for (uint32_t i = 0; i < kWideBvhWidth; ++i) {
        const auto slot = [&] { return std::string(where() + ": slot " + std::to_string(i)); };
        const bool is_interior = (n.imask >> i & 1u) != 0;
        if (n.meta[i] == 0) {
            if (is_interior) return c.fail(slot(), "interior slot() with meta 0");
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

} // namespace

Status validate_wide_bvh(const SectionViews& views, const std::string& name) {
    const auto* bytes = views.find(SectionKind::WideBvhNodes);
    if (bytes == nullptr) return Status::success();
    const auto* strings = views.find(SectionKind::StringTable);
    const Checker c{name, strings != nullptr ? *strings : std::span<const uint8_t>{}};
    const auto nodes = typed<WideBvhNode>(bytes);
    const size_t triangles = typed<TrianglePositions>(views.find(SectionKind::TrianglePositions)).size();
    const size_t analytics = typed<AnalyticPrimitive>(views.find(SectionKind::AnalyticPrimitives)).size();
    if (nodes.empty()) return c.fail("WideBvhNodes", "empty");
    if (nodes.size() > 0x7fffffffu) return c.fail("WideBvhNodes", "more than 2^31 nodes");
    for (size_t i = 0; i < nodes.size(); ++i) {
        KILN_TRY(check_wide_node(c, nodes[i], i, nodes.size(), triangles, analytics));
    }
    // The graph: from node 0, every node reached exactly once, within kMaxBvhDepth levels; every
    // primitive in exactly one leaf.
    std::vector<uint8_t> depth(nodes.size(), 0);
    std::vector<uint8_t> seen(nodes.size(), 0);
    std::vector<uint8_t> covered_tri(triangles, 0), covered_an(analytics, 0);
    std::vector<uint32_t> queue;
    queue.reserve(nodes.size());
    queue.push_back(0);
    seen[0] = 1;
    for (size_t q = 0; q < queue.size(); ++q) {
        const uint32_t i = queue[q];
        const WideBvhNode& n = nodes[i];
        const auto where = [&] { return std::string("WideBvhNodes[" + std::to_string(i) + "]"); };
        const bool analytic = (n.primitive_base & kWideLeafAnalyticBit) != 0;
        const uint32_t base = n.primitive_base & kWidePrimitiveBaseMask;
        uint32_t rank = 0;
        for (uint32_t s = 0; s < kWideBvhWidth; ++s) {
            if (n.meta[s] == 0) continue;
            if ((n.imask >> s & 1u) != 0) {
                const uint32_t child = n.child_base + rank++;
                if (seen[child] != 0) return c.fail(where(), "node " + std::to_string(child) + " reached twice");
                if (depth[i] + 1u > kMaxBvhDepth) return c.fail(where(), "deeper than kMaxBvhDepth");
                seen[child] = 1;
                depth[child] = static_cast<uint8_t>(depth[i] + 1u);
                queue.push_back(child);
                continue;
            }
            std::vector<uint8_t>& covered = analytic ? covered_an : covered_tri;
            const uint32_t first = base + (n.meta[s] & 31u);
            for (uint32_t p = first; p < first + (n.meta[s] >> 5); ++p) {
                if (covered[p] != 0) return c.fail(where(), "primitive " + std::to_string(p) + " in two leaves");
                covered[p] = 1;
            }
        }
    }
    if (queue.size() != nodes.size()) return c.fail("WideBvhNodes", "unreachable nodes");
    return check_all_covered(c, "WideBvhNodes", covered_tri, covered_an);
}

} // namespace kiln::format
