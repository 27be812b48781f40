#pragma once
/// \file
/// Paths for tests: the repository, the build tree and the shared assets (which may be absent).

#include <cctype>
#include <filesystem>
#include <string>

namespace kiln::test {

inline std::filesystem::path source_dir() { return KILN_SOURCE_DIR; }
inline std::filesystem::path binary_dir() { return KILN_BINARY_DIR; }

/// `../shared/assets` beside the repository, or empty when it is missing.
inline std::filesystem::path shared_assets() {
    const std::filesystem::path p = KILN_SHARED_ASSETS_DIR;
    return std::filesystem::is_directory(p) ? p : std::filesystem::path{};
}

/// Skips the current test with a clear message when the shared assets are missing.
#define KILN_REQUIRE_ASSETS(path_var)                                                              \
    const std::filesystem::path path_var = ::kiln::test::shared_assets();                          \
    if (path_var.empty())                                                                          \
    GTEST_SKIP() << "shared assets not found at " KILN_SHARED_ASSETS_DIR                           \
                    " (place the shared/ folder beside the repository to run this test)"

/// A GoogleTest parameter name from a file path ("scenes/cornell.json" -> "scenes_cornell_json").
inline std::string param_name(const std::string& path) {
    std::string out;
    for (const char c : path) out += std::isalnum(static_cast<unsigned char>(c)) ? c : '_';
    return out;
}

/// A fresh temporary directory for one test.
inline std::filesystem::path temp_dir(const std::string& name) {
    const std::filesystem::path p = std::filesystem::temp_directory_path() / ("kiln-test-" + name);
    std::filesystem::remove_all(p);
    std::filesystem::create_directories(p);
    return p;
}

} // namespace kiln::test
