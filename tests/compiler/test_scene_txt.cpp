// Tests of the legacy .txt scene reader (compiler/scene_txt.h): the course's base scenes of every
// generation, the reader's rules, located errors, student extensions and the JSON round trip.

#include "compiler/compile.h"
#include "compiler/scene_txt.h"
#include "format/reader.h"
#include "tests/test_support.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <string>
#include <vector>

namespace {

using namespace kiln;
using compiler::SceneIR;
using compiler::TxtSceneOptions;
using compiler::TxtTranslation;
namespace fs = std::filesystem;

fs::path data_dir() { return test::source_dir() / "tests" / "data" / "scenes" / "txt"; }

const char* const kMaterials = R"(MATERIAL 0
RGB         1 1 1
SPECEX      0
SPECRGB     0 0 0
REFL        0
REFR        0
REFRIOR     0
EMITTANCE   5

MATERIAL 1
RGB         .5 .5 .5
SPECEX      0
SPECRGB     0 0 0
REFL        0
REFR        0
REFRIOR     0
EMITTANCE   0
)";
const char* const kCamera = R"(
CAMERA
RES         8 6
FOVY        45
ITERATIONS  4
DEPTH       3
FILE        out
EYE         0 0 5
LOOKAT      0 0 0
UP          0 1 0
)";
const char* const kObjects = R"(
OBJECT 0
cube
material 0
TRANS       0 3 0
ROTAT       0 0 0
SCALE       1 .1 1

OBJECT 1
sphere
material 1
TRANS       0 0 0
ROTAT       0 0 0
SCALE       2 2 2
)";

std::string scene_text(const std::string& materials = kMaterials, const std::string& camera = kCamera,
                       const std::string& objects = kObjects) {
    return materials + camera + objects;
}

/// Translates `text` named data_dir()/inline.txt; returns the error ("" = ok).
std::string translate(const std::string& text, TxtTranslation& out, TxtSceneOptions options = {}) {
    const Status s = compiler::translate_txt_scene(text, (data_dir() / "inline.txt").string(), options, out);
    return s.ok() ? std::string() : s.message();
}

std::string translate_error(const std::string& text, TxtSceneOptions options = {}) {
    TxtTranslation t;
    return translate(text, t, options);
}

/// Loads `text` through the JSON front end; returns the error ("" = ok).
std::string load(const std::string& text, SceneIR& ir, TxtSceneOptions options = {}) {
    const Status s = compiler::load_scene_txt_text(text, (data_dir() / "inline.txt").string(), options, ir);
    return s.ok() ? std::string() : s.message();
}

bool has_warning(const std::vector<std::string>& warnings, const std::string& part) {
    for (const std::string& w : warnings)
        if (w.find(part) != std::string::npos) return true;
    return false;
}

std::string replace(std::string text, const std::string& from, const std::string& to) {
    const size_t at = text.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    if (at != std::string::npos) text.replace(at, from.size(), to);
    return text;
}

Status compile(const fs::path& input, const fs::path& output, compiler::CompileOptions options = {}) {
    options.input = input.string();
    options.output = output.string();
    options.threads = 1;
    compiler::CompileReport report;
    return compiler::compile_scene(options, report);
}

void write_file(const fs::path& p, const std::string& text) {
    std::ofstream(p, std::ios::binary) << text;
}

// ---- the course's base scenes ---------------------------------------------------------------

std::vector<std::string> base_scenes() {
    std::vector<std::string> out;
    const fs::path dir = test::shared_assets() / "seed-scenes" / "legacy-txt";
    if (test::shared_assets().empty() || !fs::is_directory(dir)) return {"missing"};
    for (const auto& year : fs::directory_iterator(dir))
        if (year.is_directory())
            for (const auto& f : fs::directory_iterator(year.path()))
                if (f.path().extension() == ".txt") out.push_back(fs::relative(f.path(), dir).generic_string());
    std::sort(out.begin(), out.end());
    return out;
}

class BaseScene : public testing::TestWithParam<std::string> {};

