// Tests of the course-dialect JSON front end (compiler/scene_json.h).

#include "compiler/scene_json.h"
#include "compiler/transform.h"
#include "tests/test_support.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <string>

namespace {

using kiln::compiler::load_scene_json;
using kiln::compiler::load_scene_json_text;
using kiln::compiler::SceneIR;
namespace fs = std::filesystem;

fs::path data_dir() { return kiln::test::source_dir() / "tests" / "data" / "scenes"; }

/// A valid one-cube scene whose parts can be replaced to make bad inputs.
std::string scene(const std::string& materials, const std::string& camera, const std::string& objects,
                  const std::string& extra = "") {
    return "{\n\"Materials\": {" + materials + "},\n\"Camera\": {" + camera + "},\n\"Objects\": [" + objects + "]" +
           extra + "\n}\n";
}
const std::string kMaterials = R"("white": {"TYPE": "Diffuse", "RGB": [0.5, 0.5, 0.5]})";
const std::string kCamera = R"("RES": [8, 6], "FOVY": 45, "ITERATIONS": 4, "DEPTH": 3, "FILE": "out",
    "EYE": [0, 0, 5], "LOOKAT": [0, 0, 0], "UP": [0, 1, 0])";
const std::string kCube = R"({"TYPE": "cube", "MATERIAL": "white", "TRANS": [0, 0, 0], "ROTAT": [0, 0, 0],
    "SCALE": [1, 1, 1]})";

/// Loads `text` as if it were tests/data/scenes/inline.json; returns the error message ("" = ok).
std::string load_error(const std::string& text, SceneIR* out_ir = nullptr) {
    SceneIR ir;
    const kiln::Status s = load_scene_json_text(text, (data_dir() / "inline.json").string(), ir);
    if (out_ir) *out_ir = ir;
    return s.ok() ? std::string() : s.message();
}

/// kCamera with one key's value replaced.
std::string camera_with(const std::string& key, const std::string& value) {
    const std::pair<const char*, const char*> keys[] = {
        {"RES", "[8, 6]"}, {"FOVY", "45"}, {"ITERATIONS", "4"}, {"DEPTH", "3"}, {"FILE", "\"out\""},
        {"EYE", "[0, 0, 5]"}, {"LOOKAT", "[0, 0, 0]"}, {"UP", "[0, 1, 0]"}};
    std::string c;
    for (const auto& [k, v] : keys) {
        if (!c.empty()) c += ", ";
        c += '"';
        c += k;
        c += "\": ";
        c += key == k ? value : std::string(v);
    }
    return c;
}

struct SeedScene {
    const char* file;
    size_t materials; ///< course materials (glTF materials come on top)
    size_t analytics;
    uint64_t mesh_triangles; ///< README's triangle counts of the glTFs named
};

class SeedScenes : public ::testing::TestWithParam<SeedScene> {};

TEST_P(SeedScenes, LoadWithExpectedCounts) {
    KILN_REQUIRE_ASSETS(assets);
    const SeedScene& p = GetParam();
    SceneIR ir;
    const kiln::Status s = load_scene_json((assets / "seed-scenes" / p.file).string(), ir);
    ASSERT_TRUE(s.ok()) << s.message();
    EXPECT_GE(ir.materials.size(), p.materials);
    EXPECT_EQ(ir.analytics.size(), p.analytics);
    uint64_t tris = 0, dropped = 0;
    for (const auto& o : ir.objects) {
        tris += o.triangle_count;
        dropped += o.dropped_triangles;
    }
    EXPECT_EQ(tris, ir.triangle_positions.size());
    EXPECT_EQ(tris + dropped, p.mesh_triangles);
    EXPECT_EQ(ir.settings.width, 800u);
    EXPECT_EQ(ir.settings.height, 800u);
    EXPECT_EQ(ir.settings.samples_per_pixel, 5000u);
    EXPECT_EQ(ir.settings.max_depth, 8u);
    for (size_t i = 0; i < p.analytics; ++i) EXPECT_EQ(ir.objects[i].name, "Objects/" + std::to_string(i));
}

