// Next-event estimation + MIS against pure BSDF sampling on the issue's scene set: the two agree
// in mean within bounds from the per-pixel sample variance, and NEE+MIS has the lower variance at
// equal spp (the ratio is printed and recorded as a test property). Also the constant-environment
// furnace and environment rotation, end to end through kiln-compile's baking.

#include "runtime/core/integrator.h"
#include "runtime/image/image_writer.h"
#include "tests/runtime/core/stat_test_support.h"
#include "tests/runtime/cpu/mean_test_support.h"
#include "tests/runtime/cpu/render_test_support.h"
#include "tests/runtime/env_test_support.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

namespace kiln::test {
namespace {

constexpr uint32_t kRes = kStatRes;

struct NeeCase {
    std::string name;
    std::string json;      ///< scene text; "@file" = a scene file of the repository
    uint32_t spp_path;
    uint32_t spp_bsdf;
    bool needs_assets;
};

std::string cornell(const std::string& light_object, const std::string& extra_materials = "",
                    const std::string& extra_objects = "") {
    return R"({"Materials": {
  "light": {"TYPE": "Emitting", "RGB": [1, 1, 1], "EMITTANCE": 5.0},
  "white": {"TYPE": "Diffuse", "RGB": [0.9, 0.9, 0.9]},
  "red": {"TYPE": "Diffuse", "RGB": [0.85, 0.35, 0.35]},
  "green": {"TYPE": "Diffuse", "RGB": [0.35, 0.85, 0.35]},
  "metal": {"TYPE": "Pbr", "RGB": [0.9, 0.8, 0.6], "METALLIC": 1.0, "ROUGHNESS": 0.4},
  "glass": {"TYPE": "Dielectric", "RGB": [1, 1, 1], "IOR": 1.5})" + extra_materials + R"(},
 "Camera": {"RES": [16, 16], "FOVY": 45.0, "ITERATIONS": 16, "DEPTH": 5, "FILE": "c",
            "EYE": [0, 5, 10.5], "LOOKAT": [0, 5, 0], "UP": [0, 1, 0]},
 "Objects": [)" + light_object + R"(,
  {"TYPE": "cube", "MATERIAL": "white", "TRANS": [0, 0, 0], "ROTAT": [0, 0, 0], "SCALE": [10, 0.01, 10]},
  {"TYPE": "cube", "MATERIAL": "white", "TRANS": [0, 10, 0], "ROTAT": [0, 0, 90], "SCALE": [0.01, 10, 10]},
  {"TYPE": "cube", "MATERIAL": "white", "TRANS": [0, 5, -5], "ROTAT": [0, 90, 0], "SCALE": [0.01, 10, 10]},
  {"TYPE": "cube", "MATERIAL": "red", "TRANS": [-5, 5, 0], "ROTAT": [0, 0, 0], "SCALE": [0.01, 10, 10]},
  {"TYPE": "cube", "MATERIAL": "green", "TRANS": [5, 5, 0], "ROTAT": [0, 0, 0], "SCALE": [0.01, 10, 10]},
  {"TYPE": "sphere", "MATERIAL": "metal", "TRANS": [-2, 2, -1], "ROTAT": [0, 0, 0], "SCALE": [3, 3, 3]},
  {"TYPE": "sphere", "MATERIAL": "glass", "TRANS": [2, 1.5, 1], "ROTAT": [0, 0, 0], "SCALE": [2.5, 2.5, 2.5]})" +
           extra_objects + "]}";
}

std::vector<NeeCase> nee_cases() {
    if (const char* extra = std::getenv("KILN_NEE_SCENE")) return {{"Extra", std::string("@") + extra, 64, 256, false}};
    return {
        {"CornellSmallLight",
         cornell(R"({"TYPE": "cube", "MATERIAL": "light", "TRANS": [0, 9.9, 0], "ROTAT": [0, 0, 0], "SCALE": [3, 0.3, 3]})"),
         96, 96, false},
        {"CornellLargeLight",
         cornell(R"({"TYPE": "cube", "MATERIAL": "light", "TRANS": [0, 9.9, 0], "ROTAT": [0, 0, 0], "SCALE": [8, 0.3, 8]})"),
         64, 64, false},
        {"TinyBrightSphere",
         cornell(R"({"TYPE": "sphere", "MATERIAL": "tiny", "TRANS": [0, 8, 0], "ROTAT": [0, 0, 0], "SCALE": [0.5, 0.5, 0.5]})",
                 R"(, "tiny": {"TYPE": "Emitting", "RGB": [1, 1, 1], "EMITTANCE": 400.0})"),
         64, 2048, false},
        // Rough glass (GGX microfacet dielectric): light samples on both sides of the interface,
        // shadow rays leaving from the side of the light, a frosted panel between camera and light.
        {"CornellRoughGlass",
         cornell(R"({"TYPE": "cube", "MATERIAL": "light", "TRANS": [0, 9.9, 0], "ROTAT": [0, 0, 0], "SCALE": [3, 0.3, 3]})",
                 R"(, "frosted": {"TYPE": "Dielectric", "RGB": [1, 1, 1], "IOR": 1.5, "ROUGHNESS": 0.3},
                    "rough_tinted": {"TYPE": "Dielectric", "RGB": [0.9, 0.8, 1.0], "IOR": 1.33, "ROUGHNESS": 0.6})",
                 R"(, {"TYPE": "cube", "MATERIAL": "frosted", "TRANS": [0, 6, 2], "ROTAT": [20, 0, 0], "SCALE": [4, 4, 0.3]},
                    {"TYPE": "sphere", "MATERIAL": "rough_tinted", "TRANS": [2, 7, -2], "ROTAT": [0, 0, 0], "SCALE": [2, 2, 2]})"),
         96, 256, false},
        // A light seen only through a frosted slab: at the slab's far face the light is behind the
        // surface from wo's side, so its sample must go through the transmission lobe.
        {"LightBehindFrostedSlab", R"({"Materials": {
  "light": {"TYPE": "Emitting", "RGB": [1, 1, 1], "EMITTANCE": 40.0},
  "frosted": {"TYPE": "Dielectric", "RGB": [1, 1, 1], "IOR": 1.5, "ROUGHNESS": 0.35},
  "grey": {"TYPE": "Diffuse", "RGB": [0.5, 0.5, 0.5]}},
 "Camera": {"RES": [16, 16], "FOVY": 30.0, "ITERATIONS": 16, "DEPTH": 5, "FILE": "f",
            "EYE": [0, 0, 10], "LOOKAT": [0, 0, 0], "UP": [0, 1, 0]},
 "Objects": [
  {"TYPE": "cube", "MATERIAL": "frosted", "TRANS": [0, 0, 0], "ROTAT": [0, 15, 0], "SCALE": [6, 6, 0.4]},
  {"TYPE": "cube", "MATERIAL": "light", "TRANS": [1, 0.5, -3], "ROTAT": [0, 0, 0], "SCALE": [0.6, 0.6, 0.1]},
  {"TYPE": "cube", "MATERIAL": "grey", "TRANS": [0, -4, 0], "ROTAT": [0, 0, 0], "SCALE": [20, 0.1, 20]}]})",
         512, 8192, false},
        // BSDF sampling of the small, bright studio lights is heavy-tailed: it needs many samples
        // before its sample variance is a fair error bar.
        {"GlossyEnvironment", "@scenes/env/glossy_env.json", 64, 1024, true},
        {"EmissiveTexturedGltf", "@scenes/env/emissive_gltf.json", 64, 256, true},
    };
}

