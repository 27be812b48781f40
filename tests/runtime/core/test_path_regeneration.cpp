/// \file
/// Path regeneration (runtime/core/integrator.h render_pixel_samples_regenerated, the CUDA
/// megakernel's loop) gives every pixel the samples render_pixel_sample gives, bit for bit, in
/// sample order, with and without BVH node counting, on compiled course scenes (host code: the
/// same functions the kernel inlines).

#include "compiler/compile.h"
#include "format/reader.h"
#include "runtime/core/camera.h"
#include "runtime/core/integrator.h"
#include "runtime/host/scene_loader.h"
#include "tests/runtime/core/traversal_test_support.h"
#include "tests/test_support.h"

#include <gtest/gtest.h>

#include <cstring>
#include <vector>

namespace kiln {
namespace {

void expect_same(const PixelSample& a, const PixelSample& b, uint32_t x, uint32_t y, uint32_t s) {
    const bool same = std::memcmp(&a.radiance, &b.radiance, sizeof(Vec3)) == 0 &&
                      std::memcmp(&a.albedo, &b.albedo, sizeof(Vec3)) == 0 &&
                      std::memcmp(&a.normal, &b.normal, sizeof(Vec3)) == 0 && a.depth == b.depth &&
                      a.material_id == b.material_id && a.metallic == b.metallic && a.roughness == b.roughness &&
                      a.bvh_nodes == b.bvh_nodes && a.ray_count == b.ray_count && a.path_flags == b.path_flags &&
                      a.path_depth == b.path_depth;
    EXPECT_TRUE(same) << "pixel " << x << "," << y << " sample " << s << ": radiance " << a.radiance.x << " vs "
                      << b.radiance.x << ", rays " << a.ray_count << " vs " << b.ray_count;
}

TEST(PathRegeneration, SameSamplesInTheSameOrderAsOnePathAtATime) {
    KILN_REQUIRE_ASSETS(assets);
    const auto dir = test::temp_dir("path-regen");
    for (const char* name : {"cornell", "microfacets"}) {
        SCOPED_TRACE(name);
        format::KilnFile file;
        SceneView scene;
        const std::string error = test::compile_seed_scene(assets, name, dir, file, scene);
        ASSERT_TRUE(error.empty()) << error;
        RenderSettings settings;
        settings.width = 24;
        settings.height = 18;
        settings.max_depth = 8;
        settings.seed = 3;
        const Camera camera = make_camera(*scene.settings, settings.width, settings.height);
        constexpr uint32_t kFirst = 2, kEnd = 9;
        uint64_t rays = 0;
        for (bool count_nodes : {true, false}) {
            for (uint32_t y = 0; y < settings.height; ++y) {
                for (uint32_t x = 0; x < settings.width; ++x) {
                    uint32_t next = kFirst;
                    render_pixel_samples_regenerated(
                        scene, camera, settings, x, y, kFirst, kEnd, count_nodes, [&](uint32_t s, const PixelSample& r) {
                            ASSERT_EQ(s, next) << "samples out of order";
                            ++next;
                            PixelSample expected = render_pixel_sample(scene, camera, settings, x, y, s);
                            if (!count_nodes) expected.bvh_nodes = 0.0f;
                            expect_same(expected, r, x, y, s);
                            rays += r.ray_count;
                        });
                    EXPECT_EQ(next, kEnd);
                }
            }
        }
        EXPECT_GT(rays, uint64_t{2} * settings.width * settings.height * (kEnd - kFirst)); // paths do bounce
    }
}

} // namespace
} // namespace kiln