TEST_P(BaseScene, CompilesWithEveryObject) {
    KILN_REQUIRE_ASSETS(assets);
    const fs::path path = assets / "seed-scenes" / "legacy-txt" / GetParam();
    ASSERT_TRUE(fs::is_regular_file(path)) << path;
    const fs::path dir = test::temp_dir("txt-base-" + test::param_name(GetParam()));
    const Status s = compile(path, dir / "out.kiln");
    ASSERT_TRUE(s.ok()) << s.message();
    format::KilnFile file;
    ASSERT_TRUE(format::KilnFile::open((dir / "out.kiln").string(), file).ok());
    // Every OBJECT block is one analytic primitive.
    std::ifstream in(path);
    size_t objects = 0;
    for (std::string line; std::getline(in, line);) objects += line.rfind("OBJECT", 0) == 0;
    EXPECT_EQ(file.section<format::AnalyticPrimitive>(format::SectionKind::AnalyticPrimitives).size(), objects);
    EXPECT_GE(file.section<format::Light>(format::SectionKind::Lights).size(), 1u);
}

INSTANTIATE_TEST_SUITE_P(LegacyTxt, BaseScene, testing::ValuesIn(base_scenes()),
                         [](const auto& p) { return test::param_name(p.param); });

void expect_near(const float* a, const float* b, int n, const char* what) {
    for (int i = 0; i < n; ++i) EXPECT_NEAR(a[i], b[i], 1e-5f) << what << "[" << i << "]";
}

TEST(SceneTxt, CornellOf2016To2023DescribesTheSameSceneAsTheJsonCornell) {
    KILN_REQUIRE_ASSETS(assets);
    const fs::path dir = test::temp_dir("txt-vs-json");
    ASSERT_TRUE(compile(assets / "seed-scenes/legacy-txt/2016-2023/cornell.txt", dir / "txt.kiln").ok());
    ASSERT_TRUE(compile(assets / "seed-scenes/reference/cornell_basecode.json", dir / "json.kiln").ok());
    format::KilnFile a, b;
    ASSERT_TRUE(format::KilnFile::open((dir / "txt.kiln").string(), a).ok());
    ASSERT_TRUE(format::KilnFile::open((dir / "json.kiln").string(), b).ok());

    const format::SceneSettings& sa = a.settings();
    const format::SceneSettings& sb = b.settings();
    EXPECT_EQ(sa.width, sb.width);
    EXPECT_EQ(sa.height, sb.height);
    EXPECT_EQ(sa.samples_per_pixel, sb.samples_per_pixel);
    EXPECT_EQ(sa.max_depth, sb.max_depth);
    EXPECT_FLOAT_EQ(sa.fovy_degrees, sb.fovy_degrees);
    EXPECT_FLOAT_EQ(sa.lens_radius, sb.lens_radius);
    expect_near(sa.eye, sb.eye, 3, "eye");
    expect_near(sa.lookat, sb.lookat, 3, "lookat");
    expect_near(sa.up, sb.up, 3, "up");
    expect_near(sa.bounds_min, sb.bounds_min, 3, "bounds_min");
    expect_near(sa.bounds_max, sb.bounds_max, 3, "bounds_max");

    // Both files emit primitives in BVH-leaf order; pair them by their world bounds.
    const auto pa = a.section<format::AnalyticPrimitive>(format::SectionKind::AnalyticPrimitives);
    const auto pb = b.section<format::AnalyticPrimitive>(format::SectionKind::AnalyticPrimitives);
    const auto ma = a.section<format::Material>(format::SectionKind::Materials);
    const auto mb = b.section<format::Material>(format::SectionKind::Materials);
    ASSERT_EQ(pa.size(), pb.size());
    ASSERT_EQ(pa.size(), 7u);
    for (const format::AnalyticPrimitive& p : pa) {
        const format::AnalyticPrimitive* match = nullptr;
        for (const format::AnalyticPrimitive& q : pb) {
            bool same = p.type == q.type;
            for (int k = 0; k < 3; ++k)
                same = same && std::fabs(p.bounds_min[k] - q.bounds_min[k]) < 1e-5f &&
                       std::fabs(p.bounds_max[k] - q.bounds_max[k]) < 1e-5f;
            if (same) match = &q;
        }
        ASSERT_NE(match, nullptr) << "no JSON primitive with the bounds of a .txt one";
        expect_near(p.world_from_object, match->world_from_object, 12, "world_from_object");
        const format::Material& x = ma[p.material];
        const format::Material& y = mb[match->material];
        EXPECT_EQ(x.type, y.type);
        expect_near(x.base_color, y.base_color, 3, "base_color");
        expect_near(x.emission, y.emission, 3, "emission");
    }
    const auto la = a.section<format::Light>(format::SectionKind::Lights);
    const auto lb = b.section<format::Light>(format::SectionKind::Lights);
    ASSERT_EQ(la.size(), lb.size());
    for (size_t i = 0; i < la.size(); ++i) {
        EXPECT_NEAR(la[i].power, lb[i].power, 1e-3f * lb[i].power);
        EXPECT_NEAR(la[i].area, lb[i].area, 1e-4f * lb[i].area);
    }
}

