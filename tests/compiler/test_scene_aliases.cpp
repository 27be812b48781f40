// The course dialect as students write it (issue 15): material TYPE and key aliases, --lenient,
// mesh path keys and the Meshes table, rect/quad/plane, a single GLTF entry, asset path
// resolution and the messages when something is missing.

#include "compiler/compile.h"
#include "compiler/scene_json.h"
#include "tests/test_support.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <string>

namespace {

using kiln::compiler::load_scene_json_text;
using kiln::compiler::SceneIR;
using kiln::compiler::SceneLoadOptions;
using kiln::format::MaterialType;
namespace fs = std::filesystem;

fs::path data_dir() { return kiln::test::source_dir() / "tests" / "data" / "scenes"; }

const std::string kCamera = R"("Camera": {"RES": [8, 6], "FOVY": 45, "ITERATIONS": 4, "DEPTH": 3,
    "EYE": [0, 0, 5], "LOOKAT": [0, 0, 0], "UP": [0, 1, 0]})";

/// A scene with one material "m" (the object text given) on one cube.
std::string material_scene(const std::string& material) {
    return "{\"Materials\": {\"m\": " + material + "}, " + kCamera +
           R"(, "Objects": [{"TYPE": "cube", "MATERIAL": "m"}]})";
}

struct Loaded {
    kiln::Status status = kiln::Status::success();
    SceneIR ir;
    bool warned(const std::string& words) const {
        for (const std::string& w : ir.warnings)
            if (w.find(words) != std::string::npos) return true;
        return false;
    }
    std::string warnings() const {
        std::string s;
        for (const std::string& w : ir.warnings) s += w + "\n";
        return s;
    }
};

Loaded load(const std::string& text, const fs::path& file, SceneLoadOptions options = {}) {
    Loaded l;
    l.status = load_scene_json_text(text, file.string(), l.ir, options);
    return l;
}

Loaded load_inline(const std::string& text, bool lenient = false) {
    SceneLoadOptions o;
    o.lenient = lenient;
    return load(text, data_dir() / "inline.json", o);
}

struct AliasCase {
    const char* name;
    const char* material;
    MaterialType type;
    float base[3];
    float ior, roughness, metallic;
    const char* warning; ///< must appear in a warning ("" = no warning at all)
};

class MaterialAliases : public ::testing::TestWithParam<AliasCase> {};

TEST_P(MaterialAliases, MapToTheKilnMaterialWithOneWarning) {
    const AliasCase& c = GetParam();
    const Loaded l = load_inline(material_scene(c.material));
    ASSERT_TRUE(l.status.ok()) << l.status.message();
    ASSERT_EQ(l.ir.materials.size(), 1u);
    const kiln::format::Material& m = l.ir.materials[0].material;
    EXPECT_EQ(m.type, static_cast<uint32_t>(c.type));
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(m.base_color[i], c.base[i], 1e-4f) << i;
    EXPECT_NEAR(m.ior, c.ior, 1e-5f);
    EXPECT_NEAR(m.roughness, c.roughness, 1e-5f);
    EXPECT_NEAR(m.metallic, c.metallic, 1e-5f);
    if (c.warning[0] == 0) EXPECT_TRUE(l.ir.warnings.empty()) << l.warnings();
    else EXPECT_TRUE(l.warned(c.warning)) << l.warnings();
    size_t mapping_lines = 0;
    for (const std::string& w : l.ir.warnings) mapping_lines += w.find("read as") != std::string::npos;
    EXPECT_LE(mapping_lines, 1u) << l.warnings();
}