class NeeAgreement : public ::testing::TestWithParam<NeeCase> {};

TEST_P(NeeAgreement, MeansAgreeAndNeeHasLowerVariance) {
    const NeeCase& c = GetParam();
    const std::filesystem::path dir = temp_dir("nee-" + c.name);
    std::filesystem::path json;
    if (c.json.rfind("@", 0) == 0) {
        if (c.needs_assets) {
            KILN_REQUIRE_ASSETS(assets);
            (void)assets;
        }
        json = c.json[1] == '/' ? std::filesystem::path(c.json.substr(1)) : source_dir() / c.json.substr(1);
    } else {
        json = dir / (c.name + ".json");
        std::ofstream(json) << c.json;
    }
    LoadedScene scene;
    const Status s = load_scene(json, dir, scene);
    ASSERT_TRUE(s.ok()) << s.message();
    const uint32_t depth = 5;
    const auto nee = render_stats(scene, IntegratorMode::Path, c.spp_path, depth, 1);
    const auto bsdf = render_stats(scene, IntegratorMode::Bsdf, c.spp_bsdf, depth, 2);
    double ma, mb;
    expect_means_agree(nee, bsdf, c.name, ma, mb);
    // Variance per sample, summed over pixels.
    double var_nee = 0.0, var_bsdf = 0.0;
    for (size_t i = 0; i < nee.size(); ++i) {
        var_nee += nee[i].variance();
        var_bsdf += bsdf[i].variance();
    }
    const double ratio = var_nee > 0.0 ? var_bsdf / var_nee : 0.0;
    std::cout << "[ nee ] " << c.name << ": mean NEE " << ma << " BSDF " << mb << ", variance ratio BSDF/NEE "
              << ratio << " at equal spp\n";
    RecordProperty("variance_ratio", std::to_string(ratio));
    EXPECT_GT(ratio, 1.2) << c.name << ": NEE+MIS should have clearly lower variance";
}