// ---- the reader's rules ---------------------------------------------------------------------

TEST(SceneTxt, DetectedByContentNotOnlyByExtension) {
    EXPECT_TRUE(compiler::looks_like_txt_scene(scene_text()));
    EXPECT_TRUE(compiler::looks_like_txt_scene("// a comment\n\n  \nCAMERA\n"));
    EXPECT_FALSE(compiler::looks_like_txt_scene("{\"Camera\": {}}"));
    EXPECT_FALSE(compiler::looks_like_txt_scene("RGB 1 1 1\nMATERIAL 0\n"));
    const fs::path dir = test::temp_dir("txt-content");
    write_file(dir / "scene.scene", scene_text());
    const Status s = compile(dir / "scene.scene", dir / "out.kiln");
    EXPECT_TRUE(s.ok()) << s.message();
}

TEST(SceneTxt, MaterialsMapToTheCourseSemantics) {
    const std::string text = scene_text(std::string(kMaterials) + R"(
MATERIAL 2
RGB         .1 .2 .3
SPECEX      0
SPECRGB     .9 .8 .7
REFL        1
REFR        0
REFRIOR     0
EMITTANCE   0

MATERIAL 3
RGB         0 0 0
SPECEX      0
SPECRGB     1 1 1
REFL        0
REFR        1
REFRIOR     1.33
EMITTANCE   0

MATERIAL 4
RGB         .5 .5 .5
SPECEX      0
SPECRGB     1 1 1
REFL        1
REFR        1
REFRIOR     1.5
EMITTANCE   0

MATERIAL 5
RGB         .5 .5 .5
SPECEX      1000
SPECRGB     .9 .9 .9
REFL        1
REFR        0
REFRIOR     0
EMITTANCE   0
)");
    TxtTranslation t;
    ASSERT_EQ(translate(text, t), "");
    const auto& m = t.document["Materials"];
    EXPECT_EQ(m["0"]["TYPE"], "Emitting");
    EXPECT_EQ(m["0"]["EMITTANCE"], 5.0);
    EXPECT_EQ(m["1"]["TYPE"], "Diffuse");
    EXPECT_FALSE(m["1"].contains("IOR")); // REFRIOR 0 on a diffuse surface means nothing
    EXPECT_EQ(m["2"]["TYPE"], "Specular");
    EXPECT_EQ(m["2"]["RGB"][0], 0.9); // a mirror is tinted by SPECRGB
    EXPECT_EQ(m["3"]["TYPE"], "Transmissive");
    EXPECT_EQ(m["3"]["IOR"], 1.33);
    EXPECT_EQ(m["3"]["RGB"][0], 1.0); // so is glass (the 2012 glass has RGB 0)
    EXPECT_EQ(m["4"]["TYPE"], "Dielectric");
    EXPECT_EQ(m["5"]["TYPE"], "Pbr");
    EXPECT_EQ(m["5"]["METALLIC"], 1.0);
    EXPECT_NEAR(m["5"]["ROUGHNESS"].get<double>(), std::pow(2.0 / 1002.0, 0.25), 1e-9);
}

TEST(SceneTxt, ACommentInsideAMaterialUsesUpALineAsTheCourseCounted) {
    // The course read exactly 7 lines after MATERIAL; the comment took one, so EMITTANCE was
    // never read and the material stayed diffuse.
    const std::string text = scene_text(replace(kMaterials, "MATERIAL 1\n", "MATERIAL 1\n// grey\n"));
    const std::string with_light = replace(text, "EMITTANCE   0\n", "EMITTANCE   7\n");
    TxtTranslation t;
    ASSERT_EQ(translate(with_light, t), "");
    EXPECT_EQ(t.document["Materials"]["1"]["TYPE"], "Diffuse");
    EXPECT_TRUE(has_warning(t.warnings, "inline.txt:18: EMITTANCE: ignored, as the course's loader ignored it"))
        << (t.warnings.empty() ? "" : t.warnings[0]);
}

