// glTF material import beyond factors: alpha modes, KHR_texture_transform, KHR_materials_transmission,
// COLOR_0, TANGENT and generated tangents (compiler/mesh_gltf.cpp, gltf_textures.cpp, mesh_tangents.cpp).
// Expectations come from the models' JSON, read here independently of the importer.

#include "compiler/mesh_import.h"
#include "compiler/mesh_tangents.h"
#include "tests/test_support.h"

#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <string>
#include <vector>

namespace {

using kiln::compiler::SceneIR;
using kiln::format::AlphaMode;
using kiln::format::kNone;
namespace fs = std::filesystem;

nlohmann::json read_json(const fs::path& p) {
    std::ifstream f(p);
    return nlohmann::json::parse(f);
}

/// A glTF model imported by Kiln next to its JSON read independently.
struct ImportedModel {
    fs::path path;
    SceneIR ir;
    std::map<std::string, kiln::format::Material> materials; ///< by glTF material name
    nlohmann::json json;
};

/// Imports `rel` (under the shared assets) into `out`; the assertion fails with the import error.
::testing::AssertionResult import_model(const fs::path& assets, const std::string& rel, ImportedModel& out) {
    out.path = assets / rel;
    const kiln::Status s = kiln::compiler::import_mesh(out.path.string(), glm::mat4(1.0f), kNone, "", out.ir);
    if (!s.ok()) return ::testing::AssertionFailure() << s.message();
    for (const auto& m : out.ir.materials) out.materials[m.name.substr(m.name.find('#') + 1)] = m.material;
    out.json = read_json(out.path);
    return ::testing::AssertionSuccess();
}

/// The largest blue (metalness) value of an image file, in [0, 1], read with OpenImageIO.
float max_blue(const fs::path& p) {
    auto in = OIIO::ImageInput::open(p.string());
    if (!in) return -1.0f;
    const OIIO::ImageSpec& spec = in->spec();
    std::vector<uint8_t> px(static_cast<size_t>(spec.width) * spec.height * spec.nchannels);
    if (!in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::UINT8, px.data())) return -1.0f;
    uint8_t most = 0;
    if (spec.nchannels >= 3)
        for (size_t i = 2; i < px.size(); i += static_cast<size_t>(spec.nchannels)) most = std::max(most, px[i]);
    return most / 255.0f;
}

/// glTF material `m`'s metalness as Kiln decides transmission by it: metallicFactor times the
/// metallicRoughnessTexture's most metallic texel.
float effective_metalness(const nlohmann::json& j, const nlohmann::json& m, const fs::path& dir) {
    const auto pbr = m.value("pbrMetallicRoughness", nlohmann::json::object());
    float metal = pbr.value("metallicFactor", 1.0f);
    if (pbr.contains("metallicRoughnessTexture")) {
        const int tex = pbr["metallicRoughnessTexture"]["index"];
        const int img = j["textures"][tex]["source"];
        metal *= max_blue(dir / j["images"][img]["uri"].get<std::string>());
    }
    return metal;
}

kiln::Status import(const fs::path& p, SceneIR& ir) { return kiln::compiler::import_mesh(p.string(), glm::mat4(1.0f), kNone, "", ir); }

TEST(GltfMaterials, AlphaModesAndCutoffsMatchTheFile) {
    KILN_REQUIRE_ASSETS(assets);
    ImportedModel model;
    ASSERT_TRUE(import_model(assets, "gltf/AlphaBlendModeTest/AlphaBlendModeTest.gltf", model));
    const auto& mats = model.materials;
    const nlohmann::json& j = model.json;
    const SceneIR& ir = model.ir;
    int masked = 0, blended = 0;
    for (const auto& m : j["materials"]) {
        const std::string name = m["name"];
        ASSERT_TRUE(mats.count(name)) << name;
        const auto& f = mats.at(name);
        const std::string mode = m.value("alphaMode", "OPAQUE");
        const AlphaMode expect = mode == "MASK" ? AlphaMode::Mask : mode == "BLEND" ? AlphaMode::Blend : AlphaMode::Opaque;
        EXPECT_EQ(f.alpha_mode, static_cast<uint32_t>(expect)) << name;
        if (expect == AlphaMode::Mask) {
            EXPECT_FLOAT_EQ(f.alpha_cutoff, m.value("alphaCutoff", 0.5f)) << name; // glTF default 0.5
            ++masked;
        }
        blended += expect == AlphaMode::Blend;
        const auto& pbr = m.value("pbrMetallicRoughness", nlohmann::json::object());
        const float a = pbr.contains("baseColorFactor") ? pbr["baseColorFactor"][3].get<float>() : 1.0f;
        EXPECT_FLOAT_EQ(f.base_alpha, a) << name;
    }
    EXPECT_EQ(masked, 3);
    EXPECT_EQ(blended, 1);
    // The model has TANGENTs and normal maps: every triangle gets a unit tangent with sign +-1.
    ASSERT_EQ(ir.triangle_tangents.size(), ir.triangle_positions.size());
    for (const auto& t : ir.triangle_tangents) {
        for (const float* r : {t.t0, t.t1, t.t2}) {
            ASSERT_NEAR(std::sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]), 1.0f, 1e-4f);
            ASSERT_EQ(std::fabs(r[3]), 1.0f);
        }
    }
}

