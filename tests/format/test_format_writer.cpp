/// The streamed KilnWriter::write against the in-memory image, sections added as views, and the
/// atomic-write guarantee of the streaming path.

#include "tests/format/tiny_scene.h"
#include "tests/test_support.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>

namespace kiln::test {
namespace {

using format::Compression;
using format::SectionKind;

std::vector<uint8_t> read_all(const std::filesystem::path& p) {
    std::ifstream f(p, std::ios::binary);
    return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

TEST(FormatWriter, StreamedFileEqualsTheInMemoryImage) {
    const TinyScene s = make_tiny_scene();
    const auto dir = temp_dir("writer-stream");
    for (const Compression c : {Compression::None, Compression::Zstd}) {
        const format::KilnWriter w = make_writer(s, c);
        std::vector<uint8_t> image;
        ASSERT_TRUE(w.to_bytes(image).ok());
        uint64_t written = 0;
        const auto path = dir / "tiny.kiln";
        ASSERT_TRUE(w.write(path.string(), 3, &written).ok());
        EXPECT_EQ(written, image.size());
        EXPECT_EQ(read_all(path), image);
    }
}

TEST(FormatWriter, ViewSectionsEqualCopiedSections) {
    const TinyScene s = make_tiny_scene();
    std::vector<uint8_t> copied, viewed;
    ASSERT_TRUE(make_writer(s).to_bytes(copied).ok());
    format::KilnWriter w;
    const uint32_t req = format::kSectionRequired;
    w.add_view(SectionKind::SceneSettings, std::span<const format::SceneSettings>(&s.settings, 1), req);
    w.add_view(SectionKind::Materials, std::span<const format::Material>(s.materials), req);
    w.add_view(SectionKind::AnalyticPrimitives, std::span<const format::AnalyticPrimitive>(s.analytics), req);
    w.add_view(SectionKind::TrianglePositions, std::span<const format::TrianglePositions>(s.tri_positions), req);
    w.add_view(SectionKind::TriangleAttributes, std::span<const format::TriangleAttributes>(s.tri_attributes), req);
    w.add_view(SectionKind::BvhNodes, std::span<const format::BvhNode>(s.nodes), req);
    w.add_view(SectionKind::StringTable, std::span<const uint8_t>(s.strings), req);
    w.add_view(SectionKind::Objects, std::span<const format::ObjectInfo>(s.objects), req);
    w.add_view(SectionKind::Lights, std::span<const format::Light>(s.lights), req);
    w.add_view(SectionKind::BvhInfo, std::span<const format::BvhInfo>(&s.info, 1), req);
    ASSERT_TRUE(w.to_bytes(viewed).ok());
    EXPECT_EQ(viewed, copied);
}

TEST(FormatWriter, OwnedSectionsKeepTheMovedArraysAndEqualCopiedSections) {
    const TinyScene s = make_tiny_scene();
    std::vector<uint8_t> copied, owned;
    ASSERT_TRUE(make_writer(s).to_bytes(copied).ok());
    const uint32_t req = format::kSectionRequired;
    std::vector<format::BvhNode> nodes = s.nodes;
    format::KilnWriter w;
    w.add(SectionKind::SceneSettings, std::span<const format::SceneSettings>(&s.settings, 1), req);
    w.add(SectionKind::Materials, std::span<const format::Material>(s.materials), req);
    w.add(SectionKind::AnalyticPrimitives, std::span<const format::AnalyticPrimitive>(s.analytics), req);
    w.add_owned(SectionKind::TrianglePositions, std::vector<format::TrianglePositions>(s.tri_positions), req);
    w.add_owned(SectionKind::TriangleAttributes, std::vector<format::TriangleAttributes>(s.tri_attributes), req);
    w.add_owned(SectionKind::BvhNodes, std::move(nodes), req);
    w.add_owned(SectionKind::StringTable, std::vector<uint8_t>(s.strings), req);
    w.add(SectionKind::Objects, std::span<const format::ObjectInfo>(s.objects), req);
    w.add(SectionKind::Lights, std::span<const format::Light>(s.lights), req);
    w.add(SectionKind::BvhInfo, std::span<const format::BvhInfo>(&s.info, 1), req);
    nodes.clear(); // moved from: the writer holds the array, not this variable
    // The moved-in arrays live as long as the writer, through a move of the writer too.
    const format::KilnWriter moved = std::move(w);
    ASSERT_TRUE(moved.to_bytes(owned).ok());
    EXPECT_EQ(owned, copied);
}

TEST(FormatWriter, SectionInPiecesEqualsTheJoinedSection) {
    std::vector<uint8_t> blob(300000);
    for (size_t i = 0; i < blob.size(); ++i) blob[i] = static_cast<uint8_t>((i * 7) % 13); // compressible
    const std::span<const uint8_t> all(blob);
    const auto dir = temp_dir("writer-pieces");
    for (const Compression c : {Compression::None, Compression::Zstd}) {
        format::KilnWriter joined, pieced;
        joined.add_section(SectionKind::TexturePixels, blob.data(), blob.size(), 1, 0, c);
        pieced.add_pieces(SectionKind::TexturePixels, {all.subspan(0, 1000), all.subspan(1000, 0), all.subspan(1000)},
                          blob.size(), 1, 0, c);
        std::vector<uint8_t> a, b;
        ASSERT_TRUE(joined.to_bytes(a).ok());
        ASSERT_TRUE(pieced.to_bytes(b).ok());
        EXPECT_EQ(a, b) << "compression " << static_cast<int>(c);
        const auto path = dir / "pieces.kiln";
        ASSERT_TRUE(pieced.write(path.string()).ok());
        EXPECT_EQ(read_all(path), a);
    }
}

TEST(FormatWriter, FailedStreamedWriteLeavesNoFile) {
    const auto dir = temp_dir("writer-fail");
    const auto target = dir / "missing-dir" / "x.kiln";
    const Status st = make_writer(make_tiny_scene()).write(target.string());
    ASSERT_FALSE(st.ok());
    EXPECT_NE(st.message().find(target.string()), std::string::npos) << st.message();
    EXPECT_TRUE(std::filesystem::is_empty(dir));
}

TEST(FormatWriter, AtomicFileDiscardedWithoutCommit) {
    const auto dir = temp_dir("writer-discard");
    {
        format::AtomicFile f;
        ASSERT_TRUE(f.open((dir / "partial.kiln").string()).ok());
        const uint8_t bytes[4] = {1, 2, 3, 4};
        ASSERT_TRUE(f.write(bytes).ok());
    } // destroyed before commit: as if the compile failed half-way
    EXPECT_TRUE(std::filesystem::is_empty(dir));
}

} // namespace
} // namespace kiln::test