INSTANTIATE_TEST_SUITE_P(
    SceneAliases, MaterialAliases,
    ::testing::Values(
        AliasCase{"GlassEta", R"({"TYPE": "Glass", "RGB": [1, 1, 1], "ETA": 1.5})", MaterialType::Dielectric,
                  {1, 1, 1}, 1.5f, 0.0f, 0.0f, R"(/Materials/m: TYPE "Glass" read as Dielectric (IOR 1.5 from "ETA"))"},
        AliasCase{"RefractiveIndexOfRefraction", R"({"TYPE": "Refractive", "RGB": [1, 1, 1], "INDEX_OF_REFRACTION": 1.33})",
                  MaterialType::Dielectric, {1, 1, 1}, 1.33f, 0.0f, 0.0f, "IOR 1.33 from \"INDEX_OF_REFRACTION\""},
        AliasCase{"RoughGlass", R"({"TYPE": "Glass", "RGB": [0.9, 0.9, 1], "IOR": 1.55, "ROUGHNESS": 0.2})",
                  MaterialType::Dielectric, {0.9f, 0.9f, 1}, 1.55f, 0.2f, 0.0f, "TYPE \"Glass\" read as Dielectric"},
        AliasCase{"Refract", R"({"TYPE": "Refract", "RGB": [1, 1, 1], "IOR": 1.4})", MaterialType::Dielectric,
                  {1, 1, 1}, 1.4f, 0.0f, 0.0f, "read as Dielectric"},
        AliasCase{"Transmission", R"({"TYPE": "Transmission", "RGB": [1, 1, 1]})", MaterialType::Dielectric,
                  {1, 1, 1}, 1.5f, 0.0f, 0.0f, "read as Dielectric"},
        AliasCase{"TransparentRefraction", R"({"TYPE": "Transparent", "RGB": [1, 1, 1], "REFRACTION": 1.2})",
                  MaterialType::Dielectric, {1, 1, 1}, 1.2f, 0.0f, 0.0f, "IOR 1.2 from \"REFRACTION\""},
        AliasCase{"MirrorSpecRgbOnly", R"({"TYPE": "Mirror", "SPEC_RGB": [0.9, 0.8, 0.7]})", MaterialType::Specular,
                  {0.9f, 0.8f, 0.7f}, 1.5f, 0.0f, 0.0f, "colour from \"SPEC_RGB\""},
        AliasCase{"PerfectSpecular", R"({"TYPE": "PerfectSpecular", "RGB": [1, 1, 1]})", MaterialType::Specular,
                  {1, 1, 1}, 1.5f, 0.0f, 0.0f, "TYPE \"PerfectSpecular\" read as Specular"},
        AliasCase{"PureReflectionSpaced", R"({"TYPE": "Pure_Reflection", "RGB": [1, 1, 1]})", MaterialType::Specular,
                  {1, 1, 1}, 1.5f, 0.0f, 0.0f, "read as Specular"},
        AliasCase{"Reflect", R"({"TYPE": "Reflect", "RGB": [0.5, 0.5, 0.5], "ROUGHNESS": 0.0})",
                  MaterialType::Specular, {0.5f, 0.5f, 0.5f}, 1.5f, 0.0f, 0.0f, "read as Specular"},
        AliasCase{"SpecularWithHasRefractiveIsGlass", R"({"TYPE": "Specular", "RGB": [1, 1, 1], "HAS_REFRACTIVE": 1, "IOR": 1.5})",
                  MaterialType::Dielectric, {1, 1, 1}, 1.5f, 0.0f, 0.0f, R"(TYPE "Specular" read as Dielectric (HAS_REFRACTIVE 1))"},
        AliasCase{"MicrofacetMetalness", R"({"TYPE": "Microfacet", "RGB": [0.8, 0.6, 0.2], "ROUGHNESS": 0.3, "METALNESS": 1})",
                  MaterialType::Pbr, {0.8f, 0.6f, 0.2f}, 1.5f, 0.3f, 1.0f, "METALLIC from \"METALNESS\""},
        AliasCase{"MicrofacetWhiteSpecRgb", R"({"TYPE": "Microfacet", "RGB": [0.5, 0.5, 0.5], "SPEC_RGB": [1, 1, 1], "ROUGHNESS": 0.6, "IOR": 1.5})",
                  MaterialType::Pbr, {0.5f, 0.5f, 0.5f}, 1.5f, 0.6f, 0.0f, "TYPE \"Microfacet\" read as Pbr"},
        AliasCase{"MicrofacetPbrAlpha", R"({"TYPE": "MicrofacetPBR", "RGB": [1, 1, 1], "ALPHA": 0.25, "METALLIC": 0.5})",
                  MaterialType::Pbr, {1, 1, 1}, 1.5f, 0.5f, 0.5f, "ROUGHNESS 0.5 from \"ALPHA\" 0.25"},
        AliasCase{"MetalDefaultsToMetallicOne", R"({"TYPE": "Metal", "RGB": [0.9, 0.9, 0.9], "ROUGHNESS": 0.1})",
                  MaterialType::Pbr, {0.9f, 0.9f, 0.9f}, 1.5f, 0.1f, 1.0f, "TYPE \"Metal\" read as Pbr"},
        AliasCase{"ConductorEtaK", R"({"TYPE": "Conductor", "ETA": [1, 1, 1], "K": [1, 0, 0], "ROUGHNESS": 0.2})",
                  MaterialType::Pbr, {0.2f, 0.0f, 0.0f}, 1.5f, 0.2f, 1.0f, "normal-incidence reflectance"},
        AliasCase{"Disney", R"({"TYPE": "Disney", "RGB": [0.7, 0.2, 0.2], "ROUGHNESS": 0.4, "METALLIC": 0, "CLEARCOAT": 0})",
                  MaterialType::Pbr, {0.7f, 0.2f, 0.2f}, 1.5f, 0.4f, 0.0f, "TYPE \"Disney\" read as Pbr"},
        AliasCase{"LightAlbedo", R"({"TYPE": "LIGHT", "ALBEDO": [1, 0.5, 0.25], "EMITTANCE": 4})",
                  MaterialType::Emitting, {1, 0.5f, 0.25f}, 1.5f, 0.0f, 0.0f, "colour from \"ALBEDO\""},
        AliasCase{"DielectricSpecRgbWithoutRgb", R"({"TYPE": "Dielectric", "SPEC_RGB": [1, 1, 1], "IOR": 1.6})",
                  MaterialType::Dielectric, {1, 1, 1}, 1.6f, 0.0f, 0.0f, "read as Dielectric (colour from \"SPEC_RGB\")"},
        AliasCase{"DielectricWithoutAnyColour", R"({"TYPE": "Dielectric", "IOR": 1.6, "ROUGHNESS": 0.0})",
                  MaterialType::Dielectric, {1, 1, 1}, 1.6f, 0.0f, 0.0f, ""},
        AliasCase{"SpecularWithBlackSpecularColourIsDiffuse",
                  R"({"TYPE": "Specular", "RGB": [0.98, 0.98, 0.98], "ROUGHNESS": 1.0, "SPECULAR_COLOR": [0, 0, 0]})",
                  MaterialType::Diffuse, {0.98f, 0.98f, 0.98f}, 1.5f, 1.0f, 0.0f, "a diffuse surface of RGB"},
        AliasCase{"SpecularWithBlackRgbReadsItsSpecularColour",
                  R"({"TYPE": "Specular", "RGB": [0, 0, 0], "SPECULAR_COLOR": [0.9, 0.9, 0.9]})",
                  MaterialType::Specular, {0.9f, 0.9f, 0.9f}, 1.5f, 0.0f, 0.0f, "colour from \"SPECULAR_COLOR\""},
        AliasCase{"KilnTypesStaySilent", R"({"TYPE": "Pbr", "RGB": [0.5, 0.5, 0.5], "METALLIC": 1, "ROUGHNESS": 0.3})",
                  MaterialType::Pbr, {0.5f, 0.5f, 0.5f}, 1.5f, 0.3f, 1.0f, ""}),
    [](const auto& test_info) { return std::string(test_info.param.name); });

