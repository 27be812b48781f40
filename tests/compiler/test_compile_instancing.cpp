/// Instancing in the compiler (issue 16): which placements become Blas + Instances, what the
/// file then holds (instance leaves, absolute node and triangle ranges, lights per instance), and
/// that --instancing off gives the same world-space triangles. Small meshes written per test.

#include "compiler/bvh_builder.h"
#include "compiler/compile.h"
#include "compiler/instancing.h"
#include "compiler/scene_json.h"
#include "format/reader.h"
#include "tests/test_support.h"

#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/quaternion.hpp>
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

namespace kiln {
namespace {

namespace fs = std::filesystem;
using format::SectionKind;

/// A unit right-corner tetrahedron: object-space area 1.5 + sqrt(3)/2.
constexpr const char* kTetraPly = R"(ply
format ascii 1.0
element vertex 4
property float x
property float y
property float z
element face 4
property list uchar int vertex_indices
end_header
0 0 0
1 0 0
0 1 0
0 0 1
3 0 2 1
3 0 1 3
3 0 3 2
3 1 2 3
)";
const float kTetraArea = 1.5f + std::sqrt(3.0f) / 2.0f;

constexpr const char* kCamera =
    R"("Camera": {"RES": [32, 32], "FOVY": 30, "ITERATIONS": 1, "DEPTH": 2, "FILE": "t",
                  "EYE": [0, 0, 10], "LOOKAT": [0, 0, 0], "UP": [0, 1, 0]})";

constexpr const char* kMaterials =
    R"("Materials": {"white": {"TYPE": "Diffuse", "RGB": [0.8, 0.8, 0.8]},
                     "red": {"TYPE": "Diffuse", "RGB": [0.8, 0.1, 0.1]},
                     "lamp": {"TYPE": "Emitting", "RGB": [1, 1, 1], "EMITTANCE": 2}})";

void write_text(const fs::path& path, const std::string& text) {
    std::ofstream(path, std::ios::binary) << text;
}

/// A scene JSON with the test materials, a camera and `objects` (the Objects array's contents).
std::string scene_json(const std::string& objects) {
    return std::string("{") + kMaterials + ",\n" + kCamera + ",\n\"Objects\": [" + objects + "]}";
}

std::string mesh_object(const std::string& file, const std::string& material, const std::string& trans,
                        const std::string& extra = "") {
    return R"({"TYPE": "mesh", "FILE": ")" + file + R"(", "MATERIAL": ")" + material + R"(", "TRANS": )" + trans +
           extra + "}";
}

struct Compiled {
    compiler::CompileReport report;
    format::KilnFile file;
};

/// Compiles `json` (written as scene.json in `dir`) into out.file; fails the test on any error.
void compile(const fs::path& dir, const std::string& json, bool instancing, Compiled& out,
             const std::string& name = "scene") {
    write_text(dir / (name + ".json"), json);
    compiler::CompileOptions o;
    o.input = (dir / (name + ".json")).string();
    o.output = (dir / (name + (instancing ? ".kiln" : "_flat.kiln"))).string();
    o.instancing = instancing;
    o.threads = 2;
    const Status s = compiler::compile_scene(o, out.report);
    ASSERT_TRUE(s.ok()) << s.message();
    const Status r = format::KilnFile::open(o.output, out.file);
    ASSERT_TRUE(r.ok()) << r.message();
}

fs::path dir_with_tetra(const std::string& test) {
    const fs::path dir = test::temp_dir("instancing-" + test);
    write_text(dir / "tetra.ply", kTetraPly);
    return dir;
}

std::array<float, 3> apply(const float* m, const float* p) {
    std::array<float, 3> out{};
    for (int r = 0; r < 3; ++r) out[r] = m[4 * r] * p[0] + m[4 * r + 1] * p[1] + m[4 * r + 2] * p[2] + m[4 * r + 3];
    return out;
}

/// A triangle as its three corners rounded to 1e-4 and sorted (winding and corner order ignored).
using TriangleKey = std::array<std::array<long, 3>, 3>;
TriangleKey key(const std::array<std::array<float, 3>, 3>& corners) {
    TriangleKey k{};
    for (int c = 0; c < 3; ++c)
        for (int a = 0; a < 3; ++a) k[c][a] = std::lround(corners[c][a] * 1e4f);
    std::sort(k.begin(), k.end());
    return k;
}

