// CUDA backend against the CPU backend: same scene, seed and spp -> the same image up to float
// rounding. Needs a CUDA device; skips cleanly without one. The scenes are .kiln files compiled
// beforehand (this binary links only the runtime, so it runs on a bare GPU machine): the directory
// KILN_GPU_SCENES, else the .kiln files the CI test suite compiled into the build tree.

#include "format/reader.h"
#include "runtime/cpu/cpu_renderer.h"
#include "runtime/cuda/cuda_renderer.h"
#include "runtime/host/scene_loader.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <vector>

namespace kiln {
namespace {

std::vector<std::filesystem::path> scene_files() {
    std::vector<std::filesystem::path> out;
    const char* dir = std::getenv("KILN_GPU_SCENES");
    if (dir == nullptr || !std::filesystem::is_directory(dir)) return out;
    for (const auto& e : std::filesystem::directory_iterator(dir)) {
        if (e.path().extension() == ".kiln") out.push_back(e.path());
    }
    std::sort(out.begin(), out.end());
    return out;
}

bool have_device(std::string& why) { return cuda::device_count(&why) > 0; }


/// A CUDA configuration under test.
struct Variant {
    const char* name;
    cuda::Pipeline pipeline;
    bool sort;
    bool compact;
    uint32_t samples_per_wave;
    bool per_class = false;
    bool wide_bvh = false;          ///< traverse the compressed wide BVH (same hits as the binary one)
    bool hardware_textures = false; ///< texture units instead of the CPU's sampler
    bool trace_bvh = true;          ///< the GPU trace layout (default); false: the reference traversal of BvhNodes
    bool regenerate = true;         ///< megakernel path regeneration (default)
    /// Megakernel sample mapping: Automatic spreads at this test's 160x120 (fewer pixels than a
    /// GPU's resident threads), so the Off variants run the one-thread-per-pixel kernels.
    cuda::SpreadSamples spread = cuda::SpreadSamples::Automatic;
};

constexpr Variant kVariants[] = {
    {"megakernel", cuda::Pipeline::Megakernel, false, false, 1},
    {"wavefront", cuda::Pipeline::Wavefront, false, true, 4},
    {"wavefront+sort", cuda::Pipeline::Wavefront, true, true, 3},
    {"wavefront+sort/class", cuda::Pipeline::Wavefront, true, false, 2, true},
    {"wavefront-compact", cuda::Pipeline::Wavefront, false, false, 16},
    {"megakernel+wide", cuda::Pipeline::Megakernel, false, false, 1, false, true},
    {"wavefront+wide", cuda::Pipeline::Wavefront, false, true, 4, false, true},
    {"megakernel+hwtex", cuda::Pipeline::Megakernel, false, false, 1, false, false, true},
    {"megakernel+reference", cuda::Pipeline::Megakernel, false, false, 1, false, false, false, false},
    {"wavefront+reference", cuda::Pipeline::Wavefront, false, true, 4, false, false, false, false},
    {"megakernel-regen", cuda::Pipeline::Megakernel, false, false, 1, false, false, false, true, false,
     cuda::SpreadSamples::Off},
    {"megakernel-nospread", cuda::Pipeline::Megakernel, false, false, 1, false, false, false, true, true,
     cuda::SpreadSamples::Off},
};

/// Bound on the relative image difference of a variant. Software texturing runs the CPU's code:
/// only libm-versus-CUDA rounding separates the images (measured up to 4e-5; bound 1e-3). The
/// texture units filter with 8-bit weights (CUDA programming guide, "Texture Fetching": 9-bit fixed
/// point with 8 fractional bits), so every bilinear weight may be off by up to 1/512 and a textured
/// value by 1/512 of the local texel contrast; over an image that stays below a few 1e-3 of its mean,
/// and paths that see a different albedo then diverge in Russian roulette: bound 2e-2.
double relative_bound(const Variant& v, const SceneView& scene) {
    return v.hardware_textures && scene.textures.count > 0 ? 2e-2 : 1e-3;
}

cuda::CudaRenderOptions options_for(const Variant& v) {
    cuda::CudaRenderOptions o;
    o.pipeline = v.pipeline;
    o.sort = v.sort;
    o.compact = v.compact;
    o.max_samples_per_wave = v.samples_per_wave;
    o.per_class_kernels = v.per_class;
    o.wide_bvh = v.wide_bvh;
    o.trace_bvh = v.trace_bvh;
    o.regenerate = v.regenerate;
    o.spread_samples = v.spread;
    o.hardware_textures = v.hardware_textures;
    return o;
}

/// |a - b| summed over the image relative to sum |a|, and the fraction of identical values.
struct Difference {
    double relative = 0.0, max_abs = 0.0, identical = 0.0;
};

Difference compare(const std::vector<float>& a, const std::vector<float>& b) {
    Difference d;
    double sum_abs = 0.0, sum_ref = 0.0;
    size_t same = 0;
    for (size_t i = 0; i < a.size(); ++i) {
        const double e = std::fabs(double(a[i]) - double(b[i]));
        sum_abs += e;
        sum_ref += std::fabs(double(a[i]));
        d.max_abs = std::max(d.max_abs, e);
        same += a[i] == b[i];
    }
    d.relative = sum_ref > 0.0 ? sum_abs / sum_ref : 0.0;
    d.identical = a.empty() ? 1.0 : double(same) / double(a.size());
    return d;
}

// CPU and every CUDA pipeline, same seed and spp, on every compiled scene. The paths are the same
// functions on both sides; they differ only where libm and CUDA round a transcendental differently
// and a path takes another branch, so the image difference stays far below the noise: <= 1e-3
// of the image's mean value (measured up to 4e-5 on the seed scenes).
TEST(CudaAgreement, EveryCompiledSceneMatchesTheCpu) {
    std::string why;
    if (!have_device(why)) GTEST_SKIP() << "no CUDA device: " << why;
    const auto files = scene_files();
    if (files.empty()) GTEST_SKIP() << "set KILN_GPU_SCENES to a directory of compiled .kiln files";
    for (const auto& path : files) {
        SCOPED_TRACE(path.string());
        format::KilnFile file;
        ASSERT_TRUE(format::KilnFile::open(path.string(), file).ok());
        SceneView scene;
        ASSERT_TRUE(host::make_scene_view(file, scene).ok());
        RenderSettings rs;
        rs.width = 160;
        rs.height = 120;
        rs.max_depth = scene.settings->max_depth;
        rs.seed = 7;
        constexpr uint32_t kSpp = 16;

        cpu::CpuRenderer cpu_r;
        cpu::CpuRenderOptions co;
        co.aov_mask = host::kAllAovs;
        ASSERT_TRUE(cpu_r.init(scene, rs, co).ok());
        ASSERT_TRUE(cpu_r.render_samples(kSpp).ok());
        const std::vector<float> a = cpu_r.mean_radiance();
        const std::vector<float> albedo_cpu = cpu_r.mean_aov(host::Aov::Albedo);

        for (const Variant& v : kVariants) {
            SCOPED_TRACE(v.name);
            cuda::CudaRenderer gpu_r;
            cuda::CudaRenderOptions go = options_for(v);
            go.albedo = true;
            const Status init = gpu_r.init(scene, rs, go);
            ASSERT_TRUE(init.ok()) << init.message();
            ASSERT_TRUE(gpu_r.render_samples(kSpp / 2).ok()); // two passes: same sums as one
            const Status st = gpu_r.render_samples(kSpp);
            ASSERT_TRUE(st.ok()) << st.message();
            std::vector<float> b, albedo_gpu;
            ASSERT_TRUE(gpu_r.mean_radiance(b).ok());
            ASSERT_TRUE(gpu_r.mean_channel("albedo", albedo_gpu).ok());
            ASSERT_EQ(a.size(), b.size());
            for (size_t i = 0; i < b.size(); ++i) ASSERT_TRUE(std::isfinite(b[i])) << "pixel value " << i;
            const Difference d = compare(a, b);
            const Difference da = compare(albedo_cpu, albedo_gpu);
            std::printf("%-24s %-18s relative %.3g  max|d| %.3g  identical %.1f%%  albedo identical %.1f%%\n",
                        path.filename().c_str(), v.name, d.relative, d.max_abs, 100.0 * d.identical,
                        100.0 * da.identical);
            const double bound = relative_bound(v, scene);
            EXPECT_LT(d.relative, bound) << "CPU and CUDA images differ by more than rounding";
            EXPECT_LT(da.relative, bound) << "first-hit albedo differs";
            const double rays_cpu = double(cpu_r.totals().rays), rays_gpu = double(gpu_r.rays_traced());
            EXPECT_LT(std::fabs(rays_gpu - rays_cpu), bound * rays_cpu) << "both traced the same paths";
        }
    }
}

/// A white diffuse sphere inside an emitting sphere of radiance 1, camera inside: every path
/// returns exactly 1 (a ray leaving the convex inner sphere always reaches the emitter next).
struct FurnaceScene {
    format::SceneSettings settings{};
    format::Material materials[2]{};
    format::AnalyticPrimitive spheres[2]{};
    format::BvhNode nodes[2]{};

