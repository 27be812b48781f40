/// tools/bvh_stats: counts, depths, histogram and SAH cost of hand-made node arrays whose answers
/// are worked out in the comments.

#include "tests/format/instanced_scene.h"
#include "tests/format/tiny_scene.h"
#include "format/bvh_stats.h"

#include <gtest/gtest.h>

namespace kiln::test {
namespace {

/// Relative error allowed when comparing a double sum of a handful of float-derived terms.
constexpr double kRel = 1e-6;

TEST(BvhStats, TinySceneCountsAndDepths) {
    const TinyScene s = make_tiny_scene();
    BvhStats st;
    ASSERT_TRUE(compute_bvh_stats(s.nodes, 1.0f, 2.0f, st).ok());
    EXPECT_EQ(st.node_array_size, 6u);
    EXPECT_EQ(st.reachable_nodes, 5u);
    EXPECT_EQ(st.interior_nodes, 2u);
    EXPECT_EQ(st.leaf_nodes, 3u);
    EXPECT_EQ(st.triangle_leaves, 1u);
    EXPECT_EQ(st.analytic_leaves, 2u);
    EXPECT_EQ(st.triangle_refs, 2u);
    EXPECT_EQ(st.analytic_refs, 2u);
    EXPECT_EQ(st.max_depth, 2u);
    EXPECT_DOUBLE_EQ(st.mean_leaf_depth, 5.0 / 3.0);      // leaves at depths 1, 2, 2
    EXPECT_DOUBLE_EQ(st.mean_primitive_depth, 6.0 / 4.0); // 2 prims at 1, 1 + 1 at 2
    EXPECT_EQ(st.max_leaf_size, 2u);
    EXPECT_DOUBLE_EQ(st.mean_leaf_size, 4.0 / 3.0);
    EXPECT_EQ(st.leaf_size_histogram[0], 0u);
    EXPECT_EQ(st.leaf_size_histogram[1], 2u);
    EXPECT_EQ(st.leaf_size_histogram[2], 1u);
    EXPECT_DOUBLE_EQ(st.root_surface_area, 56.0);
}

TEST(BvhStats, SahCostOfTheTinyScene) {
    const TinyScene s = make_tiny_scene();
    // Areas: root 56, node 3 14, floor leaf 32 (2 triangles), sphere and box leaves 6 each.
    const double want_1_2 = (56.0 + 14.0 + 2.0 * (2 * 32.0 + 6.0 + 6.0)) / 56.0;
    const double want_3_1 = (3.0 * (56.0 + 14.0) + 1.0 * (2 * 32.0 + 6.0 + 6.0)) / 56.0;
    EXPECT_NEAR(bvh_sah_cost(s.nodes, 1.0f, 2.0f), want_1_2, kRel * want_1_2);
    EXPECT_NEAR(bvh_sah_cost(s.nodes, 3.0f, 1.0f), want_3_1, kRel * want_3_1);
    EXPECT_NEAR(bvh_sah_cost(s.nodes, 1.0f, 2.0f), double{s.info.sah_cost}, 1e-6 * want_1_2);
}

TEST(BvhStats, ZeroAreaRootWeighsEveryNodeOne) {
    // Everything at one point: each interior node costs C_t, each primitive C_i.
    std::vector<format::BvhNode> nodes = {node(1, 1, 1, 1, 1, 1, 2, 0), node(0, 0, 0, 0, 0, 0, 0, 0),
                                          node(1, 1, 1, 1, 1, 1, 0, 3), node(1, 1, 1, 1, 1, 1, 3, 2)};
    EXPECT_DOUBLE_EQ(bvh_sah_cost(nodes, 2.0f, 0.5f), 2.0 + 0.5 * 5);
}

TEST(BvhStats, SingleLeafRoot) {
    const std::vector<format::BvhNode> nodes = {node(0, 0, 0, 1, 1, 1, 0, 40), node(0, 0, 0, 0, 0, 0, 0, 0)};
    BvhStats st;
    ASSERT_TRUE(compute_bvh_stats(nodes, 1.0f, 1.0f, st).ok());
    EXPECT_EQ(st.max_depth, 0u);
    EXPECT_EQ(st.leaf_nodes, 1u);
    EXPECT_EQ(st.leaf_size_histogram[kLeafHistogramBins - 1], 1u); // 40 >= 32: the last bin
    EXPECT_DOUBLE_EQ(st.sah_cost, 40.0);
}

TEST(BvhStats, MalformedTreesReturnAnErrorNotACrash) {
    std::vector<format::BvhNode> nodes = make_tiny_scene().nodes;
    nodes[3].first = 1000;
    BvhStats st;
    EXPECT_FALSE(compute_bvh_stats(nodes, 1.0f, 1.0f, st).ok());
    nodes[3].first = 2; // cycle
    EXPECT_FALSE(compute_bvh_stats(nodes, 1.0f, 1.0f, st).ok());
    EXPECT_EQ(bvh_sah_cost(nodes, 1.0f, 1.0f), 0.0);
    EXPECT_FALSE(compute_bvh_stats({}, 1.0f, 1.0f, st).ok());
}

/// The two-level scene (tests/format/instanced_scene.h): the world tree at node 0 counts its
/// instance leaf and stops there; each Blas tree is measured from its own root.
TEST(BvhStats, TwoLevelTreesFromTheirRoots) {
    const InstancedScene s = make_instanced_scene();
    BvhStats world;
    ASSERT_TRUE(compute_bvh_stats(s.base.nodes, 1.0f, 2.0f, world).ok());
    EXPECT_EQ(world.reachable_nodes, 5u); // 0, 2, 3, 4, 5: no Blas node
    EXPECT_EQ(world.triangle_leaves, 1u);
    EXPECT_EQ(world.analytic_leaves, 1u);
    EXPECT_EQ(world.instance_leaves, 1u);
    EXPECT_EQ(world.instance_refs, 3u);
    EXPECT_EQ(world.triangle_refs, 2u); // the world triangles only
    EXPECT_EQ(world.max_depth, 2u);

    BvhStats quad;
    ASSERT_TRUE(compute_bvh_stats(s.base.nodes, 6, 1.0f, 2.0f, quad).ok());
    EXPECT_EQ(quad.reachable_nodes, 3u);
    EXPECT_EQ(quad.leaf_nodes, 2u);
    EXPECT_EQ(quad.triangle_refs, 2u);
    EXPECT_EQ(quad.max_depth, s.blases[0].depth);
    // Root and both leaves share the flat unit box (area 2): 1 + 2 * (1 + 1) with C_t 1, C_i 2.
    EXPECT_NEAR(quad.sah_cost, 5.0, kRel * 5.0);

    BvhStats tri;
    ASSERT_TRUE(compute_bvh_stats(s.base.nodes, 10, 1.0f, 2.0f, tri).ok());
    EXPECT_EQ(tri.reachable_nodes, 1u);
    EXPECT_EQ(tri.max_depth, 0u);
    EXPECT_FALSE(compute_bvh_stats(s.base.nodes, 12, 1.0f, 2.0f, tri).ok()); // past the array
}

} // namespace
} // namespace kiln::test
