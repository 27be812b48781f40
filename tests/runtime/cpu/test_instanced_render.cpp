// An instanced scene against the same scene flattened (kiln-compile --instancing off), end to end
// through the compiler, the validator and the CPU integrator: scenes/instancing/tetra_room.json,
// one asymmetric mesh placed five times (rotated, non-uniformly scaled, mirrored, under four
// materials) and an emissive quad placed twice as the only lights. Every primary ray of the camera finds the same first hit in both
// files, in every traversal layout, within a stated tolerance for the transform round trip (t
// relative 1e-4, normals within 0.5 degrees, the same material); both renders agree in mean within
// bounds from the per-pixel variance, with next-event estimation (instanced lights sampled) and
// with BSDF sampling alone.

#include "runtime/core/camera.h"
#include "runtime/core/scene_query.h"
#include "runtime/core/surface.h"
#include "tests/runtime/cpu/mean_test_support.h"
#include "tests/runtime/cpu/render_test_support.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

namespace kiln::test {
namespace {

class InstancedRender : public ::testing::Test {
protected:
    void SetUp() override {
        dir_ = temp_dir("instanced-render");
        ASSERT_TRUE(load(true, instanced_).ok());
        ASSERT_TRUE(load(false, flat_).ok());
        ASSERT_EQ(instanced_.view.blas_count, 2u) << "the quad and the tetrahedron, once each";
        ASSERT_EQ(instanced_.view.instance_count, 7u);
        ASSERT_EQ(flat_.view.instance_count, 0u);
        ASSERT_EQ(instanced_.view.light_count, flat_.view.light_count) << "one light per placed triangle";
    }

    Status load(bool instancing, LoadedScene& out) {
        compiler::CompileOptions options;
        options.input = (source_dir() / "scenes" / "instancing" / "tetra_room.json").string();
        options.output = (dir_ / (instancing ? "instanced.kiln" : "flat.kiln")).string();
        options.instancing = instancing;
        options.threads = 1;
        compiler::CompileReport report;
        KILN_TRY(compiler::compile_scene(options, report));
        out.kiln_path = options.output;
        KILN_TRY(format::KilnFile::open(out.kiln_path, out.file));
        return host::make_scene_view(out.file, out.view);
    }

    std::filesystem::path dir_;
    LoadedScene instanced_, flat_;
};

SceneView with_layout(SceneView v, uint32_t flags) {
    v.flags = (v.flags & ~(kSceneWideBvh | kSceneTraceBvh)) | flags;
    return v;
}

TEST_F(InstancedRender, PrimaryRaysFindTheSameFirstHits) {
    constexpr uint32_t kSide = 96;
    const Camera camera = make_camera(*flat_.view.settings, kSide, kSide);
    for (const uint32_t layout : {0u, static_cast<uint32_t>(kSceneTraceBvh), static_cast<uint32_t>(kSceneWideBvh)}) {
        SCOPED_TRACE(layout);
        const SceneView a = with_layout(instanced_.view, layout), b = with_layout(flat_.view, layout);
        uint32_t instanced_hits = 0;
        for (uint32_t y = 0; y < kSide; ++y)
            for (uint32_t x = 0; x < kSide; ++x) {
                const Ray ray = camera_ray(camera, x, y, 0.5f, 0.5f, 0.5f, 0.5f);
                Hit ha, hb;
                const bool fa = scene_intersect_closest(a, ray, ha), fb = scene_intersect_closest(b, ray, hb);
                ASSERT_EQ(fa, fb) << "pixel " << x << ", " << y;
                if (!fa) continue;
                ASSERT_NEAR(ha.t, hb.t, 1e-4f * hb.t) << "pixel " << x << ", " << y;
                const SurfacePoint sa = surface_point(a, ray, ha), sb = surface_point(b, ray, hb);
                EXPECT_EQ(sa.material, sb.material) << "pixel " << x << ", " << y;
                EXPECT_GT(dot(sa.geometric_normal, sb.geometric_normal), 0.99996f) << "pixel " << x << ", " << y;
                EXPECT_GT(dot(sa.shading_normal, sb.shading_normal), 0.99996f) << "pixel " << x << ", " << y;
                EXPECT_LT(length(sa.position - sb.position), 1e-4f * (1.0f + length(sb.position)));
                instanced_hits += ha.instance != kNoInstance ? 1u : 0u;
            }
        EXPECT_GT(instanced_hits, kSide * kSide / 20) << "the camera must see the instances";
    }
}

TEST_F(InstancedRender, ImagesAgreeInMeanWithLightSamplingAndWithout) {
    double ma = 0.0, mb = 0.0;
    const auto nee_a = render_stats(instanced_, IntegratorMode::Path, 96, 5, 1);
    const auto nee_b = render_stats(flat_, IntegratorMode::Path, 96, 5, 2);
    expect_means_agree(nee_a, nee_b, "NEE instanced vs flattened", ma, mb);
    const auto bsdf_a = render_stats(instanced_, IntegratorMode::Bsdf, 96, 5, 3);
    expect_means_agree(bsdf_a, nee_b, "BSDF instanced vs NEE flattened", ma, mb);
}

} // namespace
} // namespace kiln::test
