/// \file
/// Validation of TraceBvhNodes (format/validate_trace_bvh.cpp): the tiny scene's tree in the trace
/// layout is accepted; each bad link, range, box or depth is rejected naming the node and slot.

#include "tests/format/tiny_scene.h"

#include <gtest/gtest.h>

#include <limits>

namespace kiln::test {
namespace {

using format::kLeafAnalyticBit;
using format::kTraceLeafBit;
using format::TraceNode;

void set_child(TraceNode& n, int s, const format::BvhNode& b, uint32_t child, uint32_t count) {
    for (int k = 0; k < 3; ++k) {
        n.child_min[s][k] = b.bounds_min[k];
        n.child_max[s][k] = b.bounds_max[k];
    }
    n.child[s] = child;
    n.count[s] = count;
}

/// The tiny scene's 6-node tree in the trace layout: root (floor leaf, node 1), node 1 (sphere, box).
TinyScene tiny_with_trace() {
    TinyScene s = make_tiny_scene();
    s.info.depth = 2;
    TraceNode root{}, inner{};
    set_child(root, 0, s.nodes[2], kTraceLeafBit | 0u, 2u);
    set_child(root, 1, s.nodes[3], 1u, 0u);
    set_child(inner, 0, s.nodes[4], kTraceLeafBit | 0u, 1u | kLeafAnalyticBit);
    set_child(inner, 1, s.nodes[5], kTraceLeafBit | 1u, 1u | kLeafAnalyticBit);
    s.trace_nodes = {root, inner};
    return s;
}

void expect_rejected(const TinyScene& s, const std::string& needle) { KILN_EXPECT_REJECTED(to_bytes(s), needle); }

TEST(FormatTraceBvh, TheTinySceneInTheTraceLayoutIsValid) {
    const Status st = load(to_bytes(tiny_with_trace()));
    EXPECT_TRUE(st.ok()) << st.message();
}

TEST(FormatTraceBvh, RejectsBadChildIndices) {
    TinyScene s = tiny_with_trace();
    s.trace_nodes[0].child[1] = 2; // past the end
    expect_rejected(s, "TraceBvhNodes[0].child[1]: child index 2 not after the node or out of range");
    s = tiny_with_trace();
    s.trace_nodes[1].child[0] = 0; // back to the root: a cycle
    s.trace_nodes[1].count[0] = 0;
    expect_rejected(s, "TraceBvhNodes[1].child[0]: child index 0 not after the node");
    s = tiny_with_trace();
    s.trace_nodes[0].child[0] = 1; // both root children are node 1
    s.trace_nodes[0].count[0] = 0;
    expect_rejected(s, "reached twice");
}

TEST(FormatTraceBvh, RejectsBadLeaves) {
    TinyScene s = tiny_with_trace();
    s.trace_nodes[0].count[0] = 3; // triangles [0, 3) of 2
    expect_rejected(s, "TraceBvhNodes[0].child[0]: leaf range [0, 3) outside the 2 triangles");
    s = tiny_with_trace();
    s.trace_nodes[1].child[1] = kTraceLeafBit | 0u; // the sphere twice, the box in no leaf
    expect_rejected(s, "primitive 0 in more than one leaf");
    s = tiny_with_trace();
    s.trace_nodes[0].count[0] = 1; // triangle 1 in no leaf
    expect_rejected(s, "triangle 1 in no leaf");
    s = tiny_with_trace();
    s.trace_nodes[0].child[1] = 1u;
    s.trace_nodes[0].count[1] = 5; // interior with a count
    expect_rejected(s, "interior child with a primitive count");
}

TEST(FormatTraceBvh, RejectsBadBoxesAndEmptyChildrenWithABox) {
    TinyScene s = tiny_with_trace();
    s.trace_nodes[1].child_min[0][2] = std::numeric_limits<float>::quiet_NaN();
    expect_rejected(s, "TraceBvhNodes[1].child[0]: non-finite box");
    s = tiny_with_trace();
    s.trace_nodes[1].child_min[1][0] = 5.0f;
    expect_rejected(s, "inverted box");
    // An empty child (leaf of no primitives) must carry the empty box, so no ray enters it.
    s = tiny_with_trace();
    s.trace_nodes[0].count[0] = 0;
    expect_rejected(s, "empty child without the empty box");
}

TEST(FormatTraceBvh, RejectsUnreachableNodesAndTreesDeeperThanRecorded) {
    TinyScene s = tiny_with_trace();
    s.trace_nodes.push_back(s.trace_nodes[1]);
    expect_rejected(s, "1 nodes unreachable from the root");
    s = tiny_with_trace();
    s.info.depth = 1; // the sphere and box leaves are 2 levels down
    expect_rejected(s, "deeper than the tree depth 1 (BvhInfo)");
    s = tiny_with_trace();
    s.info.depth = format::kMaxBvhDepth + 1;
    expect_rejected(s, "BvhInfo: depth 65 above 64");
}

} // namespace
} // namespace kiln::test