INSTANTIATE_TEST_SUITE_P(Scenes, NeeAgreement, ::testing::ValuesIn(nee_cases()),
                         [](const ::testing::TestParamInfo<NeeCase>& i) { return i.param.name; });

/// Writes an alpha-masked, double-sided, emissive glTF quad (1 x 1 in x-z, at the origin) whose
/// emission and base-colour texture is a 16 x 16 checker of 4 x 4 blocks: opaque white and
/// transparent black. Its covered texels emit 1 and the rest is cut away, so the mean of its
/// coarse mip levels (0.5) is not the emission of any covered point.
std::filesystem::path write_masked_emitter_gltf(const std::filesystem::path& dir) {
    std::vector<uint8_t> px(16 * 16 * 4);
    for (uint32_t y = 0; y < 16; ++y)
        for (uint32_t x = 0; x < 16; ++x) {
            const uint8_t v = ((x / 4 + y / 4) % 2 == 0) ? 255 : 0;
            for (int k = 0; k < 4; ++k) px[(y * 16 + x) * 4 + k] = v;
        }
    EXPECT_TRUE(image::write_png8((dir / "checker.png").string(), 16, 16, 4, px).ok());
    const float positions[12] = {-0.5f, 0, -0.5f, 0.5f, 0, -0.5f, -0.5f, 0, 0.5f, 0.5f, 0, 0.5f};
    const float uvs[8] = {0, 0, 1, 0, 0, 1, 1, 1};
    const uint16_t indices[6] = {0, 1, 3, 0, 3, 2};
    std::ofstream bin(dir / "quad.bin", std::ios::binary);
    bin.write(reinterpret_cast<const char*>(positions), sizeof(positions));
    bin.write(reinterpret_cast<const char*>(uvs), sizeof(uvs));
    bin.write(reinterpret_cast<const char*>(indices), sizeof(indices));
    bin.close();
    std::ofstream(dir / "quad.gltf") << R"({"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
 "nodes": [{"mesh": 0}],
 "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "TEXCOORD_0": 1}, "indices": 2, "material": 0}]}],
 "materials": [{"alphaMode": "MASK", "doubleSided": true, "emissiveFactor": [1, 1, 1],
                "emissiveTexture": {"index": 0},
                "pbrMetallicRoughness": {"baseColorFactor": [0, 0, 0, 1], "baseColorTexture": {"index": 0}}}],
 "textures": [{"source": 0, "sampler": 0}], "samplers": [{"magFilter": 9729, "minFilter": 9987}],
 "images": [{"uri": "checker.png"}],
 "buffers": [{"uri": "quad.bin", "byteLength": 92}],
 "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 48}, {"buffer": 0, "byteOffset": 48, "byteLength": 32},
                 {"buffer": 0, "byteOffset": 80, "byteLength": 12}],
 "accessors": [{"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3",
                "min": [-0.5, 0, -0.5], "max": [0.5, 0, 0.5]},
               {"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC2"},
               {"bufferView": 2, "componentType": 5123, "count": 6, "type": "SCALAR"}]})";
    const std::filesystem::path scene = dir / "masked_emitter.json";
    std::ofstream(scene) << R"({"Materials": {"floor": {"TYPE": "Diffuse", "RGB": [0.8, 0.8, 0.8]}},
 "Camera": {"RES": [16, 16], "FOVY": 40.0, "ITERATIONS": 16, "DEPTH": 5, "FILE": "m",
            "EYE": [0, 2.5, 2.5], "LOOKAT": [0, 0, 0], "UP": [0, 1, 0]},
 "Objects": [{"TYPE": "cube", "MATERIAL": "floor", "TRANS": [0, -0.05, 0], "ROTAT": [0, 0, 0], "SCALE": [4, 0.1, 4]}],
 "GLTF": [{"PATH": "quad.gltf", "TRANS": [0, 0.8, 0], "ROT": [0, 0, 0], "SCALE": [1, 1, 1]}]})";
    return scene;
}

