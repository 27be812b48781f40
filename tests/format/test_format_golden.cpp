/// The golden files: the tiny scene written by KilnWriter must match tests/data/golden_tiny.kiln
/// byte for byte, the two-level scene tests/data/golden_instanced.kiln. A deliberate layout change
/// regenerates them: KILN_UPDATE_GOLDEN=1 ctest -R Golden (format/SPEC.md, "Golden file").

#include "tests/format/instanced_scene.h"
#include "tests/format/tiny_scene.h"
#include "tests/test_support.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <iterator>

namespace kiln::test {
namespace {

std::filesystem::path golden_path() { return source_dir() / "tests" / "data" / "golden_tiny.kiln"; }
std::filesystem::path instanced_golden_path() { return source_dir() / "tests" / "data" / "golden_instanced.kiln"; }

/// Where byte `offset` of `bytes` lies, for a readable failure.
std::string locate(const std::vector<uint8_t>& bytes, uint64_t offset) {
    if (offset < sizeof(format::FileHeader)) return "the header";
    const format::FileHeader h = header_of(bytes);
    const uint64_t table_end = h.section_table_offset + uint64_t{h.section_count} * sizeof(format::SectionEntry);
    if (offset >= h.section_table_offset && offset < table_end) {
        return "section table row " + std::to_string((offset - h.section_table_offset) / sizeof(format::SectionEntry));
    }
    for (uint32_t i = 0; i < h.section_count; ++i) {
        const format::SectionEntry e = entry_of(bytes, i);
        if (offset >= e.offset && offset < e.offset + e.stored_size) {
            return format::section_kind_name(e.kind) + " +" + std::to_string(offset - e.offset);
        }
    }
    return "padding";
}

/// `bytes` must equal the checked-in file `path`; KILN_UPDATE_GOLDEN=1 rewrites it instead.
void expect_golden(const std::filesystem::path& path, const std::vector<uint8_t>& bytes) {
    const char* update = std::getenv("KILN_UPDATE_GOLDEN");
    if (update != nullptr && std::string(update) == "1") {
        const Status st = format::write_file_atomically(path.string(), bytes);
        ASSERT_TRUE(st.ok()) << st.message();
        GTEST_SKIP() << "regenerated " << path << " (" << bytes.size() << " bytes)";
    }
    std::ifstream in(path, std::ios::binary);
    ASSERT_TRUE(in) << path << " missing; regenerate with KILN_UPDATE_GOLDEN=1";
    const std::vector<uint8_t> golden((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (golden == bytes) return;
    size_t first = 0;
    while (first < golden.size() && first < bytes.size() && golden[first] == bytes[first]) ++first;
    FAIL() << path << ": written " << bytes.size() << " bytes, golden " << golden.size()
           << "; first difference at byte " << first << " (" << locate(bytes, first) << "). If the layout changed "
           << "on purpose, bump the format version, update format/SPEC.md and regenerate with KILN_UPDATE_GOLDEN=1.";
}

TEST(FormatGolden, TinySceneMatchesTheCheckedInBytes) { expect_golden(golden_path(), to_bytes(make_tiny_scene())); }

/// The two-level scene of tests/format/instanced_scene.h (format 1.5): kiln-dump's instancing
/// tests read it, and a reader of another language can check its two-level support against it.
TEST(FormatGolden, InstancedSceneMatchesTheCheckedInBytes) {
    expect_golden(instanced_golden_path(), to_bytes(make_instanced_scene()));
}

TEST(FormatGolden, CheckedInFileOpensAndValidates) {
    format::KilnFile f;
    const Status st = format::KilnFile::open(golden_path().string(), f);
    ASSERT_TRUE(st.ok()) << st.message();
    EXPECT_EQ(f.header().version_major, format::kVersionMajor);
    EXPECT_EQ(f.section<format::BvhNode>(format::SectionKind::BvhNodes).size(), 6u);
    EXPECT_STREQ(f.string(f.settings().output_name), "golden_tiny");
}

TEST(FormatGolden, CheckedInInstancedFileOpensAndValidates) {
    format::KilnFile f;
    const Status st = format::KilnFile::open(instanced_golden_path().string(), f);
    ASSERT_TRUE(st.ok()) << st.message();
    EXPECT_EQ(f.section<format::Instance>(format::SectionKind::Instances).size(), 3u);
    EXPECT_EQ(f.section<format::Blas>(format::SectionKind::Blas).size(), 2u);
}

} // namespace
} // namespace kiln::test
