// glTF TEXCOORD_1 end to end (compiler/mesh_gltf.cpp, gltf_textures.cpp, emit.cpp; the
// TriangleUvSet1 section; runtime/core/shading.h) and KHR_materials_ior on Pbr materials: tiny
// glTF files written here, compiled, loaded through the renderer's scene view and shaded.

#include "compiler/compile.h"
#include "format/reader.h"
#include "runtime/core/bsdf.h"
#include "runtime/core/shading.h"
#include "runtime/core/surface.h"
#include "runtime/host/scene_loader.h"
#include "tests/compiler/gltf_scene_support.h"
#include "tests/test_support.h"

#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cstring>
#include <fstream>
#include <random>
#include <string>
#include <vector>

namespace {

namespace fs = std::filesystem;
using kiln::format::SectionKind;

/// Writes a straight-alpha RGBA8 PNG.
void write_png(const fs::path& p, uint32_t w, uint32_t h, const std::vector<uint8_t>& rgba) {
    auto out = OIIO::ImageOutput::create(p.string());
    ASSERT_TRUE(out);
    OIIO::ImageSpec spec(static_cast<int>(w), static_cast<int>(h), 4, OIIO::TypeDesc::UINT8);
    ASSERT_TRUE(out->open(p.string(), spec));
    ASSERT_TRUE(out->write_image(OIIO::TypeDesc::UINT8, rgba.data()));
    ASSERT_TRUE(out->close());
}

/// A unit quad (two triangles in z = 0) whose first uv set lies in u in [0, 0.2] and whose second
/// set lies in u in [0.8, 1] (`with_uv1` false: no TEXCOORD_1 attribute), textured by a 2x1
/// clamped image, red on the left, green on the right, through `material`. `second` replaces the
/// second set's four corner uvs.
fs::path write_quad_gltf(const fs::path& dir, const nlohmann::json& material, bool with_uv1 = true,
                         const float* second = nullptr) {
    write_png(dir / "redgreen.png", 2, 1, {255, 0, 0, 255, 0, 255, 0, 255});
    const float positions[12] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0};
    const float uv0[8] = {0.0f, 0.0f, 0.2f, 0.0f, 0.2f, 1.0f, 0.0f, 1.0f};
    const float uv1[8] = {0.8f, 0.0f, 1.0f, 0.0f, 1.0f, 1.0f, 0.8f, 1.0f};
    const uint16_t indices[6] = {0, 1, 2, 0, 2, 3};
    std::vector<char> bin(sizeof(positions) + sizeof(uv0) + sizeof(uv1) + sizeof(indices));
    std::memcpy(bin.data(), positions, sizeof(positions));
    std::memcpy(bin.data() + 48, uv0, sizeof(uv0));
    std::memcpy(bin.data() + 80, second != nullptr ? second : uv1, sizeof(uv1));
    std::memcpy(bin.data() + 112, indices, sizeof(indices));
    std::ofstream(dir / "quad.bin", std::ios::binary).write(bin.data(), static_cast<std::streamsize>(bin.size()));
    nlohmann::json attributes = {{"POSITION", 0}, {"TEXCOORD_0", 1}};
    if (with_uv1) attributes["TEXCOORD_1"] = 2;
    const nlohmann::json j = {
        {"asset", {{"version", "2.0"}}},
        {"scene", 0},
        {"scenes", {{{"nodes", {0}}}}},
        {"nodes", {{{"mesh", 0}}}},
        {"meshes", {{{"primitives", {{{"attributes", attributes}, {"indices", 3}, {"material", 0}}}}}}},
        {"materials", {material}},
        {"buffers", {{{"uri", "quad.bin"}, {"byteLength", bin.size()}}}},
        {"bufferViews", {{{"buffer", 0}, {"byteOffset", 0}, {"byteLength", 112}},
                         {{"buffer", 0}, {"byteOffset", 112}, {"byteLength", 12}}}},
        {"accessors",
         {{{"bufferView", 0}, {"byteOffset", 0}, {"componentType", 5126}, {"count", 4}, {"type", "VEC3"},
           {"min", {0, 0, 0}}, {"max", {1, 1, 0}}},
          {{"bufferView", 0}, {"byteOffset", 48}, {"componentType", 5126}, {"count", 4}, {"type", "VEC2"}},
          {{"bufferView", 0}, {"byteOffset", 80}, {"componentType", 5126}, {"count", 4}, {"type", "VEC2"}},
          {{"bufferView", 1}, {"byteOffset", 0}, {"componentType", 5123}, {"count", 6}, {"type", "SCALAR"}}}},
        {"samplers", {{{"wrapS", 33071}, {"wrapT", 33071}}}},
        {"images", {{{"uri", "redgreen.png"}}}},
        {"textures", {{{"source", 0}, {"sampler", 0}}}}};
    const fs::path p = dir / "quad.gltf";
    std::ofstream(p) << j.dump(2);
    return p;
}

