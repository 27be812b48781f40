// kiln-render's up-front checks: numeric options in words, the host memory a render needs against
// an injected "available" figure, output paths, and what a file that is not a .kiln is.

#include "runtime/app/memory_check.h"
#include "runtime/app/option_checks.h"
#include "runtime/app/output_paths.h"
#include "runtime/host/file_kind.h"
#include "tests/test_support.h"

#include <gtest/gtest.h>

#include <fstream>
#include <string_view>

namespace kiln {
namespace {

bool contains(const std::string& text, std::string_view part) {
    return text.find(part) != std::string::npos;
}

TEST(OptionChecks, IntegersInRangeAreAccepted) {
    EXPECT_EQ(app::check_integer("1", 1, 10), "");
    EXPECT_EQ(app::check_integer("10", 1, 10), "");
    EXPECT_EQ(app::check_integer("0", 0, 10), "");
}

TEST(OptionChecks, BadIntegersSayWhatIsExpected) {
    const std::string zero = app::check_integer("0", 1, 4294967295u, "samples per pixel");
    EXPECT_EQ(zero, "must be a positive integer up to 4294967295 (samples per pixel), got '0'");
    EXPECT_TRUE(contains(app::check_integer("-1", 0, 100), "a non-negative integer up to 100"));
    EXPECT_TRUE(contains(app::check_integer("abc", 1, 100), "got 'abc'"));
    EXPECT_TRUE(contains(app::check_integer("99999999999999999999999", 1, 100), "up to 100"));
    EXPECT_TRUE(contains(app::check_integer("5", 10, 20), "an integer from 10 to 20"));
    EXPECT_FALSE(contains(zero, "1797693")); // never CLI11's double range
}

TEST(OptionChecks, Seconds) {
    EXPECT_EQ(app::check_seconds("0.5", false), "");
    EXPECT_EQ(app::check_seconds("0", true), "");
    EXPECT_TRUE(contains(app::check_seconds("0", false), "a positive number of seconds"));
    EXPECT_TRUE(contains(app::check_seconds("-1", true), "zero or a positive number"));
    EXPECT_FALSE(app::check_seconds("inf", true).empty());
    EXPECT_FALSE(app::check_seconds("3s", true).empty());
}

TEST(OptionChecks, ResolutionNamesTheLimit) {
    uint32_t w = 0, h = 0;
    EXPECT_EQ(app::parse_resolution("800x600", w, h), "");
    EXPECT_EQ(w, 800u);
    EXPECT_EQ(h, 600u);
    EXPECT_EQ(app::parse_resolution("65536X65536", w, h), "");
    EXPECT_TRUE(contains(app::parse_resolution("100000x100000", w, h), "at most 65536 pixels"));
    EXPECT_TRUE(contains(app::parse_resolution("0x10", w, h), "two positive integers"));
    EXPECT_TRUE(contains(app::parse_resolution("10x", w, h), "WIDTHxHEIGHT"));
    EXPECT_TRUE(contains(app::parse_resolution("-5x5", w, h), "WIDTHxHEIGHT"));
}

TEST(MemoryCheck, NeedCountsFilmOutputAndCheckpoint) {
    // 10x10 pixels, 3 AOV floats: 6 floats per pixel.
    const app::HostMemoryNeed cpu_png = app::host_memory_need(10, 10, 3, true, false, 0);
    EXPECT_EQ(cpu_png.film, 100u * 6 * 4);
    EXPECT_EQ(cpu_png.output, 100u * 6 * 4 + 2 * 100u * 3);
    EXPECT_EQ(cpu_png.checkpoint, 0u);
    const app::HostMemoryNeed gpu_exr = app::host_memory_need(10, 10, 3, false, true, 3);
    EXPECT_EQ(gpu_exr.film, 0u);
    EXPECT_EQ(gpu_exr.output, 3 * 100u * 6 * 4);
    EXPECT_EQ(gpu_exr.checkpoint, 3 * 100u * 6 * 4); // --checkpoint and --resume
}

TEST(MemoryCheck, A65536SquareFilmIsRefusedWithTheBytes) {
    const app::HostMemoryNeed need = app::host_memory_need(65536, 65536, 0, true, false, 0);
    const uint64_t available = uint64_t{24} << 30; // 24 GiB, injected
    const Status s = app::check_host_memory(need, available, "test", "a 65536x65536 render");
    ASSERT_FALSE(s.ok());
    EXPECT_TRUE(contains(s.message(), std::to_string(need.total()) + " bytes")) << s.message();
    EXPECT_TRUE(contains(s.message(), std::to_string(available) + " bytes")) << s.message();
    EXPECT_TRUE(contains(s.message(), "65536x65536")) << s.message();
    EXPECT_TRUE(app::check_host_memory(need, need.total(), "test", "x").ok());
}

TEST(MemoryCheck, AvailableMemoryIsKnown) {
    std::string source;
    const uint64_t bytes = app::available_host_memory(source);
    EXPECT_GT(bytes, 0u);
    EXPECT_FALSE(source.empty());
}

TEST(OutputPaths, MessagesLeadWithTheOption) {
    const auto dir = test::temp_dir("output-paths");
    EXPECT_TRUE(app::check_output_path("-o", (dir / "a.png").string(), "").ok());
    const Status is_dir = app::check_output_path("-o", dir.string(), "");
    ASSERT_FALSE(is_dir.ok());
    EXPECT_EQ(is_dir.message().rfind("-o " + dir.string(), 0), 0u) << is_dir.message();
    const Status missing =
        app::check_output_path("--stats-json", (dir / "nope" / "s.json").string(), "");
    ASSERT_FALSE(missing.ok());
    EXPECT_TRUE(contains(missing.message(), "does not exist")) << missing.message();
    EXPECT_EQ(missing.message().rfind("--stats-json ", 0), 0u) << missing.message();
}

TEST(FileKindAdvice, EachKindNamesItsTool) {
    using format::FileKind;
    EXPECT_EQ(host::explain_non_kiln(FileKind::Kiln), "");
    EXPECT_EQ(host::explain_non_kiln(FileKind::Unknown), "");
    EXPECT_TRUE(contains(host::explain_non_kiln(FileKind::Json), "kiln-compile SCENE.json"));
    for (const FileKind mesh : {FileKind::Glb, FileKind::Obj, FileKind::Ply}) {
        EXPECT_TRUE(contains(host::explain_non_kiln(mesh), "name the model in a scene JSON"));
    }
    for (const FileKind image :
         {FileKind::Png, FileKind::Jpeg, FileKind::RadianceHdr, FileKind::OpenExr}) {
        EXPECT_TRUE(contains(host::explain_non_kiln(image), "--env"));
    }
}

TEST(FileKindAdvice, ReadsTheFile) {
    const auto dir = test::temp_dir("file-kind");
    const std::string path = (dir / "scene.json").string();
    std::ofstream(path) << "{ \"Objects\": [] }";
    EXPECT_TRUE(contains(host::describe_non_kiln_file(path), "JSON text"));
    EXPECT_EQ(host::describe_non_kiln_file((dir / "missing.kiln").string()), "");
}

} // namespace
} // namespace kiln
