// The CPU backend's wide BVH (runtime/cpu/cpu_bvh.h): the collapse keeps every binary leaf exactly
// once, and both child-box tests (AVX2 when this CPU has it, and the scalar one the tests force)
// return the reference traversal's hits, closest (same t, same primitive and instance or a tie at
// that t) and any, on random, camera and diffuse rays over random, analytic, real-mesh, course,
// alpha-tested and instanced scenes; a CPU render with the wide tree equals the reference
// traversal's image bit for bit.

#include "compiler/bvh_builder.h"
#include "runtime/core/instance.h"
#include "runtime/core/sampling.h"
#include "runtime/core/scene_query.h"
#include "runtime/core/traverse.h"
#include "runtime/cpu/cpu_bvh.h"
#include "tests/compiler/bvh_test_support.h"
#include "tests/runtime/core/traversal_test_support.h"
#include "tests/runtime/cpu/render_test_support.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <limits>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <tuple>
#include <vector>

namespace kiln {
namespace {

using test::OrderedScene;
using test::TestScene;

uint32_t config_max_leaf() {
    return compiler::BvhBuildConfig{}.max_leaf_size;
}

/// `max_leaf_size` above the default, with a node cost that makes the SAH keep large leaves.
std::unique_ptr<OrderedScene> build(const TestScene& scene, uint32_t max_leaf_size = config_max_leaf()) {
    compiler::BvhBuildConfig config;
    config.max_leaf_size = max_leaf_size;
    if (max_leaf_size > config_max_leaf())
        config.traversal_cost = 20.0f;
    compiler::BvhBuildResult bvh;
    const Status s = compiler::build_bvh(scene.triangles, scene.analytics, config, bvh);
    EXPECT_TRUE(s.ok()) << s.message();
    return std::make_unique<OrderedScene>(scene, bvh);
}

/// t of `hit`'s primitive (in its instance) along `ray`, or -1 when the ray misses it.
float primitive_t(const SceneView& view, const Ray& ray, const Hit& hit) {
    PreparedRay r = prepare_ray(ray);
    float t = -1.0f, u, v;
    if (hit.kind == static_cast<uint32_t>(HitKind::Analytic))
        return intersect_analytic(r, view.analytics[hit.primitive], kInfinity, t) ? t : -1.0f;
    if (hit.instance != kNoInstance)
        r = prepare_ray(instance_ray(view.instances[hit.instance], r, kInfinity));
    return intersect_triangle(r, view.triangle_positions[hit.primitive], kInfinity, t, u, v)
               ? t
               : -1.0f;
}

/// How many rays hit, how many of those hit an instanced triangle, and how many another primitive
/// at the same t (ties).
struct Agreement {
    uint32_t hits = 0, instanced = 0, ties = 0;
};

/// The wide tree (with `isa`) against the reference traversal on every ray: closest hit and any
/// hit with t_max at infinity, at the hit and at fractions of it.
Agreement expect_reference_hits(const SceneView& reference, cpu::CpuIsa isa,
                                const std::vector<Ray>& rays) {
    cpu::CpuWideBvh tree;
    SceneView wide = reference;
    Status s = tree.build(wide);
    EXPECT_TRUE(s.ok()) << s.message();
    s = tree.attach(wide, isa);
    EXPECT_TRUE(s.ok()) << s.message();
    EXPECT_EQ(tree.isa(), isa);
    Agreement a;
    for (size_t i = 0; i < rays.size(); ++i) {
        const Ray& ray = rays[i];
        Hit expected, got;
        const bool e = intersect_closest(reference, ray, expected);
        const bool g = scene_intersect_closest(wide, ray, got);
        EXPECT_EQ(e, g) << "ray " << i;
        if (e != g)
            return a;
        if (e) {
            ++a.hits;
            if (got.instance != kNoInstance)
                ++a.instanced;
            EXPECT_EQ(expected.t, got.t) << "ray " << i;
            EXPECT_EQ(expected.kind, got.kind) << "ray " << i;
            if (expected.primitive == got.primitive && expected.instance == got.instance) {
                EXPECT_EQ(expected.u, got.u) << "ray " << i;
                EXPECT_EQ(expected.v, got.v) << "ray " << i;
            } else {
                ++a.ties;
                EXPECT_EQ(primitive_t(reference, ray, got), expected.t)
                    << "ray " << i << ": not a tie";
            }
        }
        for (const float fraction : {2.0f, 1.0f, 0.999f, 0.5f}) {
            Ray shadow = ray;
            shadow.t_max = e && fraction < 2.0f ? expected.t * fraction : kInfinity;
            EXPECT_EQ(intersect_any(reference, shadow), scene_intersect_any(wide, shadow))
                << "ray " << i << " t_max " << shadow.t_max;
        }
    }
    return a;
}

/// Rays through each pixel centre of a w x h image of the scene's camera, and one
/// cosine-distributed bounce off each hit (the reference traversal's), leaving on the side the
/// camera ray came from.
std::vector<Ray> camera_and_diffuse_rays(const SceneView& view, uint32_t w, uint32_t h) {
    const Camera camera = make_camera(*view.settings, w, h);
    std::vector<Ray> rays;
    std::mt19937 rng(5u);
    std::uniform_real_distribution<float> u01(0.0f, 1.0f);
    for (uint32_t y = 0; y < h; ++y) {
        for (uint32_t x = 0; x < w; ++x) {
            Ray ray = camera_ray(camera, x, y, 0.5f, 0.5f, 0.5f, 0.5f);
            ray.alpha_seed = y * w + x;
            rays.push_back(ray);
            Hit hit;
            if (!intersect_closest(view, ray, hit) ||
                hit.kind != static_cast<uint32_t>(HitKind::Triangle))
                continue;
            Vec3 p0, p1, p2;
            placed_triangle(view, hit.instance, hit.primitive, p0, p1, p2);
            Vec3 n = normalize(cross(p1 - p0, p2 - p0));
            if (dot(n, ray.direction) > 0.0f)
                n = -n;
            const Vec3 p = p0 * (1.0f - hit.u - hit.v) + p1 * hit.u + p2 * hit.v;
            const Vec3 local = sample_cosine_hemisphere(u01(rng), u01(rng));
            const Frame frame = Frame::from_normal(n);
            Ray bounce;
            bounce.origin = offset_ray_origin(p, n);
            bounce.direction = frame.to_world(local);
            bounce.alpha_seed = static_cast<uint32_t>(rng());
            rays.push_back(bounce);
        }
    }
    return rays;
}

class CpuWideTraversal : public ::testing::TestWithParam<cpu::CpuIsa> {
  protected:
    void SetUp() override {
        if (GetParam() == cpu::CpuIsa::Avx2 && !cpu::cpu_has_avx2())
            GTEST_SKIP() << "this CPU has no AVX2 + FMA";
    }
};

TEST(CpuWideBvh, EveryPrimitiveInExactlyOneLeaf) {
    TestScene scene;
    test::add_random_triangles(scene, 5000, 0.05f, 3u);
    test::add_random_analytics(scene, 500, 4u);
    const auto s = build(scene);
    cpu::CpuWideBvh tree;
    ASSERT_TRUE(tree.build(s->view).ok());
    // (kind bits, primitive index) of every primitive each tree's leaves reference.
    using Ref = std::tuple<uint32_t, uint32_t>;
    std::vector<Ref> binary, wide;
    auto add = [](std::vector<Ref>& out, uint32_t first, uint32_t count) {
        for (uint32_t i = 0; i < (count & format::kLeafCountMask); ++i)
            out.emplace_back(count & ~format::kLeafCountMask, first + i);
    };
    for (uint32_t i = 0; i < s->view.node_count; ++i) {
        const format::BvhNode& n = s->nodes[i];
        if (n.count != 0 && i != 1)
            add(binary, n.first, n.count); // node 1 is padding
    }
    uint32_t merged = 0;
    for (const cpu::CpuWideNode& n : tree.nodes()) {
        for (uint32_t k = 0; k < cpu::kCpuWideWidth; ++k) {
            if (n.count[k] == 0)
                continue;
            add(wide, tree.leaf_first(n.child[k], n.count[k]), n.count[k]);
            merged += (n.count[k] & format::kLeafCountMask) > config_max_leaf() ? 1u : 0u;
        }
    }
    std::sort(binary.begin(), binary.end());
    std::sort(wide.begin(), wide.end());
    EXPECT_EQ(binary, wide);
    EXPECT_GT(merged, 0u) << "small subtrees become one leaf";
    EXPECT_LT(tree.nodes().size() * 6, size_t{s->view.node_count})
        << "8-wide nodes: far fewer than binary ones";
}

double box_area(const float* lo, const float* hi) {
    const double dx = hi[0] - lo[0], dy = hi[1] - lo[1], dz = hi[2] - lo[2];
    return dx * dy + dy * dz + dz * dx;
}

double slot_area(const cpu::CpuWideNode& n, uint32_t s) {
    const float lo[3] = {n.box[0][s], n.box[1][s], n.box[2][s]};
    const float hi[3] = {n.box[3][s], n.box[4][s], n.box[5][s]};
    return box_area(lo, hi);
}

double node_cost() {
    return static_cast<double>(cpu::kWideNodeCost);
}

double leaf_cost(uint32_t count) {
    return static_cast<double>(cpu::wide_leaf_cost(count));
}

/// The collapse's cost (cpu_bvh.h) of the wide tree `tree` holds from wide node `w`, whose box
/// has surface area `area`, recomputed from its nodes.
double wide_tree_cost(const cpu::CpuWideBvh& tree, uint32_t w, double area) {
    const cpu::CpuWideNode& n = tree.nodes()[w];
    double cost = area * node_cost();
    for (uint32_t s = 0; s < cpu::kCpuWideWidth && !(n.box[0][s] > n.box[3][s]); ++s) {
        cost += n.count[s] == 0 ? wide_tree_cost(tree, n.child[s], slot_area(n, s))
                                : slot_area(n, s) * leaf_cost(n.count[s]);
    }
    return cost;
}

double node_area(const format::BvhNode& n) {
    return box_area(n.bounds_min, n.bounds_max);
}

/// The same cost for the usual greedy collapse of binary node `i` (open the interior child of
/// largest surface area until there are 8 children; leaves are the binary leaves).
double greedy_collapse_cost(const SceneView& view, uint32_t i) {
    std::vector<uint32_t> children{view.nodes[i].first, view.nodes[i].first + 1};
    while (children.size() < cpu::kCpuWideWidth) {
        auto widest = children.end();
        for (auto c = children.begin(); c != children.end(); ++c) {
            if (view.nodes[*c].count == 0 &&
                (widest == children.end() ||
                 node_area(view.nodes[*c]) > node_area(view.nodes[*widest])))
                widest = c;
        }
        if (widest == children.end())
            break;
        const uint32_t opened = *widest;
        *widest = view.nodes[opened].first;
        children.push_back(view.nodes[opened].first + 1);
    }
    double cost = node_area(view.nodes[i]) * node_cost();
    for (const uint32_t c : children) {
        const format::BvhNode& n = view.nodes[c];
        cost += n.count != 0 ? node_area(n) * leaf_cost(n.count) : greedy_collapse_cost(view, c);
    }
    return cost;
}

TEST(CpuWideBvh, CollapseCostIsTheBuiltTreesAndBeatsTheGreedyCollapse) {
    TestScene scene;
    test::add_random_triangles(scene, 5000, 0.05f, 11u);
    test::add_random_analytics(scene, 200, 12u);
    const auto s = build(scene);
    cpu::CpuWideBvh tree;
    ASSERT_TRUE(tree.build(s->view).ok());
    ASSERT_EQ(s->view.nodes[0].count, 0u);
    const double built = wide_tree_cost(tree, tree.world_root(), node_area(s->view.nodes[0]));
    EXPECT_NEAR(built, tree.collapse_cost(), 1e-4 * built) << "the tree is the one the costs chose";
    const double greedy = greedy_collapse_cost(s->view, 0);
    EXPECT_LT(built, greedy) << "the SAH-driven collapse costs less than the greedy one";
}

TEST(CpuWideBvh, TriangleBlocksHoldEachLeafsTrianglesInOrder) {
    TestScene scene;
    test::add_random_triangles(scene, 3000, 0.05f, 9u);
    test::add_random_analytics(scene, 300, 10u);
    const auto s = build(scene);
    cpu::CpuWideBvh tree;
    ASSERT_TRUE(tree.build(s->view).ok());
    const std::vector<cpu::TriangleBlock4>& blocks = tree.triangle_blocks();
    uint32_t padded = 0, analytic = 0;
    size_t used = 0;
    for (const cpu::CpuWideNode& n : tree.nodes()) {
        for (uint32_t k = 0; k < cpu::kCpuWideWidth; ++k) {
            if (!cpu::CpuWideBvh::is_triangle_leaf(n.count[k])) {
                analytic += n.count[k] != 0 ? 1u : 0u;
                continue;
            }
            const uint32_t first = tree.leaf_first(n.child[k], n.count[k]);
            const uint32_t count = n.count[k] & format::kLeafCountMask;
            const uint32_t lanes = cpu::kTriangleBlockLanes;
            for (uint32_t j = 0; j < (count + lanes - 1) / lanes * lanes; ++j) {
                const cpu::TriangleBlock4& b = blocks.at(n.child[k] + j / lanes);
                EXPECT_EQ(b.first, first + j / lanes * lanes);
                // Lanes past the leaf repeat its last triangle.
                const format::TrianglePositions& t =
                    s->view.triangle_positions[first + std::min(j, count - 1)];
                for (uint32_t a = 0; a < 3; ++a) {
                    EXPECT_EQ(b.corner[0][a][j % lanes], t.p0[a]);
                    EXPECT_EQ(b.corner[1][a][j % lanes], t.p1[a]);
                    EXPECT_EQ(b.corner[2][a][j % lanes], t.p2[a]);
                }
                padded += j >= count ? 1u : 0u;
            }
            used += (count + lanes - 1) / lanes;
        }
    }
    EXPECT_EQ(used, blocks.size()) << "every block belongs to one leaf";
    EXPECT_GT(padded, 0u);
    EXPECT_GT(analytic, 0u) << "analytic leaves keep their BvhNode::first";
}

TEST(CpuWideBvh, AnalyticBoundsAreABoxsBoundsAndInfiniteForOtherShapes) {
    TestScene scene;
    test::add_random_analytics(scene, 300, 12u);
    const auto s = build(scene);
    cpu::CpuWideBvh tree;
    ASSERT_TRUE(tree.build(s->view).ok());
    uint32_t boxes = 0, others = 0;
    for (uint32_t i = 0; i < s->view.analytic_count; ++i) {
        const format::AnalyticPrimitive& prim = s->view.analytics[i];
        const bool box = prim.type == static_cast<uint32_t>(format::AnalyticType::Box);
        (box ? boxes : others) += 1;
        for (uint32_t a = 0; a < 3; ++a) {
            EXPECT_EQ(tree.analytic_bounds(cpu::kBoxLoX + a)[i], box ? prim.bounds_min[a] : -kInfinity)
                << "primitive " << i;
            EXPECT_EQ(tree.analytic_bounds(cpu::kBoxHiX + a)[i], box ? prim.bounds_max[a] : kInfinity)
                << "primitive " << i;
        }
    }
    EXPECT_GT(boxes, 0u);
    EXPECT_GT(others, 0u);
    EXPECT_TRUE(tree.has_analytic_boxes());
}

TEST(CpuWideBvh, SmallAnalyticLeavesTakeASlotPerPrimitiveBoxedByItsBounds) {
    TestScene scene;
    test::add_random_analytics(scene, 300, 15u);
    const auto s = build(scene);
    uint32_t binary_single = 0;
    for (uint32_t i = 0; i < s->view.node_count; ++i)
        binary_single += s->view.nodes[i].count == (format::kLeafAnalyticBit | 1u) ? 1u : 0u;
    cpu::CpuWideBvh tree;
    ASSERT_TRUE(tree.build(s->view).ok());
    uint32_t wide_single = 0;
    for (const cpu::CpuWideNode& n : tree.nodes()) {
        for (uint32_t k = 0; k < cpu::kCpuWideWidth; ++k) {
            if (n.count[k] != (format::kLeafAnalyticBit | 1u))
                continue;
            ++wide_single;
            // The AVX2 traversal skips intersect_analytic's bounds test in these slots.
            const format::AnalyticPrimitive& prim = s->view.analytics[n.child[k]];
            for (uint32_t a = 0; a < 3; ++a) {
                EXPECT_EQ(n.box[cpu::kBoxLoX + a][k], prim.bounds_min[a])
                    << "primitive " << n.child[k];
                EXPECT_EQ(n.box[cpu::kBoxHiX + a][k], prim.bounds_max[a])
                    << "primitive " << n.child[k];
            }
        }
    }
    EXPECT_GT(wide_single, binary_single) << "some leaves of several primitives are split";
}

TEST(CpuWideBvh, EmptySceneMissesAndMalformedTreeFails) {
    SceneView empty;
    cpu::CpuWideBvh tree;
    ASSERT_TRUE(tree.build(empty).ok());
    ASSERT_TRUE(tree.attach(empty, cpu::CpuIsa::Scalar).ok());
    Ray ray;
    ray.direction = {0.0f, 0.0f, 1.0f};
    Hit hit;
    EXPECT_FALSE(scene_intersect_closest(empty, ray, hit));
    EXPECT_FALSE(scene_intersect_any(empty, ray));
    format::BvhNode nodes[2] = {};
    nodes[0].first = 6; // children 6 and 7 of a 2-node array
    SceneView bad;
    bad.nodes = nodes;
    bad.node_count = 2;
    EXPECT_FALSE(tree.build(bad).ok());
    nodes[0].first = UINT32_MAX; // children UINT32_MAX and, wrapped, 0 (a fuzz finding)
    EXPECT_FALSE(tree.build(bad).ok());
}

TEST(CpuWideBvh, PaysForEveryTreeButOneLeaf) {
    format::BvhNode nodes[3] = {};
    SceneView view;
    EXPECT_TRUE(cpu::wide_bvh_pays(view)) << "empty: the wide tree's empty answer";
    view.nodes = nodes;
    view.node_count = 1;
    nodes[0].count = 1u | format::kLeafAnalyticBit;
    EXPECT_FALSE(cpu::wide_bvh_pays(view)) << "one analytic leaf";
    nodes[0].count = 3u;
    EXPECT_FALSE(cpu::wide_bvh_pays(view)) << "one triangle leaf";
    view.blas_count = 1;
    EXPECT_TRUE(cpu::wide_bvh_pays(view)) << "bottom-level trees are behind the leaf";
    view.blas_count = 0;
    nodes[0].count = 0u;
    nodes[0].first = 1u;
    nodes[1].count = nodes[2].count = 1u | format::kLeafAnalyticBit;
    view.node_count = 3;
    EXPECT_TRUE(cpu::wide_bvh_pays(view)) << "two leaves";
}

TEST(CpuWideBvh, UnreachableNodeWithWrappingChildLinkIsIgnored) {
    // A valid file may hold nodes no tree reaches; the collapse reads every node, so a garbage
    // link there must not be followed (first + 1 wrapped to 0 and read costs[UINT32_MAX]: a fuzz
    // finding at 8982fb8).
    TestScene scene;
    test::add_random_triangles(scene, 300, 0.05f, 3u);
    const auto s = build(scene);
    std::vector<format::BvhNode> nodes(s->view.nodes, s->view.nodes + s->view.node_count);
    format::BvhNode stray = {};
    stray.first = UINT32_MAX;
    nodes.push_back(stray);
    SceneView view = s->view;
    view.nodes = nodes.data();
    view.node_count = static_cast<uint32_t>(nodes.size());
    const Agreement a =
        expect_reference_hits(view, cpu::CpuIsa::Scalar, test::make_rays(view, 2000, 2u));
    EXPECT_GT(a.hits, 50u);
}

TEST_P(CpuWideTraversal, RandomTrianglesMatchReference) {
    TestScene scene;
    test::add_random_triangles(scene, 20000, 0.05f, 7u);
    const auto s = build(scene);
    const Agreement a =
        expect_reference_hits(s->view, GetParam(), test::make_rays(s->view, 20000, 1u));
    EXPECT_GT(a.hits, 2000u);
}

TEST_P(CpuWideTraversal, AnalyticHeavyMatchesReference) {
    TestScene scene;
    test::add_random_analytics(scene, 3000, 11u);
    test::add_random_triangles(scene, 500, 0.2f, 12u);
    const auto s = build(scene);
    const Agreement a =
        expect_reference_hits(s->view, GetParam(), test::make_rays(s->view, 20000, 2u));
    EXPECT_GT(a.hits, 2000u);
}

TEST_P(CpuWideTraversal, LargeAnalyticLeavesMatchReference) {
    // Leaves of up to 20 primitives: the AVX2 leaf test takes their bounds eight at a time.
    TestScene scene;
    test::add_random_analytics(scene, 2000, 13u);
    const auto s = build(scene, 20);
    uint32_t largest = 0;
    for (uint32_t i = 0; i < s->view.node_count; ++i)
        if ((s->view.nodes[i].count & format::kLeafAnalyticBit) != 0u)
            largest = std::max(largest, s->view.nodes[i].count & format::kLeafCountMask);
    ASSERT_GT(largest, cpu::kCpuWideWidth) << "no leaf takes two 8-lane tests";
    const Agreement a =
        expect_reference_hits(s->view, GetParam(), test::make_rays(s->view, 10000, 3u));
    EXPECT_GT(a.hits, 1000u);
}

TEST_P(CpuWideTraversal, SpheresOnlyMatchReference) {
    // No boxes: the AVX2 traversal without the analytic bounds test (cpu_bvh.h).
    TestScene scene;
    test::add_random_analytics(scene, 2000, 14u);
    std::erase_if(scene.analytics, [](const format::AnalyticPrimitive& p) {
        return p.type == static_cast<uint32_t>(format::AnalyticType::Box);
    });
    const auto s = build(scene);
    cpu::CpuWideBvh tree;
    ASSERT_TRUE(tree.build(s->view).ok());
    EXPECT_FALSE(tree.has_analytic_boxes());
    const Agreement a =
        expect_reference_hits(s->view, GetParam(), test::make_rays(s->view, 10000, 4u));
    EXPECT_GT(a.hits, 1000u);
}

TEST_P(CpuWideTraversal, RealMeshMatchesReference) {
    KILN_REQUIRE_ASSETS(assets);
    TestScene scene;
    std::string error;
    ASSERT_TRUE(
        test::load_mesh((assets / "meshes/stanford-bunny/bun_zipper.ply").string(), scene, error))
        << error;
    const auto s = build(scene);
    const Agreement a =
        expect_reference_hits(s->view, GetParam(), test::make_rays(s->view, 20000, 3u));
    EXPECT_GT(a.hits, 2000u);
}

/// Rays with a NaN or infinite origin or direction component: the wide tree's empty slots must
/// not turn their NaN slab distances into a cycle (a fuzzed file's camera found one); they get
/// the reference traversal's answer.
std::vector<Ray> non_finite_rays(const SceneView& view) {
    std::vector<Ray> rays = test::make_rays(view, 64, 5u);
    const float bad[] = {std::numeric_limits<float>::quiet_NaN(), kInfinity, -kInfinity};
    for (size_t i = 0; i < rays.size(); ++i) {
        Vec3& v = i % 2 == 0 ? rays[i].origin : rays[i].direction;
        v[static_cast<int>(i / 2 % 3)] = bad[i % 3];
    }
    return rays;
}

TEST_P(CpuWideTraversal, NonFiniteRaysEndWithTheReferenceAnswer) {
    TestScene scene;
    test::add_random_triangles(scene, 2000, 0.05f, 7u);
    test::add_random_analytics(scene, 200, 11u);
    const auto s = build(scene);
    expect_reference_hits(s->view, GetParam(), non_finite_rays(s->view));
}

/// `json` compiled and opened once for the whole program (both ISAs and the render tests use it),
/// in a folder named after the first test that asks: ctest -j runs each test as a process of its
/// own, two at once, and one folder for both ISAs' tests let one's temp_dir empty it while the
/// other loaded from it (CornellMatchesReference and NonFiniteRaysThroughInstancesEnd failed now
/// and then under ctest -j2).
const test::LoadedScene& compiled(const std::filesystem::path& json) {
    static std::map<std::string, std::unique_ptr<test::LoadedScene>> scenes;
    std::unique_ptr<test::LoadedScene>& scene = scenes[json.string()];
    if (scene == nullptr) {
        scene = std::make_unique<test::LoadedScene>();
        const Status s = test::load_scene(
            json,
            test::temp_dir(
                "cpu-wide-" + json.stem().string() + "-" +
                test::param_name(::testing::UnitTest::GetInstance()->current_test_info()->name())),
            *scene);
        EXPECT_TRUE(s.ok()) << s.message();
    }
    return *scene;
}

/// Compiled course, alpha-tested and instanced scenes: camera rays, their diffuse bounces and
/// random rays.
void expect_compiled_scene_matches(const std::filesystem::path& json, cpu::CpuIsa isa,
                                   uint32_t min_hits, uint32_t min_instances = 0) {
    const test::LoadedScene& scene = compiled(json);
    ASSERT_NE(scene.view.settings, nullptr);
    ASSERT_GE(scene.view.instance_count, min_instances);
    std::vector<Ray> rays = camera_and_diffuse_rays(scene.view, 64, 64);
    const std::vector<Ray> random = test::make_rays(scene.view, 4000, 9u);
    rays.insert(rays.end(), random.begin(), random.end());
    const Agreement a = expect_reference_hits(scene.view, isa, rays);
    EXPECT_GT(a.hits, min_hits);
    if (min_instances > 0) {
        EXPECT_GT(a.instanced, min_hits / 10) << "instanced hits";
    }
}

TEST_P(CpuWideTraversal, CornellMatchesReference) {
    KILN_REQUIRE_ASSETS(assets);
    expect_compiled_scene_matches(assets / "seed-scenes/scenes/cornell.json", GetParam(), 6000);
}

TEST_P(CpuWideTraversal, InstancedSceneMatchesReference) {
    expect_compiled_scene_matches(test::source_dir() / "scenes/instancing/tetra_room.json",
                                  GetParam(), 4000, 7);
}

TEST_P(CpuWideTraversal, NonFiniteRaysThroughInstancesEnd) {
    const test::LoadedScene& scene = compiled(test::source_dir() / "scenes/instancing/tetra_room.json");
    ASSERT_NE(scene.view.settings, nullptr);
    expect_reference_hits(scene.view, GetParam(), non_finite_rays(scene.view));
}

TEST_P(CpuWideTraversal, AlphaInstancedSceneMatchesReference) {
    KILN_REQUIRE_ASSETS(assets); // the scene instances ../shared/assets/gltf/AlphaBlendModeTest
    expect_compiled_scene_matches(test::source_dir() / "scenes/instancing/alpha_pair.json",
                                  GetParam(), 1000, 2);
}

INSTANTIATE_TEST_SUITE_P(Isa, CpuWideTraversal,
                         ::testing::Values(cpu::CpuIsa::Scalar, cpu::CpuIsa::Avx2),
                         [](const ::testing::TestParamInfo<cpu::CpuIsa>& param) {
                             return param.param == cpu::CpuIsa::Scalar ? std::string("Scalar")
                                                                       : std::string("Avx2");
                         });

/// A CPU render with each child-box test equals the reference traversal's image (same seed) bit
/// for bit: the hits are the same, and a tie would have to change a sample to break it.
/// `wide_used`: whether CpuBvh::Wide is expected to trace with the wide tree (wide_bvh_pays).
void expect_same_image(const std::filesystem::path& json, bool wide_used = true) {
    const test::LoadedScene& scene = compiled(json);
    ASSERT_NE(scene.view.settings, nullptr);
    RenderSettings rs;
    rs.width = 48;
    rs.height = 48;
    rs.max_depth = scene.view.settings->max_depth;
    rs.seed = 3;
    cpu::CpuRenderOptions reference;
    reference.threads = 2;
    reference.bvh = cpu::CpuBvh::Reference;
    std::unique_ptr<cpu::CpuRenderer> base;
    ASSERT_TRUE(test::render(scene.view, rs, reference, 4, base).ok());
    for (const cpu::CpuIsa isa : {cpu::CpuIsa::Scalar, cpu::CpuIsa::Auto}) {
        cpu::CpuRenderOptions wide = reference;
        wide.bvh = cpu::CpuBvh::Wide;
        wide.isa = isa;
        std::unique_ptr<cpu::CpuRenderer> r;
        ASSERT_TRUE(test::render(scene.view, rs, wide, 4, r).ok());
        EXPECT_EQ(r->scene().host_traversal != nullptr, wide_used);
        if (!wide_used) {
            EXPECT_EQ(r->bvh_build_seconds(), 0.0) << "no wide tree is built";
        }
        const std::vector<float>& a = base->radiance_sum();
        const std::vector<float>& b = r->radiance_sum();
        ASSERT_EQ(a.size(), b.size());
        EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size() * sizeof(float)), 0)
            << "isa " << static_cast<int>(r->isa());
        EXPECT_EQ(base->totals().rays, r->totals().rays);
    }
}

TEST(CpuWideRender, CornellImageEqualsReferenceTraversal) {
    KILN_REQUIRE_ASSETS(assets);
    expect_same_image(assets / "seed-scenes/scenes/cornell.json");
}

TEST(CpuWideRender, AnalyticSeedScenesEqualReferenceTraversal) {
    // Boxes and spheres only: analytic leaves split into slots of one primitive (cpu_bvh.h).
    KILN_REQUIRE_ASSETS(assets);
    expect_same_image(assets / "seed-scenes/reference/cornell_reference.json");
    expect_same_image(assets / "seed-scenes/scenes/microfacets.json");
}

TEST(CpuWideRender, InstancedImageEqualsReferenceTraversal) {
    expect_same_image(test::source_dir() / "scenes/instancing/tetra_room.json");
}

TEST(CpuWideRender, OneLeafSceneKeepsTheReferenceTraversal) {
    KILN_REQUIRE_ASSETS(assets);
    expect_same_image(assets / "seed-scenes/scenes/sphere.json", false);
}

} // namespace
} // namespace kiln