INSTANTIATE_TEST_SUITE_P(SceneJson, SeedScenes,
                         ::testing::Values(SeedScene{"scenes/DoFtest.json", 6, 9, 0},
                                           SeedScene{"scenes/cornell.json", 5, 6, 4672 + 13614},
                                           SeedScene{"scenes/corntest.json", 6, 7, 0},
                                           SeedScene{"scenes/mats.json", 42, 42, 0},
                                           SeedScene{"scenes/microfacets.json", 17, 16, 0},
                                           SeedScene{"scenes/sphere.json", 1, 1, 0},
                                           SeedScene{"scenes/test.json", 2, 1, 0},
                                           SeedScene{"reference/cornell_basecode.json", 5, 7, 0},
                                           SeedScene{"reference/cornell_reference.json", 5, 7, 0}),
                         [](const auto& test_param) { return kiln::test::param_name(test_param.param.file); });

TEST(SceneJson, MatGltfReportsTheMissingBuffer) {
    KILN_REQUIRE_ASSETS(assets);
    SceneIR ir;
    const kiln::Status s = load_scene_json((assets / "seed-scenes/scenes/matGLTF.json").string(), ir);
    ASSERT_FALSE(s.ok());
    EXPECT_NE(s.message().find("matGLTF.json"), std::string::npos) << s.message();
    EXPECT_NE(s.message().find("/GLTF/0/Path"), std::string::npos) << s.message();
    EXPECT_NE(s.message().find("MetalRoughSpheres0.bin"), std::string::npos) << s.message();
}

TEST(SceneJson, MaterialsMapToTheFileModel) {
    KILN_REQUIRE_ASSETS(assets);
    SceneIR ir;
    ASSERT_TRUE(load_scene_json((assets / "seed-scenes/scenes/DoFtest.json").string(), ir).ok());
    ASSERT_EQ(ir.materials.size(), 6u);
    // Document order: light, diffuse_white, diffuse_red, diffuse_green, diffuse_blue, specular_white.
    const auto& light = ir.materials[0];
    EXPECT_EQ(light.name, "light");
    EXPECT_EQ(light.material.type, static_cast<uint32_t>(kiln::format::MaterialType::Emitting));
    EXPECT_FLOAT_EQ(light.material.emission[0], 5.0f);
    const auto& glass = ir.materials[5];
    EXPECT_EQ(glass.material.type, static_cast<uint32_t>(kiln::format::MaterialType::Dielectric));
    EXPECT_FLOAT_EQ(glass.material.ior, 1.55f);
    EXPECT_FLOAT_EQ(glass.material.reflection_odds, 0.5f);
    EXPECT_FLOAT_EQ(ir.materials[1].material.reflection_odds, -1.0f);
    EXPECT_FLOAT_EQ(ir.materials[1].material.emission[0], 0.0f);
    EXPECT_EQ(ir.materials[1].material.base_color_texture, kiln::format::kNone);
    EXPECT_FLOAT_EQ(ir.materials[1].material.normal_scale, 1.0f);
    EXPECT_EQ(ir.analytics[0].material, 0u);
    EXPECT_EQ(ir.output_name, "cornell");
    EXPECT_FLOAT_EQ(ir.settings.focal_distance, 10.5f);
    EXPECT_FLOAT_EQ(ir.settings.lens_radius, 0.0f);
    EXPECT_FLOAT_EQ(ir.settings.fovy_degrees, 45.0f);
}

