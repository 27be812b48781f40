/// \file
/// Replays the kept inputs of one fuzz target through its entry point, without libFuzzer, so the
/// plain build (and CI) re-runs every past finding (tests/fuzz/regressions/<target>/) and the seed
/// corpus (tests/fuzz/corpus/<target>/). Built once per target with KILN_FUZZ_TARGET naming it and
/// KILN_FUZZ_SUITE the GoogleTest suite. A crash or sanitizer report fails the test.

#include "tests/test_support.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size);

namespace {

/// Runs every file of tests/fuzz/<kind>/<target>/ (sorted) and returns how many ran.
size_t replay(const std::string& kind) {
    const std::filesystem::path dir = kiln::test::source_dir() / "tests/fuzz" / kind / KILN_FUZZ_TARGET;
    std::vector<std::filesystem::path> files;
    if (std::filesystem::is_directory(dir)) {
        for (const auto& e : std::filesystem::directory_iterator(dir)) {
            if (e.is_regular_file() && e.path().filename().string()[0] != '.') files.push_back(e.path());
        }
    }
    std::sort(files.begin(), files.end());
    for (const std::filesystem::path& f : files) {
        SCOPED_TRACE(f.string());
        std::ifstream in(f, std::ios::binary);
        const std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
        EXPECT_EQ(LLVMFuzzerTestOneInput(bytes.data(), bytes.size()), 0);
    }
    return files.size();
}

} // namespace

TEST(KILN_FUZZ_SUITE, EveryKeptFindingReplaysClean) {
    const size_t n = replay("regressions");
    if (n == 0) GTEST_SKIP() << "no regression inputs for " KILN_FUZZ_TARGET;
}

TEST(KILN_FUZZ_SUITE, EverySeedInputRunsClean) {
    EXPECT_GT(replay("corpus"), 0u) << "the seed corpus of " KILN_FUZZ_TARGET " is missing";
}