    static void sphere(format::AnalyticPrimitive& a, float scale, uint32_t material) {
        a = format::AnalyticPrimitive{};
        const float w[12] = {scale, 0, 0, 0, 0, scale, 0, 0, 0, 0, scale, 0};
        const float inv = 1.0f / scale;
        const float o[12] = {inv, 0, 0, 0, 0, inv, 0, 0, 0, 0, inv, 0};
        std::copy(w, w + 12, a.world_from_object);
        std::copy(o, o + 12, a.object_from_world);
        for (int k = 0; k < 3; ++k) {
            a.bounds_min[k] = -0.5f * scale;
            a.bounds_max[k] = 0.5f * scale;
        }
        a.type = static_cast<uint32_t>(format::AnalyticType::Sphere);
        a.material = material;
        a.object = format::kNone;
    }

    FurnaceScene() {
        settings.width = 64;
        settings.height = 48;
        settings.samples_per_pixel = 1;
        settings.max_depth = 8;
        settings.fovy_degrees = 40.0f;
        settings.eye[2] = 3.0f;
        settings.up[1] = 1.0f;
        settings.focal_distance = 3.0f;
        materials[0].type = static_cast<uint32_t>(format::MaterialType::Diffuse);
        materials[1].type = static_cast<uint32_t>(format::MaterialType::Emitting);
        for (int k = 0; k < 3; ++k) {
            materials[0].base_color[k] = 1.0f;
            materials[1].base_color[k] = 1.0f;
            materials[1].emission[k] = 1.0f;
        }
        for (format::Material& m : materials) {
            m.ior = 1.5f;
            m.reflection_odds = -1.0f;
            m.normal_scale = 1.0f;
            m.base_color_texture = m.metal_rough_texture = m.normal_texture = m.emission_texture = format::kNone;
        }
        sphere(spheres[0], 1.0f, 0);
        sphere(spheres[1], 20.0f, 1);
        for (int k = 0; k < 3; ++k) {
            nodes[0].bounds_min[k] = -10.0f;
            nodes[0].bounds_max[k] = 10.0f;
        }
        nodes[0].first = 0;
        nodes[0].count = 2u | format::kLeafAnalyticBit;
    }

