// Tests of the mesh front ends (compiler/mesh_import.h): glTF, OBJ, PLY.

#include "compiler/mesh_import.h"
#include "compiler/scene_json.h"
#include "tests/test_support.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstring>
#include <fstream>
#include <functional>
#include <string>

namespace {

using kiln::compiler::import_mesh;
using kiln::compiler::SceneIR;
namespace fs = std::filesystem;
using kiln::format::kNone;

const glm::mat4 kIdentity(1.0f);

kiln::Status import(const fs::path& p, SceneIR& ir, uint32_t material = kNone, const glm::mat4& m = kIdentity) {
    return import_mesh(p.string(), m, material, "", ir);
}

uint64_t dropped(const SceneIR& ir) {
    uint64_t d = 0;
    for (const auto& o : ir.objects) d += o.dropped_triangles;
    return d;
}

/// Triangles of a glTF counted straight from its JSON, independently of the importer: every mesh
/// instance of the default scene's node tree, per primitive count/3 (TRIANGLES) or count-2 (strip, fan).
uint64_t gltf_triangles_from_json(const fs::path& p) {
    std::ifstream f(p);
    const nlohmann::json j = nlohmann::json::parse(f);
    const auto& acc = j["accessors"];
    uint64_t total = 0;
    std::function<void(int)> visit = [&](int n) {
        const auto& node = j["nodes"][n];
        if (node.contains("mesh"))
            for (const auto& prim : j["meshes"][node["mesh"].get<int>()]["primitives"]) {
                const int mode = prim.value("mode", 4);
                const uint64_t count = prim.contains("indices")
                                           ? acc[prim["indices"].get<int>()]["count"].get<uint64_t>()
                                           : acc[prim["attributes"]["POSITION"].get<int>()]["count"].get<uint64_t>();
                if (mode == 4) total += count / 3;
                if ((mode == 5 || mode == 6) && count >= 3) total += count - 2;
            }
        if (node.contains("children"))
            for (const auto& c : node["children"]) visit(c.get<int>());
    };
    for (const auto& n : j["scenes"][j.value("scene", 0)]["nodes"]) visit(n.get<int>());
    return total;
}

void expect_unit_normals(const SceneIR& ir) {
    for (const auto& a : ir.triangle_attributes)
        for (const float* n : {a.n0, a.n1, a.n2}) {
            const float len = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
            ASSERT_NEAR(len, 1.0f, 1e-4f);
        }
}

struct GltfCase {
    const char* path;
    uint64_t triangles; ///< README table (validator count; instancing not multiplied)
    size_t objects;
};

class GltfModels : public ::testing::TestWithParam<GltfCase> {};

TEST_P(GltfModels, TriangleCountsMatch) {
    KILN_REQUIRE_ASSETS(assets);
    const GltfCase& c = GetParam();
    const fs::path p = assets / "gltf" / c.path;
    SceneIR ir;
    const kiln::Status s = import(p, ir);
    ASSERT_TRUE(s.ok()) << s.message();
    EXPECT_EQ(ir.triangle_positions.size() + dropped(ir), c.triangles);
    EXPECT_EQ(ir.triangle_attributes.size(), ir.triangle_positions.size());
    EXPECT_EQ(ir.objects.size(), c.objects);
    EXPECT_FALSE(ir.materials.empty());
    for (const auto& a : ir.triangle_attributes) ASSERT_LT(a.material, ir.materials.size());
    for (const auto& o : ir.objects) EXPECT_EQ(o.kind, kiln::format::ObjectKind::Mesh);
    expect_unit_normals(ir);
    if (p.extension() == ".gltf" && p.parent_path().filename() != "glTF-Embedded") {
        EXPECT_EQ(ir.triangle_positions.size() + dropped(ir), gltf_triangles_from_json(p));
    }
}

INSTANTIATE_TEST_SUITE_P(MeshImport, GltfModels,
                         ::testing::Values(GltfCase{"Box/Box.gltf", 12, 1},
                                           GltfCase{"Box/glTF-Binary/Box.glb", 12, 1},
                                           GltfCase{"Box/glTF-Embedded/Box.gltf", 12, 1},
                                           GltfCase{"Triangle/Triangle.gltf", 1, 1},
                                           GltfCase{"TriangleWithoutIndices/TriangleWithoutIndices.gltf", 1, 1},
                                           GltfCase{"SimpleMeshes/SimpleMeshes.gltf", 2, 2}, // one mesh, two nodes
                                           GltfCase{"SimpleSparseAccessor/SimpleSparseAccessor.gltf", 12, 1},
                                           GltfCase{"Duck/Duck.gltf", 4212, 1},
                                           GltfCase{"Duck/glTF-Quantized/Duck.gltf", 4212, 1},
                                           GltfCase{"CesiumMan/CesiumMan.gltf", 4672, 1}),
                         [](const auto& test_param) { return kiln::test::param_name(test_param.param.path); });

TEST(MeshImport, MeshPrimitiveModesSkipsPointsAndLines) {
    KILN_REQUIRE_ASSETS(assets);
    const fs::path p = assets / "gltf/MeshPrimitiveModes/MeshPrimitiveModes.gltf";
    SceneIR ir;
    ASSERT_TRUE(import(p, ir).ok());
    EXPECT_EQ(ir.triangle_positions.size() + dropped(ir), gltf_triangles_from_json(p));
    EXPECT_EQ(ir.triangle_positions.size() + dropped(ir), 16u);
    bool warned = false;
    for (const auto& w : ir.warnings) warned |= w.find("point/line") != std::string::npos;
    EXPECT_TRUE(warned);
}

TEST(MeshImport, OrientationTestNodeTransforms) {
    KILN_REQUIRE_ASSETS(assets);
    const fs::path p = assets / "gltf/OrientationTest/OrientationTest.gltf";
    SceneIR ir;
    ASSERT_TRUE(import(p, ir).ok());
    EXPECT_EQ(ir.triangle_positions.size() + dropped(ir), gltf_triangles_from_json(p));
    EXPECT_EQ(ir.objects.size(), 13u);
}

TEST(MeshImport, SparseAccessorSubstitutesPositions) {
    KILN_REQUIRE_ASSETS(assets);
    SceneIR ir;
    ASSERT_TRUE(import(assets / "gltf/SimpleSparseAccessor/SimpleSparseAccessor.gltf", ir).ok());
    float max_y = -1e30f;
    for (const auto& t : ir.triangle_positions) max_y = std::max({max_y, t.p0[1], t.p1[1], t.p2[1]});
    EXPECT_FLOAT_EQ(max_y, 4.0f); // the accessor's max, reached only through the sparse values
}

TEST(MeshImport, QuantizedDuckMatchesFloatDuck) {
    KILN_REQUIRE_ASSETS(assets);
    SceneIR a, b;
    ASSERT_TRUE(import(assets / "gltf/Duck/Duck.gltf", a).ok());
    ASSERT_TRUE(import(assets / "gltf/Duck/glTF-Quantized/Duck.gltf", b).ok());
    ASSERT_EQ(a.triangle_positions.size(), b.triangle_positions.size());
    auto bounds = [](const SceneIR& ir, int axis, bool hi) {
        float v = hi ? -1e30f : 1e30f;
        for (const auto& t : ir.triangle_positions)
            for (const float* p : {t.p0, t.p1, t.p2}) v = hi ? std::max(v, p[axis]) : std::min(v, p[axis]);
        return v;
    };
    for (int axis = 0; axis < 3; ++axis) {
        const float extent = bounds(a, axis, true) - bounds(a, axis, false);
        EXPECT_NEAR(bounds(b, axis, true), bounds(a, axis, true), 1e-3f * extent);
        EXPECT_NEAR(bounds(b, axis, false), bounds(a, axis, false), 1e-3f * extent);
    }
}

TEST(MeshImport, DracoRequiredExtensionIsAnError) {
    KILN_REQUIRE_ASSETS(assets);
    SceneIR ir;
    const kiln::Status s = import(assets / "gltf/Duck/glTF-Draco/Duck.gltf", ir);
    ASSERT_FALSE(s.ok());
    EXPECT_NE(s.message().find("KHR_draco_mesh_compression"), std::string::npos) << s.message();
    EXPECT_NE(s.message().find("Duck.gltf"), std::string::npos) << s.message();
}

TEST(MeshImport, GltfMaterialsAndOverride) {
    KILN_REQUIRE_ASSETS(assets);
    SceneIR ir;
    ASSERT_TRUE(import(assets / "gltf/Box/Box.gltf", ir).ok());
    ASSERT_EQ(ir.materials.size(), 1u);
    const auto& m = ir.materials[0].material;
    EXPECT_EQ(m.type, static_cast<uint32_t>(kiln::format::MaterialType::Pbr));
    EXPECT_NEAR(m.base_color[0], 0.8f, 1e-6f); // Box.gltf baseColorFactor [0.8, 0, 0, 1]
    EXPECT_NEAR(m.base_color[1], 0.0f, 1e-6f);

    SceneIR ov;
    ov.materials.push_back({"mine", {}});
    ASSERT_TRUE(import(assets / "gltf/Box/Box.gltf", ov, 0).ok());
    EXPECT_EQ(ov.materials.size(), 1u);
    for (const auto& a : ov.triangle_attributes) EXPECT_EQ(a.material, 0u);

    SceneIR tri; // no material in the file: the glTF default (white, metallic 1, roughness 1)
    ASSERT_TRUE(import(assets / "gltf/Triangle/Triangle.gltf", tri).ok());
    ASSERT_EQ(tri.materials.size(), 1u);
    EXPECT_FLOAT_EQ(tri.materials[0].material.metallic, 1.0f);
    EXPECT_FLOAT_EQ(tri.materials[0].material.roughness, 1.0f);
    EXPECT_FLOAT_EQ(tri.materials[0].material.base_color[0], 1.0f);
}

TEST(MeshImport, EmissiveStrengthScalesEmission) {
    KILN_REQUIRE_ASSETS(assets);
    SceneIR ir;
    ASSERT_TRUE(import(assets / "gltf/EmissiveStrengthTest/EmissiveStrengthTest.gltf", ir).ok());
    float max_emission = 0.0f;
    for (const auto& m : ir.materials) max_emission = std::max(max_emission, m.material.emission[0]);
    EXPECT_GT(max_emission, 1.0f); // emissiveFactor <= 1, so only the strength can push it past 1
}

TEST(MeshImport, MetalRoughSpheresNoTexturesImports) {
    KILN_REQUIRE_ASSETS(assets);
    SceneIR ir;
    ASSERT_TRUE(import(assets / "gltf/MetalRoughSpheresNoTextures/MetalRoughSpheresNoTextures.gltf", ir).ok());
    EXPECT_EQ(ir.triangle_positions.size() + dropped(ir), 1040409u);
}

/// Writes a glTF with one triangle (float positions, byte-strided interleaved with normals) used by
/// two nodes: one translated and rotated (TRS), one mirrored through a matrix with negative determinant.
fs::path write_synthetic_gltf(const fs::path& dir) {
    struct V { float p[3]; float n[3]; float pad; };
    const V verts[3] = {{{0, 0, 0}, {0, 0, 1}, 0}, {{1, 0, 0}, {0, 0, 1}, 0}, {{0, 1, 0}, {0, 0, 1}, 0}};
    std::ofstream(dir / "tri.bin", std::ios::binary).write(reinterpret_cast<const char*>(verts), sizeof(verts));
    const nlohmann::json j = {
        {"asset", {{"version", "2.0"}}},
        {"scene", 0},
        {"scenes", {{{"nodes", {0, 1}}}}},
        {"nodes",
         {{{"name", "trs"}, {"mesh", 0}, {"translation", {1, 2, 3}}, {"rotation", {0, 0, 0.70710678, 0.70710678}},
           {"scale", {2, 2, 2}}},
          {{"name", "mirror"}, {"mesh", 0}, {"matrix", {-1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1}}}}},
        {"meshes", {{{"primitives", {{{"attributes", {{"POSITION", 0}, {"NORMAL", 1}}}}}}}}},
        {"buffers", {{{"uri", "tri.bin"}, {"byteLength", sizeof(verts)}}}},
        {"bufferViews", {{{"buffer", 0}, {"byteOffset", 0}, {"byteLength", sizeof(verts)}, {"byteStride", sizeof(V)}}}},
        {"accessors",
         {{{"bufferView", 0}, {"byteOffset", 0}, {"componentType", 5126}, {"count", 3}, {"type", "VEC3"},
           {"min", {0, 0, 0}}, {"max", {1, 1, 0}}},
          {{"bufferView", 0}, {"byteOffset", 12}, {"componentType", 5126}, {"count", 3}, {"type", "VEC3"}}}}};
    const fs::path p = dir / "tri.gltf";
    std::ofstream(p) << j.dump(2);
    return p;
}

TEST(MeshImport, GltfNodeTransformsAndMirrorFlipsWinding) {
    const fs::path p = write_synthetic_gltf(kiln::test::temp_dir("gltf-synthetic"));
    SceneIR ir;
    const kiln::Status s = import(p, ir);
    ASSERT_TRUE(s.ok()) << s.message();
    ASSERT_EQ(ir.triangle_positions.size(), 2u);
    ASSERT_EQ(ir.objects.size(), 2u);
    EXPECT_EQ(ir.objects[0].name, "tri.gltf#trs");
    // Node 0: T(1,2,3) * Rz(90) * S(2): local (1,0,0) -> (2,0,0) -> (0,2,0) -> (1,4,3).
    const auto& t0 = ir.triangle_positions[0];
    EXPECT_NEAR(t0.p1[0], 1.0f, 1e-5f);
    EXPECT_NEAR(t0.p1[1], 4.0f, 1e-5f);
    EXPECT_NEAR(t0.p1[2], 3.0f, 1e-5f);
    // Both triangles: the winding's geometric normal agrees with the transformed shading normal.
    for (size_t i = 0; i < 2; ++i) {
        const auto& t = ir.triangle_positions[i];
        const glm::vec3 a(t.p0[0], t.p0[1], t.p0[2]), b(t.p1[0], t.p1[1], t.p1[2]), c(t.p2[0], t.p2[1], t.p2[2]);
        const glm::vec3 g = glm::cross(b - a, c - a);
        const auto& n = ir.triangle_attributes[i].n0;
        EXPECT_GT(glm::dot(g, glm::vec3(n[0], n[1], n[2])), 0.0f) << "triangle " << i;
        EXPECT_NEAR(n[2], 1.0f, 1e-6f);
    }
    // The mirrored triangle has x <= 0.
    for (const float* q : {ir.triangle_positions[1].p0, ir.triangle_positions[1].p1, ir.triangle_positions[1].p2})
        EXPECT_LE(q[0], 0.0f);
}

TEST(MeshImport, MissingUnreferencedImageIsOnlyAWarning) {
    // No material uses the image, so nothing is decoded; a referenced missing image is an error
    // (tests/compiler/test_textures.cpp).
    const fs::path dir = kiln::test::temp_dir("gltf-missing-image");
    const fs::path p = write_synthetic_gltf(dir);
    nlohmann::json j = nlohmann::json::parse(std::ifstream(p));
    j["images"] = {{{"uri", "nowhere.png"}}};
    std::ofstream(p) << j.dump();
    SceneIR ir;
    const kiln::Status s = import(p, ir);
    ASSERT_TRUE(s.ok()) << s.message();
    bool warned = false;
    for (const auto& w : ir.warnings) warned |= w.find("image") != std::string::npos;
    EXPECT_TRUE(warned);
}

TEST(MeshImport, MissingReferencedImageIsAnError) {
    const fs::path dir = kiln::test::temp_dir("gltf-missing-used-image");
    const fs::path p = write_synthetic_gltf(dir);
    nlohmann::json j = nlohmann::json::parse(std::ifstream(p));
    j["images"] = {{{"uri", "nowhere.png"}}};
    j["textures"] = {{{"source", 0}}};
    j["materials"] = {{{"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}}}}}}};
    j["meshes"][0]["primitives"][0]["material"] = 0;
    std::ofstream(p) << j.dump();
    SceneIR ir;
    const kiln::Status s = import(p, ir);
    ASSERT_FALSE(s.ok());
    EXPECT_NE(s.message().find("tri.gltf: /images/0"), std::string::npos) << s.message();
    EXPECT_NE(s.message().find("nowhere.png"), std::string::npos) << s.message();
}

TEST(MeshImport, ObjArmadillo) {
    KILN_REQUIRE_ASSETS(assets);
    SceneIR ir;
    ASSERT_TRUE(import(assets / "meshes/armadillo/armadillo.obj", ir).ok());
    EXPECT_EQ(ir.triangle_positions.size() + dropped(ir), 86482u);
    ASSERT_EQ(ir.objects.size(), 1u);
    ASSERT_EQ(ir.materials.size(), 1u); // the default diffuse material
    EXPECT_EQ(ir.materials[0].name, "kiln/default_diffuse");
    expect_unit_normals(ir);
}

TEST(MeshImport, ObjCornellBoxWithoutMtlWarns) {
    KILN_REQUIRE_ASSETS(assets);
    SceneIR ir;
    ASSERT_TRUE(import(assets / "meshes/cornellbox/CornellBox-Original-Merged.obj", ir).ok());
    EXPECT_EQ(ir.triangle_positions.size() + dropped(ir), 32u);
    EXPECT_FALSE(ir.warnings.empty()); // the .mtl is not in the source repository
}

TEST(MeshImport, ObjMtlDiffuseAndEmission) {
    const fs::path dir = kiln::test::temp_dir("obj-mtl");
    std::ofstream(dir / "m.mtl") << "newmtl red\nKd 0.8 0.1 0.1\nnewmtl lamp\nKd 0.5 0.5 0.5\nKe 10 9 8\n";
    std::ofstream(dir / "m.obj") << "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\n"
                                    "usemtl red\nf 1/1 2/2 3/3 4/1\nusemtl lamp\nf 1 3 2\n";
    SceneIR ir;
    ASSERT_TRUE(import(dir / "m.obj", ir).ok());
    ASSERT_EQ(ir.triangle_positions.size(), 3u); // the quad is triangulated
    ASSERT_EQ(ir.materials.size(), 2u);
    EXPECT_EQ(ir.materials[0].material.type, static_cast<uint32_t>(kiln::format::MaterialType::Diffuse));
    EXPECT_FLOAT_EQ(ir.materials[0].material.base_color[0], 0.8f);
    EXPECT_FLOAT_EQ(ir.materials[1].material.emission[0], 10.0f);
    EXPECT_EQ(ir.triangle_attributes[0].material, 0u);
    EXPECT_EQ(ir.triangle_attributes[2].material, 1u);
    EXPECT_FLOAT_EQ(ir.triangle_attributes[0].uv0[1], 1.0f); // v flipped to the glTF convention
}

TEST(MeshImport, PlyBunnies) {
    KILN_REQUIRE_ASSETS(assets);
    SceneIR small, full;
    ASSERT_TRUE(import(assets / "meshes/stanford-bunny/bun_zipper_res4.ply", small).ok());
    EXPECT_EQ(small.triangle_positions.size() + dropped(small), 948u);
    expect_unit_normals(small);
    ASSERT_TRUE(import(assets / "meshes/stanford-bunny/bun_zipper.ply", full).ok());
    EXPECT_EQ(full.triangle_positions.size() + dropped(full), 69451u);
}

/// Triangles of a binary little-endian PLY's tristrips counted directly: per strip (split at -1)
/// length - 2, minus the triangles with a repeated vertex index (strip stitching).
uint64_t igea_strip_triangles(const fs::path& p) {
    std::ifstream f(p, std::ios::binary);
    std::string data((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
    const size_t body = data.find("end_header\n") + 11;
    const uint64_t vertices = 134345; // header: element vertex 134345, 3 floats each
    size_t pos = body + vertices * 12;
    int32_t n = 0;
    std::memcpy(&n, data.data() + pos, 4);
    pos += 4;
    std::vector<int32_t> idx(static_cast<size_t>(n));
    std::memcpy(idx.data(), data.data() + pos, idx.size() * 4);
    uint64_t total = 0;
    size_t start = 0;
    for (size_t i = 0; i <= idx.size(); ++i) {
        if (i < idx.size() && idx[i] != -1) continue;
        const size_t len = i - start;
        if (len >= 3) {
            total += len - 2;
            for (size_t k = start + 2; k < i; ++k)
                if (idx[k] == idx[k - 1] || idx[k] == idx[k - 2] || idx[k - 1] == idx[k - 2]) --total;
        }
        start = i + 1;
    }
    return total;
}

TEST(MeshImport, PlyIgeaTristrips) {
    KILN_REQUIRE_ASSETS(assets);
    const fs::path p = assets / "meshes/igea/igea.ply";
    SceneIR ir;
    const kiln::Status s = import(p, ir);
    ASSERT_TRUE(s.ok()) << s.message();
    EXPECT_EQ(ir.triangle_positions.size() + dropped(ir), igea_strip_triangles(p));
    EXPECT_GT(ir.triangle_positions.size(), 260000u);
}

void write_file(const fs::path& p, const std::string& s) { std::ofstream(p, std::ios::binary) << s; }

TEST(MeshImport, PlyAsciiQuadsNormalsUvsAndDegenerates) {
    const fs::path dir = kiln::test::temp_dir("ply-ascii");
    write_file(dir / "q.ply", "ply\nformat ascii 1.0\nelement vertex 5\nproperty float x\nproperty float y\n"
                              "property float z\nproperty float nx\nproperty float ny\nproperty float nz\n"
                              "property float s\nproperty float t\nproperty uchar red\nelement face 2\n"
                              "property uchar flags\nproperty list uchar int vertex_indices\nend_header\n"
                              "0 0 0 0 0 2 0 0 255\n1 0 0 0 0 2 1 0 255\n1 1 0 0 0 2 1 1 255\n0 1 0 0 0 2 0 1 255\n"
                              "2 2 0 0 0 2 0 0 255\n7 4 0 1 2 3\n9 3 0 2 4\n");
    SceneIR ir;
    const kiln::Status s = import(dir / "q.ply", ir);
    ASSERT_TRUE(s.ok()) << s.message();
    EXPECT_EQ(ir.triangle_positions.size(), 2u); // quad fan-triangulated; (0, 2, 4) collinear: dropped
    EXPECT_EQ(dropped(ir), 1u);
    EXPECT_NEAR(ir.triangle_attributes[0].n0[2], 1.0f, 1e-6f); // given normal, renormalised
    EXPECT_FLOAT_EQ(ir.triangle_attributes[0].uv1[0], 1.0f);
    EXPECT_FLOAT_EQ(ir.triangle_attributes[0].uv1[1], 1.0f); // t = 0 -> v = 1
}

TEST(MeshImport, NonFiniteUvsBecomeZeroSoTheFileStaysValid) {
    const fs::path dir = kiln::test::temp_dir("ply-nan-uv");
    write_file(dir / "t.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                              "property float z\nproperty float s\nproperty float t\nelement face 1\n"
                              "property list uchar int vertex_indices\nend_header\n"
                              "0 0 0 nan 0.25\n1 0 0 0.5 inf\n0 1 0 0.75 0.5\n3 0 1 2\n");
    SceneIR ir;
    const kiln::Status s = import(dir / "t.ply", ir);
    ASSERT_TRUE(s.ok()) << s.message();
    ASSERT_EQ(ir.triangle_attributes.size(), 1u);
    const auto& a = ir.triangle_attributes[0];
    const float* uvs[3] = {a.uv0, a.uv1, a.uv2};
    for (const float* uv : uvs) EXPECT_TRUE(std::isfinite(uv[0]) && std::isfinite(uv[1]));
    EXPECT_EQ(a.uv0[0], 0.0f);        // nan
    EXPECT_FLOAT_EQ(a.uv0[1], 0.75f); // v = 1 - t
    EXPECT_FLOAT_EQ(a.uv1[0], 0.5f);
    EXPECT_EQ(a.uv1[1], 0.0f); // 1 - inf
    EXPECT_FLOAT_EQ(a.uv2[0], 0.75f);
}

TEST(MeshImport, PlyCountsLargerThanTheFileAreRefusedBeforeAllocating) {
    // Fuzz finding 10: a header declaring 4.5 billion vertices made the importer allocate 54 GB.
    const fs::path dir = kiln::test::temp_dir("ply-huge");
    const std::string header_a = "ply\nformat ascii 1.0\nelement vertex 4530000000\nproperty float x\n"
                                 "property float y\nproperty float z\nelement face 1\n"
                                 "property list uchar int vertex_indices\nend_header\n0 0 0\n";
    write_file(dir / "a.ply", header_a);
    const std::string header_b = "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
                                 "property float y\nproperty float z\nelement face 1\n"
                                 "property list uchar int vertex_indices\nend_header\n" + std::string(35, '\0');
    write_file(dir / "b.ply", header_b); // 36 bytes of vertices needed, 35 there
    for (const char* name : {"a.ply", "b.ply"}) {
        SceneIR ir;
        const kiln::Status s = import(dir / name, ir);
        ASSERT_FALSE(s.ok()) << name;
        EXPECT_NE(s.message().find(name), std::string::npos) << s.message();
        EXPECT_NE(s.message().find("element 'vertex' declares"), std::string::npos) << s.message();
    }
}

TEST(MeshImport, PlyBinaryBigEndianDoubles) {
    const fs::path dir = kiln::test::temp_dir("ply-be");
    std::string s = "ply\nformat binary_big_endian 1.0\nelement vertex 3\nproperty double x\nproperty double y\n"
                    "property double z\nelement face 1\nproperty list uchar ushort vertex_indices\nend_header\n";
    auto put_be = [&s](const void* v, size_t n) {
        const char* b = static_cast<const char*>(v);
        for (size_t i = 0; i < n; ++i) s += b[n - 1 - i];
    };
    const double xyz[9] = {0, 0, 0, 2, 0, 0, 0, 3, 0};
    for (double d : xyz) put_be(&d, 8);
    s += static_cast<char>(3);
    for (uint16_t i : {uint16_t{0}, uint16_t{1}, uint16_t{2}}) put_be(&i, 2);
    write_file(dir / "be.ply", s);
    SceneIR ir;
    const kiln::Status st = import(dir / "be.ply", ir);
    ASSERT_TRUE(st.ok()) << st.message();
    ASSERT_EQ(ir.triangle_positions.size(), 1u);
    EXPECT_FLOAT_EQ(ir.triangle_positions[0].p1[0], 2.0f);
    EXPECT_FLOAT_EQ(ir.triangle_positions[0].p2[1], 3.0f);
    EXPECT_NEAR(ir.triangle_attributes[0].n0[2], 1.0f, 1e-6f); // computed normal

    write_file(dir / "cut.ply", s.substr(0, s.size() - 3));
    SceneIR bad;
    const kiln::Status cut = import(dir / "cut.ply", bad);
    ASSERT_FALSE(cut.ok());
    EXPECT_NE(cut.message().find("cut.ply"), std::string::npos) << cut.message();
    EXPECT_NE(cut.message().find("byte offset"), std::string::npos) << cut.message();
    EXPECT_NE(cut.message().find("'face'"), std::string::npos) << cut.message();
}

TEST(MeshImport, PlyAsciiGarbageNamesLine) {
    const fs::path dir = kiln::test::temp_dir("ply-garbage");
    write_file(dir / "g.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                              "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
                              "0 0 0\n1 0 zero\n0 1 0\n3 0 1 2\n");
    SceneIR ir;
    const kiln::Status s = import(dir / "g.ply", ir);
    ASSERT_FALSE(s.ok());
    EXPECT_NE(s.message().find("g.ply:11:"), std::string::npos) << s.message();

    write_file(dir / "r.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                              "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
                              "0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n");
    SceneIR ir2;
    const kiln::Status r = import(dir / "r.ply", ir2);
    ASSERT_FALSE(r.ok());
    EXPECT_NE(r.message().find("out of range"), std::string::npos) << r.message();
}

TEST(MeshImport, UnknownExtensionIsAnError) {
    const fs::path dir = kiln::test::temp_dir("unknown-ext");
    write_file(dir / "x.stl", "solid x\n");
    SceneIR ir;
    const kiln::Status s = import(dir / "x.stl", ir);
    ASSERT_FALSE(s.ok());
    EXPECT_NE(s.message().find("x.stl"), std::string::npos);
}

} // namespace

namespace {

/// Extent of every imported vertex along each axis.
glm::vec3 extent(const SceneIR& ir) {
    glm::vec3 lo(1e30f), hi(-1e30f);
    for (const auto& t : ir.triangle_positions) {
        for (const float* p : {t.p0, t.p1, t.p2}) {
            lo = glm::min(lo, glm::vec3(p[0], p[1], p[2]));
            hi = glm::max(hi, glm::vec3(p[0], p[1], p[2]));
        }
    }
    return hi - lo;
}

} // namespace

// CesiumMan's mesh data is Z-up; its root node rotates it Y-up. The glTF rule applies the node; the
// seed's loader (course-dialect GLTF entries) did not, and its scenes' Rot values assume that.
TEST(MeshImport, GltfNodeHierarchyVersusSeedMeshesOnly) {
    KILN_REQUIRE_ASSETS(assets);
    const fs::path man = assets / "gltf/CesiumMan/CesiumMan.gltf";
    SceneIR with_nodes, meshes_only;
    ASSERT_TRUE(import_mesh(man.string(), kIdentity, kNone, "", with_nodes).ok());
    ASSERT_TRUE(import_mesh(man.string(), kIdentity, kNone, "", meshes_only,
                            kiln::compiler::GltfNodes::MeshesOnly).ok());
    ASSERT_EQ(with_nodes.triangle_positions.size(), meshes_only.triangle_positions.size());
    const glm::vec3 a = extent(with_nodes), b = extent(meshes_only);
    // Height is the largest extent: along Y with the nodes, along Z without (the same numbers).
    EXPECT_GT(a.y, a.x);
    EXPECT_GT(a.y, a.z);
    EXPECT_GT(b.z, b.x);
    EXPECT_GT(b.z, b.y);
    EXPECT_NEAR(a.y, b.z, 1e-4f);
}

TEST(SceneJsonGltf, SeedCornellPlacesCesiumManUpright) {
    KILN_REQUIRE_ASSETS(assets);
    SceneIR ir;
    const kiln::Status s = kiln::compiler::load_scene_json(
        (assets / "seed-scenes/scenes/cornell.json").string(), ir);
    ASSERT_TRUE(s.ok()) << s.message();
    // CesiumMan (4,672 triangles) is imported first: Rot [90, 180, 0] on the Z-up mesh, scale 4.
    ASSERT_GE(ir.triangle_positions.size(), 4672u);
    SceneIR man;
    man.triangle_positions.assign(ir.triangle_positions.begin(), ir.triangle_positions.begin() + 4672);
    const glm::vec3 e = extent(man);
    // Rx(90) * Ry(180) turns the Z-up mesh upright: its 1.5066 height, scaled by 4, along Y.
    EXPECT_GT(e.y, e.x);
    EXPECT_GT(e.y, e.z);
    EXPECT_NEAR(e.y, 4.0f * 1.50655f, 1e-3f) << "the seed's cornell.json shows CesiumMan standing in the box";
}
