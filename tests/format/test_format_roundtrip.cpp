/// Round trips of every section kind through KilnWriter and KilnFile (in memory and through a real
/// file, compressed and not), the layout rules the writer follows, and atomic writes.

#include "tests/format/tiny_scene.h"
#include "tests/test_support.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

namespace kiln::test {
namespace {

using format::Compression;
using format::KilnFile;
using format::SectionKind;

template <class T> void expect_section(const KilnFile& f, SectionKind kind, const std::vector<T>& want) {
    const std::span<const T> got = f.section<T>(kind);
    ASSERT_EQ(got.size(), want.size()) << format::section_kind_name(static_cast<uint32_t>(kind));
    for (size_t i = 0; i < want.size(); ++i) {
        EXPECT_TRUE(got[i] == want[i]) << format::section_kind_name(static_cast<uint32_t>(kind)) << "[" << i << "]";
    }
}

void expect_scene(const KilnFile& f, const TinyScene& s) {
    expect_section(f, SectionKind::SceneSettings, std::vector<format::SceneSettings>{s.settings});
    expect_section(f, SectionKind::Materials, s.materials);
    expect_section(f, SectionKind::AnalyticPrimitives, s.analytics);
    expect_section(f, SectionKind::TrianglePositions, s.tri_positions);
    expect_section(f, SectionKind::TriangleAttributes, s.tri_attributes);
    expect_section(f, SectionKind::BvhNodes, s.nodes);
    expect_section(f, SectionKind::StringTable, s.strings);
    expect_section(f, SectionKind::Objects, s.objects);
    expect_section(f, SectionKind::Lights, s.lights);
    expect_section(f, SectionKind::BvhInfo, std::vector<format::BvhInfo>{s.info});
    EXPECT_STREQ(f.string(f.settings().generator), "kiln-format-tests");
    EXPECT_STREQ(f.string(format::kNone), "");
}

/// A scene with enough triangles that the position section passes kLargeSectionBytes and zstd has
/// something to squeeze: one leaf per triangle pair, a balanced tree over them.
TinyScene make_large_scene(uint32_t leaf_count) {
    TinyScene s = make_tiny_scene();
    s.analytics.clear();
    s.objects.resize(1);
    s.lights.clear();
    s.tri_positions.clear();
    s.tri_attributes.clear();
    for (uint32_t i = 0; i < 2 * leaf_count; ++i) {
        format::TrianglePositions t{};
        const float x = static_cast<float>(i);
        set3(t.p0, x, 0, 0);
        set3(t.p1, x + 1, 0, 0);
        set3(t.p2, x, 1, 0);
        s.tri_positions.push_back(t);
        format::TriangleAttributes a{};
        set3(a.n0, 0, 0, 1);
        set3(a.n1, 0, 0, 1);
        set3(a.n2, 0, 0, 1);
        s.tri_attributes.push_back(a);
    }
    // Complete binary tree with leaf_count (a power of two) leaves in depth-first order.
    s.nodes.assign(2, format::BvhNode{});
    const float extent = static_cast<float>(2 * leaf_count + 1);
    s.nodes[0] = node(0, 0, 0, extent, 1, 0, 0, 0);
    struct Pending {
        uint32_t index, first_leaf, leaves;
    };
    std::vector<Pending> stack{{0, 0, leaf_count}};
    while (!stack.empty()) {
        const Pending p = stack.back();
        stack.pop_back();
        if (p.leaves == 1) {
            s.nodes[p.index].first = 2 * p.first_leaf;
            s.nodes[p.index].count = 2;
            continue;
        }
        const auto child = static_cast<uint32_t>(s.nodes.size());
        s.nodes[p.index].first = child;
        s.nodes[p.index].count = 0;
        s.nodes.push_back(s.nodes[0]);
        s.nodes.push_back(s.nodes[0]);
        stack.push_back({child + 1, p.first_leaf + p.leaves / 2, p.leaves / 2});
        stack.push_back({child, p.first_leaf, p.leaves / 2});
    }
    return s;
}

TEST(FormatRoundTrip, EverySectionKindInMemory) {
    const TinyScene s = make_tiny_scene();
    for (Compression c : {Compression::None, Compression::Zstd}) {
        KilnFile f;
        const Status st = KilnFile::from_bytes(to_bytes(s, c), "tiny.kiln", f);
        ASSERT_TRUE(st.ok()) << st.message();
        EXPECT_EQ(f.sections().size(), 10u);
        expect_scene(f, s);
    }
}

TEST(FormatRoundTrip, EverySectionKindThroughAFile) {
    const TinyScene s = make_tiny_scene();
    const std::filesystem::path dir = temp_dir("roundtrip-file");
    for (Compression c : {Compression::None, Compression::Zstd}) {
        const std::string path = (dir / (c == Compression::None ? "plain.kiln" : "zstd.kiln")).string();
        const Status w = make_writer(s, c).write(path);
        ASSERT_TRUE(w.ok()) << w.message();
        KilnFile f;
        const Status st = KilnFile::open(path, f);
        ASSERT_TRUE(st.ok()) << st.message();
        EXPECT_EQ(f.path(), path);
        EXPECT_EQ(f.header().file_size, std::filesystem::file_size(path));
        expect_scene(f, s);
    }
    std::filesystem::remove_all(dir);
}

TEST(FormatRoundTrip, ZstdSectionsAreStoredCompressed) {
    const TinyScene s = make_large_scene(512);
    KilnFile f;
    const Status st = KilnFile::from_bytes(to_bytes(s, Compression::Zstd), "large.kiln", f);
    ASSERT_TRUE(st.ok()) << st.message();
    const format::SectionEntry* e = f.find(SectionKind::TrianglePositions);
    ASSERT_NE(e, nullptr);
    EXPECT_EQ(e->compression, static_cast<uint32_t>(Compression::Zstd));
    EXPECT_LT(e->stored_size, e->uncompressed_size);
    EXPECT_EQ(e->uncompressed_size, s.tri_positions.size() * sizeof(format::TrianglePositions));
    expect_section(f, SectionKind::TrianglePositions, s.tri_positions);
    expect_section(f, SectionKind::BvhNodes, s.nodes);
}

TEST(FormatRoundTrip, HeaderAndTableDescribeTheImage) {
    const std::vector<uint8_t> bytes = to_bytes(make_tiny_scene());
    const format::FileHeader h = header_of(bytes);
    EXPECT_EQ(0, std::memcmp(h.magic, format::kMagic, sizeof(format::kMagic)));
    EXPECT_EQ(h.version_major, format::kVersionMajor);
    EXPECT_EQ(h.version_minor, format::kVersionMinor);
    EXPECT_EQ(h.header_size, sizeof(format::FileHeader));
    EXPECT_EQ(h.file_size, bytes.size());
    EXPECT_EQ(h.file_size % format::kSectionAlignment, 0u);
    EXPECT_EQ(h.section_entry_size, sizeof(format::SectionEntry));
    EXPECT_EQ(h.section_table_offset % format::kSectionAlignment, 0u);
    EXPECT_EQ(h.header_checksum, format::xxhash64(bytes.data(), offsetof(format::FileHeader, header_checksum)));
    uint64_t previous_end = h.section_table_offset + uint64_t{h.section_count} * sizeof(format::SectionEntry);
    for (uint32_t i = 0; i < h.section_count; ++i) {
        const format::SectionEntry e = entry_of(bytes, i);
        EXPECT_EQ(e.offset % e.alignment, 0u) << i;
        EXPECT_GE(e.offset, previous_end) << i;
        EXPECT_EQ(e.stored_size, e.uncompressed_size) << i;
        EXPECT_EQ(e.checksum, format::xxhash64(bytes.data() + e.offset, e.stored_size)) << i;
        EXPECT_EQ(e.flags, format::kSectionRequired);
        previous_end = e.offset + e.stored_size;
    }
}

TEST(FormatRoundTrip, LargeSectionsArePageAligned) {
    const TinyScene s = make_large_scene(1024); // 2048 triangles: 96 KiB of positions
    const std::vector<uint8_t> bytes = to_bytes(s);
    const format::FileHeader h = header_of(bytes);
    bool saw_large = false;
    for (uint32_t i = 0; i < h.section_count; ++i) {
        const format::SectionEntry e = entry_of(bytes, i);
        const uint64_t want = e.stored_size >= format::kLargeSectionBytes ? format::kPageAlignment
                                                                          : format::kSectionAlignment;
        EXPECT_EQ(e.alignment, want) << i;
        EXPECT_EQ(e.offset % want, 0u) << i;
        saw_large = saw_large || want == format::kPageAlignment;
    }
    EXPECT_TRUE(saw_large);
    EXPECT_TRUE(load(bytes).ok());
}

TEST(FormatRoundTrip, StringTableSharesEqualStrings) {
    format::StringTableBuilder st;
    EXPECT_EQ(st.add(""), 0u);
    const uint32_t a = st.add("alpha");
    const uint32_t b = st.add("beta");
    EXPECT_EQ(st.add("alpha"), a);
    EXPECT_NE(a, b);
    EXPECT_EQ(st.bytes().back(), 0);
    EXPECT_STREQ(reinterpret_cast<const char*>(st.bytes().data() + b), "beta");
}

TEST(AtomicWrite, MissingDirectoryFailsAndLeavesNoFile) {
    const std::filesystem::path dir = temp_dir("atomic-missing");
    const std::filesystem::path target = dir / "no-such-dir" / "out.kiln";
    const Status st = make_writer(make_tiny_scene()).write(target.string());
    EXPECT_FALSE(st.ok());
    EXPECT_NE(st.message().find(target.string()), std::string::npos) << st.message();
    EXPECT_FALSE(std::filesystem::exists(target));
    EXPECT_TRUE(std::filesystem::is_empty(dir));
    std::filesystem::remove_all(dir);
}

TEST(AtomicWrite, TemporaryFileIsGoneAfterSuccess) {
    const std::filesystem::path dir = temp_dir("atomic-ok");
    const std::filesystem::path target = dir / "out.kiln";
    {
        std::ofstream old(target);
        old << "previous contents";
    }
    const Status st = make_writer(make_tiny_scene()).write(target.string());
    ASSERT_TRUE(st.ok()) << st.message();
    std::vector<std::string> names;
    for (const auto& entry : std::filesystem::directory_iterator(dir)) names.push_back(entry.path().filename().string());
    ASSERT_EQ(names.size(), 1u) << names.front();
    EXPECT_EQ(names[0], "out.kiln");
    EXPECT_EQ(std::filesystem::file_size(target), to_bytes(make_tiny_scene()).size());
    EXPECT_EQ((std::filesystem::status(target).permissions() & std::filesystem::perms::owner_read),
              std::filesystem::perms::owner_read);
    std::filesystem::remove_all(dir);
}

} // namespace
} // namespace kiln::test