TEST(SceneAliases, EmissionColourTimesStrength) {
    const Loaded l = load_inline(material_scene(R"({"TYPE": "Emissive", "EMISSION": [1, 0.5, 0], "STRENGTH": 2})"));
    ASSERT_TRUE(l.status.ok()) << l.status.message();
    const kiln::format::Material& m = l.ir.materials[0].material;
    EXPECT_EQ(m.type, static_cast<uint32_t>(MaterialType::Emitting));
    EXPECT_FLOAT_EQ(m.emission[0], 2.0f);
    EXPECT_FLOAT_EQ(m.emission[1], 1.0f);
    EXPECT_FLOAT_EQ(m.emission[2], 0.0f);
}

struct Unfaithful {
    const char* name;
    const char* material;
    const char* words;
};

class UnfaithfulMaterials : public ::testing::TestWithParam<Unfaithful> {};

TEST_P(UnfaithfulMaterials, AreErrorsAndBlackWithLenient) {
    const Unfaithful& c = GetParam();
    const Loaded strict = load_inline(material_scene(c.material));
    ASSERT_FALSE(strict.status.ok());
    EXPECT_NE(strict.status.message().find("/Materials/m"), std::string::npos) << strict.status.message();
    EXPECT_NE(strict.status.message().find(c.words), std::string::npos) << strict.status.message();
    EXPECT_NE(strict.status.message().find("--lenient"), std::string::npos) << strict.status.message();

    const Loaded lenient = load_inline(material_scene(c.material), true);
    ASSERT_TRUE(lenient.status.ok()) << lenient.status.message();
    const kiln::format::Material& m = lenient.ir.materials[0].material;
    EXPECT_EQ(m.type, static_cast<uint32_t>(MaterialType::Diffuse));
    for (int i = 0; i < 3; ++i) {
        EXPECT_EQ(m.base_color[i], 0.0f);
        EXPECT_EQ(m.emission[i], 0.0f);
    }
    EXPECT_TRUE(lenient.warned("rendered black")) << lenient.warnings();
}

