/// Content validation: files built with KilnWriter from hand-made arrays holding one bad value
/// each (the checksums match, so only the content checks can catch them).

#include "tests/format/tiny_scene.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace kiln::test {
namespace {

using format::kLeafAnalyticBit;

/// Writes `s` and expects the reader to reject it with `needle` in the message.
void expect_rejected(const TinyScene& s, const std::string& needle) {
    KILN_EXPECT_REJECTED(to_bytes(s), needle);
}

TEST(FormatContents, RejectsOutOfRangeChildIndex) {
    TinyScene s = make_tiny_scene();
    s.nodes[3].first = 6; // children 6 and 7 of a 6-node array
    expect_rejected(s, "BvhNodes[3]: child index 6 out of range");
    s.nodes[3].first = 0xfffffffeu;
    expect_rejected(s, "out of range");
}

TEST(FormatContents, RejectsOddChildIndex) {
    TinyScene s = make_tiny_scene();
    s.nodes.push_back(node(0, 0, 0, 1, 1, 1, 0, 0)); // 7 nodes, so 3 + 1 is in range
    s.nodes[0].first = 3;
    expect_rejected(s, "odd");
}

TEST(FormatContents, RejectsPaddingOrRootAsChild) {
    TinyScene s = make_tiny_scene();
    s.nodes[3].first = 0;
    expect_rejected(s, "BvhNodes[3]");
}

TEST(FormatContents, RejectsCycle) {
    TinyScene s = make_tiny_scene();
    s.nodes[5] = node(-1.5f, 0.5f, -0.5f, 1.5f, 1.5f, 0.5f, 2, 0); // 5 -> (2, 3): back to an ancestor
    expect_rejected(s, "reached twice");
}

TEST(FormatContents, RejectsSharedChildren) {
    TinyScene s = make_tiny_scene();
    // 2 and 3 both interior over the pair (4, 5); the floor leaf is dropped.
    s.nodes[2] = node(-1.5f, 0.5f, -0.5f, 1.5f, 1.5f, 0.5f, 4, 0);
    expect_rejected(s, "reached twice");
}

TEST(FormatContents, RejectsUnreachableNodes) {
    TinyScene s = make_tiny_scene();
    s.nodes.push_back(node(0, 0, 0, 1, 1, 1, 0, 1));
    s.nodes.push_back(node(0, 0, 0, 1, 1, 1, 1, 1));
    expect_rejected(s, "unreachable");
}

TEST(FormatContents, RejectsLeafRangeOutsideThePrimitives) {
    TinyScene s = make_tiny_scene();
    s.nodes[2].first = 1; // triangles [1, 3) of 2
    expect_rejected(s, "leaf range [1, 3) outside the 2 triangles");
    s = make_tiny_scene();
    s.nodes[5].first = 2; // analytic [2, 3) of 2
    expect_rejected(s, "analytic primitives");
    s = make_tiny_scene();
    s.nodes[5].count = kLeafAnalyticBit; // a leaf flagged analytic with no primitives
    expect_rejected(s, "leaf range");
}

TEST(FormatContents, RejectsAPrimitiveInTwoLeaves) {
    TinyScene s = make_tiny_scene();
    s.nodes[5].first = 0; // the sphere twice, the box never
    expect_rejected(s, "primitive 0 in more than one leaf");
}

TEST(FormatContents, RejectsAPrimitiveInNoLeaf) {
    TinyScene s = make_tiny_scene();
    s.nodes[2].count = 1; // triangle 1 in no leaf
    expect_rejected(s, "BvhNodes: triangle 1 in no leaf");
}

TEST(FormatContents, RejectsAnAnalyticPrimitiveInNoLeaf) {
    TinyScene s = make_tiny_scene();
    // Node 3 becomes a leaf over the sphere alone; 4 and 5 unreachable, so drop them.
    s.nodes[3] = s.nodes[4];
    s.nodes.resize(4);
    expect_rejected(s, "BvhNodes: analytic primitive 1 in no leaf");
}

/// A caterpillar tree: every interior node has a one-triangle leaf and an interior (or, at the
/// bottom, a leaf) child. `depth` edges from the root to the deepest leaves.
TinyScene make_chain(uint32_t depth) {
    TinyScene s = make_tiny_scene();
    s.analytics.clear();
    s.lights.clear();
    s.tri_positions.assign(depth + 1, s.tri_positions[0]);
    s.tri_attributes.assign(depth + 1, s.tri_attributes[0]);
    s.nodes.assign(2 + 2 * depth, node(-2, 0, -2, 2, 1.5f, 2, 0, 0));
    uint32_t interior = 0;
    for (uint32_t level = 0; level < depth; ++level) {
        const uint32_t pair = 2 + 2 * level;
        s.nodes[interior].first = pair;
        s.nodes[interior].count = 0;
        s.nodes[pair].first = level; // leaf: triangle `level`
        s.nodes[pair].count = 1;
        interior = pair + 1;
    }
    s.nodes[interior].first = depth; // the deepest leaf
    s.nodes[interior].count = 1;
    return s;
}

TEST(FormatContents, AcceptsTheDeepestAllowedTree) {
    const Status st = load(to_bytes(make_chain(format::kMaxBvhDepth)));
    EXPECT_TRUE(st.ok()) << st.message();
}

TEST(FormatContents, RejectsTooDeepATree) {
    expect_rejected(make_chain(format::kMaxBvhDepth + 1), "deeper than");
}

TEST(FormatContents, RejectsOutOfRangeMaterialIndices) {
    TinyScene s = make_tiny_scene();
    s.analytics[1].material = 3;
    expect_rejected(s, "AnalyticPrimitives[1]: material index 3 out of range");
    s = make_tiny_scene();
    s.tri_attributes[1].material = 77;
    expect_rejected(s, "TriangleAttributes[1]: material index 77");
    s = make_tiny_scene();
    s.objects[0].material = 3;
    expect_rejected(s, "Objects[0]: material index");
}

TEST(FormatContents, RejectsOutOfRangeObjectIndex) {
    TinyScene s = make_tiny_scene();
    s.analytics[0].object = 3;
    expect_rejected(s, "AnalyticPrimitives[0]: object index");
}

TEST(FormatContents, RejectsOutOfRangeLightIndex) {
    TinyScene s = make_tiny_scene();
    s.lights[0].index = 2;
    expect_rejected(s, "Lights[0]");
    s = make_tiny_scene();
    s.lights[0].kind = static_cast<uint32_t>(format::LightKind::Triangle);
    s.lights[0].index = 2;
    expect_rejected(s, "Lights[0]");
    s = make_tiny_scene();
    s.lights[0].kind = 7;
    expect_rejected(s, "Lights[0]");
}

TEST(FormatContents, RejectsBadStringIds) {
    TinyScene s = make_tiny_scene();
    s.materials[1].name = static_cast<uint32_t>(s.strings.size()); // one past the end
    expect_rejected(s, "Materials[1]: name string id");
    s = make_tiny_scene();
    s.materials[1].name = 3; // inside "golden_tiny", not the start of a string
    expect_rejected(s, "Materials[1]: name string id");
    s = make_tiny_scene();
    s.settings.generator = 100000;
    expect_rejected(s, "SceneSettings: string id");
    s = make_tiny_scene();
    s.objects[2].source_file = static_cast<uint32_t>(s.strings.size()) + 5;
    expect_rejected(s, "Objects[2]: string id");
    s = make_tiny_scene();
    s.strings.back() = 'x'; // table not NUL-terminated
    expect_rejected(s, "NUL-terminated");
}

TEST(FormatContents, RejectsNonFiniteNumbers) {
    const float nan = std::numeric_limits<float>::quiet_NaN();
    const float inf = std::numeric_limits<float>::infinity();
    TinyScene s = make_tiny_scene();
    s.tri_positions[0].p1[2] = nan;
    expect_rejected(s, "TrianglePositions[0]: non-finite");
    s = make_tiny_scene();
    s.nodes[4].bounds_max[0] = inf;
    expect_rejected(s, "BvhNodes[4]: non-finite");
    s = make_tiny_scene();
    s.materials[0].emission[1] = nan;
    expect_rejected(s, "Materials[0]: non-finite");
    s = make_tiny_scene();
    s.settings.eye[0] = inf;
    expect_rejected(s, "SceneSettings: non-finite");
}

TEST(FormatContents, RejectsBadEnumsAndRanges) {
    TinyScene s = make_tiny_scene();
    s.materials[2].type = format::kMaterialTypeCount;
    expect_rejected(s, "unknown material type");
    s = make_tiny_scene();
    s.analytics[0].type = 2;
    expect_rejected(s, "unknown shape type");
    s = make_tiny_scene();
    s.objects[1].kind = 9;
    expect_rejected(s, "unknown object kind");
    s = make_tiny_scene();
    s.settings.width = 0;
    expect_rejected(s, "resolution");
    s = make_tiny_scene();
    s.nodes[2].bounds_min[1] = 1.0f; // min above max
    expect_rejected(s, "inverted bounds");
    s = make_tiny_scene();
    s.tri_attributes.pop_back();
    expect_rejected(s, "TriangleAttributes");
}

} // namespace
} // namespace kiln::test
