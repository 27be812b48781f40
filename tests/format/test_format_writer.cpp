/// The streamed KilnWriter::write against the in-memory image, sections added as views, and the
/// atomic-write guarantee of the streaming path.

#include "tests/format/tiny_scene.h"
#include "tests/test_support.h"

#include <gtest/gtest.h>

#include <fcntl.h>
#include <unistd.h>

#include <cstring>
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

TEST(FormatWriter, PiecesInFilesAreCopiedFromThemAndFallBackToMemory) {
    // A piece that names a file (a compile cache entry) is written from the file; where the file
    // cannot be read (a closed descriptor, a file shorter than the piece) its bytes in memory are.
    // The two differ in one byte here, to see which was written.
    std::vector<uint8_t> blob(2800000); // several of the writer's 1 MiB chunks
    for (size_t i = 0; i < blob.size(); ++i) blob[i] = static_cast<uint8_t>(i * 2654435761u >> 13);
    const auto dir = temp_dir("writer-file-pieces");
    const auto source = dir / "source.bin";
    {
        std::ofstream f(source, std::ios::binary);
        f.write(std::string(5000, '\0').data(), 5000); // the piece starts at offset 5000
        f.write(reinterpret_cast<const char*>(blob.data()), 2400000);
    }
    const int file = ::open(source.c_str(), O_RDONLY | O_CLOEXEC);
    ASSERT_GE(file, 0);
    std::vector<uint8_t> memory = blob;
    memory[10] ^= 0xff;
    const auto image_of = [](const std::vector<uint8_t>& bytes) {
        format::KilnWriter w;
        w.add_section(SectionKind::TexturePixels, bytes.data(), bytes.size(), 1, 0);
        std::vector<uint8_t> out;
        EXPECT_TRUE(w.to_bytes(out).ok());
        return out;
    };
    const std::span<const uint8_t> mem(memory);
    struct Case {
        const char* what;
        int fd;
        std::vector<uint8_t> expected;
    };
    for (const Case& c : {Case{"from the file", file, image_of(blob)}, Case{"closed descriptor", 1 << 20, image_of(memory)}}) {
        format::KilnWriter pieced;
        // 2600000 bytes named in the file, whose last 200000 it does not hold (that chunk comes
        // from memory), then the rest in memory only.
        pieced.add_pieces(SectionKind::TexturePixels,
                          {format::SectionPiece(mem.subspan(0, 2600000), c.fd, 5000), mem.subspan(2600000)},
                          memory.size(), 1, 0);
        const auto path = dir / "pieces.kiln";
        ASSERT_TRUE(pieced.write(path.string()).ok()) << c.what;
        EXPECT_EQ(read_all(path), c.expected) << c.what; // checksums included: of what was written
    }
    ::close(file);
}

TEST(FormatWriter, RewrittenPiecesAreStoredRewrittenInEveryPath) {
    // A piece with a rewrite is stored as its bytes passed through it, chunk by chunk in whole
    // elements (80 bytes here, which 1 MiB is not a multiple of), read from memory or from its
    // file: the same bytes as the rewritten array written whole, to a file, to a pipe, in memory
    // and compressed.
    constexpr uint32_t kStride = 80;
    std::vector<uint32_t> words(kStride / 4 * 36000); // 2.88 MB: several chunks
    for (size_t i = 0; i < words.size(); ++i) words[i] = static_cast<uint32_t>(i % 977);
    std::vector<uint32_t> rebased = words;
    for (size_t e = 0; e < rebased.size() / (kStride / 4); ++e) rebased[e * (kStride / 4)] += 1000 + static_cast<uint32_t>(e);
    const auto rewrite = [](uint64_t offset, std::span<uint8_t> bytes) {
        ASSERT_EQ(offset % kStride, 0u);
        ASSERT_EQ(bytes.size() % kStride, 0u);
        for (size_t at = 0; at < bytes.size(); at += kStride) {
            uint32_t w;
            std::memcpy(&w, bytes.data() + at, 4);
            w += 1000 + static_cast<uint32_t>((offset + at) / kStride);
            std::memcpy(bytes.data() + at, &w, 4);
        }
    };
    const std::span<const uint8_t> raw(reinterpret_cast<const uint8_t*>(words.data()), words.size() * 4);
    const auto dir = temp_dir("writer-rewrite");
    const auto source = dir / "source.bin";
    {
        std::ofstream f(source, std::ios::binary);
        f.write(reinterpret_cast<const char*>(raw.data()), static_cast<std::streamsize>(raw.size()));
    }
    const int file = ::open(source.c_str(), O_RDONLY | O_CLOEXEC);
    ASSERT_GE(file, 0);
    const std::vector<uint8_t> head(1000, 7);
    for (const Compression c : {Compression::None, Compression::Zstd}) {
        for (const int fd : {-1, file}) {
            format::KilnWriter whole, pieced;
            std::vector<uint8_t> joined(head);
            const auto* r = reinterpret_cast<const uint8_t*>(rebased.data());
            joined.insert(joined.end(), r, r + rebased.size() * 4);
            whole.add_section(SectionKind::WideBvhNodes, joined.data(), joined.size() / 8, 8, 0, c);
            format::SectionPiece piece(raw, fd, 0);
            piece.rewrite = rewrite;
            piece.rewrite_stride = kStride;
            pieced.add_pieces(SectionKind::WideBvhNodes, {std::span<const uint8_t>(head), piece}, joined.size() / 8, 8, 0,
                              c);
            std::vector<uint8_t> expected, image;
            ASSERT_TRUE(whole.to_bytes(expected).ok());
            ASSERT_TRUE(pieced.to_bytes(image).ok());
            EXPECT_EQ(image, expected) << "to_bytes, compression " << static_cast<int>(c) << ", fd " << fd;
            const auto path = dir / "rewritten.kiln";
            ASSERT_TRUE(pieced.write(path.string()).ok());
            EXPECT_EQ(read_all(path), expected) << "write, compression " << static_cast<int>(c) << ", fd " << fd;
        }
    }
    ::close(file);
}

TEST(FormatWriter, StreamGetsItsChecksumsFirstAndEqualsTheFile) {
    // A pipe cannot be rewritten, so its header and table are written first with every checksum
    // computed up front; a file gets them last. Both give the same bytes.
    const TinyScene s = make_tiny_scene();
    const format::KilnWriter w = make_writer(s);
    std::vector<uint8_t> image;
    ASSERT_TRUE(w.to_bytes(image).ok());
    ASSERT_LT(image.size(), 60000u); // within a pipe's buffer: the reader can wait
    int pipe_ends[2];
    ASSERT_EQ(::pipe(pipe_ends), 0);
    const Status st = w.write("/dev/fd/" + std::to_string(pipe_ends[1]));
    ::close(pipe_ends[1]);
    std::vector<uint8_t> streamed(image.size() + 1);
    size_t got = 0;
    for (ssize_t n; (n = ::read(pipe_ends[0], streamed.data() + got, streamed.size() - got)) > 0;)
        got += static_cast<size_t>(n);
    ::close(pipe_ends[0]);
    ASSERT_TRUE(st.ok()) << st.message();
    streamed.resize(got);
    EXPECT_EQ(streamed, image);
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