INSTANTIATE_TEST_SUITE_P(
    SceneAliases, UnfaithfulMaterials,
    ::testing::Values(Unfaithful{"UnknownType", R"({"TYPE": "Subsurface", "RGB": [1, 1, 1], "SIGMA_A": [1, 1, 1]})",
                                 "unknown material TYPE \"Subsurface\""},
                      Unfaithful{"DisneyClearcoat", R"({"TYPE": "Disney", "RGB": [1, 1, 1], "CLEARCOAT": 1})", "CLEARCOAT"},
                      Unfaithful{"ThinRefractive", R"({"TYPE": "Refractive", "RGB": [1, 1, 1], "IOR": 1.3, "THIN": 1})",
                                 "THIN"},
                      Unfaithful{"TintedPlasticSpecular",
                                 R"({"TYPE": "Microfacet", "RGB": [0.5, 0.5, 0.5], "SPEC_RGB": [1, 0, 0]})",
                                 "tinted specular"},
                      Unfaithful{"FractionalFlags",
                                 R"({"TYPE": "Refractive", "RGB": [1, 1, 1], "REFLECTIVE": 0.15, "REFRACTIVE": 0.8})",
                                 "fractions"},
                      Unfaithful{"MirrorWithTwoColours",
                                 R"({"TYPE": "Specular", "RGB": [0.98, 0.98, 0.98], "SPECULAR_COLOR": [0.5, 0.2, 0.1]})",
                                 "different RGB"}),
    [](const auto& test_info) { return std::string(test_info.param.name); });

TEST(SceneAliases, OutOfRangeValuesStayErrorsWithLenient) {
    const Loaded l = load_inline(material_scene(R"({"TYPE": "Glass", "RGB": [1, 1, 1], "ROUGHNESS": 2})"), true);
    ASSERT_FALSE(l.status.ok());
    EXPECT_NE(l.status.message().find("/Materials/m/ROUGHNESS"), std::string::npos) << l.status.message();
}

TEST(SceneAliases, UnknownObjectTypeIsAnErrorAndASphereWithLenient) {
    const std::string text = R"({"Materials": {"w": {"TYPE": "Diffuse", "RGB": [1, 1, 1]}}, )" + kCamera +
                             R"(, "Objects": [{"TYPE": "torus", "MATERIAL": "w"}]})";
    const Loaded strict = load_inline(text);
    ASSERT_FALSE(strict.status.ok());
    EXPECT_NE(strict.status.message().find("/Objects/0/TYPE"), std::string::npos) << strict.status.message();
    const Loaded lenient = load_inline(text, true);
    ASSERT_TRUE(lenient.status.ok()) << lenient.status.message();
    ASSERT_EQ(lenient.ir.analytics.size(), 1u);
    EXPECT_EQ(lenient.ir.analytics[0].type, static_cast<uint32_t>(kiln::format::AnalyticType::Sphere));
}

/// A scene with one object (text given) and a white material "w".
std::string object_scene(const std::string& object, const std::string& extra = "") {
    return R"({"Materials": {"w": {"TYPE": "Diffuse", "RGB": [1, 1, 1]}}, )" + kCamera + R"(, "Objects": [)" +
           object + "]" + extra + "}";
}

struct SquareCase {
    const char* type;
    const char* transform;
    float normal[3];
    float lo[3], hi[3];
};

class UnitSquares : public ::testing::TestWithParam<SquareCase> {};

