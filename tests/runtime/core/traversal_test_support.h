#pragma once
/// \file
/// Rays and hit comparisons shared by the traversal tests (wide and trace layouts against the
/// reference traversal of BvhNodes and brute force).

#include "compiler/compile.h"
#include "format/reader.h"
#include "runtime/core/intersect.h"
#include "runtime/core/ray.h"
#include "runtime/core/scene_view.h"
#include "runtime/host/scene_loader.h"
#include "tests/compiler/bvh_test_support.h"

#include <filesystem>
#include <string>

#include <gtest/gtest.h>

#include <random>
#include <vector>

namespace kiln::test {

/// Random rays through the scene's box and rays leaving random points of its triangles.
inline std::vector<Ray> make_rays(const SceneView& view, uint32_t count, uint32_t seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> u01(0.0f, 1.0f);
    Vec3 lo, hi;
    root_bounds(view, lo, hi);
    const Vec3 extent = hi - lo;
    std::vector<Ray> rays;
    rays.reserve(count);
    for (uint32_t i = 0; i < count; ++i) {
        Ray ray;
        if (i % 2 == 0 || view.triangle_count == 0) {
            ray.origin = lo - extent * 0.25f + Vec3{u01(rng) * 1.5f * extent.x, u01(rng) * 1.5f * extent.y,
                                                    u01(rng) * 1.5f * extent.z};
        } else {
            const format::TrianglePositions& t = view.triangle_positions[rng() % view.triangle_count];
            float a = u01(rng), b = u01(rng);
            if (a + b > 1.0f) {
                a = 1.0f - a;
                b = 1.0f - b;
            }
            ray.origin = make_vec3(t.p0) + (make_vec3(t.p1) - make_vec3(t.p0)) * a + (make_vec3(t.p2) - make_vec3(t.p0)) * b;
        }
        ray.direction = random_direction(rng);
        ray.alpha_seed = static_cast<uint32_t>(rng());
        rays.push_back(ray);
    }
    return rays;
}

/// `got` (same t as `expected`) is the same primitive with the same barycentrics, or another
/// primitive the ray hits at exactly that t (a tie, which traversal order decides).
inline void expect_same_hit_or_tie(const SceneView& view, const Ray& ray, const Hit& expected, const Hit& got, size_t i) {
    if (expected.kind == got.kind && expected.primitive == got.primitive) {
        EXPECT_EQ(expected.u, got.u) << "ray " << i;
        EXPECT_EQ(expected.v, got.v) << "ray " << i;
        return;
    }
    Ray probe = ray;
    probe.t_max = kInfinity;
    const PreparedRay r = prepare_ray(probe);
    float t = 0.0f, u, v;
    const bool ok = got.kind == static_cast<uint32_t>(HitKind::Triangle)
                        ? intersect_triangle(r, view.triangle_positions[got.primitive], kInfinity, t, u, v)
                        : intersect_analytic(r, view.analytics[got.primitive], kInfinity, t);
    EXPECT_TRUE(ok && t == expected.t) << "ray " << i << ": a different primitive at a different t";
}

/// Compiles the seed scene `name` (../shared/assets/seed-scenes/scenes/NAME.json) into `dir`, opens
/// it (the reader validates every section) and points `view` at it. Empty on success, else why not.
inline std::string compile_seed_scene(const std::filesystem::path& assets, const std::string& name,
                                      const std::filesystem::path& dir, format::KilnFile& file, SceneView& view) {
    compiler::CompileOptions options;
    options.input = (assets / "seed-scenes" / "scenes" / (name + ".json")).string();
    options.output = (dir / (name + ".kiln")).string();
    compiler::CompileReport report;
    if (Status s = compiler::compile_scene(options, report); !s.ok()) return s.message();
    if (Status s = format::KilnFile::open(options.output, file); !s.ok()) return s.message();
    if (Status s = host::make_scene_view(file, view); !s.ok()) return s.message();
    return {};
}

} // namespace kiln::test
