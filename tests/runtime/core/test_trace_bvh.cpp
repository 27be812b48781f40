/// \file
/// The GPU trace layout (compiler/bvh_trace_layout.h, runtime/core/trace_bvh.h), compiled here as
/// host code: the layout holds every binary leaf once, and its closest-hit and any-hit traversals
/// return the reference traversal's hits (same t; the same primitive or an equal-t tie) and brute
/// force's, on random, analytic-heavy, mesh, single-leaf and deep trees, on axis-parallel rays
/// starting on box planes, with both stack sizes, and through a compiled and validated .kiln file.

#include "compiler/bvh_builder.h"
#include "compiler/bvh_trace_layout.h"
#include "compiler/compile.h"
#include "format/reader.h"
#include "runtime/core/scene_query.h"
#include "runtime/core/trace_bvh.h"
#include "runtime/core/traverse.h"
#include "runtime/host/scene_loader.h"
#include "tests/compiler/bvh_test_support.h"
#include "tests/runtime/core/traversal_test_support.h"
#include "tests/test_support.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <memory>
#include <random>
#include <tuple>
#include <vector>

namespace kiln {
namespace {

using test::OrderedScene;
using test::TestScene;

/// A built scene with its trace layout attached to the view.
struct TraceScene {
    std::unique_ptr<OrderedScene> ordered;
    std::vector<format::TraceNode> trace;
    uint32_t depth = 0;
};

std::unique_ptr<TraceScene> build(const TestScene& scene, uint32_t max_leaf_size = 0) {
    compiler::BvhBuildConfig config;
    if (max_leaf_size != 0) config.max_leaf_size = max_leaf_size;
    compiler::BvhBuildResult bvh;
    const Status s = compiler::build_bvh(scene.triangles, scene.analytics, config, bvh);
    EXPECT_TRUE(s.ok()) << s.message();
    auto out = std::make_unique<TraceScene>();
    out->ordered = std::make_unique<OrderedScene>(scene, bvh);
    out->trace = compiler::build_trace_nodes(out->ordered->nodes);
    out->depth = bvh.info.depth;
    EXPECT_EQ(out->depth, compiler::bvh_depth(out->ordered->nodes));
    SceneView& v = out->ordered->view;
    v.trace_nodes = out->trace.data();
    v.trace_node_count = static_cast<uint32_t>(out->trace.size());
    v.trace_depth = std::max(1u, out->depth);
    return out;
}

TestScene random_triangles() {
    TestScene s;
    test::add_random_triangles(s, 20000, 0.05f, 7u);
    return s;
}

TestScene analytic_heavy() {
    TestScene s;
    test::add_random_analytics(s, 3000, 11u);
    test::add_random_triangles(s, 500, 0.2f, 12u);
    return s;
}

/// Closest and any hit of the trace traversal with stack kStack against the reference.
template <uint32_t kStack>
void expect_same_hits_with_stack(const SceneView& view, const std::vector<Ray>& rays, uint32_t& hits) {
    for (size_t i = 0; i < rays.size(); ++i) {
        const Ray& ray = rays[i];
        Hit expected, got;
        const bool e = intersect_closest(view, ray, expected);
        const bool g = trace_closest<kStack, false>(view, ray, got, nullptr);
        ASSERT_EQ(e, g) << "ray " << i;
        if (e) {
            ++hits;
            ASSERT_EQ(expected.t, got.t) << "ray " << i;
            test::expect_same_hit_or_tie(view, ray, expected, got, i);
        }
        Ray shadow = ray;
        shadow.t_max = (i % 3 == 0 || !e) ? kInfinity : expected.t * (static_cast<float>(i % 7) / 6.0f);
        ASSERT_EQ(intersect_any(view, shadow), (trace_any<kStack, false>(view, shadow, nullptr))) << "ray " << i;
    }
}

/// Both stack sizes where the tree fits the short one, else the long one.
void expect_same_hits(const SceneView& view, const std::vector<Ray>& rays, uint32_t& hits) {
    if (trace_stack_size(view.trace_depth) <= kTraceShortStack) {
        uint32_t short_hits = 0;
        expect_same_hits_with_stack<kTraceShortStack>(view, rays, short_hits);
    }
    expect_same_hits_with_stack<kTraceLongStack>(view, rays, hits);
}

/// The trace traversal against brute force over every primitive (independent of any tree).
void expect_matches_brute_force(const SceneView& view, const std::vector<Ray>& rays, size_t count) {
    for (size_t i = 0; i < std::min(count, rays.size()); ++i) {
        Hit expected, got;
        const bool e = test::brute_force_closest(view, rays[i], expected);
        const bool g = scene_trace_closest(view, rays[i], got, nullptr);
        ASSERT_EQ(e, g) << "ray " << i;
        if (!e) continue;
        ASSERT_EQ(expected.t, got.t) << "ray " << i;
        test::expect_same_hit_or_tie(view, rays[i], expected, got, i);
    }
}

using LeafKey = std::tuple<uint32_t, uint32_t>; // (first, count word)

std::vector<LeafKey> binary_leaves(const std::vector<format::BvhNode>& nodes) {
    std::vector<LeafKey> out;
    for (size_t i = 0; i < nodes.size(); ++i) {
        if (i != 1 && nodes[i].count != 0) out.emplace_back(nodes[i].first, nodes[i].count);
    }
    std::sort(out.begin(), out.end());
    return out;
}

std::vector<LeafKey> trace_leaves(const std::vector<format::TraceNode>& nodes) {
    std::vector<LeafKey> out;
    for (const format::TraceNode& n : nodes) {
        for (int s = 0; s < 2; ++s) {
            if ((n.child[s] & format::kTraceLeafBit) != 0 && n.count[s] != 0) {
                out.emplace_back(n.child[s] & format::kTraceIndexMask, n.count[s]);
            }
        }
    }
    std::sort(out.begin(), out.end());
    return out;
}

TEST(TraceBvh, EveryBinaryLeafOnceChildrenAfterParents) {
    for (const TestScene& scene : {random_triangles(), analytic_heavy()}) {
        const auto t = build(scene);
        EXPECT_EQ(binary_leaves(t->ordered->nodes), trace_leaves(t->trace));
        // One trace node per interior binary node (all but the padding node 1 and the leaves).
        EXPECT_EQ(t->trace.size(), t->ordered->nodes.size() - 1 - binary_leaves(t->ordered->nodes).size());
        for (size_t i = 0; i < t->trace.size(); ++i) {
            for (int s = 0; s < 2; ++s) {
                if ((t->trace[i].child[s] & format::kTraceLeafBit) == 0) {
                    EXPECT_GT(t->trace[i].child[s], i);
                }
            }
        }
    }
}

TEST(TraceBvh, ChildBoxesAreTheBinaryChildren) {
    const auto t = build(random_triangles());
    const std::vector<format::BvhNode>& nodes = t->ordered->nodes;
    // The root's two children, in the root's trace node.
    for (int s = 0; s < 2; ++s) {
        const format::BvhNode& c = nodes[nodes[0].first + s];
        for (int k = 0; k < 3; ++k) {
            EXPECT_EQ(t->trace[0].child_min[s][k], c.bounds_min[k]);
            EXPECT_EQ(t->trace[0].child_max[s][k], c.bounds_max[k]);
        }
    }
}

TEST(TraceTraversal, RandomTrianglesMatchReferenceAndBruteForce) {
    const auto t = build(random_triangles());
    const std::vector<Ray> rays = test::make_rays(t->ordered->view, 100000, 1u);
    uint32_t hits = 0;
    expect_same_hits(t->ordered->view, rays, hits);
    EXPECT_GT(hits, 1000u);
    expect_matches_brute_force(t->ordered->view, rays, 2000);
}

TEST(TraceTraversal, AnalyticHeavyMatchesReferenceAndBruteForce) {
    const auto t = build(analytic_heavy());
    const std::vector<Ray> rays = test::make_rays(t->ordered->view, 100000, 2u);
    uint32_t hits = 0;
    expect_same_hits(t->ordered->view, rays, hits);
    EXPECT_GT(hits, 1000u);
    expect_matches_brute_force(t->ordered->view, rays, 2000);
}

/// A tree that is one leaf (the builder splits even three triangles, so it is written by hand): node
/// 0 holds the leaf and an empty child no ray enters.
TEST(TraceTraversal, SingleLeafTreeHasAnEmptyChildNoRayEnters) {
    TestScene scene;
    test::add_random_triangles(scene, 3, 0.5f, 21u);
    compiler::BvhBuildResult bvh;
    format::BvhNode root{}, padding{};
    for (int k = 0; k < 3; ++k) {
        root.bounds_min[k] = kInfinity;
        root.bounds_max[k] = -kInfinity;
        for (const format::TrianglePositions& t : scene.triangles) {
            for (const float* p : {t.p0, t.p1, t.p2}) {
                root.bounds_min[k] = std::min(root.bounds_min[k], p[k]);
                root.bounds_max[k] = std::max(root.bounds_max[k], p[k]);
            }
        }
    }
    root.first = 0;
    root.count = 3;
    bvh.nodes = {root, padding};
    bvh.triangle_order = {0, 1, 2};
    TraceScene t;
    t.ordered = std::make_unique<OrderedScene>(scene, bvh);
    t.trace = compiler::build_trace_nodes(t.ordered->nodes);
    ASSERT_EQ(t.trace.size(), 1u);
    EXPECT_EQ(t.trace[0].count[0], 3u);
    EXPECT_EQ(t.trace[0].count[1], 0u);
    EXPECT_NE(t.trace[0].child[1] & format::kTraceLeafBit, 0u);
    SceneView& view = t.ordered->view;
    view.trace_nodes = t.trace.data();
    view.trace_node_count = 1;
    view.trace_depth = 1;
    const std::vector<Ray> rays = test::make_rays(view, 20000, 3u);
    uint32_t hits = 0;
    expect_same_hits(view, rays, hits);
    EXPECT_GT(hits, 50u);
    expect_matches_brute_force(view, rays, 20000);
}

/// Rays along the axes, starting exactly on the planes of the leaf boxes (the slab test's
/// 0 * inf and overflow cases) and on triangle vertices.
TEST(TraceTraversal, AxisParallelRaysFromBoxPlanesMatchReference) {
    const auto t = build(random_triangles());
    const SceneView& view = t->ordered->view;
    std::vector<Ray> rays;
    std::mt19937 rng(5u);
    const Vec3 axes[6] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
    for (uint32_t i = 0; i < 20000; ++i) {
        const format::TrianglePositions& tri = view.triangle_positions[rng() % view.triangle_count];
        Ray r;
        // A vertex of one triangle: it lies on the box planes of its leaf and of every ancestor.
        r.origin = make_vec3(i % 3 == 0 ? tri.p0 : (i % 3 == 1 ? tri.p1 : tri.p2));
        r.direction = axes[i % 6];
        if (i % 4 == 3) r.direction = normalize(r.direction + Vec3{0.0f, 1e-30f, 0.0f} * static_cast<float>(i % 5));
        r.origin = r.origin - r.direction * (0.25f * static_cast<float>(i % 2)); // some start outside
        rays.push_back(r);
    }
    uint32_t hits = 0;
    expect_same_hits(view, rays, hits);
    EXPECT_GT(hits, 100u);
}

/// A deep tree (leaves of one triangle over exponentially spaced triangles) with the long stack,
/// and the depth the builder records holds the traversal: no far child is ever dropped.
TEST(TraceTraversal, DeepTreeMatchesReference) {
    TestScene scene;
    for (int i = 0; i < 60; ++i) {
        const float x = std::ldexp(1.0f, -i);
        scene.triangles.push_back(test::make_triangle({x, 0, 0}, {x, 1, 0}, {x, 0, 1}));
    }
    const auto t = build(scene, 1);
    EXPECT_GT(t->depth, 20u);
    const std::vector<Ray> rays = test::make_rays(t->ordered->view, 20000, 6u);
    uint32_t hits = 0;
    expect_same_hits(t->ordered->view, rays, hits);
    EXPECT_GT(hits, 100u);
    expect_matches_brute_force(t->ordered->view, rays, 20000);
}

TEST(TraceTraversal, GltfMeshMatchesReference) {
    KILN_REQUIRE_ASSETS(assets);
    const std::string path = (assets / "gltf" / "DamagedHelmet" / "DamagedHelmet.gltf").string();
    TestScene scene;
    std::string error;
    ASSERT_TRUE(test::load_mesh(path, scene, error)) << error;
    const auto t = build(scene);
    uint32_t hits = 0;
    expect_same_hits(t->ordered->view, test::make_rays(t->ordered->view, 100000, 7u), hits);
    EXPECT_GT(hits, 1000u);
}

/// The compiler writes TraceBvhNodes and BvhInfo::depth; the reader validates and loads them; the
/// scene query picks the trace tree with kSceneTraceBvh and returns the reference's hits.
TEST(TraceTraversal, CompiledCourseSceneMatchesReference) {
    KILN_REQUIRE_ASSETS(assets);
    format::KilnFile file;
    SceneView view;
    const std::string error = test::compile_seed_scene(assets, "cornell", test::temp_dir("trace-bvh"), file, view);
    ASSERT_TRUE(error.empty()) << error;
    ASSERT_GT(view.trace_node_count, 0u);
    EXPECT_EQ(view.trace_depth, compiler::bvh_depth(std::vector<format::BvhNode>(view.nodes, view.nodes + view.node_count)));
    const std::vector<Ray> rays = test::make_rays(view, 50000, 8u);
    uint32_t hits = 0;
    expect_same_hits(view, rays, hits);
    EXPECT_GT(hits, 1000u);
    SceneView traced = view;
    traced.flags |= kSceneTraceBvh;
    for (size_t i = 0; i < 5000; ++i) {
        Hit a, b;
        ASSERT_EQ(scene_intersect_closest(view, rays[i], a), scene_intersect_closest(traced, rays[i], b)) << "ray " << i;
        EXPECT_EQ(a.t, b.t) << "ray " << i;
        ASSERT_EQ(scene_intersect_any(view, rays[i]), scene_intersect_any(traced, rays[i])) << "ray " << i;
    }
}

} // namespace
} // namespace kiln