TEST(GltfMaterials, TextureTransformBecomesTheTexturesUvMatrix) {
    KILN_REQUIRE_ASSETS(assets);
    ImportedModel model;
    ASSERT_TRUE(import_model(assets, "gltf/TextureTransformTest/TextureTransformTest.gltf", model));
    const auto& mats = model.materials;
    const nlohmann::json& j = model.json;
    const SceneIR& ir = model.ir;
    int checked = 0;
    for (const auto& m : j["materials"]) {
        const auto& ref = m["pbrMetallicRoughness"]["baseColorTexture"];
        if (!ref.contains("extensions") || !ref["extensions"].contains("KHR_texture_transform")) continue;
        const auto& x = ref["extensions"]["KHR_texture_transform"];
        const double ox = x.contains("offset") ? x["offset"][0].get<double>() : 0.0;
        const double oy = x.contains("offset") ? x["offset"][1].get<double>() : 0.0;
        const double sx = x.contains("scale") ? x["scale"][0].get<double>() : 1.0;
        const double sy = x.contains("scale") ? x["scale"][1].get<double>() : 1.0;
        const double r = x.value("rotation", 0.0);
        const auto& f = mats.at(m["name"]);
        ASSERT_NE(f.base_color_texture, kNone);
        const auto& info = ir.textures[f.base_color_texture].info;
        ASSERT_EQ(info.flags & kiln::format::kTextureTransformed, kiln::format::kTextureTransformed);
        // (u, v) = (1, 0) maps to T R S (1, 0) = (ox + sx cos r, oy - sx sin r).
        const float* mt = info.uv_transform;
        EXPECT_NEAR(mt[0] + mt[2], ox + sx * std::cos(r), 1e-5) << m["name"];
        EXPECT_NEAR(mt[3] + mt[5], oy - sx * std::sin(r), 1e-5) << m["name"];
        // (0, 1) maps to (ox + sy sin r, oy + sy cos r).
        EXPECT_NEAR(mt[1] + mt[2], ox + sy * std::sin(r), 1e-5) << m["name"];
        EXPECT_NEAR(mt[4] + mt[5], oy + sy * std::cos(r), 1e-5) << m["name"];
        ++checked;
    }
    EXPECT_GE(checked, 6);
}

TEST(GltfMaterials, TransmissionMakesNonMetalsDielectric) {
    KILN_REQUIRE_ASSETS(assets);
    ImportedModel model;
    ASSERT_TRUE(import_model(assets, "gltf/TransmissionTest/TransmissionTest.gltf", model));
    const auto& mats = model.materials;
    const nlohmann::json& j = model.json;
    std::map<std::string, int> uses; // the file reuses one name for a metal and a non-metal: skip those
    for (const auto& m : j["materials"]) ++uses[m["name"].get<std::string>()];
    int checked = 0;
    for (const auto& m : j["materials"]) {
        if (uses[m["name"].get<std::string>()] > 1) continue;
        ++checked;
        const float t = m.contains("extensions") && m["extensions"].contains("KHR_materials_transmission")
                            ? m["extensions"]["KHR_materials_transmission"].value("transmissionFactor", 0.0f)
                            : 0.0f;
        const float metal = effective_metalness(j, m, model.path.parent_path());
        ASSERT_GE(metal, 0.0f) << m["name"];
        const auto type = static_cast<kiln::format::MaterialType>(mats.at(m["name"]).type);
        const bool dielectric = t >= 0.5f && metal < 0.5f;
        EXPECT_EQ(type == kiln::format::MaterialType::Dielectric, dielectric) << m["name"];
    }
    EXPECT_GE(checked, 10);
}

TEST(GltfMaterials, TransmissionRoughnessTestIsRoughGlass) {
    // Its spheres leave metallicFactor at glTF's default 1 with an all-dielectric texture (blue 0)
    // and take roughness 1 x the texture's green grid: Dielectrics that keep that roughness and
    // their KHR_materials_ior.
    KILN_REQUIRE_ASSETS(assets);
    ImportedModel model;
    ASSERT_TRUE(import_model(assets, "gltf/TransmissionRoughnessTest/TransmissionRoughnessTest.gltf", model));
    const auto& mats = model.materials;
    const nlohmann::json& j = model.json;
    int glass = 0;
    for (const auto& m : j["materials"]) {
        const auto ext = m.value("extensions", nlohmann::json::object());
        if (!ext.contains("KHR_materials_transmission")) continue;
        const kiln::format::Material& k = mats.at(m["name"]);
        EXPECT_EQ(static_cast<kiln::format::MaterialType>(k.type), kiln::format::MaterialType::Dielectric) << m["name"];
        const auto pbr = m.value("pbrMetallicRoughness", nlohmann::json::object());
        EXPECT_FLOAT_EQ(k.roughness, pbr.value("roughnessFactor", 1.0f)) << m["name"];
        EXPECT_NE(k.metal_rough_texture, kNone) << m["name"];
        const float ior = ext.contains("KHR_materials_ior") ? ext["KHR_materials_ior"].value("ior", 1.5f) : 1.5f;
        EXPECT_FLOAT_EQ(k.ior, ior) << m["name"];
        ++glass;
    }
    EXPECT_EQ(glass, 5);
}