TEST_P(UnitSquares, AreTwoTrianglesWhereTheConventionPutsThem) {
    const SquareCase& c = GetParam();
    const Loaded l = load_inline(object_scene(std::string(R"({"TYPE": ")") + c.type +
                                              R"(", "MATERIAL": "w", )" + c.transform + "}"));
    ASSERT_TRUE(l.status.ok()) << l.status.message();
    ASSERT_EQ(l.ir.triangle_positions.size(), 2u);
    ASSERT_EQ(l.ir.objects.size(), 1u);
    EXPECT_EQ(l.ir.objects[0].name, "Objects/0");
    for (size_t t = 0; t < 2; ++t) {
        const auto& p = l.ir.triangle_positions[t];
        for (const float* v : {p.p0, p.p1, p.p2})
            for (int k = 0; k < 3; ++k) {
                EXPECT_GE(v[k], c.lo[k] - 1e-4f) << c.type << " axis " << k;
                EXPECT_LE(v[k], c.hi[k] + 1e-4f) << c.type << " axis " << k;
            }
        const auto& a = l.ir.triangle_attributes[t];
        for (int k = 0; k < 3; ++k) EXPECT_NEAR(a.n0[k], c.normal[k], 1e-5f) << c.type;
        // The geometric normal (winding) agrees with the shading normal.
        const float e1[3] = {p.p1[0] - p.p0[0], p.p1[1] - p.p0[1], p.p1[2] - p.p0[2]};
        const float e2[3] = {p.p2[0] - p.p0[0], p.p2[1] - p.p0[1], p.p2[2] - p.p0[2]};
        const float n[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]};
        EXPECT_GT(n[0] * c.normal[0] + n[1] * c.normal[1] + n[2] * c.normal[2], 0.0f) << c.type;
    }
}

INSTANTIATE_TEST_SUITE_P(
    SceneAliases, UnitSquares,
    ::testing::Values(
        // rubenaryo-style ceiling light: the xy square turned by ROTAT x 90 faces down.
        SquareCase{"rect", R"("TRANS": [0, 9.9, 0], "ROTAT": [90, 0, 0], "SCALE": [3, 3, 0.1])", {0, -1, 0},
                   {-1.5f, 9.9f, -1.5f}, {1.5f, 9.9f, 1.5f}},
        SquareCase{"quad", R"("TRANS": [1, 2, 3], "SCALE": [2, 4, 1])", {0, 0, 1}, {0, 0, 3}, {2, 4, 3}},
        SquareCase{"plane", R"("TRANS": [0, 5, 0], "SCALE": [4, 0.01, 4])", {0, 1, 0}, {-2, 5, -2}, {2, 5, 2}}),
    [](const auto& test_info) { return std::string(test_info.param.type); });

TEST(SceneAliases, PositionSizeAndRadiusPlaceCubesAndSpheres) {
    const Loaded l = load_inline(object_scene(R"({"TYPE": "cube", "MATERIAL": "w", "POSITION": [0, 5, 0], "SIZE": [10, 0.5, 2]},
                                                 {"TYPE": "sphere", "MATERIAL": "w", "POSITION": [1, 2, 3], "RADIUS": 2})"));
    ASSERT_TRUE(l.status.ok()) << l.status.message();
    ASSERT_EQ(l.ir.analytics.size(), 2u);
    EXPECT_FLOAT_EQ(l.ir.analytics[0].bounds_min[0], -5.0f);
    EXPECT_FLOAT_EQ(l.ir.analytics[0].bounds_max[1], 5.25f);
    EXPECT_FLOAT_EQ(l.ir.analytics[1].bounds_min[0], -1.0f);
    EXPECT_FLOAT_EQ(l.ir.analytics[1].bounds_max[2], 5.0f);
}

TEST(SceneAliases, TopLevelLightsBecomeEmitters) {
    const Loaded l = load_inline(object_scene(R"({"TYPE": "cube", "MATERIAL": "w"})",
        R"(, "Lights": [{"TYPE": "rect", "EMISSION": [10, 10, 10], "POSITION": [-1.5, 9.85, -1.5],
                          "EDGE1": [3, 0, 0], "EDGE2": [0, 0, 3]},
                         {"TYPE": "AREA", "GEOMTYPE": "SPHERE", "RGB": [1, 0.5, 0.5], "EMITTANCE": 4,
                          "TRANS": [0, 8, 0], "SCALE": [1, 1, 1]}])"));
    ASSERT_TRUE(l.status.ok()) << l.status.message();
    EXPECT_EQ(l.ir.triangle_positions.size(), 2u);
    EXPECT_EQ(l.ir.analytics.size(), 2u);
    ASSERT_EQ(l.ir.materials.size(), 3u);
    EXPECT_EQ(l.ir.materials[1].material.type, static_cast<uint32_t>(MaterialType::Emitting));
    EXPECT_FLOAT_EQ(l.ir.materials[1].material.emission[0], 10.0f);
    EXPECT_FLOAT_EQ(l.ir.materials[2].material.emission[1], 2.0f);
    for (const float* v : {l.ir.triangle_positions[0].p0, l.ir.triangle_positions[0].p1, l.ir.triangle_positions[0].p2})
        EXPECT_FLOAT_EQ(v[1], 9.85f);
}

