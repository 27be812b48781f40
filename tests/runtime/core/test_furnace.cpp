// Furnace tests of the whole integrator (camera -> traversal -> shading -> roulette) in scenes whose
// answer is known analytically. The SceneView is built by hand (one BVH leaf holding every analytic
// primitive: node 0 leaf, node 1 padding), so these tests do not depend on the compiler.

#include "runtime/core/integrator.h"
#include "runtime/core/bsdf.h"
#include "tests/runtime/core/stat_test_support.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace kiln {
namespace {

using test::MeanEstimator;

constexpr float kEnclosureRadius = 10.0f;

format::Material material(format::MaterialType type, float color, float emission = 0.0f) {
    format::Material m{};
    m.type = static_cast<uint32_t>(type);
    for (int c = 0; c < 3; ++c) {
        m.base_color[c] = color;
        m.emission[c] = emission;
    }
    m.ior = 1.5f;
    m.reflection_odds = -1.0f;
    return m;
}

/// A sphere of `radius` at `center` (the format's unit sphere has radius 0.5).
format::AnalyticPrimitive sphere(Vec3 center, float radius, uint32_t material_index) {
    format::AnalyticPrimitive p{};
    const float s = 2.0f * radius;
    const float w[12] = {s, 0, 0, center.x, 0, s, 0, center.y, 0, 0, s, center.z};
    const float inv[12] = {1 / s, 0, 0, -center.x / s, 0, 1 / s, 0, -center.y / s,
                           0, 0, 1 / s, -center.z / s};
    for (int i = 0; i < 12; ++i) {
        p.world_from_object[i] = w[i];
        p.object_from_world[i] = inv[i];
    }
    for (int k = 0; k < 3; ++k) {
        p.bounds_min[k] = center[k] - radius;
        p.bounds_max[k] = center[k] + radius;
    }
    p.type = static_cast<uint32_t>(format::AnalyticType::Sphere);
    p.material = material_index;
    return p;
}

/// A large enclosure (material 0) around the camera and an inner sphere (material 1) in view.
struct FurnaceScene {
    format::SceneSettings settings{};
    std::vector<format::Material> materials;
    std::vector<format::AnalyticPrimitive> analytics;
    format::BvhNode nodes[2]{};
    SceneView view;