/// Every triangle the file shows, in world space: its world triangles, then each instance's Blas
/// triangles transformed (SBVH copies are absent with the default builder).
std::vector<TriangleKey> world_triangles(const format::KilnFile& f) {
    const auto tris = f.section<format::TrianglePositions>(SectionKind::TrianglePositions);
    const auto blas = f.section<format::Blas>(SectionKind::Blas);
    const auto instances = f.section<format::Instance>(SectionKind::Instances);
    uint32_t world = static_cast<uint32_t>(tris.size());
    for (const format::Blas& b : blas) world = std::min(world, b.first_triangle);
    std::vector<TriangleKey> out;
    for (uint32_t t = 0; t < world; ++t)
        out.push_back(key({{{tris[t].p0[0], tris[t].p0[1], tris[t].p0[2]},
                            {tris[t].p1[0], tris[t].p1[1], tris[t].p1[2]},
                            {tris[t].p2[0], tris[t].p2[1], tris[t].p2[2]}}}));
    for (const format::Instance& inst : instances) {
        const format::Blas& b = blas[inst.blas];
        for (uint32_t t = b.first_triangle; t < b.first_triangle + b.triangle_count; ++t) {
            const float* m = inst.world_from_object;
            out.push_back(key({apply(m, tris[t].p0), apply(m, tris[t].p1), apply(m, tris[t].p2)}));
        }
    }
    std::sort(out.begin(), out.end());
    return out;
}

uint32_t instance_leaves(const format::KilnFile& f) {
    uint32_t leaves = 0;
    const auto nodes = f.section<format::BvhNode>(SectionKind::BvhNodes);
    const auto blas = f.section<format::Blas>(SectionKind::Blas);
    const uint32_t world_nodes = blas.empty() ? static_cast<uint32_t>(nodes.size()) : blas[0].node_root;
    for (uint32_t i = 0; i < world_nodes; ++i)
        if (i != 1 && (nodes[i].count & format::kLeafInstanceBit) != 0) leaves += nodes[i].count & format::kLeafCountMask;
    return leaves;
}

TEST(CompileInstancing, SameFileNamedThreeTimesIsOneBlasAndThreeInstances) {
    const fs::path dir = dir_with_tetra("same-file");
    Compiled c;
    compile(dir,
            scene_json(mesh_object("tetra.ply", "white", "[0, 0, 0]") + "," +
                       mesh_object("tetra.ply", "red", "[3, 0, 0]") + "," +
                       mesh_object("tetra.ply", "white", "[6, 0, 0]", R"(, "ROTAT": [0, 45, 0])")),
            true, c);
    const auto blas = c.file.section<format::Blas>(SectionKind::Blas);
    const auto instances = c.file.section<format::Instance>(SectionKind::Instances);
    ASSERT_EQ(blas.size(), 1u);
    ASSERT_EQ(instances.size(), 3u);
    EXPECT_EQ(blas[0].triangle_count, 4u);
    EXPECT_EQ(blas[0].node_root % 2, 0u);
    EXPECT_EQ(instance_leaves(c.file), 3u); // every instance in one world-tree leaf
    EXPECT_EQ(c.report.instances, 3u);
    EXPECT_EQ(c.report.unique_meshes, 1u);
    EXPECT_EQ(c.report.stored_triangles, 4u);
    EXPECT_EQ(c.report.effective_triangles, 12u);
    // The Blas triangles carry the first placement's material; the red one overrides it.
    uint32_t overrides = 0;
    for (const format::Instance& inst : instances) {
        EXPECT_EQ(inst.blas, 0u);
        if (inst.material != format::kNone) {
            ++overrides;
            EXPECT_EQ(inst.material, 1u); // "red"
        }
    }
    EXPECT_EQ(overrides, 1u);
}

TEST(CompileInstancing, TwoFilesOfIdenticalContentShareOneBlas) {
    const fs::path dir = dir_with_tetra("same-content");
    write_text(dir / "copy.ply", kTetraPly);
    Compiled c;
    compile(dir, scene_json(mesh_object("tetra.ply", "white", "[0, 0, 0]") + "," + mesh_object("copy.ply", "white", "[3, 0, 0]")),
            true, c);
    EXPECT_EQ(c.file.section<format::Blas>(SectionKind::Blas).size(), 1u);
    EXPECT_EQ(c.file.section<format::Instance>(SectionKind::Instances).size(), 2u);
    EXPECT_EQ(c.report.stored_triangles, 4u);
}

TEST(CompileInstancing, MeshPlacedOnceStaysSingleLevel) {
    const fs::path dir = dir_with_tetra("once");
    Compiled c;
    compile(dir, scene_json(mesh_object("tetra.ply", "white", "[0, 0, 0]") +
                            R"(, {"TYPE": "sphere", "MATERIAL": "white", "TRANS": [3, 0, 0]})"),
            true, c);
    EXPECT_EQ(c.file.find(SectionKind::Instances), nullptr);
    EXPECT_EQ(c.file.find(SectionKind::Blas), nullptr);
    EXPECT_EQ(c.report.stored_triangles, 4u);
    EXPECT_EQ(c.report.effective_triangles, 4u);
}

