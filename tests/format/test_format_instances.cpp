/// \file
/// Validation of two-level files (format 1.5, issue 16): the hand-built instanced scene is
/// accepted, with and without its optional layouts; each broken rule is rejected naming the
/// section and the element (format/validate_instances.cpp, format/validate_trees.cpp and the three
/// tree walks).

#include "tests/format/instanced_scene.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

namespace kiln::test {
namespace {

using namespace format;

void expect_rejected(const InstancedScene& s, const std::string& needle) { KILN_EXPECT_REJECTED(to_bytes(s), needle); }

TEST(FormatInstances, TheTwoLevelSceneIsValid) {
    InstancedScene s = make_instanced_scene();
    Status st = load(to_bytes(s));
    EXPECT_TRUE(st.ok()) << st.message();
    s.wide_nodes.clear(); // the Blas still name wide roots
    expect_rejected(s, "Blas[0]: wide_root must be kNone and wide_node_count 0 in a file without WideBvhNodes");
    for (Blas& b : s.blases) {
        b.wide_root = kNone;
        b.wide_node_count = 0;
    }
    st = load(to_bytes(s));
    EXPECT_TRUE(st.ok()) << "without WideBvhNodes, wide fields cleared: " << st.message();
    s.base.trace_nodes.clear();
    st = load(to_bytes(s));
    EXPECT_TRUE(st.ok()) << "without TraceBvhNodes: " << st.message();
}

TEST(FormatInstances, OlderMinorFilesStillValidate) {
    std::vector<uint8_t> bytes = to_bytes(make_tiny_scene());
    for (uint16_t minor : {0, 4}) {
        FileHeader h = header_of(bytes);
        h.version_minor = minor;
        std::memcpy(bytes.data(), &h, sizeof(h));
        rehash(bytes);
        const Status st = load(bytes);
        EXPECT_TRUE(st.ok()) << "minor " << minor << ": " << st.message();
    }
}

TEST(FormatInstances, RejectsABadBlasId) {
    InstancedScene s = make_instanced_scene();
    s.instances[1].blas = 5;
    expect_rejected(s, "Instances[1]: blas 5 out of range (2 Blas)");
    s = make_instanced_scene();
    s.blases.clear(); // instances, but no Blas at all
    expect_rejected(s, "Instances[0]: blas 0 out of range (0 Blas)");
}

TEST(FormatInstances, RejectsABlasNoInstancePlaces) {
    InstancedScene s = make_instanced_scene();
    s.instances[2].blas = 0; // the quad, twice its size at z = 1: Blas 1 is left unplaced
    set3(s.instances[2].bounds_min, -1.0f, -1.0f, 1.0f);
    set3(s.instances[2].bounds_max, 1.0f, 1.0f, 1.0f);
    expect_rejected(s, "Blas[1]: placed by no instance");
}

TEST(FormatInstances, RejectsNonFiniteAndSingularTransforms) {
    InstancedScene s = make_instanced_scene();
    s.instances[2].world_from_object[5] = std::numeric_limits<float>::quiet_NaN();
    expect_rejected(s, "Instances[2]: non-finite transform");
    s = make_instanced_scene();
    s.instances[2].object_from_world[3] = std::numeric_limits<float>::infinity();
    expect_rejected(s, "Instances[2]: non-finite transform");
    s = make_instanced_scene();
    s.instances[0].world_from_object[10] = 0.0f; // flattens z: no inverse
    expect_rejected(s, "Instances[0]: world_from_object is not invertible");
    s = make_instanced_scene();
    float* m = s.instances[0].world_from_object; // row 1 = row 0: dependent rows
    m[4] = 1.0f;
    m[5] = 0.0f;
    expect_rejected(s, "Instances[0]: world_from_object is not invertible");
}

TEST(FormatInstances, RejectsAnInverseThatDoesNotMatch) {
    InstancedScene s = make_instanced_scene();
    s.instances[1].object_from_world[3] += 0.01f; // translation off by 0.01
    expect_rejected(s, "Instances[1]: object_from_world is not the inverse of world_from_object: entry (0, 3)");
    s = make_instanced_scene();
    s.instances[2].object_from_world[0] = 0.4f; // 1 / 2 expected
    expect_rejected(s, "Instances[2]: object_from_world is not the inverse");
    // Float rounding of a real inverse passes: 1/3 scale stored as the nearest floats.
    s = make_instanced_scene();
    for (int r = 0; r < 3; ++r) {
        s.instances[2].world_from_object[r * 5] = 3.0f;
        s.instances[2].object_from_world[r * 5] = 1.0f / 3.0f;
    }
    s.instances[2].object_from_world[3] = 0.0f;
    s.instances[2].object_from_world[7] = 0.0f;
    s.instances[2].object_from_world[11] = -1.0f / 3.0f;
    set3(s.instances[2].bounds_max, 3.0f, 3.0f, 1.0f);
    const Status st = load(to_bytes(s));
    EXPECT_TRUE(st.ok()) << st.message();
}

TEST(FormatInstances, RejectsAWrongMirroredFlag) {
    InstancedScene s = make_instanced_scene();
    s.instances[1].flags = 0; // det -1
    expect_rejected(s, "Instances[1]: kInstanceMirrored clear but the determinant is -1");
    s = make_instanced_scene();
    s.instances[0].flags = kInstanceMirrored; // det 1
    expect_rejected(s, "Instances[0]: kInstanceMirrored set but the determinant is 1");
    s = make_instanced_scene();
    s.instances[0].flags = 1u << 5;
    expect_rejected(s, "Instances[0]: unknown flags");
}

TEST(FormatInstances, RejectsBadIdsAndBounds) {
    InstancedScene s = make_instanced_scene();
    s.instances[0].material = 3;
    expect_rejected(s, "Instances[0]: material index 3 out of range");
    s = make_instanced_scene();
    s.instances[0].object = 6;
    expect_rejected(s, "Instances[0]: object index out of range");
    s = make_instanced_scene();
    s.instances[1].bounds_max[0] = 1.5f; // the mirrored quad reaches x = 2
    expect_rejected(s, "Instances[1]: bounds do not hold Blas[0]'s box placed by world_from_object (axis 0");
    s = make_instanced_scene();
    s.instances[2].bounds_min[2] = std::numeric_limits<float>::quiet_NaN();
    expect_rejected(s, "Instances[2]: non-finite bounds");
}

TEST(FormatInstances, RejectsAnInstanceMissingFromOrTwiceInTheWorldTree) {
    InstancedScene s = make_instanced_scene();
    s.base.nodes[5].count = 2 | kLeafInstanceBit;
    expect_rejected(s, "BvhNodes: instance 2 in no leaf");
    s = make_instanced_scene();
    s.base.nodes[4] = node(0, 0, 0, 1, 1, 1, 0, 1 | kLeafInstanceBit); // instance 0 twice, analytics in none
    expect_rejected(s, "instance 0 in more than one leaf");
    s = make_instanced_scene();
    s.base.trace_nodes[1].count[1] = 2 | kLeafInstanceBit;
    expect_rejected(s, "TraceBvhNodes: instance 2 in no leaf");
    s = make_instanced_scene();
    s.wide_nodes[2].meta[0] = (2 << 5) | 1; // instances [1, 3): 0 in no leaf
    expect_rejected(s, "WideBvhNodes: instance 0 in no leaf");
    s = make_instanced_scene();
    s.base.nodes[5].count = 4 | kLeafInstanceBit;
    expect_rejected(s, "BvhNodes[5]: leaf range [0, 4) outside the 3 instances");
}

TEST(FormatInstances, RejectsALeafFlaggedAnalyticAndInstance) {
    InstancedScene s = make_instanced_scene();
    s.base.nodes[5].count |= kLeafAnalyticBit;
    expect_rejected(s, "BvhNodes[5]: leaf flagged both analytic and instance");
    s = make_instanced_scene();
    s.wide_nodes[2].primitive_base |= kWideLeafAnalyticBit;
    expect_rejected(s, "WideBvhNodes[2]: primitive_base flagged both analytic and instance");
}

TEST(FormatInstances, RejectsABlasTreeThatEscapesItsTriangleRange) {
    InstancedScene s = make_instanced_scene();
    s.base.nodes[9].first = 4; // Blas 1's triangle
    expect_rejected(s, "BvhNodes[9] (Blas[0]): leaf range [4, 5) outside Blas[0]'s triangles [2, 4)");
    s = make_instanced_scene();
    s.base.nodes[2].count = 3; // the floor leaf reaches Blas 0's first triangle
    expect_rejected(s, "BvhNodes[2]: leaf range [0, 3) outside the world tree's triangles [0, 2)");
    s = make_instanced_scene();
    s.base.nodes[6].first = 10; // Blas 0's root takes Blas 1's nodes as children
    expect_rejected(s, "BvhNodes[6] (Blas[0]): child index 10 out of range or odd");
    s = make_instanced_scene();
    s.base.trace_nodes[2].child[1] = kTraceLeafBit | 1u; // a world triangle
    expect_rejected(s, "TraceBvhNodes[2].child[1] (Blas[0]): leaf range [1, 2) outside Blas[0]'s triangles [2, 4)");
    s = make_instanced_scene();
    s.wide_nodes[4].primitive_base = 3; // Blas 1's leaf over Blas 0's triangle 3
    expect_rejected(s, "WideBvhNodes[4] (Blas[1]): slot 0: leaf range [3, 4) outside Blas[1]'s triangles [4, 5)");
    s = make_instanced_scene();
    s.wide_nodes[0].child_base = 3; // the world root's interior slots point into Blas 0's nodes
    expect_rejected(s, "WideBvhNodes[0]: child 3 outside the tree's nodes [0, 3)");
}

TEST(FormatInstances, RejectsABlasTreeOfTheWrongDepth) {
    InstancedScene s = make_instanced_scene();
    s.blases[0].depth = 2;
    expect_rejected(s, "Blas[0]: tree depth 1, the entry says 2");
    s = make_instanced_scene();
    s.blases[0].depth = 3;
    expect_rejected(s, "Blas[0]: depth 3 above BvhInfo's depth 2");
}

TEST(FormatInstances, RejectsOverlappingOrOutOfOrderBlasRanges) {
    InstancedScene s = make_instanced_scene();
    s.blases[1].node_root = 8; // inside Blas 0's nodes
    expect_rejected(s, "Blas[1]: BvhNodes range [8, 10) does not start at 10, where Blas[0] ends");
    s = make_instanced_scene();
    s.blases[1].first_triangle = 3;
    expect_rejected(s, "Blas[1]: TrianglePositions range [3, 4) does not start at 4, where Blas[0] ends");
    s = make_instanced_scene();
    s.blases[1].trace_root = 2;
    expect_rejected(s, "Blas[1]: TraceBvhNodes range [2, 3) does not start at 3");
    s = make_instanced_scene();
    s.blases[1].wide_root = kNone;
    expect_rejected(s, "Blas[1]: WideBvhNodes range");
    s = make_instanced_scene();
    s.blases[1].triangle_count = 0;
    expect_rejected(s, "Blas[1]: TrianglePositions range [4, 4) empty or outside the 5 elements");
    s = make_instanced_scene();
    s.blases[0].node_count = 6; // Blas 0 swallows Blas 1's nodes, which then start past the end
    expect_rejected(s, "Blas[1]: BvhNodes range [10, 12) does not start at 12");
    s = make_instanced_scene();
    s.blases[1].node_root = 11;
    expect_rejected(s, "Blas[1]: node_root 11 is odd");
    s = make_instanced_scene();
    s.base.tri_positions.push_back(s.base.tri_positions.back()); // a triangle after the last Blas
    s.base.tri_attributes.push_back(s.base.tri_attributes.back());
    expect_rejected(s, "Blas[1]: TrianglePositions ranges end at 5, the section has 6 elements");
}

TEST(FormatInstances, RejectsInstanceLightsOutsideTheirBlas) {
    InstancedScene s = make_instanced_scene();
    s.base.lights[1].index = 4; // Blas 1's triangle, but instance 0 places Blas 0
    expect_rejected(s, "Lights[1]: triangle 4 outside the triangles [2, 4) of instance 0's Blas[0]");
    s = make_instanced_scene();
    s.base.lights[1].kind = instance_light_kind(7);
    expect_rejected(s, "Lights[1]: instance 7 out of range (3 instances)");
    s = make_instanced_scene();
    s.base.lights[0].kind = static_cast<uint32_t>(LightKind::Analytic) | (1u << kLightInstanceShift);
    expect_rejected(s, "Lights[0]: instance bits set on a light that is not an InstanceTriangle");
    s = make_instanced_scene();
    s.base.lights[0].kind = 3;
    expect_rejected(s, "Lights[0]: unknown light kind 3");
    s = make_instanced_scene();
    s.base.lights[0] = Light{static_cast<uint32_t>(LightKind::Triangle), 2, 1.0f, 1.0f}; // an object-space triangle
    expect_rejected(s, "Lights[0]: primitive index 2 out of range (2 world triangles)");
}

TEST(FormatInstances, RejectsInstanceAndAnalyticLeavesInABlasTree) {
    InstancedScene s = make_instanced_scene();
    s.base.nodes[9] = node(0, 0, 0, 1, 1, 1, 0, 1 | kLeafInstanceBit);
    expect_rejected(s, "BvhNodes[9] (Blas[0]): instance leaf in Blas[0]'s tree (a Blas holds only its own triangles)");
    s = make_instanced_scene();
    s.base.nodes[10].count = 1 | kLeafAnalyticBit;
    expect_rejected(s, "BvhNodes[10] (Blas[1]): analytic leaf in Blas[1]'s tree");
    s = make_instanced_scene();
    s.base.trace_nodes[3].count[0] = 1 | kLeafInstanceBit;
    expect_rejected(s, "TraceBvhNodes[3].child[0] (Blas[1]): instance leaf in Blas[1]'s tree");
    s = make_instanced_scene();
    s.wide_nodes[3].primitive_base = kWideLeafInstanceBit;
    expect_rejected(s, "WideBvhNodes[3] (Blas[0]): slot 0: instance leaf in Blas[0]'s tree");
}

TEST(FormatInstances, RejectsInstanceLeavesAndLightsInAFileWithoutInstances) {
    TinyScene s = make_tiny_scene();
    s.nodes[5].count = 1 | kLeafInstanceBit;
    KILN_EXPECT_REJECTED(to_bytes(s), "BvhNodes[5]: instance leaf in a file without Instances");
    s = make_tiny_scene();
    s.lights[0].kind = instance_light_kind(0);
    KILN_EXPECT_REJECTED(to_bytes(s), "Lights[0]: instance 0 out of range (0 instances)");
}

/// Random words (small integers, so indices land near the real ones, or random bytes) written into
/// the sections instancing reads, with the checksums recomputed so the corruption reaches the
/// content checks: every file loads or is rejected with a message, never a crash (and under
/// KILN_SANITIZE never an out-of-bounds read).
TEST(FormatInstances, ReChecksummedCorruptionOfTheTwoLevelSectionsNeverCrashes) {
    const std::vector<uint8_t> bytes = to_bytes(make_instanced_scene());
    std::vector<uint32_t> rows;
    for (uint32_t row = 0; row < header_of(bytes).section_count; ++row) {
        const uint32_t kind = entry_of(bytes, row).kind;
        for (SectionKind k : {SectionKind::Instances, SectionKind::Blas, SectionKind::BvhNodes, SectionKind::TraceBvhNodes,
                              SectionKind::WideBvhNodes, SectionKind::Lights}) {
            if (kind == static_cast<uint32_t>(k)) rows.push_back(row);
        }
    }
    ASSERT_EQ(rows.size(), 6u);
    std::mt19937 rng(16);
    int rejected = 0;
    for (int trial = 0; trial < 4000; ++trial) {
        std::vector<uint8_t> bad = bytes;
        const uint32_t row = rows[trial % rows.size()];
        SectionEntry e = entry_of(bad, row);
        std::uniform_int_distribution<uint64_t> word(0, e.stored_size / 4 - 1);
        for (int k = 0; k < 1 + trial % 3; ++k) {
            const uint32_t value = trial % 2 == 0 ? rng() % 16 : static_cast<uint32_t>(rng());
            std::memcpy(bad.data() + e.offset + 4 * word(rng), &value, sizeof(value));
        }
        e.checksum = xxhash64(bad.data() + e.offset, e.stored_size);
        set_entry(bad, row, e);
        rehash(bad);
        const Status st = load(bad, "fuzz.kiln");
        if (!st.ok()) {
            ++rejected;
            EXPECT_NE(st.message().find("fuzz.kiln"), std::string::npos) << st.message();
        }
    }
    EXPECT_GT(rejected, 2000);
}

} // namespace
} // namespace kiln::test