/// Compiles a course-dialect scene placing the glTF `input` into `dir/out.kiln`.
void compile(const fs::path& input, const fs::path& dir, kiln::compiler::CompileReport& report,
             const std::string& builder = "binned") {
    kiln::compiler::CompileOptions options = kiln::test::gltf_scene_options(input, dir, {0.5, 0.5, 3}, {0.5, 0.5, 0});
    options.bvh_builder = builder;
    const kiln::Status s = kiln::compiler::compile_scene(options, report);
    ASSERT_TRUE(s.ok()) << s.message();
}

bool has_warning(const kiln::compiler::CompileReport& r, const std::string& needle) {
    return std::any_of(r.warnings.begin(), r.warnings.end(),
                       [&](const std::string& w) { return w.find(needle) != std::string::npos; });
}

/// Base colour of triangle `t` of `view` at its centroid with its textures at the finest level.
kiln::Vec3 shaded_base_color(const kiln::SceneView& view, uint32_t t) {
    kiln::Hit hit;
    hit.kind = static_cast<uint32_t>(kiln::HitKind::Triangle);
    hit.primitive = t;
    hit.u = hit.v = 1.0f / 3.0f;
    const kiln::SurfacePoint sp = kiln::triangle_surface_point(view, hit);
    kiln::Vec3 n;
    const kiln::format::Material m =
        kiln::textured_material(view, view.materials[sp.material], sp, -64.0f, n);
    return {m.base_color[0], m.base_color[1], m.base_color[2]};
}