TEST(CompileInstancing, OffFlattensToTheSameWorldTriangles) {
    const fs::path dir = dir_with_tetra("off");
    const std::string json = scene_json(
        mesh_object("tetra.ply", "white", "[0, 0, 0]", R"(, "SCALE": [2, 1, 0.5])") + "," +
        mesh_object("tetra.ply", "red", "[3, 1, 0]", R"(, "ROTAT": [10, 20, 30])") + "," +
        mesh_object("tetra.ply", "white", "[-3, 0, 0]", R"(, "SCALE": [-1, 1, 1])") +
        R"(, {"TYPE": "rect", "MATERIAL": "white", "TRANS": [0, -2, 0], "SCALE": [10, 10, 1]})");
    Compiled on, off;
    compile(dir, json, true, on);
    compile(dir, json, false, off);
    EXPECT_EQ(on.file.section<format::Instance>(SectionKind::Instances).size(), 3u);
    EXPECT_EQ(off.file.find(SectionKind::Instances), nullptr);
    EXPECT_EQ(off.file.find(SectionKind::Blas), nullptr);
    EXPECT_EQ(off.report.stored_triangles, 14u);
    EXPECT_EQ(on.report.effective_triangles, off.report.effective_triangles);
    EXPECT_EQ(world_triangles(on.file), world_triangles(off.file));
}

TEST(CompileInstancing, MirroredPlacementIsFlagged) {
    const fs::path dir = dir_with_tetra("mirrored");
    Compiled c;
    compile(dir, scene_json(mesh_object("tetra.ply", "white", "[0, 0, 0]") + "," +
                            mesh_object("tetra.ply", "white", "[3, 0, 0]", R"(, "SCALE": [1, -1, 1])")),
            true, c);
    const auto instances = c.file.section<format::Instance>(SectionKind::Instances);
    ASSERT_EQ(instances.size(), 2u);
    uint32_t mirrored = 0;
    for (const format::Instance& inst : instances) {
        const bool flagged = (inst.flags & format::kInstanceMirrored) != 0;
        EXPECT_EQ(flagged, inst.world_from_object[5] < 0.0f); // the one with SCALE y = -1
        mirrored += flagged ? 1u : 0u;
    }
    EXPECT_EQ(mirrored, 1u);
}

TEST(CompileInstancing, InstancesExtensionComposesWithTheObjectTransform) {
    const fs::path dir = dir_with_tetra("extension");
    Compiled c;
    compile(dir,
            scene_json(mesh_object("tetra.ply", "white", "[10, 0, 0]",
                                   R"(, "SCALE": [2, 2, 2], "INSTANCES": [{"TRANS": [1, 0, 0]},
                                      {"TRANS": [0, 1, 0], "MATERIAL": "red"}, {"ROTAT": [0, 90, 0]}])") +
                       R"(, {"TYPE": "sphere", "MATERIAL": "white", "TRANS": [0, 5, 0],
                            "INSTANCES": [{"TRANS": [1, 0, 0]}, {"TRANS": [-1, 0, 0]}]})"),
            true, c);
    const auto instances = c.file.section<format::Instance>(SectionKind::Instances);
    ASSERT_EQ(instances.size(), 3u);
    EXPECT_EQ(c.file.section<format::AnalyticPrimitive>(SectionKind::AnalyticPrimitives).size(), 2u);
    // world = object M * entry M: the entry's translation is scaled by the object's SCALE 2.
    std::vector<std::array<float, 3>> origins;
    for (const format::Instance& inst : instances)
        origins.push_back({inst.world_from_object[3], inst.world_from_object[7], inst.world_from_object[11]});
    std::sort(origins.begin(), origins.end());
    const std::vector<std::array<float, 3>> expected = {{10, 0, 0}, {10, 2, 0}, {12, 0, 0}};
    EXPECT_EQ(origins, expected);
    // The entry's MATERIAL overrides the object's.
    uint32_t red = 0;
    for (const format::Instance& inst : instances) red += inst.material == 1u ? 1u : 0u;
    EXPECT_EQ(red, 1u);
    EXPECT_EQ(c.file.section<format::ObjectInfo>(SectionKind::Objects).size(), 5u);
}

TEST(CompileInstancing, InstancesOfASquareAreMoreSquares) {
    const fs::path dir = dir_with_tetra("squares");
    Compiled c;
    compile(dir,
            scene_json(R"({"TYPE": "rect", "MATERIAL": "white", "TRANS": [0, 0, 5],
                          "INSTANCES": [{"TRANS": [1, 0, 0]}, {"TRANS": [-1, 0, 0], "MATERIAL": "red"}]},
                          {"TYPE": "plane", "MATERIAL": "white", "INSTANCES": [{"SCALE": [4, 1, 4]}]})"),
            true, c);
    EXPECT_TRUE(c.file.section<format::Instance>(SectionKind::Instances).empty());
    const auto positions = c.file.section<format::TrianglePositions>(SectionKind::TrianglePositions);
    ASSERT_EQ(positions.size(), 6u); // three squares of two triangles
    const auto objects = c.file.section<format::ObjectInfo>(SectionKind::Objects);
    ASSERT_EQ(objects.size(), 3u);
    std::vector<uint32_t> materials;
    for (const format::ObjectInfo& o : objects) materials.push_back(o.material);
    EXPECT_EQ(std::count(materials.begin(), materials.end(), 1u), 1) << "one copy is red (material 1)";
    EXPECT_EQ(std::count(materials.begin(), materials.end(), materials[0]), materials[0] == 1u ? 1 : 2);
    // The rect's copies sit at x = +-1 in its plane z = 5; the plane's spans x in [-2, 2].
    float min_x = 1e9f, max_x = -1e9f;
    for (const format::TrianglePositions& t : positions) {
        for (const float* p : {t.p0, t.p1, t.p2}) {
            min_x = std::min(min_x, p[0]);
            max_x = std::max(max_x, p[0]);
        }
    }
    EXPECT_FLOAT_EQ(min_x, -2.0f);
    EXPECT_FLOAT_EQ(max_x, 2.0f);
}