TEST(SceneJson, PbrRoughnessDefaultsToHalfAndEmittanceOnAnyType) {
    SceneIR ir;
    const std::string mats = kMaterials + R"(, "p": {"TYPE": "Pbr", "RGB": [1, 1, 1], "METALLIC": 0.25},
        "glow": {"TYPE": "Diffuse", "RGB": [0.5, 0.25, 1], "EMITTANCE": 2})";
    ASSERT_EQ(load_error(scene(mats, kCamera, kCube), &ir), "");
    EXPECT_FLOAT_EQ(ir.materials[1].material.roughness, 0.5f);
    EXPECT_FLOAT_EQ(ir.materials[1].material.metallic, 0.25f);
    EXPECT_FLOAT_EQ(ir.materials[2].material.emission[0], 1.0f);
    EXPECT_FLOAT_EQ(ir.materials[2].material.emission[1], 0.5f);
    EXPECT_FLOAT_EQ(ir.materials[2].material.emission[2], 2.0f);
    EXPECT_FLOAT_EQ(ir.materials[0].material.roughness, 0.0f);
}

TEST(SceneJson, TransformMatchesHandComputedExample) {
    // M = T * Rx * Ry * Rz * S. Local (0.5, 0, 0): S -> (1, 0, 0); Rz(90) -> (0, 1, 0); T -> (1, 3, 3).
    SceneIR ir;
    const std::string obj = R"({"TYPE": "cube", "MATERIAL": "white", "TRANS": [1, 2, 3], "ROTAT": [0, 0, 90],
        "SCALE": [2, 1, 1]})";
    ASSERT_EQ(load_error(scene(kMaterials, kCamera, obj), &ir), "");
    ASSERT_EQ(ir.analytics.size(), 1u);
    const float* m = ir.analytics[0].world_from_object;
    const float x = 0.5f, y = 0.0f, z = 0.0f;
    EXPECT_NEAR(m[0] * x + m[1] * y + m[2] * z + m[3], 1.0f, 1e-6f);
    EXPECT_NEAR(m[4] * x + m[5] * y + m[6] * z + m[7], 3.0f, 1e-6f);
    EXPECT_NEAR(m[8] * x + m[9] * y + m[10] * z + m[11], 3.0f, 1e-6f);
    // object_from_world takes (1, 3, 3) back to (0.5, 0, 0).
    const float* w = ir.analytics[0].object_from_world;
    EXPECT_NEAR(w[0] * 1 + w[1] * 3 + w[2] * 3 + w[3], 0.5f, 1e-6f);
    EXPECT_NEAR(w[4] * 1 + w[5] * 3 + w[6] * 3 + w[7], 0.0f, 1e-6f);
    EXPECT_NEAR(w[8] * 1 + w[9] * 3 + w[10] * 3 + w[11], 0.0f, 1e-6f);
    // Cube bounds: x [0.5, 1.5], y [1, 3], z [2.5, 3.5].
    const auto& a = ir.analytics[0];
    EXPECT_NEAR(a.bounds_min[0], 0.5f, 1e-6f);
    EXPECT_NEAR(a.bounds_max[0], 1.5f, 1e-6f);
    EXPECT_NEAR(a.bounds_min[1], 1.0f, 1e-6f);
    EXPECT_NEAR(a.bounds_max[1], 3.0f, 1e-6f);
    EXPECT_NEAR(a.bounds_min[2], 2.5f, 1e-6f);
    EXPECT_NEAR(a.bounds_max[2], 3.5f, 1e-6f);
    EXPECT_EQ(a.type, static_cast<uint32_t>(kiln::format::AnalyticType::Box));
    EXPECT_EQ(a.object, 0u);
}

TEST(SceneJson, RotationOrderIsXThenYThenZAppliedRightToLeft) {
    // Rx(90) * Ry(90) takes (1, 0, 0) to (0, 1, 0); the other order (Ry * Rx) would give (0, 0, -1).
    const glm::mat4 m = kiln::compiler::make_world_from_object(glm::vec3(0.0f), glm::vec3(90.0f, 90.0f, 0.0f),
                                                               glm::vec3(1.0f));
    const glm::vec4 p = m * glm::vec4(1.0f, 0.0f, 0.0f, 1.0f);
    EXPECT_NEAR(p.x, 0.0f, 1e-6f);
    EXPECT_NEAR(p.y, 1.0f, 1e-6f);
    EXPECT_NEAR(p.z, 0.0f, 1e-6f);
}

