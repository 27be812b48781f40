#pragma once
/// \file
/// A small fixed scene written by hand (3 materials, 1 sphere, 1 box, 2 triangles, a 6-node BVH)
/// and helpers that turn it, or a corrupted copy of it, into `.kiln` bytes. Used by the format
/// tests and by the golden-file test (tests/data/golden_tiny.kiln).

#include "format/checksum.h"
#include "format/kiln_format.h"
#include "format/reader.h"
#include "format/writer.h"

#include <gtest/gtest.h>

#include <cstring>
#include <string>
#include <vector>

namespace kiln::test {

/// Every section of a file as plain arrays; tests edit them to make bad files.
struct TinyScene {
    format::SceneSettings settings{};
    std::vector<format::Material> materials;
    std::vector<format::AnalyticPrimitive> analytics;
    std::vector<format::TrianglePositions> tri_positions;
    std::vector<format::TriangleAttributes> tri_attributes;
    std::vector<format::BvhNode> nodes;
    std::vector<uint8_t> strings;
    std::vector<format::ObjectInfo> objects;
    std::vector<format::Light> lights;
    format::BvhInfo info{};
    /// Empty in the tiny scene (the golden file has no texture sections); written when non-empty.
    std::vector<format::TextureInfo> textures;
    std::vector<uint8_t> texture_pixels;
    /// Empty in the tiny scene (the golden file predates the trace layout); written when non-empty.
    std::vector<format::TraceNode> trace_nodes;
};

inline void set3(float* d, float x, float y, float z) {
    d[0] = x;
    d[1] = y;
    d[2] = z;
}

inline format::BvhNode node(float x0, float y0, float z0, float x1, float y1, float z1,
                            uint32_t first, uint32_t count) {
    format::BvhNode n{};
    set3(n.bounds_min, x0, y0, z0);
    set3(n.bounds_max, x1, y1, z1);
    n.first = first;
    n.count = count;
    return n;
}

/// Unit-scale analytic primitive translated to (x, y, z): bounds [p - 0.5, p + 0.5].
inline format::AnalyticPrimitive analytic_at(format::AnalyticType type, float x, float y, float z,
                                             uint32_t material, uint32_t object) {
    format::AnalyticPrimitive a{};
    const float w[12] = {1, 0, 0, x, 0, 1, 0, y, 0, 0, 1, z};
    const float o[12] = {1, 0, 0, -x, 0, 1, 0, -y, 0, 0, 1, -z};
    std::memcpy(a.world_from_object, w, sizeof(w));
    std::memcpy(a.object_from_world, o, sizeof(o));
    set3(a.bounds_min, x - 0.5f, y - 0.5f, z - 0.5f);
    set3(a.bounds_max, x + 0.5f, y + 0.5f, z + 0.5f);
    a.type = static_cast<uint32_t>(type);
    a.material = material;
    a.object = object;
    return a;
}

/// The golden scene. Root bounds [-2,0,-2]..[2,1.5,2] (area 56); node 2: the floor leaf (2
/// triangles, area 32); node 3: interior over the sphere leaf 4 and the box leaf 5 (area 14, leaves
/// area 6 each). C_t = 1, C_i = 2, so SAH = (56 + 14 + 2 * (2 * 32 + 6 + 6)) / 56 = 222 / 56.
inline TinyScene make_tiny_scene() {
    using namespace format;
    TinyScene s;
    format::StringTableBuilder st;
    SceneSettings& g = s.settings;
    g.width = 64;
    g.height = 48;
    g.samples_per_pixel = 16;
    g.max_depth = 8;
    set3(g.eye, 0.0f, 1.0f, 6.0f);
    g.fovy_degrees = 30.0f;
    set3(g.lookat, 0.0f, 0.5f, 0.0f);
    g.lens_radius = 0.0f;
    set3(g.up, 0.0f, 1.0f, 0.0f);
    g.focal_distance = 6.0f;
    set3(g.bounds_min, -2.0f, 0.0f, -2.0f);
    set3(g.bounds_max, 2.0f, 1.5f, 2.0f);
    g.output_name = st.add("golden_tiny");
    g.source_file = st.add("golden_tiny.json");
    g.generator = st.add("kiln-format-tests");

    const char* names[3] = {"floor", "light", "glass"};
    for (uint32_t i = 0; i < 3; ++i) {
        Material m{};
        m.type = i == 0 ? 0u : (i == 1 ? 1u : 4u);
        set3(m.base_color, 0.8f, 0.8f, 0.8f);
        if (i == 1) set3(m.emission, 5.0f, 5.0f, 4.0f);
        m.ior = i == 2 ? 1.5f : 1.0f;
        m.roughness = 1.0f;
        m.reflection_odds = -1.0f;
        m.name = st.add(names[i]);
        m.flags = kMaterialDoubleSided;
        m.base_color_texture = m.metal_rough_texture = m.normal_texture = m.emission_texture = kNone;
        m.normal_scale = 1.0f;
        s.materials.push_back(m);
    }
    s.analytics.push_back(analytic_at(AnalyticType::Sphere, -1.0f, 1.0f, 0.0f, 1, 0));
    s.analytics.push_back(analytic_at(AnalyticType::Box, 1.0f, 1.0f, 0.0f, 2, 1));

    TrianglePositions t0{}, t1{};
    set3(t0.p0, -2, 0, -2);
    set3(t0.p1, -2, 0, 2);
    set3(t0.p2, 2, 0, 2);
    set3(t1.p0, -2, 0, -2);
    set3(t1.p1, 2, 0, 2);
    set3(t1.p2, 2, 0, -2);
    s.tri_positions = {t0, t1};
    for (int i = 0; i < 2; ++i) {
        TriangleAttributes a{};
        set3(a.n0, 0, 1, 0);
        set3(a.n1, 0, 1, 0);
        set3(a.n2, 0, 1, 0);
        a.uv1[1] = 1.0f;
        a.uv2[0] = 1.0f;
        a.material = 0;
        s.tri_attributes.push_back(a);
    }

    s.nodes = {
        node(-2, 0, -2, 2, 1.5f, 2, 2, 0),                               // 0: root
        node(0, 0, 0, 0, 0, 0, 0, 0),                                    // 1: padding
        node(-2, 0, -2, 2, 0, 2, 0, 2),                                  // 2: floor leaf
        node(-1.5f, 0.5f, -0.5f, 1.5f, 1.5f, 0.5f, 4, 0),                // 3: interior
        node(-1.5f, 0.5f, -0.5f, -0.5f, 1.5f, 0.5f, 0, 1 | kLeafAnalyticBit), // 4: sphere
        node(0.5f, 0.5f, -0.5f, 1.5f, 1.5f, 0.5f, 1, 1 | kLeafAnalyticBit),   // 5: box
    };

    ObjectInfo sphere{}, box{}, floor{};
    sphere.kind = static_cast<uint32_t>(ObjectKind::Sphere);
    sphere.name = st.add("Objects/0");
    sphere.source_file = kNone;
    sphere.material = 1;
    box.kind = static_cast<uint32_t>(ObjectKind::Box);
    box.name = st.add("Objects/1");
    box.source_file = kNone;
    box.material = 2;
    floor.kind = static_cast<uint32_t>(ObjectKind::Mesh);
    floor.name = st.add("Objects/2");
    floor.source_file = st.add("floor.obj");
    floor.material = kNone;
    floor.triangle_count = 2;
    s.objects = {sphere, box, floor};

    Light l{};
    l.kind = static_cast<uint32_t>(LightKind::Analytic);
    l.index = 0;
    l.area = 3.14159265f;
    l.power = 15.0f;
    s.lights = {l};

    s.info.builder = 0;
    s.info.bin_count = 16;
    s.info.max_leaf_size = 4;
    s.info.traversal_cost = 1.0f;
    s.info.intersection_cost = 2.0f;
    s.info.sah_cost = 222.0f / 56.0f;
    s.info.build_seconds = 0.0f;
    s.strings = st.bytes();
    return s;
}

/// A writer holding every section of `s` (all flagged required), compressed or not.
inline format::KilnWriter make_writer(const TinyScene& s,
                                      format::Compression c = format::Compression::None) {
    using format::SectionKind;
    format::KilnWriter w;
    const uint32_t req = format::kSectionRequired;
    w.add(SectionKind::SceneSettings, std::span<const format::SceneSettings>(&s.settings, 1), req, c);
    w.add(SectionKind::Materials, std::span<const format::Material>(s.materials), req, c);
    w.add(SectionKind::AnalyticPrimitives, std::span<const format::AnalyticPrimitive>(s.analytics), req, c);
    w.add(SectionKind::TrianglePositions, std::span<const format::TrianglePositions>(s.tri_positions), req, c);
    w.add(SectionKind::TriangleAttributes, std::span<const format::TriangleAttributes>(s.tri_attributes), req, c);
    w.add(SectionKind::BvhNodes, std::span<const format::BvhNode>(s.nodes), req, c);
    w.add(SectionKind::StringTable, std::span<const uint8_t>(s.strings), req, c);
    w.add(SectionKind::Objects, std::span<const format::ObjectInfo>(s.objects), req, c);
    w.add(SectionKind::Lights, std::span<const format::Light>(s.lights), req, c);
    w.add(SectionKind::BvhInfo, std::span<const format::BvhInfo>(&s.info, 1), req, c);
    if (!s.textures.empty() || !s.texture_pixels.empty()) {
        w.add(SectionKind::Textures, std::span<const format::TextureInfo>(s.textures), req, c);
        w.add(SectionKind::TexturePixels, std::span<const uint8_t>(s.texture_pixels), req, c);
    }
    if (!s.trace_nodes.empty()) w.add(SectionKind::TraceBvhNodes, std::span<const format::TraceNode>(s.trace_nodes), 0, c);
    return w;
}

/// The file image of `s`.
inline std::vector<uint8_t> to_bytes(const TinyScene& s,
                                     format::Compression c = format::Compression::None) {
    std::vector<uint8_t> out;
    const Status st = make_writer(s, c).to_bytes(out);
    EXPECT_TRUE(st.ok()) << st.message();
    return out;
}

/// The header of an image (copied: the bytes need not be aligned).
inline format::FileHeader header_of(const std::vector<uint8_t>& bytes) {
    format::FileHeader h;
    std::memcpy(&h, bytes.data(), sizeof(h));
    return h;
}

inline format::SectionEntry entry_of(const std::vector<uint8_t>& bytes, size_t row) {
    format::SectionEntry e;
    std::memcpy(&e, bytes.data() + header_of(bytes).section_table_offset + row * sizeof(e), sizeof(e));
    return e;
}

inline void set_entry(std::vector<uint8_t>& bytes, size_t row, const format::SectionEntry& e) {
    std::memcpy(bytes.data() + header_of(bytes).section_table_offset + row * sizeof(e), &e, sizeof(e));
}

/// Recomputes the table and header checksums after a test edited them on purpose, so the edit
/// reaches the check it is meant to reach.
inline void rehash(std::vector<uint8_t>& bytes) {
    format::FileHeader h = header_of(bytes);
    h.section_table_checksum = format::xxhash64(bytes.data() + h.section_table_offset,
                                                uint64_t{h.section_count} * sizeof(format::SectionEntry));
    h.header_checksum = format::xxhash64(&h, offsetof(format::FileHeader, header_checksum));
    std::memcpy(bytes.data(), &h, sizeof(h));
}

/// Loads `bytes`; returns the status (the KilnFile is discarded).
inline Status load(std::vector<uint8_t> bytes, const std::string& name = "test.kiln") {
    format::KilnFile f;
    return format::KilnFile::from_bytes(std::move(bytes), name, f);
}

/// Expects `bytes` to be rejected with a message that names the file and contains `needle`.
#define KILN_EXPECT_REJECTED(bytes, needle)                                                        \
    do {                                                                                           \
        const ::kiln::Status kiln_st_ = ::kiln::test::load(bytes, "bad.kiln");                     \
        EXPECT_FALSE(kiln_st_.ok()) << "accepted, expected: " << (needle);                         \
        EXPECT_NE(kiln_st_.message().find("bad.kiln"), std::string::npos) << kiln_st_.message();   \
        EXPECT_NE(kiln_st_.message().find(needle), std::string::npos) << kiln_st_.message();       \
    } while (0)

} // namespace kiln::test