    FurnaceScene(const format::Material& enclosure, const format::Material& inner) {
        materials = {enclosure, inner};
        analytics = {sphere({0.0f, 0.0f, 0.0f}, kEnclosureRadius, 0),
                     sphere({0.0f, 0.0f, -4.0f}, 1.5f, 1)};
        settings.width = 16;
        settings.height = 16;
        settings.max_depth = 64;
        settings.eye[2] = 0.0f;
        settings.lookat[2] = -1.0f;
        settings.up[1] = 1.0f;
        settings.fovy_degrees = 25.0f;
        settings.focal_distance = 4.0f;
        for (int k = 0; k < 3; ++k) {
            nodes[0].bounds_min[k] = -kEnclosureRadius;
            nodes[0].bounds_max[k] = kEnclosureRadius;
        }
        nodes[0].first = 0;
        nodes[0].count = format::kLeafAnalyticBit | 2u;
        view.settings = &settings;
        view.materials = materials.data();
        view.material_count = static_cast<uint32_t>(materials.size());
        view.nodes = nodes;
        view.node_count = 2;
        view.analytics = analytics.data();
        view.analytic_count = static_cast<uint32_t>(analytics.size());
    }
};

struct FurnaceResult {
    MeanEstimator radiance;     ///< green channel of every sample
    double inner_fraction = 0.0; ///< camera rays whose first hit is the inner sphere
    double truncated_fraction = 0.0;
    bool all_finite = true;
    std::vector<float> samples;
};

FurnaceResult render(const FurnaceScene& scene, uint32_t max_depth, uint32_t rr_start,
                     uint32_t spp, float lens_radius = 0.0f) {
    RenderSettings rs;
    rs.width = scene.settings.width;
    rs.height = scene.settings.height;
    rs.max_depth = max_depth;
    rs.rr_start_depth = rr_start;
    rs.seed = 1234u;
    format::SceneSettings settings = scene.settings;
    settings.lens_radius = lens_radius;
    const Camera camera = make_camera(settings, rs.width, rs.height);
    FurnaceResult r;
    uint64_t inner = 0, truncated = 0, total = 0;
    for (uint32_t y = 0; y < rs.height; ++y) {
        for (uint32_t x = 0; x < rs.width; ++x) {
            for (uint32_t s = 0; s < spp; ++s) {
                const PixelSample p = render_pixel_sample(scene.view, camera, rs, x, y, s);
                r.all_finite = r.all_finite && is_finite(p.radiance);
                r.radiance.add(p.radiance.y);
                r.samples.push_back(p.radiance.y);
                inner += p.material_id == 1.0f ? 1u : 0u;
                truncated += (p.path_flags & kPathTruncated) != 0u ? 1u : 0u;
                ++total;
            }
        }
    }
    r.inner_fraction = double(inner) / double(total);
    r.truncated_fraction = double(truncated) / double(total);
    return r;
}

/// |mean - expected| within 5 standard errors; the 1e-6 covers float rounding of a zero-variance
/// estimator (every sample exactly the answer).
::testing::AssertionResult within_five_sigma(const MeanEstimator& m, double expected) {
    const double tolerance = 5.0 * m.standard_error() + 1e-6;
    if (std::fabs(m.mean() - expected) <= tolerance) return ::testing::AssertionSuccess();
    return ::testing::AssertionFailure() << "mean " << m.mean() << " expected " << expected
                                         << " tolerance " << tolerance;
}

TEST(Furnace, WhiteDiffuseSphereInUnitEmitterIsOne) {
    const FurnaceScene scene(material(format::MaterialType::Emitting, 1.0f, 1.0f),
                             material(format::MaterialType::Diffuse, 1.0f));
    for (uint32_t rr : {0u, 1u, 3u}) {
        const FurnaceResult r = render(scene, 64, rr, 16);
        ASSERT_TRUE(r.all_finite);
        EXPECT_GT(r.inner_fraction, 0.2) << "the camera must see the sphere";
        EXPECT_TRUE(within_five_sigma(r.radiance, 1.0)) << "rr " << rr;
        for (float v : r.samples) ASSERT_NEAR(v, 1.0f, 1e-5f);
    }
}

TEST(Furnace, EmittingDiffuseEnclosureCountsDepthIntersections) {
    // Every surface has albedo a = 1/2 and emission Le = 1/2. With DEPTH = D intersections counted,
    // each path collects Le (1 + a + ... + a^(D-1)) = 1 - 2^-D exactly (no randomness without RR).
    const format::Material m = material(format::MaterialType::Diffuse, 0.5f, 0.5f);
    const FurnaceScene scene(m, m);
    for (uint32_t depth : {1u, 2u, 8u}) {
        const double expected = 1.0 - std::ldexp(1.0, -static_cast<int>(depth));
        const FurnaceResult r = render(scene, depth, 0, 8);
        ASSERT_TRUE(r.all_finite);
        for (float v : r.samples) ASSERT_NEAR(v, expected, 1e-6) << "depth " << depth;
        // Unbiased Russian roulette: same expectation, now with variance.
        for (uint32_t rr : {1u, 2u}) {
            const FurnaceResult q = render(scene, depth, rr, 32);
            ASSERT_TRUE(q.all_finite);
            EXPECT_TRUE(within_five_sigma(q.radiance, expected)) << "depth " << depth << " rr " << rr;
        }
    }
}

TEST(Furnace, LosslessDielectricSphereIsOne) {
    // A lossless dielectric only redirects light: every path that leaves the sphere carries exactly
    // 1, and only paths still inside at DEPTH are lost (measured, and tiny for a sphere).
    for (float odds : {-1.0f, 0.5f}) {
        format::Material glass = material(format::MaterialType::Dielectric, 1.0f);
        glass.reflection_odds = odds;
        const FurnaceScene scene(material(format::MaterialType::Emitting, 1.0f, 1.0f), glass);
        for (uint32_t rr : {0u, 2u}) {
            const FurnaceResult r = render(scene, 64, rr, 32);
            ASSERT_TRUE(r.all_finite);
            EXPECT_GT(r.inner_fraction, 0.2);
            EXPECT_LT(r.truncated_fraction, 1e-3);
            EXPECT_TRUE(within_five_sigma(r.radiance, 1.0 - r.truncated_fraction))
                << "odds " << odds << " rr " << rr;
            if (odds < 0.0f && rr == 0u) {
                for (float v : r.samples) {
                    ASSERT_TRUE(std::fabs(v - 1.0f) < 1e-5f || v == 0.0f);
                }
            }
        }
    }
}

TEST(Furnace, TransmissiveSphereIsOne) {
    const FurnaceScene scene(material(format::MaterialType::Emitting, 1.0f, 1.0f),
                             material(format::MaterialType::Transmissive, 1.0f));
    const FurnaceResult r = render(scene, 64, 0, 16);
    ASSERT_TRUE(r.all_finite);
    EXPECT_TRUE(within_five_sigma(r.radiance, 1.0 - r.truncated_fraction));
}

/// Directional albedo of a material at cos(theta_o) = mu by quadrature of eval over the hemisphere.
double quadrature_albedo(const format::Material& m, double mu) {
    const Vec3 wo{float(std::sqrt(1.0 - mu * mu)), 0.0f, float(mu)};
    test::DirectionHistogram grid(256, 64, 0.0);
    const auto e = grid.expected([&](Vec3 wi) { return double(bsdf_eval(m, wo, wi).y); }, 1.0, 4);
    double sum = 0.0;
    for (double v : e) sum += v;
    return sum;
}

TEST(Furnace, WhiteGgxMetalLosesOnlySingleScatteringEnergy) {
    // F0 = 1, so the only loss is single-scattering GGX (light that would scatter again between
    // microfacets, Kulla and Conty, "Revisiting Physically Based Shading at Imageworks", 2017).
    // Expected: between (1 - f) + f * min_mu E(mu) and 1, f = fraction of camera rays on the sphere,
    // E(mu) the directional albedo by quadrature of eval (grazing angles included).
    for (float roughness : {0.1f, 0.5f, 1.0f}) {
        format::Material metal = material(format::MaterialType::Pbr, 1.0f);
        metal.metallic = 1.0f;
        metal.roughness = roughness;
        double min_albedo = 1.0;
        for (double mu = 0.02; mu <= 1.0; mu += 0.049) {
            min_albedo = std::min(min_albedo, quadrature_albedo(metal, mu));
        }
        const FurnaceScene scene(material(format::MaterialType::Emitting, 1.0f, 1.0f), metal);
        const FurnaceResult r = render(scene, 64, 0, 32);
        ASSERT_TRUE(r.all_finite);
        const double lower = (1.0 - r.inner_fraction) + r.inner_fraction * min_albedo;
        const double tol = 5.0 * r.radiance.standard_error();
        EXPECT_LE(r.radiance.mean(), 1.0 + tol) << "roughness " << roughness;
        EXPECT_GE(r.radiance.mean(), lower - tol)
            << "roughness " << roughness << " min albedo " << min_albedo;
        if (roughness >= 0.5f) {
            EXPECT_LT(r.radiance.mean(), 1.0) << "rough GGX must lose energy";
        }
    }
}

TEST(Furnace, WhitePbrDielectricBaseNeverExceedsOne) {
    for (float roughness : {0.0f, 0.5f, 1.0f}) {
        format::Material plastic = material(format::MaterialType::Pbr, 1.0f);
        plastic.roughness = roughness;
        const FurnaceScene scene(material(format::MaterialType::Emitting, 1.0f, 1.0f), plastic);
        const FurnaceResult r = render(scene, 64, 3, 32);
        ASSERT_TRUE(r.all_finite);
        EXPECT_LE(r.radiance.mean(), 1.0 + 5.0 * r.radiance.standard_error())
            << "roughness " << roughness;
    }
}

TEST(Furnace, ThinLensKeepsTheAnswer) {
    const FurnaceScene scene(material(format::MaterialType::Emitting, 1.0f, 1.0f),
                             material(format::MaterialType::Diffuse, 1.0f));
    const FurnaceResult r = render(scene, 64, 0, 8, 0.2f);
    ASSERT_TRUE(r.all_finite);
    for (float v : r.samples) ASSERT_NEAR(v, 1.0f, 1e-5f);
}

TEST(Integrator, SampleIsAPureFunctionOfItsCoordinates) {
    const format::Material m = material(format::MaterialType::Diffuse, 0.5f, 0.5f);
    const FurnaceScene scene(m, m);
    RenderSettings rs;
    rs.width = 16;
    rs.height = 16;
    rs.max_depth = 16;
    rs.rr_start_depth = 1;
    const Camera camera = make_camera(scene.settings, rs.width, rs.height);
    // Forward and backward traversal orders give bit-identical samples.
    std::vector<float> forward, backward;
    for (uint32_t i = 0; i < 256; ++i) {
        forward.push_back(render_pixel_sample(scene.view, camera, rs, i % 16, i / 16, i % 5).radiance.x);
    }
    for (uint32_t i = 256; i-- > 0;) {
        backward.push_back(render_pixel_sample(scene.view, camera, rs, i % 16, i / 16, i % 5).radiance.x);
    }
    for (uint32_t i = 0; i < 256; ++i) EXPECT_EQ(forward[i], backward[255 - i]);
    // Different seeds give different noise.
    RenderSettings other = rs;
    other.seed = 99u;
    int differing = 0;
    for (uint32_t i = 0; i < 256; ++i) {
        differing += render_pixel_sample(scene.view, camera, other, i % 16, i / 16, i % 5).radiance.x !=
                     forward[i];
    }
    EXPECT_GT(differing, 0);
}

TEST(Camera, MatchesTheCourseConventions) {
    // Eye at the origin looking down -Z with +Y up, FOVY 45 (half angle), 200 x 100 pixels.
    format::SceneSettings s{};
    s.lookat[2] = -1.0f;
    s.up[1] = 1.0f;
    s.fovy_degrees = 45.0f;
    const Camera c = make_camera(s, 200, 100);
    EXPECT_FLOAT_EQ(c.aspect, 2.0f);
    // Left edge of the middle row looks towards -X (the red wall of the Cornell box).
    const Ray left = camera_ray(c, 0, 50, 0.0f, 0.0f, 0.0f, 0.0f);
    EXPECT_LT(left.direction.x, 0.0f);
    EXPECT_NEAR(left.direction.x / -left.direction.z, -2.0f, 1e-5f); // tan(45) * aspect
    // Row 0 is the top: +Y, at exactly tan(FOVY) on the top edge.
    const Ray top = camera_ray(c, 100, 0, 0.0f, 0.0f, 0.0f, 0.0f);
    EXPECT_NEAR(top.direction.y / -top.direction.z, 1.0f, 1e-5f);
    // The centre of the image looks straight ahead.
    const Ray mid = camera_ray(c, 100, 50, 0.0f, 0.0f, 0.0f, 0.0f);
    EXPECT_NEAR(mid.direction.z, -1.0f, 1e-6f);
    EXPECT_NEAR(length(mid.direction), 1.0f, 1e-6f);
}

TEST(Camera, ThinLensRaysMeetOnTheFocalPlane) {
    format::SceneSettings s{};
    s.lookat[2] = -1.0f;
    s.up[1] = 1.0f;
    s.fovy_degrees = 30.0f;
    s.lens_radius = 0.5f;
    s.focal_distance = 6.0f;
    const Camera c = make_camera(s, 64, 64);
    const Ray a = camera_ray(c, 10, 20, 0.3f, 0.6f, 0.1f, 0.9f);
    const Ray b = camera_ray(c, 10, 20, 0.3f, 0.6f, 0.8f, 0.2f);
    EXPECT_GT(length(a.origin - b.origin), 0.1f);
    // Both reach the plane z = -6 at the same point.
    const Vec3 pa = a.origin + a.direction * ((-6.0f - a.origin.z) / a.direction.z);
    const Vec3 pb = b.origin + b.direction * ((-6.0f - b.origin.z) / b.direction.z);
    EXPECT_NEAR(length(pa - pb), 0.0f, 1e-4f);
}

} // namespace
} // namespace kiln
