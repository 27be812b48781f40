// Sphere texture coordinates are computed only where a texture can read them
// (runtime/core/surface.h analytic_surface_point).

#include "format/kiln_format.h"
#include "runtime/core/surface.h"

#include <gtest/gtest.h>

namespace kiln {
namespace {

/// The unit-diameter object-space sphere, placed by the identity.
format::AnalyticPrimitive identity_sphere() {
    format::AnalyticPrimitive prim{};
    prim.type = static_cast<uint32_t>(format::AnalyticType::Sphere);
    for (int k = 0; k < 3; ++k) {
        prim.world_from_object[k * 4 + k] = 1.0f;
        prim.object_from_world[k * 4 + k] = 1.0f;
    }
    return prim;
}

/// The surface point of a ray along -z hitting the sphere at (0, 0, 0.5): phi = pi / 2 and
/// theta = pi / 2, so uv = (0.25, 0.5).
SurfacePoint hit_front(const SceneView& scene) {
    const Ray ray{{0.0f, 0.0f, 2.0f}, kInfinity, {0.0f, 0.0f, -1.0f}};
    Hit hit;
    hit.t = 1.5f;
    hit.kind = static_cast<uint32_t>(HitKind::Analytic);
    hit.primitive = 0;
    return surface_point(scene, ray, hit);
}

TEST(AnalyticUv, SphereUvWhenTheSceneHasTextures) {
    const format::AnalyticPrimitive prim = identity_sphere();
    SceneView scene;
    scene.analytics = &prim;
    scene.analytic_count = 1;
    scene.textures.count = 1; // never read by surface_point
    const SurfacePoint sp = hit_front(scene);
    EXPECT_NEAR(sp.uv.x, 0.25f, 1e-6f);
    EXPECT_NEAR(sp.uv.y, 0.5f, 1e-6f);
    EXPECT_EQ(sp.uv1.x, sp.uv.x);
    EXPECT_EQ(sp.uv1.y, sp.uv.y);
    EXPECT_NEAR(sp.geometric_normal.z, 1.0f, 1e-6f);
}

TEST(AnalyticUv, SphereSkipsUvWithoutTextures) {
    const format::AnalyticPrimitive prim = identity_sphere();
    SceneView scene;
    scene.analytics = &prim;
    scene.analytic_count = 1;
    const SurfacePoint sp = hit_front(scene);
    EXPECT_EQ(sp.uv.x, 0.0f);
    EXPECT_EQ(sp.uv.y, 0.0f);
    // The rest of the shading data is the same.
    EXPECT_NEAR(sp.position.z, 0.5f, 1e-6f);
    EXPECT_NEAR(sp.geometric_normal.z, 1.0f, 1e-6f);
    EXPECT_NEAR(sp.shading_normal.z, 1.0f, 1e-6f);
}

} // namespace
} // namespace kiln