TEST(SceneTxt, CameraLinesInAnyOrderWithViewOrLookatAndTrailingWhitespace) {
    const std::string camera = "\nCAMERA   \nUP 0 1 0\t\nFILE out.bmp  \nEYE 1 2 3\nDEPTH 3\nVIEW 0 0 -2\n"
                               "ITERATIONS 4\nFOVY 30\nRES 8 6\n";
    TxtTranslation t;
    ASSERT_EQ(translate(scene_text(kMaterials, camera), t), "");
    const auto& c = t.document["Camera"];
    EXPECT_EQ(c["LOOKAT"], (nlohmann::ordered_json{1.0, 2.0, 1.0})); // EYE + VIEW
    EXPECT_EQ(c["FILE"], "out");
    EXPECT_EQ(c["RES"], (nlohmann::ordered_json{8, 6}));
    SceneIR ir;
    ASSERT_EQ(load(scene_text(kMaterials, camera), ir), "");
    EXPECT_FLOAT_EQ(ir.settings.fovy_degrees, 30.0f);
}

TEST(SceneTxt, V0WithoutDepthGetsEightAndFramesArePickedByFrame) {
    const std::string camera = "\nCAMERA\nRES 8 6\nFOVY 45\nITERATIONS 4\nFILE out.bmp\nframe 0\nEYE 0 0 5\n"
                               "VIEW 0 0 -1\nUP 0 1 0\nframe 1\nEYE 0 0 9\nVIEW 0 0 -1\nUP 0 1 0\n";
    const std::string objects = "\nOBJECT 0\ncube\nmaterial 0\nframe 0\nTRANS 0 3 0\nSCALE 1 1 1\n"
                                "frame 1\nTRANS 0 4 0\nSCALE 1 1 1\n";
    const std::string text = scene_text(kMaterials, camera, objects);
    TxtTranslation t0, t1;
    ASSERT_EQ(translate(text, t0), "");
    EXPECT_EQ(t0.document["Camera"]["DEPTH"], 8);
    EXPECT_TRUE(has_warning(t0.warnings, "no DEPTH line"));
    EXPECT_EQ(t0.document["Objects"][0]["TRANS"][1], 3.0);
    ASSERT_EQ(translate(text, t1, {1, false, {}}), "");
    EXPECT_EQ(t1.document["Objects"][0]["TRANS"][1], 4.0);
    EXPECT_EQ(t1.document["Camera"]["EYE"][2], 9.0);
    EXPECT_EQ(translate_error(text, {2, false, {}}), data_dir().string() + "/inline.txt:19: CAMERA: has no frame 2 "
                                                                       "(--frame; its frames: 0, 1)");
}

// ---- errors and --lenient -------------------------------------------------------------------

TEST(SceneTxt, ErrorsNameTheFileLineAndToken) {
    const std::string f = data_dir().string() + "/inline.txt:";
    EXPECT_EQ(translate_error(scene_text(replace(kMaterials, "RGB         .5 .5 .5", "RGB .5 x .5"))),
              f + "11: RGB: 'x' is not a number (or does not fit a 32-bit float)");
    EXPECT_EQ(translate_error(scene_text(replace(kMaterials, "RGB         .5 .5 .5", "RGB .5 .5"))),
              f + "11: RGB: expected 3 numbers, got 2");
    EXPECT_EQ(translate_error(scene_text(kMaterials, kCamera, replace(kObjects, "SCALE       2 2 2", "SCALE 2 0 2"))),
              f + "41: SCALE: SCALE components must be non-zero");
    EXPECT_EQ(translate_error(scene_text(kMaterials, kCamera, replace(kObjects, "material 1", "material 9"))),
              f + "38: material: material 9 is not defined (the scene has 2 MATERIAL blocks)");
    EXPECT_EQ(translate_error(scene_text(kMaterials, replace(kCamera, "FOVY        45", "FOVY 90"))),
              f + "21: FOVY: degrees, half-angle, must be in (0, 90), got 90");
    EXPECT_EQ(translate_error(scene_text(kMaterials, kCamera, replace(kObjects, "sphere", "torus"))),
              f + "37: torus: unknown object type (expected cube, sphere, mesh or a .obj, .gltf, .glb or .ply "
                  "file) (--lenient makes this a warning)");
    EXPECT_EQ(translate_error(scene_text(kMaterials, replace(kCamera, "FILE        out", "FILE o\xff"))),
              f + "24: FILE: not valid UTF-8 (file names and words must be)"); // fuzz regression
    EXPECT_EQ(translate_error(scene_text(kMaterials, "", kObjects)),
              data_dir().string() + "/inline.txt: no CAMERA block (every legacy scene has one)");
    // Errors the JSON front end finds come back at the line they came from.
    SceneIR ir;
    EXPECT_EQ(load(scene_text(kMaterials, replace(kCamera, "UP          0 1 0", "UP 0 0 -1")), ir),
              f + "27: UP: UP is parallel to the view direction (LOOKAT - EYE)");
}

