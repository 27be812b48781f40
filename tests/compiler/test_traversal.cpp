/// \file
/// Traversal against brute force, any-hit against closest-hit, watertightness, and the analytic
/// shapes' intersection and surface data.

#include "compiler/bvh_builder.h"
#include "runtime/core/intersect.h"
#include "runtime/core/surface.h"
#include "runtime/core/traverse.h"
#include "tests/compiler/bvh_test_support.h"
#include "tests/test_support.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <memory>
#include <random>
#include <string>
#include <vector>

namespace kiln {
namespace {

using test::OrderedScene;
using test::TestScene;

std::unique_ptr<OrderedScene> build_ordered(const TestScene& scene, uint32_t leaf = 4) {
    compiler::BvhBuildConfig config;
    config.max_leaf_size = leaf;
    compiler::BvhBuildResult bvh;
    const Status s = compiler::build_bvh(scene.triangles, scene.analytics, config, bvh);
    EXPECT_TRUE(s.ok()) << s.message();
    return std::make_unique<OrderedScene>(scene, bvh);
}

/// Traversal must return the brute-force t exactly (same routines); the primitive may differ only
/// when another one has the same t. Any-hit must agree with the closest hit for a random t_max.
void expect_matches_brute_force(const SceneView& view, const Ray& ray, std::mt19937& rng, uint32_t& hits) {
    Hit expected, got;
    const bool e = test::brute_force_closest(view, ray, expected);
    TraversalStats stats;
    const bool g = intersect_closest(view, ray, got, &stats);
    ASSERT_EQ(e, g) << "origin " << ray.origin.x << " " << ray.origin.y << " " << ray.origin.z << " dir "
                    << ray.direction.x << " " << ray.direction.y << " " << ray.direction.z;
    EXPECT_GE(stats.nodes_visited, 1u);
    EXPECT_LE(stats.nodes_visited, view.node_count);
    if (e) {
        ++hits;
        ASSERT_EQ(expected.t, got.t);
        if (expected.kind != got.kind || expected.primitive != got.primitive) {
            // A tie: the primitive traversal found must be hit at exactly the same t.
            Ray probe = ray;
            probe.t_max = kInfinity;
            const PreparedRay r = prepare_ray(probe);
            float t = 0.0f, u, v;
            const bool ok = got.kind == static_cast<uint32_t>(HitKind::Triangle)
                                ? intersect_triangle(r, view.triangle_positions[got.primitive], kInfinity, t, u, v)
                                : intersect_analytic(r, view.analytics[got.primitive], kInfinity, t);
            EXPECT_TRUE(ok);
            EXPECT_EQ(t, expected.t);
        }
    }
    // Any-hit: true iff the closest hit is below t_max. t_max is kept a factor of 2 away from the
    // hit: a computed triangle t is only within its error bound (which it exceeds, see
    // intersect_triangle) of the true distance the boxes bound.
    std::uniform_real_distribution<float> frac(0.0f, 1.0f);
    Ray shadow = ray;
    const bool below = frac(rng) < 0.5f;
    shadow.t_max = e ? expected.t * (below ? 0.5f * frac(rng) : 2.0f + frac(rng)) : ray.t_max;
    const bool any = intersect_any(view, shadow);
    EXPECT_EQ(any, e && expected.t < shadow.t_max)
        << "t_max " << shadow.t_max << " closest " << expected.t << " kind " << expected.kind << " prim "
        << expected.primitive << " origin " << ray.origin.x << " " << ray.origin.y << " " << ray.origin.z
        << " dir " << ray.direction.x << " " << ray.direction.y << " " << ray.direction.z;
    if (e) {
        shadow.t_max = expected.t; // exclusive: the closest hit itself does not count
        EXPECT_FALSE(intersect_any(view, shadow));
    }
}

void run_ray_suite(const OrderedScene& scene, uint32_t rays, uint32_t seed) {
    const SceneView& view = scene.view;
    Vec3 lo, hi;
    test::root_bounds(view, lo, hi);
    const Vec3 centre = (lo + hi) * 0.5f;
    const float radius = length(hi - lo);
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> u01(0.0f, 1.0f);
    auto inside = [&] { return lo + (hi - lo) * Vec3{u01(rng), u01(rng), u01(rng)}; };
    uint32_t hits = 0;
    for (uint32_t i = 0; i < rays; ++i) {
        // From outside towards a point inside the bounds.
        Ray outside;
        outside.origin = centre + test::random_direction(rng) * radius;
        outside.direction = inside() - outside.origin;
        expect_matches_brute_force(view, outside, rng, hits);
        // From inside, random direction, sometimes not unit length.
        Ray in;
        in.origin = inside();
        in.direction = test::random_direction(rng) * (i % 3 == 0 ? 7.5f : 1.0f);
        expect_matches_brute_force(view, in, rng, hits);
        // Axis-parallel: two direction components exactly 0; the origin often exactly on a node
        // plane, the case where the slab test meets 0 * inf.
        Ray axis;
        axis.origin = inside();
        const format::BvhNode& n = view.nodes[(i * 7919u) % view.node_count];
        if (i % 2 == 0 && n.count != 0) axis.origin = {n.bounds_min[0], n.bounds_max[1], n.bounds_min[2]};
        const int k = static_cast<int>(i % 3);
        axis.direction = Vec3{};
        axis.direction[k] = (i / 3) % 2 == 0 ? 1.0f : -1.0f;
        expect_matches_brute_force(view, axis, rng, hits);
        // From a surface point of a previous hit (as secondary rays start), both with and without
        // the origin offset.
        Hit h;
        if (intersect_closest(view, outside, h)) {
            const SurfacePoint sp = surface_point(view, outside, h);
            Ray bounce;
            const Vec3 d = test::random_direction(rng);
            const Vec3 n_side = dot(d, sp.geometric_normal) >= 0.0f ? sp.geometric_normal : -sp.geometric_normal;
            bounce.origin = (i % 2 == 0) ? sp.position : offset_ray_origin(sp.position, n_side);
            bounce.direction = d;
            expect_matches_brute_force(view, bounce, rng, hits);
        }
    }
    EXPECT_GT(hits, rays / 4) << "too few hits for the comparison to mean much";
}

TEST(Traversal, ClosestHitMatchesBruteForceOnMesh) {
    KILN_REQUIRE_ASSETS(assets);
    TestScene scene;
    std::string error;
    ASSERT_TRUE(test::load_mesh((assets / "meshes/stanford-bunny/bun_zipper_res2.ply").string(), scene, error))
        << error;
    for (uint32_t leaf : {1u, 4u}) {
        const auto ordered = build_ordered(scene, leaf);
        run_ray_suite(*ordered, 600, 17 + leaf);
    }
}

TEST(Traversal, ClosestHitMatchesBruteForceOnCornellBox) {
    KILN_REQUIRE_ASSETS(assets);
    TestScene scene;
    std::string error;
    ASSERT_TRUE(test::load_mesh((assets / "meshes/cornellbox/CornellBox-Original-Merged.obj").string(), scene, error))
        << error;
    const auto ordered = build_ordered(scene, 1);
    run_ray_suite(*ordered, 1500, 3);
}

TEST(Traversal, ClosestHitMatchesBruteForceOnMixedScene) {
    TestScene scene;
    test::add_random_triangles(scene, 3000, 0.15f, 21);
    test::add_random_analytics(scene, 200, 22);
    const auto ordered = build_ordered(scene, 4);
    run_ray_suite(*ordered, 1500, 23);
}

/// A closed cube mesh (n x n quads per face, two triangles each, shared vertices).
TestScene closed_cube(int n, float jitter, uint32_t seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> u(-jitter, jitter);
    // Vertices on the surface of [-1, 1]^3, indexed by integer grid coordinates so that shared
    // vertices are bit-identical.
    auto grid = [n](int i) { return -1.0f + 2.0f * static_cast<float>(i) / static_cast<float>(n); };
    std::vector<Vec3> jitter_of((n + 1) * (n + 1) * (n + 1));
    for (Vec3& j : jitter_of) j = Vec3{u(rng), u(rng), u(rng)};
    auto vertex = [&](int x, int y, int z) {
        Vec3 p{grid(x), grid(y), grid(z)};
        const bool corner_edge = (x == 0 || x == n) + (y == 0 || y == n) + (z == 0 || z == n) >= 2;
        if (!corner_edge) p += jitter_of[(x * (n + 1) + y) * (n + 1) + z] * 0.5f;
        return p;
    };
    TestScene scene;
    for (int axis = 0; axis < 3; ++axis) {
        for (int side = 0; side <= n; side += n) {
            for (int a = 0; a < n; ++a) {
                for (int b = 0; b < n; ++b) {
                    int c[4][3];
                    const int quad[4][2] = {{a, b}, {a + 1, b}, {a + 1, b + 1}, {a, b + 1}};
                    for (int q = 0; q < 4; ++q) {
                        c[q][axis] = side;
                        c[q][(axis + 1) % 3] = quad[q][0];
                        c[q][(axis + 2) % 3] = quad[q][1];
                    }
                    Vec3 v[4];
                    for (int q = 0; q < 4; ++q) v[q] = vertex(c[q][0], c[q][1], c[q][2]);
                    scene.triangles.push_back(test::make_triangle(v[0], v[1], v[2]));
                    scene.triangles.push_back(test::make_triangle(v[0], v[2], v[3]));
                }
            }
        }
    }
    return scene;
}

TEST(Traversal, WatertightAtSharedEdgesAndVertices) {
    for (float jitter : {0.0f, 0.3f}) {
        const TestScene scene = closed_cube(8, jitter / 8.0f, 99);
        const auto ordered = build_ordered(scene, 4);
        std::mt19937 rng(5);
        std::uniform_real_distribution<float> u(-0.7f, 0.7f);
        std::uniform_int_distribution<size_t> pick(0, scene.triangles.size() - 1);
        uint32_t misses = 0, brute_misses = 0, rays = 0;
        for (int i = 0; i < 20000; ++i) {
            const format::TrianglePositions& t = scene.triangles[pick(rng)];
            const Vec3 p0 = make_vec3(t.p0), p1 = make_vec3(t.p1), p2 = make_vec3(t.p2);
            // Aim at a vertex or at an edge point (midpoint or random point of an edge).
            Vec3 target;
            switch (i % 4) {
            case 0: target = p0; break;
            case 1: target = (p0 + p1) * 0.5f; break;
            case 2: target = lerp(p1, p2, std::uniform_real_distribution<float>(0.0f, 1.0f)(rng)); break;
            default: target = p2; break;
            }
            Ray ray;
            ray.origin = i % 5 == 0 ? Vec3{} : Vec3{u(rng), u(rng), u(rng)};
            ray.direction = target - ray.origin;
            Hit hit;
            ++rays;
            if (!intersect_closest(ordered->view, ray, hit)) ++misses;
            if (!test::brute_force_closest(ordered->view, ray, hit)) ++brute_misses;
        }
        EXPECT_EQ(misses, 0u) << "of " << rays << " rays (jitter " << jitter << ")";
        EXPECT_EQ(brute_misses, 0u);
    }
}

TEST(Intersect, SphereFromOutsideAndInside) {
    const format::AnalyticPrimitive s =
        test::make_analytic(format::AnalyticType::Sphere, {0, 0, 0}, {0, 0, 0}, {2, 2, 2}); // radius 1
    float t = 0.0f;
    PreparedRay r = prepare_ray(Ray{{10, 0, 0}, kInfinity, {-1, 0, 0}});
    ASSERT_TRUE(intersect_analytic(r, s, kInfinity, t));
    EXPECT_FLOAT_EQ(t, 9.0f);
    r = prepare_ray(Ray{{10, 0, 0}, kInfinity, {-2, 0, 0}});
    ASSERT_TRUE(intersect_analytic(r, s, kInfinity, t));
    EXPECT_FLOAT_EQ(t, 4.5f); // the ray's parameter, not a distance
    r = prepare_ray(Ray{{0.25f, 0, 0}, kInfinity, {1, 0, 0}});
    ASSERT_TRUE(intersect_analytic(r, s, kInfinity, t));
    EXPECT_FLOAT_EQ(t, 0.75f); // from inside: the far hit
    EXPECT_FALSE(intersect_analytic(r, s, 0.5f, t)); // beyond t_max
    r = prepare_ray(Ray{{10, 1.5f, 0}, kInfinity, {-1, 0, 0}});
    EXPECT_FALSE(intersect_analytic(r, s, kInfinity, t));
}

TEST(Intersect, BoxFromOutsideAndInsideWithZeroComponents) {
    const format::AnalyticPrimitive b =
        test::make_analytic(format::AnalyticType::Box, {1, 0, 0}, {0, 0, 0}, {2, 4, 2}); // [0,2]x[-2,2]x[-1,1]
    float t = 0.0f;
    ASSERT_TRUE(intersect_analytic(prepare_ray(Ray{{-3, 0, 0}, kInfinity, {1, 0, 0}}), b, kInfinity, t));
    EXPECT_FLOAT_EQ(t, 3.0f);
    ASSERT_TRUE(intersect_analytic(prepare_ray(Ray{{1, 0, 0}, kInfinity, {0, 0.5f, 0}}), b, kInfinity, t));
    EXPECT_FLOAT_EQ(t, 4.0f); // inside, exits at y = 2 with |d| = 0.5
    EXPECT_FALSE(intersect_analytic(prepare_ray(Ray{{-3, 3, 0}, kInfinity, {1, 0, 0}}), b, kInfinity, t));
}

TEST(Intersect, AabbSlabHandlesZeroDirectionAndOriginOnPlane) {
    const float lo[3] = {0, 0, 0}, hi[3] = {1, 1, 1};
    float t = 0.0f;
    // Origin exactly on the x = 0 plane, direction with x == 0: 0 * inf must not reject the box.
    EXPECT_TRUE(intersect_aabb(prepare_ray(Ray{{0, 0.5f, -1}, kInfinity, {0, 0, 1}}), lo, hi, kInfinity, t));
    EXPECT_FLOAT_EQ(t, 1.0f);
    EXPECT_TRUE(intersect_aabb(prepare_ray(Ray{{1, 0.5f, -1}, kInfinity, {-0.0f, 0, 1}}), lo, hi, kInfinity, t));
    EXPECT_FALSE(intersect_aabb(prepare_ray(Ray{{1.5f, 0.5f, -1}, kInfinity, {0, 0, 1}}), lo, hi, kInfinity, t));
    EXPECT_FALSE(intersect_aabb(prepare_ray(Ray{{0.5f, 0.5f, -1}, kInfinity, {0, 0, 1}}), lo, hi, 0.5f, t));
    EXPECT_FALSE(intersect_aabb(prepare_ray(Ray{{0.5f, 0.5f, -1}, kInfinity, {0, 0, -1}}), lo, hi, kInfinity, t));
}

TEST(Surface, TriangleInterpolatesAttributes) {
    TestScene scene;
    scene.triangles.push_back(test::make_triangle({0, 0, 0}, {2, 0, 0}, {0, 2, 0}));
    format::TriangleAttributes a{};
    a.n0[2] = 1.0f;
    a.n1[0] = 1.0f;
    a.n2[1] = 1.0f;
    a.uv1[0] = 1.0f;
    a.uv2[1] = 1.0f;
    a.material = 3;
    scene.attributes.push_back(a);
    const auto ordered = build_ordered(scene);
    const Ray ray{{0.5f, 0.5f, 5.0f}, kInfinity, {0, 0, -1}};
    Hit hit;
    ASSERT_TRUE(intersect_closest(ordered->view, ray, hit));
    EXPECT_FLOAT_EQ(hit.t, 5.0f);
    const SurfacePoint sp = surface_point(ordered->view, ray, hit);
    EXPECT_FLOAT_EQ(sp.position.x, 0.5f);
    EXPECT_FLOAT_EQ(sp.position.y, 0.5f);
    EXPECT_EQ(sp.position.z, 0.0f);
    EXPECT_FLOAT_EQ(sp.geometric_normal.z, 1.0f); // winding p0 p1 p2 counter-clockwise seen from +z
    const float inv = 1.0f / sqrtf(0.5f * 0.5f + 0.25f * 0.25f + 0.25f * 0.25f);
    EXPECT_NEAR(sp.shading_normal.x, 0.25f * inv, 1e-6f);
    EXPECT_NEAR(sp.shading_normal.y, 0.25f * inv, 1e-6f);
    EXPECT_NEAR(sp.shading_normal.z, 0.5f * inv, 1e-6f);
    EXPECT_FLOAT_EQ(sp.uv.x, 0.25f);
    EXPECT_FLOAT_EQ(sp.uv.y, 0.25f);
    EXPECT_EQ(sp.material, 3u);
}

TEST(Surface, EllipsoidNormalUsesInverseTranspose) {
    TestScene scene;
    scene.analytics.push_back(test::make_analytic(format::AnalyticType::Sphere, {1, 2, 3}, {0, 0, 0}, {2, 4, 6}, 5));
    const auto ordered = build_ordered(scene);
    std::mt19937 rng(8);
    for (int i = 0; i < 200; ++i) {
        const Ray ray{Vec3{1, 2, 3} + test::random_direction(rng) * 20.0f, kInfinity, {}};
        Ray aimed = ray;
        aimed.direction = Vec3{1, 2, 3} - ray.origin;
        Hit hit;
        ASSERT_TRUE(intersect_closest(ordered->view, aimed, hit));
        const SurfacePoint sp = surface_point(ordered->view, aimed, hit);
        // Ellipsoid with semi-axes (1, 2, 3): the gradient of x^2/1 + y^2/4 + z^2/9.
        const Vec3 q = sp.position - Vec3{1, 2, 3};
        const Vec3 expected = normalize(Vec3{q.x, q.y / 4.0f, q.z / 9.0f});
        EXPECT_NEAR(dot(sp.geometric_normal, expected), 1.0f, 1e-4f);
        EXPECT_NEAR(length(sp.geometric_normal), 1.0f, 1e-5f);
        EXPECT_LT(dot(sp.geometric_normal, aimed.direction), 0.0f); // outward, seen from outside
        EXPECT_EQ(sp.material, 5u);
        EXPECT_GE(sp.uv.x, 0.0f);
        EXPECT_LE(sp.uv.x, 1.0f);
        EXPECT_GE(sp.uv.y, 0.0f);
        EXPECT_LE(sp.uv.y, 1.0f);
    }
}

TEST(Surface, BoxFaceNormalAndUv) {
    TestScene scene;
    scene.analytics.push_back(test::make_analytic(format::AnalyticType::Box, {0, 0, 0}, {0, 0, 90}, {2, 2, 2}));
    const auto ordered = build_ordered(scene);
    // Ray from inside towards +x exits through the face x = 1; outward normal +x.
    const Ray ray{{0, 0.2f, 0.4f}, kInfinity, {1, 0, 0}};
    Hit hit;
    ASSERT_TRUE(intersect_closest(ordered->view, ray, hit));
    EXPECT_NEAR(hit.t, 1.0f, 1e-6f);
    const SurfacePoint sp = surface_point(ordered->view, ray, hit);
    EXPECT_NEAR(sp.geometric_normal.x, 1.0f, 1e-6f);
    EXPECT_NEAR(sp.geometric_normal.y, 0.0f, 1e-6f);
    EXPECT_NEAR(sp.geometric_normal.z, 0.0f, 1e-6f);
    EXPECT_GE(sp.uv.x, 0.0f);
    EXPECT_LE(sp.uv.y, 1.0f);
}

} // namespace
} // namespace kiln