TEST(CompileInstancing, InstancesExtensionMustBeANonEmptyArray) {
    const fs::path dir = dir_with_tetra("extension-bad");
    write_text(dir / "scene.json", scene_json(mesh_object("tetra.ply", "white", "[0, 0, 0]", R"(, "INSTANCES": [])")));
    compiler::CompileOptions o;
    o.input = (dir / "scene.json").string();
    compiler::CompileReport report;
    const Status s = compiler::compile_scene(o, report);
    ASSERT_FALSE(s.ok());
    EXPECT_NE(s.message().find("/Objects/0/INSTANCES"), std::string::npos) << s.message();
    EXPECT_FALSE(fs::exists(dir / "scene.kiln"));
}

TEST(CompileInstancing, EmissiveInstancesAreLightsInWorldSpace) {
    const fs::path dir = dir_with_tetra("lights");
    Compiled c;
    compile(dir, scene_json(mesh_object("tetra.ply", "lamp", "[0, 0, 0]") + "," +
                            mesh_object("tetra.ply", "lamp", "[4, 0, 0]", R"(, "SCALE": [3, 3, 3])") +
                            R"(, {"TYPE": "sphere", "MATERIAL": "lamp", "TRANS": [0, 5, 0]})"),
            true, c);
    const auto lights = c.file.section<format::Light>(SectionKind::Lights);
    const auto instances = c.file.section<format::Instance>(SectionKind::Instances);
    ASSERT_EQ(instances.size(), 2u);
    ASSERT_EQ(lights.size(), 1u + 2u * 4u); // the sphere, and each instance's four triangles
    float area[2] = {0.0f, 0.0f};
    for (const format::Light& l : lights) {
        if ((l.kind & format::kLightKindMask) != static_cast<uint32_t>(format::LightKind::InstanceTriangle)) continue;
        const uint32_t i = l.kind >> format::kLightInstanceShift;
        ASSERT_LT(i, 2u);
        area[i] += l.area;
    }
    const float scale2[2] = {instances[0].world_from_object[0] * instances[0].world_from_object[0],
                             instances[1].world_from_object[0] * instances[1].world_from_object[0]};
    for (int i = 0; i < 2; ++i) EXPECT_NEAR(area[i], kTetraArea * scale2[i], 1e-4f * scale2[i]);
    for (size_t i = 1; i < lights.size(); ++i) {
        const bool ordered = lights[i - 1].kind < lights[i].kind ||
                             (lights[i - 1].kind == lights[i].kind && lights[i - 1].index < lights[i].index);
        EXPECT_TRUE(ordered) << "light " << i;
    }
}

// ---- the world tree's third leaf kind ----------------------------------------------------------

