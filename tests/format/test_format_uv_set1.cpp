/// The TriangleUvSet1 section and Material::uv_sets (format 1.3): round trip and the validator's
/// rules (one finite row per triangle, known slot bits only, a set bit needs the section).

#include "tests/format/tiny_scene.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace kiln::test {
namespace {

using format::SectionKind;
using format::TriangleUvSet1;

/// One row per triangle of `s`, corner k of triangle t at (t + k / 4, 1 - k / 4).
std::vector<TriangleUvSet1> uv_rows(const TinyScene& s) {
    std::vector<TriangleUvSet1> rows(s.tri_positions.size());
    for (size_t t = 0; t < rows.size(); ++t) {
        float* corners[3] = {rows[t].uv0, rows[t].uv1, rows[t].uv2};
        for (int k = 0; k < 3; ++k) {
            corners[k][0] = static_cast<float>(t) + 0.25f * static_cast<float>(k);
            corners[k][1] = 1.0f - 0.25f * static_cast<float>(k);
        }
    }
    return rows;
}

/// The tiny scene with `rows` as its TriangleUvSet1 section (none when `with_section` is false).
std::vector<uint8_t> bytes_with(const TinyScene& s, const std::vector<TriangleUvSet1>& rows, bool with_section) {
    format::KilnWriter w = make_writer(s);
    if (with_section) w.add(SectionKind::TriangleUvSet1, std::span<const TriangleUvSet1>(rows), format::kSectionRequired);
    std::vector<uint8_t> out;
    const Status st = w.to_bytes(out);
    EXPECT_TRUE(st.ok()) << st.message();
    return out;
}

TEST(FormatUvSet1, SectionAndMaterialBitsRoundTrip) {
    TinyScene s = make_tiny_scene();
    s.materials[0].uv_sets = format::kUvSet1BaseColor | format::kUvSet1Normal;
    const std::vector<TriangleUvSet1> rows = uv_rows(s);
    format::KilnFile f;
    const Status st = format::KilnFile::from_bytes(bytes_with(s, rows, true), "t.kiln", f);
    ASSERT_TRUE(st.ok()) << st.message();
    const auto back = f.section<TriangleUvSet1>(SectionKind::TriangleUvSet1);
    ASSERT_EQ(back.size(), rows.size());
    for (size_t i = 0; i < rows.size(); ++i) EXPECT_TRUE(back[i] == rows[i]) << i;
    EXPECT_EQ(f.section<format::Material>(SectionKind::Materials)[0].uv_sets, 5u);
    EXPECT_EQ(format::section_kind_name(19), "TriangleUvSet1");
    EXPECT_TRUE(format::is_known_section_kind(19));
}

TEST(FormatUvSet1, RejectsARowCountOtherThanTheTriangles) {
    const TinyScene s = make_tiny_scene();
    std::vector<TriangleUvSet1> rows = uv_rows(s);
    rows.pop_back();
    KILN_EXPECT_REJECTED(bytes_with(s, rows, true), "TriangleUvSet1: 1 elements for 2 triangles");
}

TEST(FormatUvSet1, RejectsANonFiniteUv) {
    const TinyScene s = make_tiny_scene();
    std::vector<TriangleUvSet1> rows = uv_rows(s);
    rows[1].uv2[1] = std::numeric_limits<float>::quiet_NaN();
    KILN_EXPECT_REJECTED(bytes_with(s, rows, true), "TriangleUvSet1[1]: non-finite uv");
    rows[1].uv2[1] = std::numeric_limits<float>::infinity();
    KILN_EXPECT_REJECTED(bytes_with(s, rows, true), "TriangleUvSet1[1]: non-finite uv");
}

TEST(FormatUvSet1, RejectsAMaterialNamingTheSecondSetWithoutTheSection) {
    TinyScene s = make_tiny_scene();
    s.materials[2].uv_sets = format::kUvSet1Emission;
    KILN_EXPECT_REJECTED(bytes_with(s, {}, false), "Materials[2]: uv_sets names the second uv set");
    EXPECT_TRUE(load(bytes_with(s, uv_rows(s), true)).ok()); // with the section it is fine
}

TEST(FormatUvSet1, RejectsUnknownSlotBits) {
    TinyScene s = make_tiny_scene();
    s.materials[1].uv_sets = 1u << 4;
    KILN_EXPECT_REJECTED(bytes_with(s, uv_rows(s), true), "Materials[1]: unknown uv_sets bits 16");
}

TEST(FormatUvSet1, AMinorTwoFileWithoutTheSectionStillLoads) {
    // Minor 2 wrote uv_sets as reserved (0) and had no kind 19: such a file is read unchanged.
    const TinyScene s = make_tiny_scene();
    std::vector<uint8_t> bytes = bytes_with(s, {}, false);
    format::FileHeader h = header_of(bytes);
    h.version_minor = 2;
    std::memcpy(bytes.data(), &h, sizeof(h));
    rehash(bytes);
    format::KilnFile f;
    const Status st = format::KilnFile::from_bytes(std::move(bytes), "old.kiln", f);
    ASSERT_TRUE(st.ok()) << st.message();
    EXPECT_EQ(f.header().version_minor, 2u);
    EXPECT_TRUE(f.section<TriangleUvSet1>(SectionKind::TriangleUvSet1).empty());
}

} // namespace
} // namespace kiln::test