TEST(SceneTxt, UnknownKeysAreErrorsOrWithLenientWarnings) {
    const std::string text = scene_text(replace(kMaterials, "SPECEX      0\nSPECRGB     0 0 0\nREFL        0\n"
                                                            "REFR        0\nREFRIOR     0\nEMITTANCE   0\n",
                                                "SPECEX 0\nSPECRGB 0 0 0\nREFL 0\nREFR 0\nREFRIOR 0\nEMITTANCE 0\n"
                                                "GLOW 3\n"),
                                        kCamera, replace(kObjects, "SCALE       1 .1 1", "SCALE 1 .1 1\nSPIN 1 2 3"));
    EXPECT_NE(translate_error(text).find("inline.txt:18: GLOW: unknown material key"), std::string::npos);
    TxtTranslation t;
    ASSERT_EQ(translate(text, t, {0, true, {}}), "");
    EXPECT_TRUE(has_warning(t.warnings, "inline.txt:18: GLOW: unknown material key; line ignored (--lenient)"));
    EXPECT_TRUE(has_warning(t.warnings, "SPIN: unknown object key"));
}

// ---- student extensions ---------------------------------------------------------------------

TEST(SceneTxt, StudentExtensionsAreRecognised) {
    SceneIR ir;
    const Status s = compiler::load_scene_txt((data_dir() / "student_extensions.txt").string(), {}, ir);
    ASSERT_TRUE(s.ok()) << s.message();
    ASSERT_EQ(ir.materials.size(), 5u);
    EXPECT_EQ(ir.materials[1].material.type, uint32_t(format::MaterialType::Pbr));
    EXPECT_FLOAT_EQ(ir.materials[1].material.metallic, 1.0f);
    EXPECT_FLOAT_EQ(ir.materials[1].material.roughness, 0.3f);
    EXPECT_EQ(ir.materials[2].material.type, uint32_t(format::MaterialType::Dielectric));
    EXPECT_FLOAT_EQ(ir.materials[2].material.ior, 1.7f);           // IOR wins over REFRIOR
    EXPECT_FLOAT_EQ(ir.materials[2].material.roughness, 0.2f);     // rough glass
    EXPECT_EQ(ir.materials[3].material.type, uint32_t(format::MaterialType::Specular)); // TYPE mirror
    EXPECT_TRUE(has_warning(ir.warnings, "checker.png' ignored: course-dialect materials carry no textures"));
    EXPECT_EQ(ir.settings.samples_per_pixel, 4u * 2u); // ITERATIONS x SPP
    EXPECT_FLOAT_EQ(ir.settings.lens_radius, 0.25f);
    EXPECT_FLOAT_EQ(ir.settings.focal_distance, 7.0f);
    EXPECT_GT(ir.triangle_positions.size(), 0u); // the mesh objects
    EXPECT_EQ(ir.analytics.size(), 2u);
}

TEST(SceneTxt, AMeshErrorIsReportedAtItsLine) {
    const std::string objects = std::string(kObjects) + "\nOBJECT 2\nmesh\nmaterial 1\nFILE student_extensions.txt\n";
    SceneIR ir;
    const std::string e = load(scene_text(kMaterials, kCamera, objects), ir);
    EXPECT_EQ(e.rfind(data_dir().string() + "/inline.txt:46: FILE: ", 0), 0u) << e;
    EXPECT_NE(e.find("student_extensions.txt"), std::string::npos) << e;
}

