// rect / plane / quad as the renderer sees them: camera rays of the compiled corpus scene
// squares_and_gltf.json hit the ceiling light, the floor and the back wall where the course's
// conventions (docs/scene-format.md, "Rect, quad and plane") put them.

#include "compiler/compile.h"
#include "format/reader.h"
#include "runtime/core/camera.h"
#include "runtime/core/scene_query.h"
#include "runtime/host/scene_loader.h"
#include "tests/test_support.h"

#include <gtest/gtest.h>

namespace {

namespace fs = std::filesystem;

struct Traced {
    kiln::format::KilnFile file;
    kiln::SceneView view;
    kiln::Camera camera;
};

void compile_and_open(Traced& t) {
    const fs::path dir = kiln::test::temp_dir("squares-trace");
    kiln::compiler::CompileOptions options;
    options.input = (kiln::test::source_dir() / "tests" / "data" / "scenes" / "corpus" / "squares_and_gltf.json").string();
    options.output = (dir / "out.kiln").string();
    options.threads = 1;
    kiln::compiler::CompileReport report;
    const kiln::Status c = kiln::compiler::compile_scene(options, report);
    ASSERT_TRUE(c.ok()) << c.message();
    ASSERT_TRUE(kiln::format::KilnFile::open(options.output, t.file).ok());
    ASSERT_TRUE(kiln::host::make_scene_view(t.file, t.view).ok());
    t.camera = kiln::make_camera(*t.view.settings, 32, 32);
}

/// The hit of the camera ray through the centre of pixel (x, y): world position and material.
bool hit_at(const Traced& t, uint32_t x, uint32_t y, kiln::Vec3& p, const kiln::format::Material*& m) {
    const kiln::Ray ray = kiln::camera_ray(t.camera, x, y, 0.5f, 0.5f, 0.0f, 0.0f);
    kiln::Hit hit;
    if (!kiln::scene_intersect_closest(t.view, ray, hit)) return false;
    p = ray.origin + ray.direction * hit.t;
    m = &t.view.materials[t.view.triangle_attributes[hit.primitive].material];
    return true;
}

TEST(SceneSquaresTrace, CameraRaysHitTheSquaresWhereTheConventionPutsThem) {
    Traced t;
    compile_and_open(t);
    kiln::Vec3 p;
    const kiln::format::Material* m = nullptr;
    // Above the centre: the rect light (xy square turned by ROTAT x 90) at y = 9.9.
    ASSERT_TRUE(hit_at(t, 16, 8, p, m));
    EXPECT_NEAR(p.y, 9.9f, 1e-3f);
    EXPECT_GT(m->emission[0], 0.0f);
    // Higher up the ray passes beyond the 3 x 3 light (z > 1.5): nothing there.
    EXPECT_FALSE(hit_at(t, 16, 2, p, m));
    // Straight ahead: the quad (xy square, normal +z) at z = -5.
    ASSERT_TRUE(hit_at(t, 16, 16, p, m));
    EXPECT_NEAR(p.z, -5.0f, 1e-3f);
    // Low: the plane (xz square, normal +y) at y = 0.
    ASSERT_TRUE(hit_at(t, 16, 30, p, m));
    EXPECT_NEAR(p.y, 0.0f, 1e-3f);
    EXPECT_EQ(m->emission[0], 0.0f);
}

} // namespace
