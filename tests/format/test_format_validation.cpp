/// The reader's rejections: truncation, corrupted header/table/sections, bad placement, and (files
/// built with KilnWriter from hand-made arrays, so checksums match) bad indices and bad trees.

#include "tests/format/tiny_scene.h"

#include <gtest/gtest.h>

#include <random>
#include <set>

namespace kiln::test {
namespace {

using format::SectionKind;

uint64_t table_end(const std::vector<uint8_t>& bytes) {
    const format::FileHeader h = header_of(bytes);
    return h.section_table_offset + uint64_t{h.section_count} * sizeof(format::SectionEntry);
}

/// Row of the table holding `kind`.
size_t row_of(const std::vector<uint8_t>& bytes, SectionKind kind) {
    for (size_t i = 0; i < header_of(bytes).section_count; ++i) {
        if (entry_of(bytes, i).kind == static_cast<uint32_t>(kind)) return i;
    }
    ADD_FAILURE() << "no section " << format::section_kind_name(static_cast<uint32_t>(kind));
    return 0;
}

TEST(FormatValidation, TheTinySceneIsValid) {
    const Status st = load(to_bytes(make_tiny_scene()));
    EXPECT_TRUE(st.ok()) << st.message();
}

TEST(FormatValidation, RejectsTruncationAtEveryHeaderTableAndSectionBoundary) {
    const std::vector<uint8_t> bytes = to_bytes(make_tiny_scene());
    std::set<uint64_t> lengths;
    for (uint64_t n = 0; n <= table_end(bytes); ++n) lengths.insert(n);
    for (size_t i = 0; i < header_of(bytes).section_count; ++i) {
        const format::SectionEntry e = entry_of(bytes, i);
        lengths.insert(e.offset);
        lengths.insert(e.offset + 1);
        lengths.insert(e.offset + e.stored_size - 1);
        lengths.insert(e.offset + e.stored_size);
    }
    lengths.insert(bytes.size() - 1);
    for (uint64_t n : lengths) {
        if (n >= bytes.size()) continue;
        const std::vector<uint8_t> prefix(bytes.begin(), bytes.begin() + static_cast<std::ptrdiff_t>(n));
        const Status st = load(prefix, "bad.kiln");
        ASSERT_FALSE(st.ok()) << "prefix of " << n << " bytes accepted";
        EXPECT_NE(st.message().find("bad.kiln"), std::string::npos) << st.message();
        EXPECT_NE(st.message().find("truncated"), std::string::npos) << n << ": " << st.message();
    }
}

TEST(FormatValidation, RejectsEveryBitFlipInHeaderAndTable) {
    const std::vector<uint8_t> bytes = to_bytes(make_tiny_scene());
    for (uint64_t i = 0; i < table_end(bytes); ++i) {
        for (int bit = 0; bit < 8; ++bit) {
            std::vector<uint8_t> bad = bytes;
            bad[i] ^= static_cast<uint8_t>(1u << bit);
            const Status st = load(bad, "bad.kiln");
            ASSERT_FALSE(st.ok()) << "flip of bit " << bit << " of byte " << i << " accepted";
            EXPECT_NE(st.message().find("bad.kiln"), std::string::npos) << st.message();
        }
    }
}

TEST(FormatValidation, RejectsRandomBytesInHeaderAndTable) {
    const std::vector<uint8_t> bytes = to_bytes(make_tiny_scene());
    std::mt19937 rng(12345);
    std::uniform_int_distribution<uint64_t> where(0, table_end(bytes) - 1);
    std::uniform_int_distribution<int> value(0, 255);
    for (int trial = 0; trial < 2000; ++trial) {
        std::vector<uint8_t> bad = bytes;
        const int changes = 1 + trial % 8;
        for (int k = 0; k < changes; ++k) bad[where(rng)] = static_cast<uint8_t>(value(rng));
        if (bad == bytes) continue;
        const Status st = load(bad, "bad.kiln");
        ASSERT_FALSE(st.ok()) << "trial " << trial << " accepted";
        EXPECT_FALSE(st.message().empty());
    }
}

/// Random bytes written into the table or into a section, with every checksum recomputed, so the
/// corruption reaches the placement and content checks. Each file must load or be rejected with a
/// message; under the sanitizer build (KILN_SANITIZE) this also proves no out-of-bounds access.
TEST(FormatValidation, ReChecksummedRandomCorruptionNeverCrashes) {
    for (format::Compression c : {format::Compression::None, format::Compression::Zstd}) {
        const std::vector<uint8_t> bytes = to_bytes(make_tiny_scene(), c);
        const format::FileHeader h = header_of(bytes);
        std::mt19937 rng(c == format::Compression::None ? 7u : 8u);
        std::uniform_int_distribution<int> value(0, 255);
        std::uniform_int_distribution<uint32_t> row_dist(0, h.section_count - 1);
        int rejected = 0;
        for (int trial = 0; trial < 3000; ++trial) {
            std::vector<uint8_t> bad = bytes;
            const uint32_t row = row_dist(rng);
            format::SectionEntry e = entry_of(bad, row);
            const bool in_table = trial % 2 == 0;
            const uint64_t begin = in_table ? h.section_table_offset + row * sizeof(e) : e.offset;
            const uint64_t size = in_table ? sizeof(e) : e.stored_size;
            std::uniform_int_distribution<uint64_t> where(begin, begin + size - 1);
            for (int k = 0; k < 1 + trial % 4; ++k) bad[where(rng)] = static_cast<uint8_t>(value(rng));
            if (!in_table) {
                e.checksum = format::xxhash64(bad.data() + e.offset, e.stored_size);
                set_entry(bad, row, e);
            }
            rehash(bad);
            const Status st = load(bad, "fuzz.kiln");
            if (!st.ok()) {
                ++rejected;
                EXPECT_NE(st.message().find("fuzz.kiln"), std::string::npos) << st.message();
            }
        }
        EXPECT_GT(rejected, 0);
    }
}

TEST(FormatValidation, RejectsFlipsInsideSectionsByChecksum) {
    for (format::Compression c : {format::Compression::None, format::Compression::Zstd}) {
        const std::vector<uint8_t> bytes = to_bytes(make_tiny_scene(), c);
        for (size_t row = 0; row < header_of(bytes).section_count; ++row) {
            const format::SectionEntry e = entry_of(bytes, row);
            for (uint64_t i = e.offset; i < e.offset + e.stored_size; ++i) {
                std::vector<uint8_t> bad = bytes;
                bad[i] ^= static_cast<uint8_t>(1u << (i % 8));
                const Status st = load(bad, "bad.kiln");
                ASSERT_FALSE(st.ok()) << "flip at " << i << " in row " << row << " accepted";
                EXPECT_NE(st.message().find("checksum mismatch"), std::string::npos) << st.message();
                EXPECT_NE(st.message().find(format::section_kind_name(e.kind)), std::string::npos) << st.message();
            }
        }
    }
}

TEST(FormatValidation, RejectsOverlappingSections) {
    std::vector<uint8_t> bytes = to_bytes(make_tiny_scene());
    const size_t big = row_of(bytes, SectionKind::AnalyticPrimitives); // 288 bytes
    const size_t small = row_of(bytes, SectionKind::Lights);           // 16 bytes
    format::SectionEntry e = entry_of(bytes, small);
    e.offset = entry_of(bytes, big).offset + 64;
    e.checksum = format::xxhash64(bytes.data() + e.offset, e.stored_size);
    set_entry(bytes, small, e);
    rehash(bytes);
    KILN_EXPECT_REJECTED(bytes, "overlap");
}

TEST(FormatValidation, RejectsMisalignedSectionsAndTable) {
    const std::vector<uint8_t> good = to_bytes(make_tiny_scene());
    {
        std::vector<uint8_t> bytes = good;
        const size_t row = row_of(bytes, SectionKind::Materials);
        format::SectionEntry e = entry_of(bytes, row);
        e.offset += 8;
        e.checksum = format::xxhash64(bytes.data() + e.offset, e.stored_size);
        set_entry(bytes, row, e);
        rehash(bytes);
        KILN_EXPECT_REJECTED(bytes, "not aligned");
    }
    {
        std::vector<uint8_t> bytes = good;
        format::SectionEntry e = entry_of(bytes, 0);
        e.alignment = 128;
        set_entry(bytes, 0, e);
        rehash(bytes);
        KILN_EXPECT_REJECTED(bytes, "bad alignment");
    }
    {
        std::vector<uint8_t> bytes = good;
        format::FileHeader h = header_of(bytes);
        h.section_table_offset += 8;
        std::memcpy(bytes.data(), &h, sizeof(h));
        rehash(bytes);
        KILN_EXPECT_REJECTED(bytes, "misaligned section table");
    }
}

TEST(FormatValidation, RejectsAnotherMajorVersionAcceptsANewerMinor) {
    const std::vector<uint8_t> good = to_bytes(make_tiny_scene());
    for (uint16_t major : {uint16_t(0), uint16_t(format::kVersionMajor + 1)}) {
        std::vector<uint8_t> bytes = good;
        format::FileHeader h = header_of(bytes);
        h.version_major = major;
        std::memcpy(bytes.data(), &h, sizeof(h));
        rehash(bytes);
        KILN_EXPECT_REJECTED(bytes, "format version " + std::to_string(major));
    }
    std::vector<uint8_t> bytes = good;
    format::FileHeader h = header_of(bytes);
    h.version_minor = static_cast<uint16_t>(format::kVersionMinor + 1);
    std::memcpy(bytes.data(), &h, sizeof(h));
    rehash(bytes);
    const Status st = load(bytes);
    EXPECT_TRUE(st.ok()) << st.message();
}

TEST(FormatValidation, UnknownRequiredKindRejectedUnknownOptionalKindSkipped) {
    const TinyScene s = make_tiny_scene();
    const std::vector<uint8_t> payload(200, 0x5a);
    for (format::Compression c : {format::Compression::None, format::Compression::Zstd}) {
        format::KilnWriter required = make_writer(s);
        required.add_raw_section(999, payload, payload.size(), 1, format::kSectionRequired, c);
        std::vector<uint8_t> bytes;
        ASSERT_TRUE(required.to_bytes(bytes).ok());
        KILN_EXPECT_REJECTED(bytes, "does not know");

        format::KilnWriter optional = make_writer(s);
        optional.add_raw_section(999, payload, payload.size(), 1, 0, c);
        ASSERT_TRUE(optional.to_bytes(bytes).ok());
        format::KilnFile f;
        const Status st = format::KilnFile::from_bytes(bytes, "optional.kiln", f);
        ASSERT_TRUE(st.ok()) << st.message();
        EXPECT_EQ(f.sections().size(), 11u);
        EXPECT_EQ(f.section<format::Material>(SectionKind::Materials).size(), s.materials.size());
    }
}

TEST(FormatValidation, UnknownOptionalKindIsNeverRead) {
    // An optional row of an unknown kind whose bytes lie outside the file, claiming zstd: a reader
    // must skip it without touching those bytes.
    format::KilnWriter w = make_writer(make_tiny_scene());
    const std::vector<uint8_t> payload(300, 1);
    w.add_raw_section(1000, payload, payload.size(), 1, 0, format::Compression::Zstd);
    std::vector<uint8_t> bytes;
    ASSERT_TRUE(w.to_bytes(bytes).ok());
    const size_t row = header_of(bytes).section_count - 1;
    format::SectionEntry e = entry_of(bytes, row);
    e.offset = uint64_t{1} << 40;
    e.compression = static_cast<uint32_t>(format::Compression::Zstd);
    set_entry(bytes, row, e);
    rehash(bytes);
    const Status st = load(bytes);
    EXPECT_TRUE(st.ok()) << st.message();
}

TEST(FormatValidation, RejectsDuplicateAndMissingRequiredSections) {
    const TinyScene s = make_tiny_scene();
    format::KilnWriter dup = make_writer(s);
    dup.add(SectionKind::Lights, std::span<const format::Light>(s.lights));
    std::vector<uint8_t> bytes;
    ASSERT_TRUE(dup.to_bytes(bytes).ok());
    KILN_EXPECT_REJECTED(bytes, "duplicate");

    format::KilnWriter missing;
    missing.add(SectionKind::SceneSettings, std::span<const format::SceneSettings>(&s.settings, 1));
    missing.add(SectionKind::StringTable, std::span<const uint8_t>(s.strings));
    missing.add(SectionKind::BvhNodes, std::span<const format::BvhNode>(s.nodes));
    ASSERT_TRUE(missing.to_bytes(bytes).ok());
    KILN_EXPECT_REJECTED(bytes, "Materials");
}

TEST(FormatValidation, RejectsWrongStride) {
    const TinyScene s = make_tiny_scene();
    format::KilnWriter w;
    w.add_section(SectionKind::SceneSettings, &s.settings, 1, sizeof(s.settings));
    w.add_section(SectionKind::Materials, s.materials.data(), 2, 168); // 336 bytes as 2 x 168
    std::vector<uint8_t> bytes;
    ASSERT_TRUE(w.to_bytes(bytes).ok());
    KILN_EXPECT_REJECTED(bytes, "stride");
}

} // namespace
} // namespace kiln::test