TEST(SceneTxt, ObjectLinesWhereStudentsMovedThem) {
    // The mesh file alone on the line after `mesh`, and the material line after the transform.
    const std::string objects = std::string(kObjects) + "\nOBJECT 2\nmesh\ntetra.obj\nTRANS 1 0 0\nmaterial 1\n";
    TxtTranslation t;
    ASSERT_EQ(translate(scene_text(kMaterials, kCamera, objects), t), "");
    EXPECT_EQ(t.document["Objects"][2]["FILE"], "tetra.obj");
    EXPECT_EQ(t.document["Objects"][2]["MATERIAL"], "1");
    SceneIR ir;
    ASSERT_EQ(load(scene_text(kMaterials, kCamera, objects), ir), "");
    EXPECT_EQ(ir.triangle_positions.size(), 4u);
}

TEST(SceneTxt, RefractionWithoutAnIndexGetsOnePointFiveWithAWarning) {
    const std::string materials = replace(kMaterials, "REFR        0\nREFRIOR     0\nEMITTANCE   0",
                                          "REFR        1\nREFRIOR     0\nEMITTANCE   0");
    SceneIR ir;
    ASSERT_EQ(load(scene_text(materials), ir), "");
    EXPECT_EQ(ir.materials[1].material.type, uint32_t(format::MaterialType::Transmissive));
    EXPECT_FLOAT_EQ(ir.materials[1].material.ior, 1.5f);
    EXPECT_TRUE(has_warning(ir.warnings, "inline.txt:16: REFRIOR: a refractive material needs an index"));
}

// ---- --to-json ------------------------------------------------------------------------------

TEST(SceneTxt, ToJsonRoundTripCompilesToTheSameContents) {
    const fs::path dir = test::temp_dir("txt-to-json");
    fs::copy_file(data_dir() / "student_extensions.txt", dir / "round.txt");
    fs::copy_file(data_dir() / "tetra.obj", dir / "tetra.obj");
    compiler::CompileOptions to_json;
    to_json.to_json = true;
    // Same-length file names, so the two string tables line up byte for byte.
    ASSERT_TRUE(compile(dir / "round.txt", dir / "round.jsn", to_json).ok());
    ASSERT_TRUE(compile(dir / "round.txt", dir / "a.kiln").ok());
    const Status s = compile(dir / "round.jsn", dir / "b.kiln");
    ASSERT_TRUE(s.ok()) << s.message();
    format::KilnFile a, b;
    ASSERT_TRUE(format::KilnFile::open((dir / "a.kiln").string(), a).ok());
    ASSERT_TRUE(format::KilnFile::open((dir / "b.kiln").string(), b).ok());
    ASSERT_EQ(a.sections().size(), b.sections().size());
    for (const format::SectionEntry& e : a.sections()) {
        const auto kind = static_cast<format::SectionKind>(e.kind);
        // BvhInfo holds the build time; SceneSettings and the strings the scene file's name.
        if (kind == format::SectionKind::BvhInfo || kind == format::SectionKind::StringTable) continue;
        const auto x = a.section_bytes(kind);
        const auto y = b.section_bytes(kind);
        EXPECT_TRUE(std::equal(x.begin(), x.end(), y.begin(), y.end()))
            << "section " << format::section_kind_name(e.kind) << " differs";
    }
    // -o in another folder: the mesh path is rewritten to stay valid from there.
    fs::create_directories(dir / "json");
    ASSERT_TRUE(compile(dir / "round.txt", dir / "json" / "round.json", to_json).ok());
    std::ifstream in(dir / "json" / "round.json");
    const auto doc = nlohmann::ordered_json::parse(in);
    EXPECT_EQ(doc["Objects"][2]["FILE"], "../tetra.obj");
    EXPECT_TRUE(compile(dir / "json" / "round.json", dir / "c.kiln").ok());
    // --to-json never overwrites its input.
    compiler::CompileOptions self = to_json;
    EXPECT_FALSE(compile(dir / "round.txt", dir / "round.txt", self).ok());
}

} // namespace