/// Triangles, analytic primitives and instances crowded in one small region (so that leaves would
/// mix kinds): every leaf holds one kind, every primitive of each kind is in exactly one leaf, and
/// the orders are permutations.
TEST(CompileInstancing, WorldTreeLeavesNeverMixKinds) {
    std::vector<format::TrianglePositions> tris;
    std::vector<format::AnalyticPrimitive> analytics;
    std::vector<format::Instance> instances;
    for (int i = 0; i < 60; ++i) {
        const float x = static_cast<float>(i % 7) * 0.1f, y = static_cast<float>(i % 5) * 0.1f;
        if (i % 3 == 0) {
            format::TrianglePositions t{};
            const float p[3][3] = {{x, y, 0}, {x + 0.1f, y, 0}, {x, y + 0.1f, 0}};
            std::copy(p[0], p[0] + 3, t.p0);
            std::copy(p[1], p[1] + 3, t.p1);
            std::copy(p[2], p[2] + 3, t.p2);
            tris.push_back(t);
        }
        float lo[3] = {x, y, 0}, hi[3] = {x + 0.1f, y + 0.1f, 0.1f};
        if (i % 3 == 1) {
            format::AnalyticPrimitive a{};
            std::copy(lo, lo + 3, a.bounds_min);
            std::copy(hi, hi + 3, a.bounds_max);
            analytics.push_back(a);
        } else if (i % 3 == 2) {
            format::Instance inst{};
            std::copy(lo, lo + 3, inst.bounds_min);
            std::copy(hi, hi + 3, inst.bounds_max);
            instances.push_back(inst);
        }
    }
    for (const compiler::BvhBuilder builder : {compiler::BvhBuilder::Binned, compiler::BvhBuilder::Sbvh}) {
        compiler::BvhBuildConfig config;
        config.builder = builder;
        config.max_leaf_size = 8;
        compiler::BvhBuildResult out;
        ASSERT_TRUE(compiler::build_bvh(tris, analytics, instances, config, out).ok());
        std::vector<uint32_t> seen_analytic(analytics.size(), 0), seen_instance(instances.size(), 0);
        uint32_t instance_leaves_seen = 0;
        for (size_t i = 0; i < out.nodes.size(); ++i) {
            const format::BvhNode& n = out.nodes[i];
            if (i == 1 || n.count == 0) continue;
            const bool analytic = (n.count & format::kLeafAnalyticBit) != 0;
            const bool instance = (n.count & format::kLeafInstanceBit) != 0;
            ASSERT_FALSE(analytic && instance) << "node " << i;
            const uint32_t count = n.count & format::kLeafCountMask;
            for (uint32_t k = n.first; k < n.first + count; ++k) {
                if (analytic) ++seen_analytic[out.analytic_order.at(k)];
                if (instance) ++seen_instance[out.instance_order.at(k)];
            }
            instance_leaves_seen += instance ? 1u : 0u;
        }
        EXPECT_GT(instance_leaves_seen, 0u);
        // The crowding made make_leaf split mixed ranges: sibling leaves of different kinds.
        uint32_t kind_splits = 0;
        for (size_t i = 0; i < out.nodes.size(); ++i) {
            const format::BvhNode& n = out.nodes[i];
            if (i == 1 || n.count != 0) continue;
            const uint32_t a = out.nodes[n.first].count, b = out.nodes[n.first + 1].count;
            const uint32_t kind_bits = format::kLeafAnalyticBit | format::kLeafInstanceBit;
            kind_splits += a != 0 && b != 0 && (a & kind_bits) != (b & kind_bits) ? 1u : 0u;
        }
        EXPECT_GT(kind_splits, 0u);
        EXPECT_EQ(std::count(seen_analytic.begin(), seen_analytic.end(), 1u), static_cast<long>(analytics.size()));
        EXPECT_EQ(std::count(seen_instance.begin(), seen_instance.end(), 1u), static_cast<long>(instances.size()));
        EXPECT_EQ(out.instance_order.size(), instances.size());
        EXPECT_EQ(out.analytic_order.size(), analytics.size());
    }
}

// ---- glTF ------------------------------------------------------------------------------------

std::string base64(const std::vector<uint8_t>& bytes) {
    static const char* k = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    std::string out;
    for (size_t i = 0; i < bytes.size(); i += 3) {
        const uint32_t n = (uint32_t{bytes[i]} << 16) | (i + 1 < bytes.size() ? uint32_t{bytes[i + 1]} << 8 : 0u) |
                           (i + 2 < bytes.size() ? uint32_t{bytes[i + 2]} : 0u);
        out += k[n >> 18 & 63];
        out += k[n >> 12 & 63];
        out += i + 1 < bytes.size() ? k[n >> 6 & 63] : '=';
        out += i + 2 < bytes.size() ? k[n & 63] : '=';
    }
    return out;
}

template <class T> void append_bytes(std::vector<uint8_t>& out, const std::vector<T>& v) {
    const auto* p = reinterpret_cast<const uint8_t*>(v.data());
    out.insert(out.end(), p, p + v.size() * sizeof(T));
}

/// EXT_mesh_gpu_instancing attributes of one node: TRANSLATION / ROTATION (xyzw) / SCALE per
/// instance, each empty when the node does not give it.
struct GpuInstances {
    std::vector<float> translations;
    std::vector<float> rotations;
    std::vector<float> scales;
};

/// A glTF with one triangle mesh (one triangle) placed by `nodes` (the JSON of the nodes array,
/// whose entries name mesh 0) and the EXT_mesh_gpu_instancing attributes of `gpu` as accessors 1,
/// 2, ... in the order translations, rotations, scales (those given).
std::string gltf_scene(const std::string& nodes, const std::string& scene_nodes, const GpuInstances& gpu = {}) {
    const std::vector<float> positions = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    std::vector<uint8_t> buffer;
    append_bytes(buffer, positions);
    std::string views = R"({"buffer": 0, "byteOffset": 0, "byteLength": 36})";
    std::string accessors = R"({"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
                                "min": [0, 0, 0], "max": [1, 1, 0]})";
    uint32_t view = 0; // bufferView (= accessor) of the last attribute added
    const auto add = [&](const std::vector<float>& v, int width) {
        if (v.empty()) return;
        ++view;
        views += R"(, {"buffer": 0, "byteOffset": )" + std::to_string(buffer.size()) + R"(, "byteLength": )" +
                 std::to_string(v.size() * 4) + "}";
        append_bytes(buffer, v);
        accessors += R"(, {"bufferView": )" + std::to_string(view) + R"(, "componentType": 5126, "count": )" +
                     std::to_string(v.size() / width) + R"(, "type": ")" + (width == 4 ? "VEC4" : "VEC3") + R"("})";
    };
    add(gpu.translations, 3);
    add(gpu.rotations, 4);
    add(gpu.scales, 3);
    std::string json = R"({"asset": {"version": "2.0"},)";
    if (view != 0) json += R"("extensionsUsed": ["EXT_mesh_gpu_instancing"],)";
    json += R"("buffers": [{"byteLength": )" + std::to_string(buffer.size()) +
            R"(, "uri": "data:application/octet-stream;base64,)" + base64(buffer) + R"("}],
        "bufferViews": [)" + views + R"(], "accessors": [)" + accessors + R"(],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
        "nodes": )" + nodes + R"(, "scenes": [{"nodes": )" + scene_nodes + R"(}], "scene": 0})";
    return json;
}