/// A scratch folder with the tetrahedron under `rel`.
fs::path tree_with_mesh(const std::string& name, const std::string& rel) {
    const fs::path dir = kiln::test::temp_dir(name);
    fs::create_directories((dir / rel).parent_path());
    fs::copy_file(data_dir() / "meshes" / "tetra.ply", dir / rel);
    return dir;
}

TEST(SceneAliases, MeshPathKeysAreRead) {
    const fs::path dir = tree_with_mesh("alias-mesh-keys", "scenes/meshes/tetra.ply");
    for (const char* key : {"FILENAME", "OBJFILE", "MESH_PATH", "FILEPATH", "MESH"}) {
        const Loaded l = load(object_scene(std::string(R"({"TYPE": "mesh", ")") + key +
                                           R"(": "meshes/tetra.ply", "MATERIAL": "w"})"),
                              dir / "scenes" / "s.json");
        ASSERT_TRUE(l.status.ok()) << key << ": " << l.status.message();
        EXPECT_EQ(l.ir.triangle_positions.size(), 4u) << key;
        EXPECT_TRUE(l.warned(key)) << l.warnings();
    }
}

TEST(SceneAliases, MeshesTableIsReferencedByName) {
    const fs::path dir = tree_with_mesh("alias-mesh-table", "scenes/assets/tetra.ply");
    const Loaded l = load(object_scene(R"({"TYPE": "mesh", "MESH": "tet", "MATERIAL": "w"},
                                          {"TYPE": "mesh", "MESH": "tet", "MATERIAL": "w", "TRANS": [3, 0, 0]})",
                                       R"(, "Meshes": {"tet": "./assets/tetra.ply"})"),
                          dir / "scenes" / "s.json");
    ASSERT_TRUE(l.status.ok()) << l.status.message();
    EXPECT_EQ(l.ir.triangle_positions.size(), 8u);
    EXPECT_TRUE(l.ir.warnings.empty()) << l.warnings();
}

TEST(SceneAliases, UnknownTypeWithAMeshFileIsAMesh) {
    const fs::path dir = tree_with_mesh("alias-custom-type", "scenes/tetra.ply");
    const Loaded l = load(object_scene(R"({"TYPE": "custom_mesh", "PATH": "tetra.ply", "MATERIAL": "w"})"),
                          dir / "scenes" / "s.json");
    ASSERT_TRUE(l.status.ok()) << l.status.message();
    EXPECT_EQ(l.ir.triangle_positions.size(), 4u);
    EXPECT_TRUE(l.warned("read as TYPE mesh")) << l.warnings();
}

TEST(SceneAliases, ExtensionlessMeshNameGetsOne) {
    const fs::path dir = tree_with_mesh("alias-no-extension", "scenes/tetra.ply");
    const Loaded l = load(object_scene(R"({"TYPE": "mesh", "OBJFILE": "tetra", "MATERIAL": "w"})"),
                          dir / "scenes" / "s.json");
    ASSERT_TRUE(l.status.ok()) << l.status.message();
    EXPECT_TRUE(l.warned("extension added")) << l.warnings();
}

TEST(SceneAliases, SingleGltfEntryObjectIsAListOfOne) {
    const fs::path dir = tree_with_mesh("alias-gltf-object", "scenes/tetra.ply");
    const Loaded l = load(object_scene(R"({"TYPE": "cube", "MATERIAL": "w"})",
                                       R"(, "GLTF": {"Path": "tetra.ply", "Trans": [0, 1, 0]})"),
                          dir / "scenes" / "s.json");
    ASSERT_TRUE(l.status.ok()) << l.status.message();
    EXPECT_EQ(l.ir.triangle_positions.size(), 4u);
    EXPECT_TRUE(l.warned("list of one")) << l.warnings();
}