TEST(GltfMaterials, VertexColoursAreImported) {
    KILN_REQUIRE_ASSETS(assets);
    SceneIR ir;
    ASSERT_TRUE(import(assets / "gltf/VertexColorTest/VertexColorTest.gltf", ir).ok());
    ASSERT_EQ(ir.triangle_colors.size(), ir.triangle_positions.size());
    int non_white = 0;
    for (const auto& c : ir.triangle_colors) {
        for (const float* r : {c.c0, c.c1, c.c2}) {
            for (int k = 0; k < 4; ++k) ASSERT_TRUE(r[k] >= 0.0f && r[k] <= 1.0f);
            non_white += (r[0] < 0.99f || r[1] < 0.99f || r[2] < 0.99f) ? 1 : 0;
        }
    }
    EXPECT_GT(non_white, 0);
}

TEST(MeshTangents, UnitQuadHasTangentAlongPlusU) {
    // Quad in the xy plane, uv = xy: dp/du = +x, dp/dv = +y, normal +z, so bitangent = cross(n, t).
    const std::vector<glm::vec3> p = {{0, 0, 0}, {2, 0, 0}, {2, 1, 0}, {0, 1, 0}};
    const std::vector<glm::vec2> uv = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
    const std::vector<uint32_t> idx = {0, 1, 2, 0, 2, 3};
    kiln::compiler::TangentSums sums;
    kiln::compiler::accumulate_tangents(p, uv, idx, sums);
    for (size_t v = 0; v < p.size(); ++v) {
        const glm::vec4 t = kiln::compiler::finish_tangent(sums.tangent[v], sums.bitangent[v], {0, 0, 1});
        EXPECT_NEAR(t.x, 1.0f, 1e-6f) << v;
        EXPECT_NEAR(t.y, 0.0f, 1e-6f) << v;
        EXPECT_EQ(t.w, 1.0f) << v;
    }
    // Mirrored in v (v = 1 - y): the tangent stays +x, the bitangent turns to -y: sign -1.
    const std::vector<glm::vec2> mirrored = {{0, 1}, {1, 1}, {1, 0}, {0, 0}};
    kiln::compiler::accumulate_tangents(p, mirrored, idx, sums);
    const glm::vec4 m = kiln::compiler::finish_tangent(sums.tangent[0], sums.bitangent[0], {0, 0, 1});
    EXPECT_NEAR(m.x, 1.0f, 1e-6f);
    EXPECT_EQ(m.w, -1.0f);
    // Degenerate uvs give no frame.
    const std::vector<glm::vec2> flat(4, glm::vec2(0.5f));
    kiln::compiler::accumulate_tangents(p, flat, idx, sums);
    EXPECT_EQ(kiln::compiler::finish_tangent(sums.tangent[0], sums.bitangent[0], {0, 0, 1}), glm::vec4(0.0f));
}

TEST(MeshTangents, NormalMappedModelWithoutTangentsGetsGeneratedOnes) {
    KILN_REQUIRE_ASSETS(assets);
    // NormalTangentTest has no TANGENT attribute but a normal texture.
    const fs::path p = assets / "gltf/NormalTangentTest/NormalTangentTest.gltf";
    const nlohmann::json j = read_json(p);
    for (const auto& mesh : j["meshes"])
        for (const auto& prim : mesh["primitives"]) ASSERT_FALSE(prim["attributes"].contains("TANGENT"));
    SceneIR ir;
    ASSERT_TRUE(import(p, ir).ok());
    ASSERT_EQ(ir.triangle_tangents.size(), ir.triangle_positions.size());
    size_t framed = 0;
    for (size_t i = 0; i < ir.triangle_tangents.size(); ++i) {
        const auto& t = ir.triangle_tangents[i];
        const auto& a = ir.triangle_attributes[i];
        // Each tangent is orthogonal to its vertex normal.
        const float d = t.t0[0] * a.n0[0] + t.t0[1] * a.n0[1] + t.t0[2] * a.n0[2];
        EXPECT_NEAR(d, 0.0f, 1e-4f);
        framed += t.t0[3] != 0.0f;
    }
    EXPECT_EQ(framed, ir.triangle_tangents.size());
}

} // namespace