std::string gltf_object(const std::string& file) {
    return scene_json(R"({"TYPE": "gltf", "FILE": ")" + file + R"("})");
}

TEST(CompileInstancing, GltfMeshOfSeveralNodesIsStoredOnce) {
    const fs::path dir = test::temp_dir("instancing-gltf-nodes");
    write_text(dir / "nodes.gltf", gltf_scene(R"([{"mesh": 0}, {"mesh": 0, "translation": [2, 0, 0]},
                                                  {"mesh": 0, "translation": [4, 0, 0], "scale": [1, 1, -1]}])",
                                              "[0, 1, 2]"));
    Compiled c;
    compile(dir, gltf_object("nodes.gltf"), true, c);
    EXPECT_EQ(c.file.section<format::Blas>(SectionKind::Blas).size(), 1u);
    EXPECT_EQ(c.file.section<format::Instance>(SectionKind::Instances).size(), 3u);
    EXPECT_EQ(c.report.stored_triangles, 1u);
    EXPECT_EQ(c.report.effective_triangles, 3u);
    Compiled flat;
    compile(dir, gltf_object("nodes.gltf"), false, flat);
    EXPECT_EQ(world_triangles(c.file), world_triangles(flat.file));
}

/// Two glTF meshes naming the same accessors, each with its own material, placed by two nodes
/// (MetalRoughSpheres' layout, in small).
std::string gltf_two_meshes_one_geometry() {
    std::string json = gltf_scene(R"([{"mesh": 0}, {"mesh": 1, "translation": [2, 0, 0]}])", "[0, 1]");
    const std::string one = R"("meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}])";
    const std::string two = R"("materials": [{"name": "a"}, {"name": "b", "emissiveFactor": [1, 0, 0]}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "material": 0}]},
                   {"primitives": [{"attributes": {"POSITION": 0}, "material": 1}]}])";
    json.replace(json.find(one), one.size(), two);
    return json;
}

TEST(CompileInstancing, GltfMeshesOfTheSameAccessorsShareOneParse) {
    const fs::path dir = test::temp_dir("instancing-gltf-shared-accessors");
    write_text(dir / "two.gltf", gltf_two_meshes_one_geometry());
    compiler::SceneIR scene;
    scene.instancing = true;
    const Status s = compiler::load_scene_json_text(gltf_object("two.gltf"), (dir / "scene.json").string(), scene);
    ASSERT_TRUE(s.ok()) << s.message();
    ASSERT_EQ(scene.mesh_sources.size(), 2u);
    ASSERT_EQ(scene.mesh_sources[0].parts.size(), 1u);
    ASSERT_EQ(scene.mesh_sources[1].parts.size(), 1u);
    // One MeshData read once, each part with its own material.
    EXPECT_EQ(scene.mesh_sources[0].parts[0].data.get(), scene.mesh_sources[1].parts[0].data.get());
    EXPECT_NE(scene.mesh_sources[0].parts[0].material, scene.mesh_sources[1].parts[0].material);

    // Compiled: one Blas, the second instance with its own material; the same world triangles
    // as flattened.
    Compiled c;
    compile(dir, gltf_object("two.gltf"), true, c);
    const auto instances = c.file.section<format::Instance>(SectionKind::Instances);
    ASSERT_EQ(instances.size(), 2u);
    EXPECT_EQ(c.file.section<format::Blas>(SectionKind::Blas).size(), 1u);
    EXPECT_EQ(instances[0].material, format::kNone);
    EXPECT_NE(instances[1].material, format::kNone);
    Compiled flat;
    compile(dir, gltf_object("two.gltf"), false, flat);
    EXPECT_EQ(world_triangles(c.file), world_triangles(flat.file));
}