const nlohmann::json kBaseColorOnSet1 = {
    {"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}, {"texCoord", 1}}}, {"metallicFactor", 0.0}}},
    {"emissiveTexture", {{"index", 0}, {"texCoord", 2}}},
    {"emissiveFactor", {1.0, 1.0, 1.0}}};

TEST(GltfTexcoord1, BaseColourTextureSamplesTheSecondUvSet) {
    const fs::path dir = kiln::test::temp_dir("texcoord1-quad");
    kiln::compiler::CompileReport report;
    compile(write_quad_gltf(dir, kBaseColorOnSet1), dir, report);
    kiln::format::KilnFile file;
    const kiln::Status o = kiln::format::KilnFile::open((dir / "out.kiln").string(), file);
    ASSERT_TRUE(o.ok()) << o.message();

    const auto materials = file.section<kiln::format::Material>(SectionKind::Materials);
    ASSERT_EQ(materials.size(), 1u);
    EXPECT_EQ(materials[0].uv_sets, kiln::format::kUvSet1BaseColor); // emission (texCoord 2) reads set 0
    EXPECT_TRUE(has_warning(report, "emissiveTexture: uses TEXCOORD_2")) << "no warning for texCoord 2";
    const kiln::format::SectionEntry* entry = file.find(SectionKind::TriangleUvSet1);
    ASSERT_NE(entry, nullptr);
    EXPECT_NE(entry->flags & kiln::format::kSectionRequired, 0u);
    const auto uv1 = file.section<kiln::format::TriangleUvSet1>(SectionKind::TriangleUvSet1);
    ASSERT_EQ(uv1.size(), file.section<kiln::format::TrianglePositions>(SectionKind::TrianglePositions).size());
    ASSERT_EQ(uv1.size(), 2u);
    for (const auto& row : uv1)
        for (const float* c : {row.uv0, row.uv1, row.uv2}) EXPECT_GE(c[0], 0.8f - 1e-6f);

    kiln::SceneView view;
    const kiln::Status v = kiln::host::make_scene_view(file, view);
    ASSERT_TRUE(v.ok()) << v.message();
    ASSERT_NE(view.triangle_uv1, nullptr);
    for (uint32_t t = 0; t < view.triangle_count; ++t) {
        const kiln::Vec3 c = shaded_base_color(view, t);
        EXPECT_NEAR(c.x, 0.0f, 1e-6f) << "triangle " << t << " read the first uv set (red)";
        EXPECT_NEAR(c.y, 1.0f, 1e-6f) << "triangle " << t;
    }
    // The same file with the material's bit cleared reads the first set: red.
    std::vector<kiln::format::Material> first_set(materials.begin(), materials.end());
    first_set[0].uv_sets = 0;
    view.materials = first_set.data();
    for (uint32_t t = 0; t < view.triangle_count; ++t) {
        const kiln::Vec3 c = shaded_base_color(view, t);
        EXPECT_NEAR(c.x, 1.0f, 1e-6f) << "triangle " << t;
        EXPECT_NEAR(c.y, 0.0f, 1e-6f) << "triangle " << t;
    }
}

/// `count` long thin triangles crossing each other (what SBVH splits), non-indexed, whose
/// TEXCOORD_1 is each vertex's (x, y): a row of TriangleUvSet1 that stayed parallel to its
/// triangle equals the xy of the triangle's corners.
fs::path write_thin_triangles_gltf(const fs::path& dir, uint32_t count) {
    std::mt19937 rng(5);
    std::uniform_real_distribution<float> u(-1.0f, 1.0f);
    std::vector<float> positions, uvs;
    for (uint32_t i = 0; i < count; ++i) {
        const float a[3] = {u(rng), u(rng), u(rng)}, b[3] = {u(rng), u(rng), u(rng)};
        const float c[3] = {a[0] + 0.01f * u(rng), a[1] + 0.01f * u(rng), a[2] + 0.01f * u(rng)};
        for (const float* p : {a, b, c}) {
            positions.insert(positions.end(), p, p + 3);
            uvs.insert(uvs.end(), p, p + 2);
        }
    }
    const size_t pos_bytes = positions.size() * sizeof(float), uv_bytes = uvs.size() * sizeof(float);
    std::ofstream bin(dir / "thin.bin", std::ios::binary);
    bin.write(reinterpret_cast<const char*>(positions.data()), static_cast<std::streamsize>(pos_bytes));
    bin.write(reinterpret_cast<const char*>(uvs.data()), static_cast<std::streamsize>(uv_bytes));
    bin.close();
    const size_t vertices = size_t{count} * 3;
    const nlohmann::json j = {
        {"asset", {{"version", "2.0"}}},
        {"scene", 0},
        {"scenes", {{{"nodes", {0}}}}},
        {"nodes", {{{"mesh", 0}}}},
        {"meshes", {{{"primitives", {{{"attributes", {{"POSITION", 0}, {"TEXCOORD_0", 1}, {"TEXCOORD_1", 1}}},
                                      {"material", 0}}}}}}},
        {"materials", {kBaseColorOnSet1}},
        {"buffers", {{{"uri", "thin.bin"}, {"byteLength", pos_bytes + uv_bytes}}}},
        {"bufferViews", {{{"buffer", 0}, {"byteOffset", 0}, {"byteLength", pos_bytes}},
                         {{"buffer", 0}, {"byteOffset", pos_bytes}, {"byteLength", uv_bytes}}}},
        {"accessors",
         {{{"bufferView", 0}, {"componentType", 5126}, {"count", vertices}, {"type", "VEC3"},
           {"min", {-1.1, -1.1, -1.1}}, {"max", {1.1, 1.1, 1.1}}},
          {{"bufferView", 1}, {"componentType", 5126}, {"count", vertices}, {"type", "VEC2"}}}},
        {"samplers", {{{"wrapS", 33071}, {"wrapT", 33071}}}},
        {"images", {{{"uri", "redgreen.png"}}}},
        {"textures", {{{"source", 0}, {"sampler", 0}}}}};
    write_png(dir / "redgreen.png", 2, 1, {255, 0, 0, 255, 0, 255, 0, 255});
    const fs::path p = dir / "thin.gltf";
    std::ofstream(p) << j.dump();
    return p;
}

TEST(GltfTexcoord1, SecondSetStaysParallelThroughBvhReorderAndSbvhCopies) {
    for (const std::string builder : {"binned", "sbvh"}) {
        const fs::path dir = kiln::test::temp_dir("texcoord1-" + builder);
        kiln::compiler::CompileReport report;
        compile(write_thin_triangles_gltf(dir, 2000), dir, report, builder);
        kiln::format::KilnFile file;
        ASSERT_TRUE(kiln::format::KilnFile::open((dir / "out.kiln").string(), file).ok());
        const auto pos = file.section<kiln::format::TrianglePositions>(SectionKind::TrianglePositions);
        const auto uv1 = file.section<kiln::format::TriangleUvSet1>(SectionKind::TriangleUvSet1);
        ASSERT_EQ(uv1.size(), pos.size()) << builder;
        if (builder == "sbvh") {
            EXPECT_GT(pos.size(), 2000u) << "SBVH copied no triangle: the copy path went untested";
        }
        size_t mismatched = 0;
        for (size_t t = 0; t < pos.size(); ++t) {
            const float* p[3] = {pos[t].p0, pos[t].p1, pos[t].p2};
            const float* q[3] = {uv1[t].uv0, uv1[t].uv1, uv1[t].uv2};
            for (int k = 0; k < 3; ++k) mismatched += (p[k][0] != q[k][0] || p[k][1] != q[k][1]) ? 1 : 0;
        }
        EXPECT_EQ(mismatched, 0u) << builder;
    }
}

TEST(GltfTexcoord1, MaterialsOnTheFirstSetWriteNoSecondSet) {
    const fs::path dir = kiln::test::temp_dir("texcoord1-none");
    kiln::compiler::CompileReport report;
    compile(write_quad_gltf(dir, {{"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}}}}}}), dir, report);
    kiln::format::KilnFile file;
    ASSERT_TRUE(kiln::format::KilnFile::open((dir / "out.kiln").string(), file).ok());
    EXPECT_EQ(file.find(SectionKind::TriangleUvSet1), nullptr); // TEXCOORD_1 present but unused
    EXPECT_EQ(file.section<kiln::format::Material>(SectionKind::Materials)[0].uv_sets, 0u);
}

TEST(GltfTexcoord1, MissingAttributeWarnsAndReadsZero) {
    const fs::path dir = kiln::test::temp_dir("texcoord1-missing");
    kiln::compiler::CompileReport report;
    compile(write_quad_gltf(dir, kBaseColorOnSet1, false), dir, report);
    EXPECT_TRUE(has_warning(report, "reads TEXCOORD_1 but the primitive has none"));
    kiln::format::KilnFile file;
    ASSERT_TRUE(kiln::format::KilnFile::open((dir / "out.kiln").string(), file).ok());
    const auto uv1 = file.section<kiln::format::TriangleUvSet1>(SectionKind::TriangleUvSet1);
    ASSERT_EQ(uv1.size(), 2u);
    for (const auto& row : uv1)
        for (const float* c : {row.uv0, row.uv1, row.uv2}) {
            EXPECT_EQ(c[0], 0.0f);
            EXPECT_EQ(c[1], 0.0f);
        }
}

TEST(GltfTexcoord1, NormalMapOnTheSecondSetGetsTangentsFromIt) {
    // TEXCOORD_0 runs u along +x; TEXCOORD_1 = (y, x) runs u along +y: the generated tangent
    // (dp/du) follows the set the normal texture reads.
    const float rotated[8] = {0.0f, 0.0f, 0.0f, 1.0f, 1.0f, 1.0f, 1.0f, 0.0f};
    for (int set : {0, 1}) {
        const fs::path dir = kiln::test::temp_dir("texcoord1-tangent" + std::to_string(set));
        kiln::compiler::CompileReport report;
        compile(write_quad_gltf(dir, {{"normalTexture", {{"index", 0}, {"texCoord", set}}}}, true, rotated), dir,
                report);
        kiln::format::KilnFile file;
        ASSERT_TRUE(kiln::format::KilnFile::open((dir / "out.kiln").string(), file).ok());
        const auto tangents = file.section<kiln::format::TriangleTangents>(SectionKind::TriangleTangents);
        ASSERT_EQ(tangents.size(), 2u);
        for (const auto& t : tangents)
            for (const float* c : {t.t0, t.t1, t.t2}) {
                EXPECT_NEAR(c[0], set == 0 ? 1.0f : 0.0f, 1e-5f) << "set " << set;
                EXPECT_NEAR(c[1], set == 0 ? 0.0f : 1.0f, 1e-5f) << "set " << set;
            }
    }
}

TEST(GltfPbrIor, KhrMaterialsIorIsKeptOnPbrMaterials) {
    const fs::path dir = kiln::test::temp_dir("pbr-ior");
    kiln::compiler::CompileReport report;
    compile(write_quad_gltf(dir, {{"pbrMetallicRoughness", {{"metallicFactor", 0.0}}},
                                  {"extensions", {{"KHR_materials_ior", {{"ior", 2.0}}}}}}),
            dir, report);
    kiln::format::KilnFile file;
    ASSERT_TRUE(kiln::format::KilnFile::open((dir / "out.kiln").string(), file).ok());
    const kiln::format::Material& m = file.section<kiln::format::Material>(SectionKind::Materials)[0];
    EXPECT_EQ(m.type, static_cast<uint32_t>(kiln::format::MaterialType::Pbr));
    EXPECT_EQ(m.ior, 2.0f);
}

TEST(GltfTransmission, RoughTransmissionIsARoughDielectric) {
    // KHR_materials_transmission on a non-metal with roughness 0.4: a Dielectric that keeps its
    // roughness and ior, so the runtime shades it as rough glass (not a delta lobe), no warning.
    const fs::path dir = kiln::test::temp_dir("rough-transmission");
    kiln::compiler::CompileReport report;
    compile(write_quad_gltf(dir, {{"pbrMetallicRoughness", {{"metallicFactor", 0.0}, {"roughnessFactor", 0.4}}},
                                  {"extensions",
                                   {{"KHR_materials_transmission", {{"transmissionFactor", 1.0}}},
                                    {"KHR_materials_ior", {{"ior", 1.33}}}}}}),
            dir, report);
    EXPECT_FALSE(has_warning(report, "transmission"));
    kiln::format::KilnFile file;
    ASSERT_TRUE(kiln::format::KilnFile::open((dir / "out.kiln").string(), file).ok());
    const kiln::format::Material& m = file.section<kiln::format::Material>(SectionKind::Materials)[0];
    EXPECT_EQ(m.type, static_cast<uint32_t>(kiln::format::MaterialType::Dielectric));
    EXPECT_FLOAT_EQ(m.roughness, 0.4f);
    EXPECT_FLOAT_EQ(m.ior, 1.33f);
    EXPECT_FALSE(kiln::material_is_delta(m));
}

} // namespace
