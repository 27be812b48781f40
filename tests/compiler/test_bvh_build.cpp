/// \file
/// Structural invariants of the binned-SAH builder's output on real meshes and synthetic inputs.

#include "compiler/bvh_builder.h"
#include "compiler/bvh_binned_builder.h"
#include "compiler/bvh_small_subtree.h"
#include "compiler/bvh_task_queue.h"
#include "format/bvh_stats.h"
#include "tests/compiler/bvh_test_support.h"
#include "tests/test_support.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <numeric>
#include <string>
#include <vector>

namespace kiln {
namespace {

using compiler::BvhBuildConfig;
using compiler::BvhBuildResult;
using format::BvhNode;
using test::TestScene;

bool contains(const BvhNode& outer, const BvhNode& inner) {
    for (int k = 0; k < 3; ++k) {
        if (inner.bounds_min[k] < outer.bounds_min[k] || inner.bounds_max[k] > outer.bounds_max[k]) return false;
    }
    return true;
}

bool contains(const BvhNode& node, const float* lo, const float* hi) {
    for (int k = 0; k < 3; ++k) {
        if (lo[k] < node.bounds_min[k] || hi[k] > node.bounds_max[k]) return false;
    }
    return true;
}

/// Checks every invariant of the emitted layout against the input scene.
void check_invariants(const TestScene& scene, const BvhBuildResult& bvh, uint32_t max_leaf_size) {
    const std::vector<BvhNode>& nodes = bvh.nodes;
    const size_t nt = scene.triangles.size(), na = scene.analytics.size();
    ASSERT_GE(nodes.size(), 2u);
    // Node 1 is the zeroed padding node.
    const BvhNode& pad = nodes[1];
    EXPECT_EQ(pad.first, 0u);
    EXPECT_EQ(pad.count, 0u);
    for (int k = 0; k < 3; ++k) {
        EXPECT_EQ(pad.bounds_min[k], 0.0f);
        EXPECT_EQ(pad.bounds_max[k], 0.0f);
    }
    // The orders are permutations.
    ASSERT_EQ(bvh.triangle_order.size(), nt);
    ASSERT_EQ(bvh.analytic_order.size(), na);
    std::vector<uint8_t> seen_t(nt, 0), seen_a(na, 0);
    for (uint32_t i : bvh.triangle_order) {
        ASSERT_LT(i, nt);
        ASSERT_EQ(seen_t[i]++, 0) << "triangle " << i << " twice in triangle_order";
    }
    for (uint32_t i : bvh.analytic_order) {
        ASSERT_LT(i, na);
        ASSERT_EQ(seen_a[i]++, 0) << "analytic " << i << " twice in analytic_order";
    }
    // Walk the tree: every node reached once, children in the parent, leaves disjoint, covering
    // and in depth-first order (leaf ranges of each kind appear in increasing order).
    std::vector<uint8_t> reached(nodes.size(), 0), leaf_t(nt, 0), leaf_a(na, 0);
    reached[0] = reached[1] = 1;
    struct Item {
        uint32_t node, depth;
    };
    std::vector<Item> stack{{0, 0}};
    uint32_t next_t = 0, next_a = 0, deepest = 0;
    uint32_t expected_next_pair = 2;
    while (!stack.empty()) {
        const Item it = stack.back();
        stack.pop_back();
        const BvhNode& n = nodes[it.node];
        deepest = std::max(deepest, it.depth);
        if (n.count == 0) {
            ASSERT_EQ(n.first % 2, 0u) << "node " << it.node;
            ASSERT_GE(n.first, 2u);
            ASSERT_LT(n.first + 1, nodes.size());
            // Depth-first emission: pairs are allocated in visiting order.
            EXPECT_EQ(n.first, expected_next_pair) << "node " << it.node;
            expected_next_pair += 2;
            for (uint32_t c = n.first; c <= n.first + 1; ++c) {
                ASSERT_EQ(reached[c]++, 0) << "node " << c << " reached twice";
                EXPECT_TRUE(contains(n, nodes[c])) << "child " << c << " outside parent " << it.node;
            }
            stack.push_back({n.first + 1, it.depth + 1}); // left is visited first
            stack.push_back({n.first, it.depth + 1});
            continue;
        }
        const uint32_t count = n.count & format::kLeafCountMask;
        const bool analytic = (n.count & format::kLeafAnalyticBit) != 0;
        ASSERT_GE(count, 1u);
        EXPECT_LE(count, max_leaf_size) << "leaf " << it.node;
        if (analytic) {
            ASSERT_EQ(n.first, next_a) << "analytic leaves out of depth-first order";
            next_a += count;
            ASSERT_LE(next_a, na);
            for (uint32_t i = n.first; i < n.first + count; ++i) {
                ASSERT_EQ(leaf_a[i]++, 0);
                const format::AnalyticPrimitive& p = scene.analytics[bvh.analytic_order[i]];
                EXPECT_TRUE(contains(n, p.bounds_min, p.bounds_max));
            }
        } else {
            ASSERT_EQ(n.first, next_t) << "triangle leaves out of depth-first order";
            next_t += count;
            ASSERT_LE(next_t, nt);
            for (uint32_t i = n.first; i < n.first + count; ++i) {
                ASSERT_EQ(leaf_t[i]++, 0);
                const format::TrianglePositions& t = scene.triangles[bvh.triangle_order[i]];
                EXPECT_TRUE(contains(n, t.p0, t.p0) && contains(n, t.p1, t.p1) && contains(n, t.p2, t.p2));
            }
        }
    }
    EXPECT_EQ(next_t, nt) << "triangles in no leaf";
    EXPECT_EQ(next_a, na) << "analytics in no leaf";
    EXPECT_EQ(expected_next_pair, nodes.size()) << "nodes unreachable from the root";
    EXPECT_LE(deepest, format::kMaxBvhDepth);
    EXPECT_EQ(deepest, compiler::bvh_depth(nodes));
    EXPECT_TRUE(std::isfinite(bvh.info.sah_cost));
    EXPECT_EQ(bvh.info.max_leaf_size, max_leaf_size);
}

/// Half the surface area of a node's box, in doubles.
struct Box4Area {
    double of(const BvhNode& n) const {
        double e[3];
        for (int k = 0; k < 3; ++k) e[k] = static_cast<double>(n.bounds_max[k]) - static_cast<double>(n.bounds_min[k]);
        const double x = e[0], y = e[1], z = e[2];
        return x * y + y * z + z * x;
    }
};

BvhBuildResult build(const TestScene& scene, const BvhBuildConfig& config = {}) {
    BvhBuildResult out;
    const Status s = compiler::build_bvh(scene.triangles, scene.analytics, config, out);
    EXPECT_TRUE(s.ok()) << s.message();
    return out;
}

TEST(BvhBuild, InvariantsOnRealMeshes) {
    KILN_REQUIRE_ASSETS(assets);
    for (const char* rel : {"meshes/stanford-bunny/bun_zipper.ply", "meshes/armadillo/armadillo.obj",
                            "meshes/igea/igea.ply", "meshes/cornellbox/CornellBox-Original-Merged.obj"}) {
        SCOPED_TRACE(rel);
        TestScene scene;
        std::string error;
        ASSERT_TRUE(test::load_mesh((assets / rel).string(), scene, error)) << error;
        ASSERT_GT(scene.triangles.size(), 0u);
        for (uint32_t leaf : {4u, 1u}) {
            BvhBuildConfig config;
            config.max_leaf_size = leaf;
            check_invariants(scene, build(scene, config), leaf);
        }
    }
}

TEST(BvhBuild, RandomTriangleSoups) {
    for (uint32_t seed = 1; seed <= 4; ++seed) {
        TestScene scene;
        test::add_random_triangles(scene, 500 * seed * seed, 0.2f / static_cast<float>(seed), seed);
        for (uint32_t bins : {2u, 16u, 64u}) {
            for (uint32_t leaf : {1u, 4u, 8u}) {
                SCOPED_TRACE("seed " + std::to_string(seed) + " bins " + std::to_string(bins) + " leaf " +
                             std::to_string(leaf));
                BvhBuildConfig config;
                config.bin_count = bins;
                config.max_leaf_size = leaf;
                check_invariants(scene, build(scene, config), leaf);
            }
        }
    }
}

TEST(BvhBuild, SingleTriangleIsARootLeaf) {
    TestScene scene;
    scene.triangles.push_back(test::make_triangle({0, 0, 0}, {1, 0, 0}, {0, 1, 0}));
    const BvhBuildResult bvh = build(scene);
    check_invariants(scene, bvh, 4);
    ASSERT_EQ(bvh.nodes.size(), 2u);
    EXPECT_EQ(bvh.nodes[0].count, 1u);
    EXPECT_EQ(bvh.nodes[0].first, 0u);
    EXPECT_EQ(bvh.nodes[0].bounds_max[0], 1.0f);
    EXPECT_FLOAT_EQ(bvh.info.sah_cost, 1.0f); // C_i * 1 primitive * area ratio 1
}

TEST(BvhBuild, IdenticalTrianglesSplitInTheMiddle) {
    TestScene scene;
    for (int i = 0; i < 1000; ++i) scene.triangles.push_back(test::make_triangle({0, 0, 0}, {1, 0, 0}, {0, 1, 1}));
    const BvhBuildResult bvh = build(scene);
    check_invariants(scene, bvh, 4);
    // Median splits of the index range: a balanced tree of ceil(1000 / 4) = 250 leaves at most.
    EXPECT_LE(compiler::bvh_depth(bvh.nodes), 9u);
}

TEST(BvhBuild, PointLikeTrianglesFormValidTree) {
    TestScene scene;
    for (int i = 0; i < 300; ++i) scene.triangles.push_back(test::make_triangle({2, 2, 2}, {2, 2, 2}, {2, 2, 2}));
    check_invariants(scene, build(scene), 4);
}

TEST(BvhBuild, LeavesNeverMixTriangleAndAnalytic) {
    TestScene tiny;
    tiny.triangles.push_back(test::make_triangle({0, 0, 0}, {1, 0, 0}, {0, 1, 0}));
    tiny.analytics.push_back(test::make_analytic(format::AnalyticType::Sphere, {0.2f, 0.2f, 0}, {0, 0, 0}, {1, 1, 1}));
    const BvhBuildResult bvh = build(tiny);
    check_invariants(tiny, bvh, 4);
    EXPECT_EQ(bvh.nodes.size(), 4u); // root split by type into two leaves
    EXPECT_EQ(bvh.nodes[0].count, 0u);

    for (uint32_t seed = 1; seed <= 3; ++seed) {
        TestScene scene;
        test::add_random_triangles(scene, 2000, 0.1f, seed);
        test::add_random_analytics(scene, 300 * seed, seed + 100);
        for (uint32_t leaf : {1u, 4u, 16u}) {
            BvhBuildConfig config;
            config.max_leaf_size = leaf;
            check_invariants(scene, build(scene, config), leaf);
        }
    }
    TestScene only_analytics;
    test::add_random_analytics(only_analytics, 500, 7);
    check_invariants(only_analytics, build(only_analytics), 4);
}

TEST(BvhBuild, AdversarialInputStaysWithinMaxDepth) {
    // Geometrically spaced triangles with two bins: every split peels off only the ~14 triangles
    // in the upper half of the centroid range, so without the depth guard the tree would be about
    // 1500 / 14 levels deep.
    TestScene scene;
    float x = 1.0f;
    for (int i = 0; i < 1500; ++i) {
        scene.triangles.push_back(test::make_triangle({x, 0, 0}, {x, 1, 0}, {x, 0, 1}));
        x *= 1.05f;
    }
    BvhBuildConfig config;
    config.max_leaf_size = 1;
    config.bin_count = 2;
    const BvhBuildResult bvh = build(scene, config);
    check_invariants(scene, bvh, 1);
    EXPECT_LE(compiler::bvh_depth(bvh.nodes), format::kMaxBvhDepth);
    EXPECT_GE(compiler::bvh_depth(bvh.nodes), 20u); // the input really is adversarial
}

/// Scaling every coordinate by a power of two is exact, and the builder's decisions are
/// scale-free, so the trees must be identical.
TEST(BvhBuild, HugeAndTinyCoordinatesGiveTheSameTree) {
    TestScene base;
    test::add_random_triangles(base, 5000, 0.05f, 11);
    const BvhBuildResult reference = build(base);
    for (float scale : {0x1p100f, 0x1p-100f}) {
        TestScene scaled = base;
        for (format::TrianglePositions& t : scaled.triangles) {
            for (int k = 0; k < 3; ++k) {
                t.p0[k] *= scale;
                t.p1[k] *= scale;
                t.p2[k] *= scale;
            }
        }
        const BvhBuildResult bvh = build(scaled);
        check_invariants(scaled, bvh, 4);
        EXPECT_EQ(bvh.triangle_order, reference.triangle_order) << "scale " << scale;
        EXPECT_EQ(bvh.nodes.size(), reference.nodes.size());
        EXPECT_FLOAT_EQ(bvh.info.sah_cost, reference.info.sah_cost);
    }
}

TEST(BvhBuild, ThreadCountDoesNotChangeTheTree) {
    TestScene scene;
    test::add_random_triangles(scene, 150000, 0.02f, 5);
    BvhBuildConfig one;
    one.threads = 1;
    BvhBuildConfig four;
    four.threads = 4;
    const BvhBuildResult a = build(scene, one);
    const BvhBuildResult b = build(scene, four);
    check_invariants(scene, b, 4);
    ASSERT_EQ(a.nodes.size(), b.nodes.size());
    EXPECT_EQ(a.triangle_order, b.triangle_order);
    EXPECT_EQ(0, std::memcmp(a.nodes.data(), b.nodes.data(), a.nodes.size() * sizeof(BvhNode)));
}

/// Greedy top-down SAH with an exact sweep over every centroid-order split position of every
/// axis (doubles, written independently of the builder): the SAH cost of the tree it makes, not
/// yet divided by the root's area. Random inputs have no equal centroids or cost ties.
double greedy_exact_sah(const std::vector<format::TrianglePositions>& tris, std::vector<uint32_t> ids,
                        uint32_t leaf_size, double ct, double ci) {
    struct Box {
        double lo[3] = {1e300, 1e300, 1e300}, hi[3] = {-1e300, -1e300, -1e300};
        void grow(const format::TrianglePositions& t) {
            for (const float* p : {t.p0, t.p1, t.p2}) {
                for (int k = 0; k < 3; ++k) {
                    lo[k] = std::min(lo[k], double{p[k]});
                    hi[k] = std::max(hi[k], double{p[k]});
                }
            }
        }
        double area() const {
            const double x = hi[0] - lo[0], y = hi[1] - lo[1], z = hi[2] - lo[2];
            return x * y + y * z + z * x;
        }
    };
    auto centroid = [&](uint32_t i, int k) {
        const format::TrianglePositions& t = tris[i];
        return static_cast<double>(std::min({t.p0[k], t.p1[k], t.p2[k]})) * 0.5 +
               static_cast<double>(std::max({t.p0[k], t.p1[k], t.p2[k]})) * 0.5;
    };
    Box box;
    for (uint32_t i : ids) box.grow(tris[i]);
    const size_t n = ids.size();
    double best = 1e300;
    int best_axis = -1;
    size_t best_pos = 0;
    for (int k = 0; k < 3; ++k) {
        std::stable_sort(ids.begin(), ids.end(), [&](uint32_t a, uint32_t b) { return centroid(a, k) < centroid(b, k); });
        std::vector<double> right(n, 0.0);
        Box acc;
        for (size_t i = n - 1; i > 0; --i) {
            acc.grow(tris[ids[i]]);
            right[i] = acc.area() * static_cast<double>(n - i);
        }
        Box left;
        for (size_t i = 1; i < n; ++i) {
            left.grow(tris[ids[i - 1]]);
            const double c = left.area() * static_cast<double>(i) + right[i];
            if (c < best) {
                best = c;
                best_axis = k;
                best_pos = i;
            }
        }
    }
    const double split_cost = ct + ci * best / box.area();
    if (n <= leaf_size && (best_axis < 0 || split_cost >= ci * static_cast<double>(n))) {
        return ci * static_cast<double>(n) * box.area();
    }
    std::stable_sort(ids.begin(), ids.end(),
                     [&](uint32_t a, uint32_t b) { return centroid(a, best_axis) < centroid(b, best_axis); });
    const std::vector<uint32_t> l(ids.begin(), ids.begin() + static_cast<std::ptrdiff_t>(best_pos));
    const std::vector<uint32_t> r(ids.begin() + static_cast<std::ptrdiff_t>(best_pos), ids.end());
    return ct * box.area() + greedy_exact_sah(tris, l, leaf_size, ct, ci) + greedy_exact_sah(tris, r, leaf_size, ct, ci);
}

/// Nodes of at most kSmallMaxPrims primitives are finished by the presorted exact sweep: on inputs
/// that small the whole tree must be the greedy exact-SAH tree.
TEST(BvhBuild, SmallNodesGetTheGreedyExactSahTree) {
    for (uint32_t seed = 1; seed <= 40; ++seed) {
        TestScene scene;
        const uint32_t n = 1 + seed % compiler::bvh::kSmallMaxPrims;
        test::add_random_triangles(scene, n, 0.3f, seed);
        for (uint32_t leaf : {1u, 2u, 4u}) {
            BvhBuildConfig config;
            config.max_leaf_size = leaf;
            config.traversal_cost = 1.0f + 0.25f * static_cast<float>(seed % 3);
            const BvhBuildResult bvh = build(scene, config);
            check_invariants(scene, bvh, leaf);
            std::vector<uint32_t> ids(n);
            std::iota(ids.begin(), ids.end(), 0u);
            Box4Area root;
            const double root_area = root.of(bvh.nodes[0]);
            const double expected = greedy_exact_sah(scene.triangles, ids, leaf, config.traversal_cost, 1.0) / root_area;
            EXPECT_NEAR(bvh.info.sah_cost, expected, 1e-5 * expected) << "seed " << seed << " n " << n << " leaf " << leaf;
        }
    }
}

/// The parallel paths (data-parallel root, subtree tasks, parallel emission with analytic leaves
/// among the triangle leaves) give the same bytes on any thread count.
TEST(BvhBuild, ThreadCountDoesNotChangeTheTreeWithAnalytics) {
    TestScene scene;
    test::add_random_triangles(scene, 140000, 0.02f, 21);
    test::add_random_analytics(scene, 3000, 22);
    BvhBuildResult first;
    for (uint32_t threads : {1u, 2u, 3u}) {
        BvhBuildConfig config;
        config.threads = threads;
        const BvhBuildResult bvh = build(scene, config);
        check_invariants(scene, bvh, 4);
        if (threads == 1) {
            first = bvh;
            continue;
        }
        ASSERT_EQ(bvh.nodes.size(), first.nodes.size()) << threads << " threads";
        EXPECT_EQ(bvh.triangle_order, first.triangle_order) << threads << " threads";
        EXPECT_EQ(bvh.analytic_order, first.analytic_order) << threads << " threads";
        EXPECT_EQ(0, std::memcmp(bvh.nodes.data(), first.nodes.data(), bvh.nodes.size() * sizeof(BvhNode)));
    }
}

TEST(BvhBuild, MoreThreadsThanTopNodesGiveTheSameTree) {
    // Each worker allocates node pairs from its own block of the arena: with many workers on a
    // small input most blocks stay partly unused, which must neither overflow the arena nor show
    // in the emitted tree.
    TestScene scene;
    test::add_random_triangles(scene, 40000, 0.03f, 31);
    test::add_random_analytics(scene, 500, 32);
    BvhBuildConfig one;
    one.threads = 1;
    const BvhBuildResult first = build(scene, one);
    for (uint32_t threads : {7u, 16u}) {
        BvhBuildConfig config;
        config.threads = threads;
        const BvhBuildResult bvh = build(scene, config);
        check_invariants(scene, bvh, 4);
        ASSERT_EQ(bvh.nodes.size(), first.nodes.size()) << threads << " threads";
        EXPECT_EQ(bvh.triangle_order, first.triangle_order) << threads << " threads";
        EXPECT_EQ(bvh.analytic_order, first.analytic_order) << threads << " threads";
        EXPECT_EQ(0, std::memcmp(bvh.nodes.data(), first.nodes.data(), bvh.nodes.size() * sizeof(BvhNode)));
    }
}

TEST(BvhBuild, PairCursorsHandOutDisjointPairsWithinTheArena) {
    constexpr uint32_t kCursors = 3, kPairs = 1000; // 1000 pairs: several blocks per cursor
    compiler::bvh::NodeArena arena(compiler::bvh::BinnedSahBuilder::arena_nodes(kCursors * kPairs, kCursors));
    std::vector<compiler::bvh::PairCursor> cursors(kCursors, compiler::bvh::PairCursor(arena));
    std::vector<uint32_t> pairs;
    for (uint32_t i = 0; i < kPairs; ++i) {
        for (compiler::bvh::PairCursor& c : cursors) pairs.push_back(c.allocate_pair());
    }
    std::sort(pairs.begin(), pairs.end());
    EXPECT_TRUE(std::adjacent_find(pairs.begin(), pairs.end()) == pairs.end()) << "a pair handed out twice";
    for (uint32_t p : pairs) {
        EXPECT_EQ(p % 2, 0u);
        EXPECT_GE(p, 2u); // 0 is the root, 1 unused
        EXPECT_LE(size_t{p} + 2, arena.capacity());
    }
}

TEST(BvhTaskQueue, EachWorkerRunsOneTaskAtATime) {
    // Tasks that take their worker index use it for per-thread state (the builder's PairCursor):
    // the index must be below the thread count and never be given to two running tasks.
    for (uint32_t threads : {1u, 2u, 4u}) {
        compiler::TaskQueue q;
        std::vector<std::atomic<int>> running(threads);
        std::atomic<int> bad{0}, ran{0};
        for (int t = 0; t < 2000; ++t) {
            q.push([&, threads](uint32_t w) {
                if (w >= threads) {
                    bad.fetch_add(1);
                    return;
                }
                if (running[w].fetch_add(1) != 0) bad.fetch_add(1);
                volatile uint32_t spin = 0;
                for (uint32_t i = 0; i < 2000; ++i) spin = spin + i;
                running[w].fetch_sub(1);
                ran.fetch_add(1);
            });
        }
        q.run(threads);
        EXPECT_EQ(bad.load(), 0) << threads << " threads";
        EXPECT_EQ(ran.load(), 2000) << threads << " threads";
    }
}

TEST(BvhBuild, RejectsEmptyAndNonFiniteInput) {
    BvhBuildResult out;
    EXPECT_FALSE(compiler::build_bvh({}, {}, {}, out).ok());
    TestScene scene;
    scene.triangles.push_back(test::make_triangle({0, 0, 0}, {1, 0, 0}, {0, NAN, 0}));
    EXPECT_FALSE(compiler::build_bvh(scene.triangles, scene.analytics, {}, out).ok());
    scene.triangles[0].p1[1] = 0.0f;
    scene.triangles[0].p2[1] = INFINITY;
    EXPECT_FALSE(compiler::build_bvh(scene.triangles, scene.analytics, {}, out).ok());
}

TEST(BvhSah, CostOfTwoLeafTree) {
    // Two right triangles in the planes x = 0 and x = 3; with leaves of one the root must split.
    TestScene scene;
    scene.triangles.push_back(test::make_triangle({0, 0, 0}, {0, 1, 0}, {0, 0, 1}));
    scene.triangles.push_back(test::make_triangle({3, 0, 0}, {3, 1, 0}, {3, 0, 1}));
    BvhBuildConfig config;
    config.max_leaf_size = 1;
    config.traversal_cost = 2.0f;
    config.intersection_cost = 3.0f;
    const BvhBuildResult bvh = build(scene, config);
    ASSERT_EQ(bvh.nodes.size(), 4u);
    // Root half area 3*1 + 1*1 + 1*3 = 7; each leaf is a 0 x 1 x 1 box: half area 1.
    const float expected = 2.0f * 1.0f + 3.0f * (1.0f / 7.0f) * 2.0f;
    EXPECT_FLOAT_EQ(static_cast<float>(kiln::bvh_sah_cost(bvh.nodes, 2.0f, 3.0f)), expected);
    EXPECT_FLOAT_EQ(bvh.info.sah_cost, expected);
    EXPECT_EQ(bvh.info.traversal_cost, 2.0f);
    EXPECT_EQ(bvh.info.intersection_cost, 3.0f);
}

} // namespace
} // namespace kiln