TEST(CompileInstancing, GltfGpuInstancingGivesEveryInstance) {
    const fs::path dir = test::temp_dir("instancing-gltf-gpu");
    std::vector<float> translations;
    for (int i = 0; i < 5; ++i) translations.insert(translations.end(), {static_cast<float>(2 * i), 0.0f, 1.0f});
    write_text(dir / "gpu.gltf",
               gltf_scene(R"([{"mesh": 0, "translation": [0, 10, 0],
                               "extensions": {"EXT_mesh_gpu_instancing": {"attributes": {"TRANSLATION": 1}}}}])",
                          "[0]", {translations, {}, {}}));
    Compiled c;
    compile(dir, gltf_object("gpu.gltf"), true, c);
    const auto instances = c.file.section<format::Instance>(SectionKind::Instances);
    ASSERT_EQ(instances.size(), 5u);
    EXPECT_EQ(c.report.effective_triangles, 5u);
    // Each instance's transform applied in the node's space, before the node's own translation.
    std::vector<float> xs;
    for (const format::Instance& inst : instances) {
        EXPECT_FLOAT_EQ(inst.world_from_object[7], 10.0f);
        EXPECT_FLOAT_EQ(inst.world_from_object[11], 1.0f);
        xs.push_back(inst.world_from_object[3]);
    }
    std::sort(xs.begin(), xs.end());
    EXPECT_EQ(xs, (std::vector<float>{0, 2, 4, 6, 8}));
    // Flattened, the same five triangles.
    Compiled flat;
    compile(dir, gltf_object("gpu.gltf"), false, flat);
    EXPECT_EQ(flat.report.stored_triangles, 5u);
    EXPECT_EQ(world_triangles(c.file), world_triangles(flat.file));
}

/// The layout of Khronos' SimpleInstancing sample (its .bin is not in the shared assets): one node
/// whose EXT_mesh_gpu_instancing places the mesh 125 times on a 5 x 5 x 5 grid with TRANSLATION,
/// ROTATION and SCALE. Every instance is stored, each transform is the node's times T * R * S of
/// its entry (glm computes the expected matrix), and flattening gives the same 125 triangles.
TEST(CompileInstancing, GltfGpuInstancingWithRotationAndScaleGivesAll125) {
    const fs::path dir = test::temp_dir("instancing-gltf-125");
    GpuInstances gpu;
    std::vector<glm::mat4> expected;
    const glm::mat4 node = glm::translate(glm::mat4(1.0f), glm::vec3(1.0f, 2.0f, 3.0f));
    for (int i = 0; i < 125; ++i) {
        const glm::vec3 t(2.5f * (i % 5), 2.5f * (i / 5 % 5), 2.5f * (i / 25));
        const glm::quat q = glm::angleAxis(glm::radians(9.0f * i), glm::normalize(glm::vec3(1.0f, 0.5f + i % 3, 0.25f)));
        const glm::vec3 sc(1.0f + 0.008f * i, 1.0f + 0.004f * (124 - i), 1.5f);
        gpu.translations.insert(gpu.translations.end(), {t.x, t.y, t.z});
        gpu.rotations.insert(gpu.rotations.end(), {q.x, q.y, q.z, q.w});
        gpu.scales.insert(gpu.scales.end(), {sc.x, sc.y, sc.z});
        expected.push_back(node * glm::translate(glm::mat4(1.0f), t) * glm::mat4_cast(q) * glm::scale(glm::mat4(1.0f), sc));
    }
    write_text(dir / "grid.gltf",
               gltf_scene(R"([{"mesh": 0, "translation": [1, 2, 3], "extensions": {"EXT_mesh_gpu_instancing":
                               {"attributes": {"TRANSLATION": 1, "ROTATION": 2, "SCALE": 3}}}}])",
                          "[0]", gpu));
    Compiled c;
    compile(dir, gltf_object("grid.gltf"), true, c);
    const auto instances = c.file.section<format::Instance>(SectionKind::Instances);
    ASSERT_EQ(instances.size(), 125u);
    EXPECT_EQ(c.report.effective_triangles, 125u);
    // Instances are in world-tree order: match each to its entry by the translation column.
    std::vector<bool> matched(expected.size(), false);
    for (const format::Instance& inst : instances) {
        size_t best = 0;
        float best_d = std::numeric_limits<float>::max();
        for (size_t k = 0; k < expected.size(); ++k) {
            const glm::vec4& col = expected[k][3];
            const float d = std::fabs(inst.world_from_object[3] - col.x) + std::fabs(inst.world_from_object[7] - col.y) +
                            std::fabs(inst.world_from_object[11] - col.z);
            if (d < best_d) {
                best_d = d;
                best = k;
            }
        }
        ASSERT_LT(best_d, 1e-4f);
        EXPECT_FALSE(matched[best]) << "two instances with entry " << best << "'s transform";
        matched[best] = true;
        for (int r = 0; r < 3; ++r)
            for (int col = 0; col < 4; ++col)
                EXPECT_NEAR(inst.world_from_object[4 * r + col], expected[best][col][r], 1e-5f) << "entry " << best;
    }
    Compiled flat;
    compile(dir, gltf_object("grid.gltf"), false, flat);
    EXPECT_EQ(flat.report.stored_triangles, 125u);
    EXPECT_EQ(world_triangles(c.file), world_triangles(flat.file));
}

