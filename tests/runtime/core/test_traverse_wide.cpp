/// \file
/// The wide compressed BVH (compiler/bvh_wide.h, runtime/core/traverse_wide.h): the collapse keeps
/// every binary leaf exactly once, the SAH collapse is no worse than the greedy one, and wide
/// traversal returns the binary traversal's hits (closest and any-hit, ordered and unordered) on
/// random, mesh and analytic-heavy scenes, also through a compiled and validated .kiln file.

#include "compiler/bvh_builder.h"
#include "compiler/bvh_wide.h"
#include "compiler/compile.h"
#include "format/reader.h"
#include "runtime/core/traverse.h"
#include "runtime/core/traverse_wide.h"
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

/// A built scene with its wide tree attached to the view.
struct WideScene {
    std::unique_ptr<OrderedScene> ordered;
    compiler::WideBvhResult wide;
};

std::unique_ptr<WideScene> build(const TestScene& scene, compiler::WideCollapse collapse = compiler::WideCollapse::Sah) {
    compiler::BvhBuildConfig config;
    compiler::BvhBuildResult bvh;
    const Status s = compiler::build_bvh(scene.triangles, scene.analytics, config, bvh);
    EXPECT_TRUE(s.ok()) << s.message();
    auto out = std::make_unique<WideScene>();
    out->ordered = std::make_unique<OrderedScene>(scene, bvh);
    compiler::WideBvhConfig wc;
    wc.collapse = collapse;
    const Status ws = compiler::build_wide_bvh(out->ordered->nodes, wc, out->wide);
    EXPECT_TRUE(ws.ok()) << ws.message();
    out->ordered->view.wide_nodes = out->wide.nodes.data();
    out->ordered->view.wide_node_count = static_cast<uint32_t>(out->wide.nodes.size());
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

/// Wide closest-hit and any-hit agree with the binary tree's on every ray: same t; same primitive
/// and barycentrics, or another primitive hit at exactly that t (a tie).
void expect_same_hits(const SceneView& binary_view, const std::vector<Ray>& rays, uint32_t& hits) {
    for (uint32_t flags : {0u, static_cast<uint32_t>(kSceneWideUnordered)}) {
        SceneView view = binary_view;
        view.flags |= flags;
        for (size_t i = 0; i < rays.size(); ++i) {
            const Ray& ray = rays[i];
            Hit expected, got;
            const bool e = intersect_closest(view, ray, expected);
            const bool g = intersect_closest_wide(view, ray, got);
            ASSERT_EQ(e, g) << "ray " << i;
            if (!e) continue;
            ++hits;
            ASSERT_EQ(expected.t, got.t) << "ray " << i;
            test::expect_same_hit_or_tie(view, ray, expected, got, i);
            Ray shadow = ray;
            shadow.t_max = (i % 3 == 0) ? kInfinity : expected.t * (static_cast<float>(i % 7) / 6.0f);
            ASSERT_EQ(intersect_any(view, shadow), intersect_any_wide(view, shadow)) << "ray " << i;
        }
    }
}

/// (first, count, analytic) of every leaf of each tree.
using LeafKey = std::tuple<uint32_t, uint32_t, bool>;

std::vector<LeafKey> binary_leaves(const std::vector<format::BvhNode>& nodes) {
    std::vector<LeafKey> out;
    std::vector<uint32_t> stack = {0};
    while (!stack.empty()) {
        const format::BvhNode& n = nodes[stack.back()];
        stack.pop_back();
        if (n.count != 0) {
            out.emplace_back(n.first, n.count & format::kLeafCountMask, (n.count & format::kLeafAnalyticBit) != 0);
        } else {
            stack.push_back(n.first);
            stack.push_back(n.first + 1);
        }
    }
    std::sort(out.begin(), out.end());
    return out;
}

std::vector<LeafKey> wide_leaves(const std::vector<format::WideBvhNode>& nodes) {
    std::vector<LeafKey> out;
    for (const format::WideBvhNode& n : nodes) {
        for (uint32_t s = 0; s < format::kWideBvhWidth; ++s) {
            if (n.meta[s] == 0 || (n.imask >> s & 1u) != 0) continue;
            const format::BvhNode leaf = wide_leaf(n, s);
            out.emplace_back(leaf.first, leaf.count & format::kLeafCountMask, (leaf.count & format::kLeafAnalyticBit) != 0);
        }
    }
    std::sort(out.begin(), out.end());
    return out;
}

TEST(WideBvh, EveryBinaryLeafExactlyOnce) {
    for (const TestScene& scene : {random_triangles(), analytic_heavy()}) {
        const auto w = build(scene);
        EXPECT_EQ(binary_leaves(w->ordered->nodes), wide_leaves(w->wide.nodes));
        EXPECT_EQ(w->wide.leaves, binary_leaves(w->ordered->nodes).size());
        EXPECT_LT(w->wide.nodes.size(), w->ordered->nodes.size() / 2);
    }
}

TEST(WideBvh, SahCollapseNoWorseThanGreedy) {
    for (const TestScene& scene : {random_triangles(), analytic_heavy()}) {
        const auto sah = build(scene, compiler::WideCollapse::Sah);
        const auto greedy = build(scene, compiler::WideCollapse::Greedy);
        EXPECT_GT(sah->wide.sah_cost, 0.0f);
        // The dynamic program is optimal over all collapses, the greedy one among them; float
        // summation order differs, hence the relative slack of a few ulps per node.
        EXPECT_LE(sah->wide.sah_cost, greedy->wide.sah_cost * (1.0f + 1e-5f));
        EXPECT_EQ(wide_leaves(sah->wide.nodes), wide_leaves(greedy->wide.nodes));
    }
}

TEST(WideBvh, QuantizedBoxesHoldTheirChildren) {
    const auto w = build(analytic_heavy());
    const std::vector<format::WideBvhNode>& nodes = w->wide.nodes;
    for (const format::WideBvhNode& n : nodes) {
        for (uint32_t s = 0; s < format::kWideBvhWidth; ++s) {
            if ((n.imask >> s & 1u) == 0) continue;
            // The child's own slots, decoded, lie inside this slot's decoded box.
            float lo[3], hi[3];
            compiler::wide_slot_box(n, s, lo, hi);
            const format::WideBvhNode& c = nodes[n.child_base + wide_popcount(n.imask & ((1u << s) - 1u))];
            for (uint32_t cs = 0; cs < format::kWideBvhWidth; ++cs) {
                if (c.meta[cs] == 0) continue;
                float clo[3], chi[3];
                compiler::wide_slot_box(c, cs, clo, chi);
                for (int k = 0; k < 3; ++k) {
                    // Child boxes are quantized outward too, by at most one step of the child's scale.
                    const float step = wide_scale(c.exponent[k]);
                    EXPECT_GE(clo[k] + step, lo[k]);
                    EXPECT_LE(chi[k] - step, hi[k]);
                }
            }
        }
    }
}

TEST(WideTraversal, RandomTrianglesMatchBinary) {
    const auto w = build(random_triangles());
    uint32_t hits = 0;
    expect_same_hits(w->ordered->view, test::make_rays(w->ordered->view, 100000, 1u), hits);
    EXPECT_GT(hits, 1000u);
}

TEST(WideTraversal, AnalyticHeavyMatchesBinary) {
    const auto w = build(analytic_heavy());
    uint32_t hits = 0;
    expect_same_hits(w->ordered->view, test::make_rays(w->ordered->view, 100000, 2u), hits);
    EXPECT_GT(hits, 1000u);
}

TEST(WideTraversal, GltfMeshMatchesBinary) {
    KILN_REQUIRE_ASSETS(assets);
    const std::string path = (assets / "gltf" / "DamagedHelmet" / "DamagedHelmet.gltf").string();
    TestScene scene;
    std::string error;
    ASSERT_TRUE(test::load_mesh(path, scene, error)) << error;
    const auto w = build(scene);
    uint32_t hits = 0;
    expect_same_hits(w->ordered->view, test::make_rays(w->ordered->view, 100000, 3u), hits);
    EXPECT_GT(hits, 1000u);
}

TEST(WideTraversal, CompiledCourseSceneMatchesBinary) {
    KILN_REQUIRE_ASSETS(assets);
    format::KilnFile file;
    SceneView view;
    const std::string error = test::compile_seed_scene(assets, "cornell", test::temp_dir("wide-bvh"), file, view);
    ASSERT_TRUE(error.empty()) << error;
    ASSERT_GT(view.wide_node_count, 0u);
    uint32_t hits = 0;
    expect_same_hits(view, test::make_rays(view, 100000, 4u), hits);
    EXPECT_GT(hits, 1000u);
}

} // namespace
} // namespace kiln
