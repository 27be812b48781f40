// Light sampling: the alias table reproduces the power distribution, every light sampler's density
// equals light_point_pdf at the sampled point, and 1 / pdf integrates to the solid angle the light
// covers (triangles: the Van Oosterom-Strackee formula; closed shapes from inside: 4 pi).

#include "compiler/light_tables.h"
#include "runtime/core/light_sample.h"
#include "tests/runtime/core/stat_test_support.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace kiln {
namespace {

using test::chi_square;
using test::MeanEstimator;
using test::test_uniform;

/// M = T * Ry(angle) * S and its inverse, in the AnalyticPrimitive layout.
format::AnalyticPrimitive make_prim(format::AnalyticType type, Vec3 scale, Vec3 t, float y_degrees) {
    format::AnalyticPrimitive p{};
    p.type = static_cast<uint32_t>(type);
    const float a = y_degrees * kPi / 180.0f, c = std::cos(a), s = std::sin(a);
    const float r[9] = {c, 0, s, 0, 1, 0, -s, 0, c};
    const float sc[3] = {scale.x, scale.y, scale.z};
    const float tt[3] = {t.x, t.y, t.z};
    for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) {
            p.world_from_object[4 * i + j] = r[3 * i + j] * sc[j];
            p.object_from_world[4 * i + j] = r[3 * j + i] / sc[i]; // S^-1 R^T
        }
        p.world_from_object[4 * i + 3] = tt[i];
    }
    for (int i = 0; i < 3; ++i) {
        p.object_from_world[4 * i + 3] = -(p.object_from_world[4 * i] * tt[0] + p.object_from_world[4 * i + 1] * tt[1] +
                                           p.object_from_world[4 * i + 2] * tt[2]);
    }
    return p;
}

double triangle_solid_angle(Vec3 ref, Vec3 p0, Vec3 p1, Vec3 p2) {
    const Vec3 a = p0 - ref, b = p1 - ref, c = p2 - ref;
    const double la = length(a), lb = length(b), lc = length(c);
    const double num = std::fabs(double(dot(a, cross(b, c))));
    const double den = la * lb * lc + double(dot(a, b)) * lc + double(dot(a, c)) * lb + double(dot(b, c)) * la;
    double omega = 2.0 * std::atan2(num, den);
    if (omega < 0.0) omega += 2.0 * test::kPiDouble;
    return omega;
}

/// Draws n points of `light` from `ref`, checks pdf consistency, returns the mean of 1 / pdf.
MeanEstimator check_light(const SceneView& scene, const format::Light& light, Vec3 ref, int n, uint32_t seed) {
    MeanEstimator m;
    for (int i = 0; i < n; ++i) {
        const LightPoint lp = light_sample_point(scene, light, ref, test_uniform(seed, i, 0), test_uniform(seed, i, 1));
        if (!lp.valid) {
            m.add(0.0);
            continue;
        }
        const float pdf = light_point_pdf(scene, light, ref, lp.position, lp.normal);
        EXPECT_NEAR(pdf, lp.pdf, 2e-3f * lp.pdf) << "sample " << i;
        EXPECT_NEAR(length(lp.normal), 1.0f, 1e-4f);
        m.add(1.0 / double(lp.pdf));
    }
    return m;
}

TEST(LightSampling, AliasTableFollowsThePowers) {
    const std::vector<float> power = {1.0f, 0.0f, 5.0f, 0.25f, 2.0f, 2.0f, 30.0f, 0.5f};
    const std::vector<format::LightAlias> table = compiler::build_alias_table(power);
    ASSERT_EQ(table.size(), power.size());
    SceneView scene;
    scene.light_alias = table.data();
    scene.light_count = uint32_t(table.size());
    double total = 0.0;
    for (float p : power) total += double(p);
    const int n = 200000;
    std::vector<double> observed(power.size(), 0.0), expected(power.size());
    for (size_t i = 0; i < power.size(); ++i) {
        expected[i] = n * double(power[i]) / total;
        EXPECT_NEAR(double(table[i].pmf), double(power[i]) / total, 1e-6);
    }
    for (int i = 0; i < n; ++i) {
        float pmf;
        const uint32_t k = light_pick(scene, test_uniform(31, i, 0), pmf);
        ASSERT_LT(k, power.size());
        EXPECT_EQ(pmf, table[k].pmf);
        observed[k] += 1.0;
    }
    EXPECT_EQ(observed[1], 0.0) << "a zero-power light was picked";
    const auto r = chi_square(observed, expected);
    EXPECT_GT(r.p_value, 1e-4) << "chi2 " << r.statistic;
}

TEST(LightSampling, TriangleByAreaCoversItsSolidAngle) {
    format::TrianglePositions tri{{-1.0f, 2.0f, -0.5f}, 0, {1.5f, 2.2f, 0.0f}, 0, {0.2f, 1.8f, 1.5f}, 0};
    SceneView scene;
    scene.triangle_positions = &tri;
    scene.triangle_count = 1;
    const format::Light light{static_cast<uint32_t>(format::LightKind::Triangle), 0, 1.0f, 1.0f};
    const Vec3 ref{0.1f, 0.0f, 0.2f};
    const MeanEstimator m = check_light(scene, light, ref, 200000, 37);
    const double omega = triangle_solid_angle(ref, make_vec3(tri.p0), make_vec3(tri.p1), make_vec3(tri.p2));
    EXPECT_NEAR(m.mean(), omega, 5.0 * m.standard_error() + 1e-4 * omega);
}