/// The scene as loaded (and resolved) with instancing on or off, from `json` in `dir`.
compiler::SceneIR load_resolved(const fs::path& dir, const std::string& json, bool instancing, size_t& loaded) {
    compiler::SceneIR scene;
    scene.instancing = instancing;
    const Status s = compiler::load_scene_json_text(json, (dir / "scene.json").string(), scene);
    EXPECT_TRUE(s.ok()) << s.message();
    loaded = scene.triangle_positions.size();
    const Status r = compiler::resolve_instancing(scene);
    EXPECT_TRUE(r.ok()) << r.message();
    return scene;
}

template <class T> std::vector<uint8_t> bytes(const std::vector<T>& v, size_t begin, size_t end) {
    const auto* p = reinterpret_cast<const uint8_t*>(v.data());
    return std::vector<uint8_t>(p + begin * sizeof(T), p + end * sizeof(T));
}

TEST(CompileInstancing, InstancedMeshIsNeverFlattenedAndTheRestKeepTheirSlots) {
    const fs::path dir = dir_with_tetra("slots");
    std::string wedge = kTetraPly; // another mesh, placed once
    wedge.replace(wedge.find("0 0 1\n"), 6, "0 0 2\n");
    write_text(dir / "wedge.ply", wedge);
    const auto square = [](int x) {
        return R"({"TYPE": "square", "MATERIAL": "red", "TRANS": [)" + std::to_string(x) + R"(, 0, 0]})";
    };
    // World triangles with instancing off: square 0-1, wedge 2-5, square 6-7, tetra 8-11,
    // square 12-13, tetra 14-17, square 18-19.
    const std::string json = scene_json(square(0) + "," + mesh_object("wedge.ply", "white", "[1, 0, 0]") + "," +
                                        square(2) + "," + mesh_object("tetra.ply", "white", "[3, 0, 0]") + "," +
                                        square(4) + "," + mesh_object("tetra.ply", "white", "[5, 1, 0]") + "," +
                                        square(6));
    size_t loaded_on = 0, loaded_off = 0;
    const compiler::SceneIR on = load_resolved(dir, json, true, loaded_on);
    const compiler::SceneIR off = load_resolved(dir, json, false, loaded_off);
    EXPECT_EQ(loaded_on, 8u); // only the squares: no mesh is flattened before instancing is decided
    EXPECT_EQ(loaded_off, 20u);
    ASSERT_EQ(on.instances.size(), 2u);
    ASSERT_EQ(on.triangle_positions.size(), 12u);
    ASSERT_EQ(off.triangle_positions.size(), 20u);
    // The wedge flattened into its slot between the squares, exactly as with instancing off.
    for (const auto& [a, b] : {std::pair<size_t, size_t>{0, 8}, {12, 14}, {18, 20}}) {
        const size_t at = a < 8 ? a : a == 12 ? 8 : 10;
        EXPECT_EQ(bytes(on.triangle_positions, at, at + (b - a)), bytes(off.triangle_positions, a, b)) << a;
        EXPECT_EQ(bytes(on.triangle_attributes, at, at + (b - a)), bytes(off.triangle_attributes, a, b)) << a;
    }
    for (size_t o = 0; o < on.objects.size(); ++o) {
        EXPECT_EQ(on.objects[o].triangle_count, off.objects[o].triangle_count) << o;
        EXPECT_EQ(on.objects[o].dropped_triangles, off.objects[o].dropped_triangles) << o;
    }
}

TEST(CompileInstancing, DegenerateFirstPlacementWarnsWithoutBeingFlattened) {
    const fs::path dir = dir_with_tetra("degenerate");
    write_text(dir / "line.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                                 "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
                                 "end_header\n0 0 0\n1 0 0\n2 0 0\n3 0 1 2\n");
    const std::string json = scene_json(mesh_object("line.ply", "white", "[0, 0, 0]") + "," +
                                        mesh_object("tetra.ply", "white", "[1, 0, 0]") + "," +
                                        mesh_object("tetra.ply", "white", "[3, 0, 0]"));
    size_t loaded = 0;
    const compiler::SceneIR on = load_resolved(dir, json, true, loaded);
    EXPECT_EQ(loaded, 0u); // and yet not "no primitives": the tetra placements keep triangles
    ASSERT_EQ(on.warnings.size(), 1u);
    EXPECT_NE(on.warnings[0].find("line.ply: PLY file has no non-degenerate triangles"), std::string::npos)
        << on.warnings[0];
    EXPECT_EQ(on.objects[0].dropped_triangles, 1u);
    EXPECT_EQ(on.instances.size(), 2u);

    // Nothing that keeps a triangle: the loader's "no primitives" error, as before.
    compiler::SceneIR none;
    none.instancing = true;
    const Status s = compiler::load_scene_json_text(scene_json(mesh_object("line.ply", "white", "[0, 0, 0]")),
                                                    (dir / "scene.json").string(), none);
    ASSERT_FALSE(s.ok());
    EXPECT_NE(s.message().find("the scene has no primitives"), std::string::npos) << s.message();
}

} // namespace
} // namespace kiln