TEST(SceneAliases, PathsResolveInOtherLetterCase) {
    const fs::path dir = tree_with_mesh("alias-case", "scenes/glTF/Tetra.ply");
    const Loaded l = load(object_scene(R"({"TYPE": "mesh", "FILE": "gltf/tetra.ply", "MATERIAL": "w"})"),
                          dir / "scenes" / "s.json");
    ASSERT_TRUE(l.status.ok()) << l.status.message();
    EXPECT_TRUE(l.warned("another letter case")) << l.warnings();
}

TEST(SceneAliases, PathsRelativeToTheRepositoryRootResolveWithAWarning) {
    const fs::path dir = tree_with_mesh("alias-ancestor", "scenes/models/tetra.ply");
    const Loaded l = load(object_scene(R"({"TYPE": "mesh", "FILE": "scenes/models/tetra.ply", "MATERIAL": "w"})"),
                          dir / "scenes" / "s.json");
    ASSERT_TRUE(l.status.ok()) << l.status.message();
    EXPECT_TRUE(l.warned("an ancestor of the scene's folder")) << l.warnings();
}

TEST(SceneAliases, ForeignAbsolutePathsResolveByTheirTail) {
    const fs::path dir = tree_with_mesh("alias-foreign", "scenes/models/tetra.ply");
    const Loaded l = load(object_scene(R"({"TYPE": "mesh", "FILEPATH": "C:/Users/someone/Desktop/Project3/scenes/models/tetra.ply", "MATERIAL": "w"})"),
                          dir / "scenes" / "s.json");
    ASSERT_TRUE(l.status.ok()) << l.status.message();
    EXPECT_TRUE(l.warned("path component(s)")) << l.warnings();
}

TEST(SceneAliases, RootedPathsAreAlsoTriedUnderTheScenesFolder) {
    // A loader that concatenates the JSON's folder and "/obj/x.obj".
    const fs::path dir = tree_with_mesh("alias-rooted", "scenes/obj/tetra.ply");
    const Loaded l = load(object_scene(R"({"TYPE": "obj", "PATH": "/obj/tetra.ply", "MATERIAL": "w"})"),
                          dir / "scenes" / "s.json");
    ASSERT_FALSE(l.status.ok()); // TYPE obj with a .ply file: the path was found, the TYPE does not match
    EXPECT_NE(l.status.message().find("does not match the object's TYPE"), std::string::npos) << l.status.message();
    EXPECT_TRUE(l.warned("/obj/tetra.ply' not found; using")) << l.warnings();
}

TEST(SceneAliases, MaterialListsKeepTheFilesMaterials) {
    const fs::path dir = tree_with_mesh("alias-material-list", "scenes/tetra.ply");
    const Loaded l = load(object_scene(R"({"TYPE": "mesh", "PATH": "tetra.ply", "MATERIAL": ["w", "w"]})"),
                          dir / "scenes" / "s.json");
    ASSERT_TRUE(l.status.ok()) << l.status.message();
    EXPECT_TRUE(l.warned("own materials are used")) << l.warnings();
    EXPECT_EQ(l.ir.materials[l.ir.triangle_attributes[0].material].name, "kiln/default_diffuse");
}

TEST(SceneAliases, UndefinedMaterialIsTheFirstWithLenient) {
    const std::string text = object_scene(R"({"TYPE": "sphere", "MATERIAL": "typo"})");
    const Loaded strict = load_inline(text);
    ASSERT_FALSE(strict.status.ok());
    EXPECT_NE(strict.status.message().find("--lenient uses the first material"), std::string::npos);
    const Loaded lenient = load_inline(text, true);
    ASSERT_TRUE(lenient.status.ok()) << lenient.status.message();
    EXPECT_EQ(lenient.ir.analytics[0].material, 0u);
    EXPECT_TRUE(lenient.warned("the first material 'w'")) << lenient.warnings();
}

TEST(SceneAliases, SearchPathIsUsed) {
    const fs::path dir = tree_with_mesh("alias-search-path", "elsewhere/deep/tetra.ply");
    fs::create_directories(dir / "a" / "b" / "c" / "d" / "e" / "scenes");
    const fs::path scene = dir / "a" / "b" / "c" / "d" / "e" / "scenes" / "s.json";
    const std::string text = object_scene(R"({"TYPE": "mesh", "FILE": "tetra.ply", "MATERIAL": "w"})");
    EXPECT_FALSE(load(text, scene).status.ok());
    SceneLoadOptions o;
    o.search_paths = {(dir / "elsewhere" / "deep").string()};
    const Loaded l = load(text, scene, o);
    ASSERT_TRUE(l.status.ok()) << l.status.message();
    EXPECT_TRUE(l.warned("--search-path")) << l.warnings();
}