    SceneView view() const {
        SceneView v;
        v.settings = &settings;
        v.materials = materials;
        v.material_count = 2;
        v.analytics = spheres;
        v.analytic_count = 2;
        v.nodes = nodes;
        v.node_count = 2;
        return v;
    }
};

TEST(CudaFurnace, WhiteDiffuseSphereInUnitEmitterIsExactlyOne) {
    std::string why;
    if (!have_device(why)) GTEST_SKIP() << "no CUDA device: " << why;
    const FurnaceScene f;
    const SceneView scene = f.view();
    RenderSettings rs;
    rs.width = f.settings.width;
    rs.height = f.settings.height;
    rs.max_depth = 8;
    for (const Variant& v : kVariants) {
        SCOPED_TRACE(v.name);
        cuda::CudaRenderer r;
        const cuda::CudaRenderOptions o = options_for(v);
        ASSERT_TRUE(r.init(scene, rs, o).ok());
        ASSERT_TRUE(r.render_samples(32).ok());
        std::vector<float> img;
        ASSERT_TRUE(r.mean_radiance(img).ok());
        for (size_t i = 0; i < img.size(); ++i) ASSERT_FLOAT_EQ(img[i], 1.0f) << "value " << i;
    }
}

TEST(CudaFiles, CorruptedFileIsRefusedBeforeUpload) {
    const auto files = scene_files();
    if (files.empty()) GTEST_SKIP() << "set KILN_GPU_SCENES to a directory of compiled .kiln files";
    std::ifstream in(files.front(), std::ios::binary);
    std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    ASSERT_GT(bytes.size(), 200u);
    bytes[bytes.size() / 2] ^= 0x5a;
    format::KilnFile file;
    const Status st = format::KilnFile::from_bytes(bytes, "corrupt.kiln", file);
    ASSERT_FALSE(st.ok());
    EXPECT_NE(st.message().find("corrupt.kiln"), std::string::npos) << st.message();
}

} // namespace
} // namespace kiln