// Regression: a light sample must read the emission texture as a BSDF ray reaching the same
// point would (at that ray's cone level of detail), or the two MIS strategies estimate different
// integrands. A floor lit by an alpha-masked checker emitter makes any mismatch large.
TEST(NeeTexturedEmitter, MaskedEmissionTextureAgreesWithBsdfSampling) {
    const std::filesystem::path dir = temp_dir("nee-masked-emitter");
    LoadedScene scene;
    const Status s = load_scene(write_masked_emitter_gltf(dir), dir, scene);
    ASSERT_TRUE(s.ok()) << s.message();
    ASSERT_EQ(scene.view.textures.count, 1u);
    ASSERT_GT(scene.view.light_count, 0u);
    const auto nee = render_stats(scene, IntegratorMode::Path, 32, 5, 1);
    const auto bsdf = render_stats(scene, IntegratorMode::Bsdf, 128, 5, 2);
    double ma, mb;
    expect_means_agree(nee, bsdf, "MaskedEmitter", ma, mb);
    std::cout << "[ nee ] MaskedEmitter: mean NEE " << ma << " BSDF " << mb << "\n";
}

/// A scene under a constant environment written as a tiny .hdr.
std::filesystem::path constant_env_scene(const std::filesystem::path& dir, const std::string& env_options) {
    write_hdr(dir / "white.hdr", 4, 2, std::vector<float>(4 * 2 * 3, 1.0f));
    const std::string json = R"({"Materials": {"grey": {"TYPE": "Diffuse", "RGB": [0.8, 0.8, 0.8]}},
 "Camera": {"RES": [16, 16], "FOVY": 30.0, "ITERATIONS": 16, "DEPTH": 4, "FILE": "f",
            "EYE": [0, 0, 6], "LOOKAT": [0, 0, 0], "UP": [0, 1, 0]},
 "Objects": [{"TYPE": "sphere", "MATERIAL": "grey", "TRANS": [0, 0, 0], "ROTAT": [0, 0, 0], "SCALE": [3, 3, 3]}],
 "EnvironmentMap": {"FILE": "white.hdr")" + env_options + "}}";
    std::ofstream(dir / "furnace.json") << json;
    return dir / "furnace.json";
}

TEST(NeeFurnace, ConstantEnvironmentGivesAlbedoTimesRadiance) {
    const std::filesystem::path dir = temp_dir("nee-furnace");
    LoadedScene scene;
    const Status s = load_scene(constant_env_scene(dir, R"(, "INTENSITY": 1.5)"), dir, scene);
    ASSERT_TRUE(s.ok()) << s.message();
    for (IntegratorMode mode : {IntegratorMode::Path, IntegratorMode::Bsdf}) {
        RenderSettings rs;
        rs.width = kRes;
        rs.height = kRes;
        rs.max_depth = 4;
        rs.integrator = static_cast<uint32_t>(mode);
        const Camera camera = make_camera(*scene.view.settings, kRes, kRes);
        MeanEstimator hit, miss;
        for (uint32_t y = 0; y < kRes; ++y)
            for (uint32_t x = 0; x < kRes; ++x)
                for (uint32_t i = 0; i < 32; ++i) {
                    const PixelSample p = render_pixel_sample(scene.view, camera, rs, x, y, i);
                    (p.material_id >= 0.0f ? hit : miss).add(double(p.radiance.y));
                }
        ASSERT_GT(hit.count(), 100u);
        ASSERT_GT(miss.count(), 100u);
        // A convex sphere sees only the environment: one bounce, albedo * L.
        EXPECT_NEAR(hit.mean(), 0.8 * 1.5, 4.5 * hit.standard_error() + 1e-5) << "mode " << int(mode);
        EXPECT_NEAR(miss.mean(), 1.5, 1e-5) << "mode " << int(mode);
        EXPECT_NEAR(miss.variance(), 0.0, 1e-9);
    }
}

