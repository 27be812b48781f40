/// format/file_kind.h: files recognised by their first bytes, whatever their name.

#include "format/file_kind.h"
#include "format/kiln_format.h"

#include <gtest/gtest.h>

#include <string>
#include <string_view>

namespace kiln::test {
namespace {

using format::FileKind;

FileKind kind_of(std::string_view head) {
    return format::detect_file_kind(
        std::span<const uint8_t>(reinterpret_cast<const uint8_t*>(head.data()), head.size()));
}

TEST(FileKind, MagicNumbers) {
    const std::string kiln(reinterpret_cast<const char*>(format::kMagic), sizeof(format::kMagic));
    EXPECT_EQ(kind_of(kiln + std::string(8, '\0')), FileKind::Kiln);
    EXPECT_EQ(kind_of(std::string("glTF\x02\0\0\0", 8)), FileKind::Glb);
    EXPECT_EQ(kind_of("\x89PNG\r\n\x1a\n...."), FileKind::Png);
    EXPECT_EQ(kind_of("\xFF\xD8\xFF\xE0"), FileKind::Jpeg);
    EXPECT_EQ(kind_of("#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n"), FileKind::RadianceHdr);
    EXPECT_EQ(kind_of("#?RGBE\n"), FileKind::RadianceHdr);
    EXPECT_EQ(kind_of(std::string("\x76\x2F\x31\x01\x02\0\0\0", 8)), FileKind::OpenExr);
    EXPECT_EQ(kind_of("ply\nformat ascii 1.0\n"), FileKind::Ply);
}

TEST(FileKind, TextFormats) {
    EXPECT_EQ(kind_of("\xEF\xBB\xBF  {\"Camera\": {}}"), FileKind::Json);
    EXPECT_EQ(kind_of("\n[1, 2]"), FileKind::Json);
    EXPECT_EQ(kind_of("# exported\n# by hand\nv 0 0 0\nv 1 0 0\n"), FileKind::Obj);
    EXPECT_EQ(kind_of("mtllib a.mtl\n"), FileKind::Obj);
}

TEST(FileKind, UnknownContent) {
    EXPECT_EQ(kind_of(""), FileKind::Unknown);
    EXPECT_EQ(kind_of("KILN"), FileKind::Unknown); // a truncated magic is no magic
    EXPECT_EQ(kind_of("hello world\n"), FileKind::Unknown);
    EXPECT_EQ(kind_of("v"), FileKind::Unknown); // a keyword needs what follows it
    EXPECT_STREQ(format::file_kind_description(FileKind::Unknown), "");
    EXPECT_STREQ(format::file_kind_description(FileKind::Kiln), "a compiled .kiln file");
}

} // namespace
} // namespace kiln::test