TEST(SceneJson, SphereBoundsAreTight) {
    SceneIR ir;
    const std::string obj = R"({"TYPE": "sphere", "MATERIAL": "white", "TRANS": [0, 0, 0], "ROTAT": [0, 0, 45],
        "SCALE": [2, 2, 2]})";
    ASSERT_EQ(load_error(scene(kMaterials, kCamera, obj), &ir), "");
    for (int i = 0; i < 3; ++i) {
        EXPECT_NEAR(ir.analytics[0].bounds_min[i], -1.0f, 1e-5f);
        EXPECT_NEAR(ir.analytics[0].bounds_max[i], 1.0f, 1e-5f);
    }
}

TEST(SceneJson, AcceptsDocumentedVariants) {
    SceneIR ir;
    const kiln::Status s = load_scene_json((data_dir() / "good_variants.json").string(), ir);
    ASSERT_TRUE(s.ok()) << s.message();
    EXPECT_EQ(ir.materials.size(), 3u);
    EXPECT_EQ(ir.analytics.size(), 2u);
    EXPECT_EQ(ir.triangle_positions.size(), 4u); // tetra.ply through a backslash path
    EXPECT_EQ(ir.objects.size(), 3u);
    EXPECT_EQ(ir.objects[2].name, "Objects/2");
    EXPECT_EQ(ir.triangle_attributes[0].material, 2u); // the MATERIAL override
    EXPECT_EQ(ir.settings.width, 640u);
    EXPECT_EQ(ir.settings.max_depth, 4u);
    EXPECT_FLOAT_EQ(ir.settings.lens_radius, 0.25f);
    EXPECT_FLOAT_EQ(ir.settings.focal_distance, 7.0f);
    EXPECT_FLOAT_EQ(ir.materials[1].material.emission[1], 2.0f);
    bool comment_warned = false;
    for (const std::string& w : ir.warnings) comment_warned |= w.find("/objects/1/COMMENT") != std::string::npos;
    EXPECT_TRUE(comment_warned);
    // The EnvMap spelling with PATH, INTENSITY and ROTATION (a 2x1 RGBE file) is the scene's map.
    ASSERT_EQ(ir.environments.size(), 1u);
    EXPECT_TRUE(ir.environments[0].scene_default);
    EXPECT_FLOAT_EQ(ir.environments[0].intensity, 2.0f);
}

TEST(SceneJson, SyntaxErrorGivesFileLineColumn) {
    SceneIR ir;
    const kiln::Status s = load_scene_json((data_dir() / "bad_syntax.json").string(), ir);
    ASSERT_FALSE(s.ok());
    EXPECT_NE(s.message().find("bad_syntax.json:3:57:"), std::string::npos) << s.message();
}

TEST(SceneJson, SyntaxErrorColumnIgnoresByteOrderMark) {
    const std::string e = load_error("\xEF\xBB\xBF{\"a\": [1,,2]}");
    EXPECT_NE(e.find("inline.json:1:10:"), std::string::npos) << e;
}

TEST(SceneJson, NumberOverflowGivesLineColumn) {
    const std::string e = load_error("{\n\"Camera\": {\"FOVY\": 1e999}}");
    EXPECT_NE(e.find("inline.json:2:20:"), std::string::npos) << e;
}

TEST(SceneJson, UnknownMaterialNamesObjectAndMaterial) {
    SceneIR ir;
    const kiln::Status s = load_scene_json((data_dir() / "bad_unknown_material.json").string(), ir);
    ASSERT_FALSE(s.ok());
    EXPECT_NE(s.message().find("bad_unknown_material.json: /Objects/1/MATERIAL"), std::string::npos) << s.message();
    EXPECT_NE(s.message().find("'chrome'"), std::string::npos) << s.message();
    EXPECT_NE(s.message().find("Objects/1"), std::string::npos) << s.message();
}