TEST(SceneAliases, TheOnlyFileOfThatNameInTheRepositoryIsUsed) {
    // A loader that prefixed a fixed folder: "../models/" + name + ".obj".
    const fs::path dir = tree_with_mesh("alias-unique", "project/models/tetra.ply");
    fs::create_directories(dir / "project" / "scenes");
    const Loaded l = load(object_scene(R"({"TYPE": "mesh", "MESH": "tetra", "MATERIAL": "w"})"),
                          dir / "project" / "scenes" / "s.json");
    ASSERT_TRUE(l.status.ok()) << l.status.message();
    EXPECT_TRUE(l.warned("the only file of that name")) << l.warnings();
}

TEST(SceneAliases, NotFoundListsFilesOfThatName) {
    const fs::path dir = tree_with_mesh("alias-candidates", "project/assets/misc/tetra.ply");
    fs::create_directories(dir / "project" / "scenes");
    fs::create_directories(dir / "project" / "old");
    fs::copy_file(dir / "project" / "assets" / "misc" / "tetra.ply", dir / "project" / "old" / "tetra.ply");
    const Loaded l = load(object_scene(R"({"TYPE": "mesh", "FILE": "meshes/tetra.ply", "MATERIAL": "w"})"),
                          dir / "project" / "scenes" / "s.json");
    ASSERT_FALSE(l.status.ok());
    const std::string& msg = l.status.message();
    EXPECT_NE(msg.find("/Objects/0/FILE"), std::string::npos) << msg;
    EXPECT_NE(msg.find("files of that name"), std::string::npos) << msg;
    EXPECT_NE(msg.find((dir / "project" / "assets" / "misc" / "tetra.ply").string()), std::string::npos) << msg;
    EXPECT_NE(msg.find("--search-path"), std::string::npos) << msg;
}

TEST(SceneAliases, NoPrimitivesNamesTheKeysNotRead) {
    const Loaded l = load_inline(R"({"Materials": {}, )" + kCamera + R"(, "shapes": [{"kind": "ball"}]})");
    ASSERT_FALSE(l.status.ok());
    EXPECT_NE(l.status.message().find("no primitives"), std::string::npos) << l.status.message();
    EXPECT_NE(l.status.message().find("\"shapes\""), std::string::npos) << l.status.message();
}

TEST(SceneAliases, GltfWithMeshesAndNoNodesImportsTheMeshes) {
    const fs::path dir = kiln::test::temp_dir("alias-gltf-no-nodes");
    const float tri[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    std::ofstream(dir / "t.bin", std::ios::binary).write(reinterpret_cast<const char*>(tri), sizeof(tri));
    std::ofstream(dir / "t.gltf") << R"({"asset": {"version": "2.0"},
        "buffers": [{"uri": "t.bin", "byteLength": 36}],
        "bufferViews": [{"buffer": 0, "byteLength": 36}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
                       "min": [0, 0, 0], "max": [1, 1, 0]}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}]})";
    const Loaded l = load(object_scene(R"({"TYPE": "gltf", "FILE": "t.gltf", "MATERIAL": "w"})"), dir / "s.json");
    ASSERT_TRUE(l.status.ok()) << l.status.message();
    EXPECT_EQ(l.ir.triangle_positions.size(), 1u);
    EXPECT_TRUE(l.warned("no node")) << l.warnings();
}

TEST(SceneAliases, CompileKeepsTheWarningsWhenItFails) {
    const fs::path dir = kiln::test::temp_dir("alias-warnings-on-failure");
    // The mapping warning of the material comes before the error of the missing mesh.
    std::ofstream(dir / "s.json") << "{\"Materials\": {\"g\": {\"TYPE\": \"Glass\", \"RGB\": [1, 1, 1]}}, " + kCamera +
                                         R"(, "Objects": [{"TYPE": "mesh", "FILE": "nowhere.obj"}]})";
    kiln::compiler::CompileOptions options;
    options.input = (dir / "s.json").string();
    kiln::compiler::CompileReport report;
    const kiln::Status s = kiln::compiler::compile_scene(options, report);
    ASSERT_FALSE(s.ok());
    ASSERT_FALSE(report.warnings.empty());
    EXPECT_NE(report.warnings[0].find("read as Dielectric"), std::string::npos) << report.warnings[0];
}

} // namespace