TEST(LightSampling, SphereConeSamplesHitTheSphere) {
    const format::AnalyticPrimitive prim = make_prim(format::AnalyticType::Sphere, {0.6f, 0.6f, 0.6f}, {0.0f, 3.0f, 1.0f}, 0.0f);
    SceneView scene;
    scene.analytics = &prim;
    scene.analytic_count = 1;
    const format::Light light{static_cast<uint32_t>(format::LightKind::Analytic), 0, 1.0f, 1.0f};
    const Vec3 ref{0.5f, 0.0f, 0.0f};
    const MeanEstimator m = check_light(scene, light, ref, 20000, 41);
    const Vec3 c{0.0f, 3.0f, 1.0f};
    const double omc = 1.0 - std::sqrt(1.0 - 0.09 / double(length_squared(c - ref)));
    EXPECT_NEAR(m.mean(), 2.0 * test::kPiDouble * omc, 1e-3 * omc);
    for (int i = 0; i < 2000; ++i) {
        const LightPoint lp = light_sample_point(scene, light, ref, test_uniform(43, i, 0), test_uniform(43, i, 1));
        ASSERT_TRUE(lp.valid);
        EXPECT_NEAR(length(lp.position - c), 0.3f, 1e-4f);
        EXPECT_LT(dot(lp.normal, lp.position - ref), 0.0f) << "the far side of the sphere was sampled";
    }
}

TEST(LightSampling, ClosedShapesFromInsideCoverTheWholeSphere) {
    const format::AnalyticPrimitive prims[] = {
        make_prim(format::AnalyticType::Sphere, {2.0f, 2.0f, 2.0f}, {0.1f, 0.2f, 0.0f}, 0.0f),  // inside: area sampling
        make_prim(format::AnalyticType::Sphere, {3.0f, 1.0f, 2.0f}, {0.2f, 0.0f, 0.1f}, 30.0f), // ellipsoid
        make_prim(format::AnalyticType::Box, {3.0f, 1.0f, 2.0f}, {0.2f, 0.1f, 0.1f}, 30.0f),
    };
    SceneView scene;
    scene.analytics = prims;
    scene.analytic_count = 3;
    for (uint32_t k = 0; k < 3; ++k) {
        const format::Light light{static_cast<uint32_t>(format::LightKind::Analytic), k, 1.0f, 1.0f};
        const MeanEstimator m = check_light(scene, light, Vec3{0.0f, 0.0f, 0.0f}, 200000, 47 + k);
        EXPECT_NEAR(m.mean(), 4.0 * test::kPiDouble, 5.0 * m.standard_error()) << "primitive " << k;
    }
}

TEST(LightSampling, BoxFromOutsideCoversEveryFaceOnce) {
    const format::AnalyticPrimitive prim = make_prim(format::AnalyticType::Box, {2.0f, 0.5f, 1.0f}, {0.0f, 3.0f, 0.0f}, 25.0f);
    SceneView scene;
    scene.analytics = &prim;
    scene.analytic_count = 1;
    const format::Light light{static_cast<uint32_t>(format::LightKind::Analytic), 0, 1.0f, 1.0f};
    const Vec3 ref{0.5f, 0.0f, 0.7f};
    const MeanEstimator m = check_light(scene, light, ref, 300000, 53);
    // Every face's solid angle (two triangles each): front and back faces both cover the outline.
    double omega = 0.0;
    for (int axis = 0; axis < 3; ++axis) {
        for (float sign : {-0.5f, 0.5f}) {
            Vec3 q[4];
            for (int corner = 0; corner < 4; ++corner) {
                Vec3 p{};
                p[axis] = sign;
                p[(axis + 1) % 3] = (corner & 1) ? 0.5f : -0.5f;
                p[(axis + 2) % 3] = (corner & 2) ? 0.5f : -0.5f;
                q[corner] = transform_point(prim.world_from_object, p);
            }
            omega += triangle_solid_angle(ref, q[0], q[1], q[3]) + triangle_solid_angle(ref, q[0], q[3], q[2]);
        }
    }
    EXPECT_NEAR(m.mean(), omega, 5.0 * m.standard_error() + 1e-4 * omega);
}

TEST(LightSampling, LightFindUsesTheSortedOrder) {
    const format::Light lights[] = {{0, 2, 1, 1}, {0, 7, 1, 1}, {0, 9, 1, 1}, {1, 0, 1, 1}, {1, 4, 1, 1}};
    SceneView scene;
    scene.lights = lights;
    scene.light_count = 5;
    for (uint32_t i = 0; i < 5; ++i) EXPECT_EQ(light_find(scene, lights[i].kind, lights[i].index), i);
    EXPECT_EQ(light_find(scene, 0, 3), format::kNone);
    EXPECT_EQ(light_find(scene, 1, 9), format::kNone);
}

} // namespace
} // namespace kiln
