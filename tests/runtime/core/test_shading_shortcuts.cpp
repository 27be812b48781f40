// The render loop's shortcuts give the floats of the long way (issue 19's CPU render speed): the
// box light's face areas without matrix products (light_sample.h box_face_areas), no alpha seeds
// hashed in scenes that never test coverage (path.h path_alpha_seed), no lens numbers for a pinhole,
// and a box's bounds tested before its object-space test (intersect.h intersect_analytic).

#include "format/kiln_format.h"
#include "runtime/core/intersect.h"
#include "runtime/core/light_sample.h"
#include "runtime/core/path.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

namespace kiln {
namespace {

bool same_bits(float a, float b) { return std::memcmp(&a, &b, sizeof a) == 0; }

/// A box whose 3x4 matrices hold `values` cycled (any finite floats: the equivalence is algebraic,
/// it needs no true inverse), with `zeros` entries forced to +0 or -0 as axis-aligned boxes have.
format::AnalyticPrimitive box_with(const float* values, int count, uint32_t zeros) {
    format::AnalyticPrimitive prim{};
    prim.type = static_cast<uint32_t>(format::AnalyticType::Box);
    for (int i = 0; i < 12; ++i) {
        prim.world_from_object[i] = values[i % count];
        prim.object_from_world[i] = values[(i * 5 + 3) % count];
        if ((zeros >> i) & 1u) prim.object_from_world[i] = (i & 1) ? -0.0f : 0.0f;
    }
    return prim;
}

TEST(BoxFaceAreas, EqualTheAreaScaleAtEachAxisBitForBit) {
    const float values[] = {0.01f, -3.0f, 10.0f, 0.3f, -0.7071068f, 1.0e-3f, 5.5f, -2.25f, 0.0f, 7.0e4f, -1.0e-5f};
    int checked = 0;
    for (uint32_t zeros : {0u, 0x0f6u, 0x555u, 0xaaau, 0x0e7u}) {
        for (int count = 5; count <= 11; ++count) {
            const format::AnalyticPrimitive prim = box_with(values, count, zeros);
            float areas[3];
            box_face_areas(prim, areas);
            for (int k = 0; k < 3; ++k) {
                Vec3 axis{};
                axis[k] = 1.0f;
                EXPECT_TRUE(same_bits(areas[k], analytic_area_scale(prim, axis)))
                    << "axis " << k << " zeros " << zeros << " count " << count << ": " << areas[k] << " vs "
                    << analytic_area_scale(prim, axis);
                ++checked;
            }
        }
    }
    EXPECT_EQ(checked, 5 * 7 * 3);
}

TEST(PathAlphaSeed, ZeroWhereNoMaterialTestsCoverage) {
    SceneView scene;
    const RngKey key{7u, 1234u, 9u};
    EXPECT_EQ(path_alpha_seed(scene, key, 4u), 0u);
    EXPECT_EQ(path_alpha_seed(scene, key, 11u), 0u);
}

TEST(PathAlphaSeed, TheBouncesHashWhereCoverageIsTested) {
    SceneView scene;
    scene.flags = kSceneAlphaTested;
    const RngKey key{7u, 1234u, 9u};
    EXPECT_EQ(path_alpha_seed(scene, key, 4u), hash4(1234u, 9u, 7u, 4u));
    EXPECT_EQ(path_alpha_seed(scene, key, 11u), hash4(1234u, 9u, 7u, 11u));
    EXPECT_NE(path_alpha_seed(scene, key, 4u), path_alpha_seed(scene, key, 11u));
}

/// A camera's ray from path_begin equals camera_ray's with the path's own random numbers; a pinhole
/// (which skips hashing the lens dimensions) equals it whatever the lens numbers are.
void expect_path_begin_ray(float lens_radius) {
    format::SceneSettings settings{};
    settings.eye[2] = 10.0f;
    settings.up[1] = 1.0f;
    settings.fovy_degrees = 45.0f;
    settings.lens_radius = lens_radius;
    settings.focal_distance = 8.0f;
    const Camera camera = make_camera(settings, 64, 48);
    RenderSettings render;
    render.width = 64;
    render.height = 48;
    render.seed = 3u;
    for (uint32_t s = 0; s < 8u; ++s) {
        const PathState state = path_begin(camera, render, 17u, 5u, s);
        const RngKey key{3u, 5u * 64u + 17u, s};
        const Sample2 jitter = rng_uniform2(key, 0u);
        const Sample2 lens = lens_radius > 0.0f ? rng_uniform2(key, 2u) : Sample2{0.9f, 0.1f};
        const Ray ray = camera_ray(camera, 17u, 5u, jitter.x, jitter.y, lens.x, lens.y);
        for (int k = 0; k < 3; ++k) {
            EXPECT_TRUE(same_bits(state.ray.origin[k], ray.origin[k])) << "sample " << s << " axis " << k;
            EXPECT_TRUE(same_bits(state.ray.direction[k], ray.direction[k])) << "sample " << s << " axis " << k;
        }
    }
}

TEST(PathBegin, PinholeRaysNeedNoLensNumbers) { expect_path_begin_ray(0.0f); }

TEST(PathBegin, ThinLensRaysReadTheLensDimensions) { expect_path_begin_ray(0.5f); }

/// intersect_analytic (a box's bounds tested first) against the object-space box test alone, on
/// rays from around a wall-like box and a rotated one towards points in and near them: the same
/// hits with the same t, and the misses the bounds catch are misses of the box test too.
TEST(AnalyticBoxBounds, CullOnlyWhatTheBoxTestMisses) {
    const float wall[12] = {0.01f, 0, 0, -5.0f, 0, 10.0f, 0, 5.0f, 0, 0, 10.0f, 0.0f};
    const float wall_inv[12] = {100.0f, 0, 0, 500.0f, 0, 0.1f, 0, -0.5f, 0, 0, 0.1f, 0.0f};
    const float c = 0.8f, sn = 0.6f; // a rotation about y, scale 2
    const float turned[12] = {2 * c, 0, 2 * sn, 1.0f, 0, 2.0f, 0, 2.0f, -2 * sn, 0, 2 * c, -1.0f};
    const float turned_inv[12] = {c / 2, 0, -sn / 2, -(c + sn) / 2, 0, 0.5f, 0, -1.0f, sn / 2, 0, c / 2, (c - sn) / 2};
    int hits = 0, culled = 0;
    for (int shape = 0; shape < 2; ++shape) {
        format::AnalyticPrimitive prim{};
        prim.type = static_cast<uint32_t>(format::AnalyticType::Box);
        for (int i = 0; i < 12; ++i) {
            prim.world_from_object[i] = shape == 0 ? wall[i] : turned[i];
            prim.object_from_world[i] = shape == 0 ? wall_inv[i] : turned_inv[i];
        }
        const float* m = prim.world_from_object;
        for (int r = 0; r < 3; ++r) { // box_world_bounds (compiler/transform.h)
            const float half = 0.5f * (std::fabs(m[4 * r]) + std::fabs(m[4 * r + 1]) + std::fabs(m[4 * r + 2]));
            prim.bounds_min[r] = m[4 * r + 3] - half;
            prim.bounds_max[r] = m[4 * r + 3] + half;
        }
        for (int i = 0; i < 4000; ++i) {
            const auto u = [&](int d) { return 2.0f * rng_uniform({11u, static_cast<uint32_t>(i), 0u}, d) - 1.0f; };
            const Vec3 centre = transform_point(m, {0, 0, 0});
            const Vec3 origin = centre + Vec3{12 * u(0), 12 * u(1), 12 * u(2)};
            const Vec3 target = transform_point(m, {0.7f * u(3), 0.7f * u(4), 0.7f * u(5)}) + Vec3{u(6), u(7), u(8)};
            Ray ray;
            ray.origin = origin;
            ray.direction = target - origin;
            ray.t_max = kInfinity;
            const PreparedRay pr = prepare_ray(ray);
            const float t_max = i % 3 == 0 ? 0.5f : kInfinity;
            float t_fast = -1.0f, t_full = -1.0f;
            const bool fast = intersect_analytic(pr, prim, t_max, t_fast);
            const bool full = intersect_unit_box(transform_point(prim.object_from_world, pr.origin),
                                                 transform_vector(prim.object_from_world, pr.direction), t_max, t_full);
            ASSERT_EQ(fast, full) << "shape " << shape << " ray " << i;
            if (fast) {
                EXPECT_TRUE(same_bits(t_fast, t_full)) << "shape " << shape << " ray " << i;
            }
            float t_entry;
            hits += fast ? 1 : 0;
            culled += !intersect_aabb(pr, prim.bounds_min, prim.bounds_max, t_max, t_entry) ? 1 : 0;
        }
    }
    EXPECT_GT(hits, 1000); // both outcomes are exercised
    EXPECT_GT(culled, 1000);
}

} // namespace
} // namespace kiln