TEST(SceneJson, MissingMeshFileNamesFileAndPointer) {
    SceneIR ir;
    const kiln::Status s = load_scene_json((data_dir() / "bad_missing_mesh.json").string(), ir);
    ASSERT_FALSE(s.ok());
    EXPECT_NE(s.message().find("/GLTF/0/Path"), std::string::npos) << s.message();
    EXPECT_NE(s.message().find("does_not_exist.gltf"), std::string::npos) << s.message();
}

struct BadCase {
    const char* name;
    std::string text;
    const char* pointer; ///< must appear in the message
    const char* words;   ///< must appear too
};

class BadScenes : public ::testing::TestWithParam<BadCase> {};

TEST_P(BadScenes, ErrorNamesFileAndPointer) {
    const BadCase& c = GetParam();
    const std::string e = load_error(c.text);
    ASSERT_FALSE(e.empty()) << c.name;
    EXPECT_NE(e.find("inline.json: "), std::string::npos) << e;
    EXPECT_NE(e.find(c.pointer), std::string::npos) << e;
    EXPECT_NE(e.find(c.words), std::string::npos) << e;
}

const std::string kObjTail = R"("TRANS": [0, 0, 0], "ROTAT": [0, 0, 0], "SCALE": [1, 1, 1]})";

INSTANTIATE_TEST_SUITE_P(
    SceneJson, BadScenes,
    ::testing::Values(
        BadCase{"UnknownMaterialType", scene(R"("m": {"TYPE": "Glossy", "RGB": [1, 1, 1]})", kCamera, kCube),
                "/Materials/m/TYPE", "Glossy"},
        BadCase{"UnknownObjectType",
                scene(kMaterials, kCamera, R"({"TYPE": "torus", "MATERIAL": "white", )" + kObjTail),
                "/Objects/0/TYPE", "torus"},
        BadCase{"NonFiniteNumber",
                scene(kMaterials, kCamera, R"({"TYPE": "cube", "MATERIAL": "white", "TRANS": [0, 1e39, 0]})"),
                "/Objects/0/TRANS/1", "non-finite"},
        BadCase{"ZeroScale",
                scene(kMaterials, kCamera, R"({"TYPE": "cube", "MATERIAL": "white", "SCALE": [1, 0, 1]})"),
                "/Objects/0/SCALE/1", "non-zero"},
        BadCase{"ScaleNotAVector",
                scene(kMaterials, kCamera, R"({"TYPE": "cube", "MATERIAL": "white", "SCALE": [1, 1]})"),
                "/Objects/0/SCALE", "expected an array of 3 numbers"},
        BadCase{"EyeEqualsLookat", scene(kMaterials, camera_with("LOOKAT", "[0, 0, 5]"), kCube), "/Camera/LOOKAT",
                "EYE"},
        BadCase{"UpParallelToView", scene(kMaterials, camera_with("UP", "[0, 0, -2]"), kCube), "/Camera/UP",
                "parallel"},
        BadCase{"FovyZero", scene(kMaterials, camera_with("FOVY", "0"), kCube), "/Camera/FOVY", "(0, 90)"},
        BadCase{"FovyNinety", scene(kMaterials, camera_with("FOVY", "90"), kCube), "/Camera/FOVY", "(0, 90)"},
        BadCase{"ResNotPositive", scene(kMaterials, camera_with("RES", "[0, 8]"), kCube), "/Camera/RES/0",
                "positive integer"},
        BadCase{"IterationsZero", scene(kMaterials, camera_with("ITERATIONS", "0"), kCube), "/Camera/ITERATIONS",
                "positive integer"},
        BadCase{"DepthFractional", scene(kMaterials, camera_with("DEPTH", "2.5"), kCube), "/Camera/DEPTH",
                "positive integer"},
        BadCase{"MissingCameraKey", scene(kMaterials, R"("RES": [8, 8])", kCube), "/Camera", "FOVY"},
        BadCase{"RoughnessOutOfRange",
                scene(R"("white": {"TYPE": "Pbr", "RGB": [1, 1, 1], "ROUGHNESS": 1.5})", kCamera, kCube),
                "/Materials/white/ROUGHNESS", "[0, 1]"},
        BadCase{"IorNotPositive",
                scene(R"("white": {"TYPE": "Dielectric", "RGB": [1, 1, 1], "IOR": 0})", kCamera, kCube),
                "/Materials/white/IOR", "> 0"},
        BadCase{"NegativeRgb", scene(R"("white": {"TYPE": "Diffuse", "RGB": [1, -0.1, 1]})", kCamera, kCube),
                "/Materials/white/RGB", ">= 0"},
        BadCase{"EmittingWithoutEmittance", scene(R"("white": {"TYPE": "Emitting", "RGB": [1, 1, 1]})", kCamera, kCube),
                "/Materials/white", "EMITTANCE"},
        // Each factor is a finite float, their product is not (found by the scene_txt fuzz target:
        // the compiler wrote a file the validator refused, "Materials[0]: non-finite colour").
        BadCase{"EmissionOverflowsFloat",
                scene(R"("white": {"TYPE": "Emitting", "RGB": [1e30, 1, 1], "EMITTANCE": 1e30})", kCamera, kCube),
                "/Materials/white", "does not fit a 32-bit float"},
        BadCase{"LightRadianceOverflowsFloat",
                scene(kMaterials, kCamera, kCube,
                      R"(, "Lights": [{"TYPE": "AREA", "GEOMTYPE": "SPHERE", "RGB": [1, 1e30, 1], "EMITTANCE": 1e30,
                                       "TRANS": [0, 8, 0], "SCALE": [1, 1, 1]}])"),
                "/Lights/0", "does not fit a 32-bit float"},
        BadCase{"EmptyScene", scene(kMaterials, kCamera, ""), "no primitives", "no primitives"},
        BadCase{"DuplicateKey", scene(kMaterials, kCamera + R"(, "FOVY": 30)", kCube), "/Camera/FOVY", "duplicate"},
        BadCase{"CaseDuplicateKey", scene(kMaterials, kCamera + R"(, "fovy": 30)", kCube), "/Camera",
                "mean the same thing"},
        BadCase{"MissingMeshObjectFile",
                scene(kMaterials, kCamera, kCube + R"(, {"TYPE": "obj", "FILE": "meshes/nope.obj"})"),
                "/Objects/1/FILE", "nope.obj"},
        BadCase{"MeshTypeMismatch",
                scene(kMaterials, kCamera, R"({"TYPE": "obj", "FILE": "meshes/tetra.ply"})"), "/Objects/0/FILE",
                "does not match"},
        BadCase{"MissingEnvironmentFile",
                scene(kMaterials, kCamera, kCube, R"(, "EnvironmentMap": {"FILE": "missing.hdr"})"),
                "/EnvironmentMap/FILE", "missing.hdr"},
        BadCase{"TopLevelNotObject", "[1, 2]", "/", "top level"}),
    [](const ::testing::TestParamInfo<BadCase>& param_info) { return std::string(param_info.param.name); });

TEST(SceneJson, UnknownKeysWarnWithPointer) {
    SceneIR ir;
    const std::string mats = R"("white": {"TYPE": "Diffuse", "RGB": [1, 1, 1], "SHINY": 3})";
    // (A top-level "Lights" list is read since issue 15; "Notes" is not.)
    ASSERT_EQ(load_error(scene(mats, kCamera, kCube, R"(, "Notes": [])"), &ir), "");
    bool mat = false, top = false;
    for (const std::string& w : ir.warnings) {
        mat |= w.find("inline.json: /Materials/white/SHINY") != std::string::npos;
        top |= w.find("inline.json: /Notes") != std::string::npos;
    }
    EXPECT_TRUE(mat);
    EXPECT_TRUE(top);
}

} // namespace