TEST(NeeEnvironment, RotatingMapAndCameraTogetherGivesTheSameImage) {
    const std::filesystem::path dir = temp_dir("nee-rotation");
    std::vector<float> texels(16 * 8 * 3);
    for (size_t i = 0; i < 16 * 8; ++i) {
        texels[i * 3] = 0.9f;
        texels[i * 3 + 1] = 0.1f + 0.05f * float(i % 16);
        texels[i * 3 + 2] = 0.1f + 0.1f * float(i / 16);
    }
    write_hdr(dir / "map.hdr", 16, 8, texels);
    // Scene B: map rotated by Ry(90) and the camera rotated with it: (x, y, z) -> (z, y, -x).
    auto scene_text = [](const std::string& eye, const std::string& look, const std::string& sphere, float rot) {
        return R"({"Materials": {"m": {"TYPE": "Diffuse", "RGB": [0.5, 0.5, 0.5]}},
 "Camera": {"RES": [16, 16], "FOVY": 40.0, "ITERATIONS": 4, "DEPTH": 2, "FILE": "r", "EYE": )" + eye +
               R"(, "LOOKAT": )" + look + R"(, "UP": [0, 1, 0]},
 "Objects": [{"TYPE": "sphere", "MATERIAL": "m", "TRANS": )" + sphere + R"(, "ROTAT": [0, 0, 0], "SCALE": [0.1, 0.1, 0.1]}],
 "EnvironmentMap": {"FILE": "map.hdr", "ROTATION": [0, )" + std::to_string(rot) + ", 0]}}";
    };
    std::ofstream(dir / "a.json") << scene_text("[0.5, 0.2, 1.0]", "[2.5, 0.9, -1.0]", "[-30, 0, 40]", 0.0f);
    std::ofstream(dir / "b.json") << scene_text("[1.0, 0.2, -0.5]", "[-1.0, 0.9, -2.5]", "[40, 0, 30]", 90.0f);
    LoadedScene a, b;
    ASSERT_TRUE(load_scene(dir / "a.json", dir, a).ok());
    ASSERT_TRUE(load_scene(dir / "b.json", dir, b).ok());
    RenderSettings rs;
    rs.width = kRes;
    rs.height = kRes;
    const Camera ca = make_camera(*a.view.settings, kRes, kRes), cb = make_camera(*b.view.settings, kRes, kRes);
    RenderSettings no_env = rs;
    no_env.environment = format::kNone;
    double differs_unrotated = 0.0;
    for (uint32_t y = 0; y < kRes; ++y)
        for (uint32_t x = 0; x < kRes; ++x) {
            const PixelSample pa = render_pixel_sample(a.view, ca, rs, x, y, 0);
            const PixelSample pb = render_pixel_sample(b.view, cb, rs, x, y, 0);
            for (int k = 0; k < 3; ++k) ASSERT_NEAR(pa.radiance[k], pb.radiance[k], 2e-3f) << x << "," << y;
            // The camera of B in the map of A sees something else: the rotation matters.
            const PixelSample pc = render_pixel_sample(a.view, cb, rs, x, y, 0);
            differs_unrotated += std::fabs(double(pc.radiance.y - pa.radiance.y));
            EXPECT_TRUE(is_black(render_pixel_sample(a.view, ca, no_env, x, y, 0).radiance));
        }
    EXPECT_GT(differs_unrotated, 0.5);
}

} // namespace
} // namespace kiln::test
