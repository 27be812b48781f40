/// \file
/// The three builders against each other (SAH), SBVH against brute-force traversal, EPO on a
/// hand-computed case, the statistics' histograms, and determinism across thread counts.

#include "compiler/bvh_builder.h"
#include "format/bvh_stats.h"
#include "runtime/core/traverse.h"
#include "tests/compiler/bvh_test_support.h"
#include "tests/test_support.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <algorithm>
#include <memory>
#include <numeric>
#include <random>
#include <string>
#include <vector>

namespace kiln {
namespace {

using compiler::BvhBuildConfig;
using compiler::BvhBuilder;
using compiler::BvhBuildResult;
using test::TestScene;

BvhBuildResult build(const TestScene& scene, BvhBuilder builder, uint32_t threads = 0) {
    BvhBuildConfig config;
    config.builder = builder;
    config.threads = threads;
    BvhBuildResult out;
    const Status s = compiler::build_bvh(scene.triangles, scene.analytics, config, out);
    EXPECT_TRUE(s.ok()) << s.message();
    return out;
}

/// Long thin triangles crossing each other in every direction: the case spatial splits are for.
void add_long_thin_triangles(TestScene& scene, uint32_t count, uint32_t seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> u(-1.0f, 1.0f);
    for (uint32_t i = 0; i < count; ++i) {
        const Vec3 a{u(rng), u(rng), u(rng)};
        const Vec3 b{u(rng), u(rng), u(rng)};
        const Vec3 off = Vec3{u(rng), u(rng), u(rng)} * 0.01f;
        scene.triangles.push_back(test::make_triangle(a, b, a + off));
    }
}

TEST(BvhBuilders, SweepSahIsNoWorseThanBinned) {
    TestScene soup;
    test::add_random_triangles(soup, 20000, 0.05f, 11);
    EXPECT_LE(build(soup, BvhBuilder::Sweep).info.sah_cost, build(soup, BvhBuilder::Binned).info.sah_cost);
    TestScene thin;
    add_long_thin_triangles(thin, 5000, 12);
    EXPECT_LE(build(thin, BvhBuilder::Sweep).info.sah_cost, build(thin, BvhBuilder::Binned).info.sah_cost);
}

TEST(BvhBuilders, SweepSahIsNoWorseThanBinnedOnMesh) {
    KILN_REQUIRE_ASSETS(assets);
    const std::string path = (assets / "meshes/stanford-bunny/bun_zipper_res2.ply").string();
    TestScene mesh;
    std::string error;
    ASSERT_TRUE(test::load_mesh(path, mesh, error)) << error;
    const BvhBuildResult sweep = build(mesh, BvhBuilder::Sweep), binned = build(mesh, BvhBuilder::Binned);
    EXPECT_LE(sweep.info.sah_cost, binned.info.sah_cost);
    EXPECT_EQ(sweep.info.builder, 1u);
    EXPECT_EQ(binned.info.builder, 0u);
}

TEST(BvhBuilders, SbvhBeatsBinnedOnOverlappingTriangles) {
    TestScene thin;
    add_long_thin_triangles(thin, 5000, 13);
    const BvhBuildResult sbvh = build(thin, BvhBuilder::Sbvh), binned = build(thin, BvhBuilder::Binned);
    EXPECT_LT(sbvh.info.sah_cost, binned.info.sah_cost);
    EXPECT_GT(sbvh.triangle_order.size(), thin.triangles.size()) << "no reference was split";
    EXPECT_EQ(sbvh.info.builder, 2u);
    EXPECT_EQ(sbvh.info.triangle_refs, sbvh.triangle_order.size());
    EXPECT_EQ(sbvh.info.unique_triangles, thin.triangles.size());
}

TEST(BvhBuilders, SbvhReferencesEveryPrimitiveAndDuplicatesNoAnalytic) {
    TestScene scene;
    add_long_thin_triangles(scene, 3000, 14);
    test::add_random_analytics(scene, 200, 15);
    const BvhBuildResult bvh = build(scene, BvhBuilder::Sbvh);
    std::vector<uint32_t> seen(scene.triangles.size(), 0);
    for (uint32_t t : bvh.triangle_order) {
        ASSERT_LT(t, seen.size());
        ++seen[t];
    }
    for (size_t i = 0; i < seen.size(); ++i) EXPECT_GE(seen[i], 1u) << "triangle " << i << " in no leaf";
    std::vector<uint32_t> a = bvh.analytic_order;
    std::sort(a.begin(), a.end());
    std::vector<uint32_t> expected(scene.analytics.size());
    std::iota(expected.begin(), expected.end(), 0u);
    EXPECT_EQ(a, expected);
}

TEST(BvhBuilders, SbvhTraversalMatchesBruteForce) {
    TestScene scene;
    add_long_thin_triangles(scene, 2000, 16);
    test::add_random_analytics(scene, 50, 17);
    const BvhBuildResult bvh = build(scene, BvhBuilder::Sbvh);
    ASSERT_GT(bvh.triangle_order.size(), scene.triangles.size());
    const auto ordered = std::make_unique<test::OrderedScene>(scene, bvh);
    const SceneView& view = ordered->view;
    std::mt19937 rng(18);
    std::uniform_real_distribution<float> u(-1.2f, 1.2f);
    uint32_t hits = 0;
    for (uint32_t i = 0; i < 3000; ++i) {
        Ray ray;
        ray.origin = i % 2 == 0 ? test::random_direction(rng) * 4.0f : Vec3{u(rng), u(rng), u(rng)};
        ray.direction = i % 2 == 0 ? Vec3{u(rng), u(rng), u(rng)} * 0.5f - ray.origin : test::random_direction(rng);
        Hit expected, got;
        const bool e = test::brute_force_closest(view, ray, expected);
        const bool g = intersect_closest(view, ray, got);
        ASSERT_EQ(e, g) << "ray " << i;
        if (e) {
            ++hits;
            EXPECT_EQ(expected.t, got.t) << "ray " << i;
        }
        Ray shadow = ray;
        shadow.t_max = e ? expected.t * 0.5f : ray.t_max;
        EXPECT_FALSE(intersect_any(view, shadow)) << "ray " << i;
    }
    EXPECT_GT(hits, 300u);
}

TEST(BvhBuilders, TreesDoNotDependOnTheThreadCount) {
    TestScene big; // above the data-parallel threshold: the chunked partition runs
    test::add_random_triangles(big, 300000, 0.01f, 19);
    const BvhBuildResult a = build(big, BvhBuilder::Binned, 1), b = build(big, BvhBuilder::Binned, 3);
    ASSERT_EQ(a.nodes.size(), b.nodes.size());
    EXPECT_EQ(0, std::memcmp(a.nodes.data(), b.nodes.data(), a.nodes.size() * sizeof(format::BvhNode)));
    EXPECT_EQ(a.triangle_order, b.triangle_order);
    TestScene small;
    add_long_thin_triangles(small, 4000, 20);
    test::add_random_analytics(small, 100, 21);
    for (BvhBuilder builder : {BvhBuilder::Sweep, BvhBuilder::Sbvh}) {
        const BvhBuildResult x = build(small, builder, 1), y = build(small, builder, 4);
        ASSERT_EQ(x.nodes.size(), y.nodes.size());
        EXPECT_EQ(0, std::memcmp(x.nodes.data(), y.nodes.data(), x.nodes.size() * sizeof(format::BvhNode)));
        EXPECT_EQ(x.triangle_order, y.triangle_order);
        EXPECT_EQ(x.analytic_order, y.analytic_order);
    }
}

TEST(BvhEpo, TwoLeafCaseByHand) {
    // T0 = (0,0,0) (1,0,0) (0,1,0), area 1/2, alone in leaf A = [0,1]^2 x {0}; T1 = (0,0,0) (2,0,0)
    // (0,2,0), area 2, alone in leaf B = [0,2]^2 x {0}. T1 covers all of A's unit square (area
    // 1); T0 lies wholly in B (area 1/2); the root holds both. EPO = C_i * (1 * 1 + 1 * 1/2) /
    // (1/2 + 2) = 0.6 C_i, no interior term.
    const format::TrianglePositions tris[2] = {test::make_triangle({0, 0, 0}, {1, 0, 0}, {0, 1, 0}),
                                               test::make_triangle({0, 0, 0}, {2, 0, 0}, {0, 2, 0})};
    std::vector<format::BvhNode> nodes(4);
    nodes[0] = {{0, 0, 0}, 2, {2, 2, 0}, 0};
    nodes[2] = {{0, 0, 0}, 0, {1, 1, 0}, 1};
    nodes[3] = {{0, 0, 0}, 1, {2, 2, 0}, 1};
    BvhEpo epo;
    ASSERT_TRUE(compute_bvh_epo(nodes, tris, {}, 2.0f, 3.0f, 1, epo).ok());
    EXPECT_NEAR(epo.scene_area, 2.5, 1e-12);
    EXPECT_NEAR(epo.interior_term, 0.0, 1e-12);
    EXPECT_NEAR(epo.leaf_term, 0.6, 1e-12);
    EXPECT_NEAR(epo.epo_cost, 1.8, 1e-12);
    // The same two triangles as copies of one (an SBVH split): nothing lies outside its subtree.
    const uint32_t same[2] = {0, 0};
    const format::TrianglePositions one[1] = {tris[1]};
    ASSERT_TRUE(compute_bvh_epo(nodes, one, same, 2.0f, 3.0f, 1, epo).ok());
    EXPECT_EQ(epo.unique_triangles, 1u);
    EXPECT_NEAR(epo.epo_cost, 0.0, 1e-12);
}

TEST(BvhEpo, DoesNotDependOnTheThreadCountAndSweepBeatsNothing) {
    TestScene scene;
    test::add_random_triangles(scene, 30000, 0.05f, 22);
    const BvhBuildResult bvh = build(scene, BvhBuilder::Binned);
    BvhEpo one, three;
    ASSERT_TRUE(compute_bvh_epo(bvh.nodes, scene.triangles, bvh.triangle_order, 1.0f, 1.0f, 1, one).ok());
    ASSERT_TRUE(compute_bvh_epo(bvh.nodes, scene.triangles, bvh.triangle_order, 1.0f, 1.0f, 3, three).ok());
    EXPECT_EQ(one.epo_cost, three.epo_cost);
    EXPECT_GT(one.epo_cost, 0.0);
    EXPECT_EQ(one.unique_triangles, scene.triangles.size());
}

TEST(BvhStats, HistogramsSumToNodeCounts) {
    TestScene scene;
    test::add_random_triangles(scene, 20000, 0.05f, 23);
    test::add_random_analytics(scene, 100, 24);
    const BvhBuildResult bvh = build(scene, BvhBuilder::Binned);
    BvhStats stats;
    ASSERT_TRUE(compute_bvh_stats(bvh.nodes, 1.0f, 1.0f, stats).ok());
    uint64_t by_depth = 0, by_level = 0, by_size = 0;
    for (uint64_t c : stats.depth_histogram) by_depth += c;
    for (uint64_t c : stats.level_nodes) by_level += c;
    for (uint64_t c : stats.leaf_size_histogram) by_size += c;
    EXPECT_EQ(by_depth, stats.leaf_nodes);
    EXPECT_EQ(by_size, stats.leaf_nodes);
    EXPECT_EQ(by_level, stats.reachable_nodes);
    EXPECT_EQ(stats.reachable_nodes, bvh.nodes.size() - 1);
    EXPECT_EQ(stats.level_nodes[0], 1u);
    EXPECT_DOUBLE_EQ(stats.level_area[0], 1.0);
    EXPECT_NEAR(stats.sah_interior_term + stats.sah_leaf_term, stats.sah_cost, 1e-9 * stats.sah_cost);
    for (uint32_t d = stats.max_depth + 1; d < stats.level_nodes.size(); ++d) EXPECT_EQ(stats.level_nodes[d], 0u);
}

} // namespace
} // namespace kiln
