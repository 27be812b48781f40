#pragma once
/// \file
/// What the compile cache tests share: a folder per test, compiles of a scene with every kind of
/// cached product, and the cache's counts.

#include "compiler/compile.h"
#include "compiler/compile_cache.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <unistd.h>

namespace kiln::test::cache {

namespace fs = std::filesystem;
using kiln::compiler::CacheKind;
using kiln::compiler::CompileOptions;
using kiln::compiler::CompileReport;

/// A fresh folder per test under the system temporary folder, removed afterwards.
class TempDir {
  public:
    TempDir() {
        const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
        path_ = fs::temp_directory_path() / ("kiln_cache_test_" + std::to_string(::getpid()) + "_" + info->name());
        fs::remove_all(path_);
        fs::create_directories(path_);
    }
    ~TempDir() { fs::remove_all(path_); }
    const fs::path& path() const { return path_; }

  private:
    fs::path path_;
};

inline std::string read_bytes(const fs::path& p) {
    std::ifstream f(p, std::ios::binary);
    return std::string((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}

inline void write_text(const fs::path& p, const std::string& text) {
    std::ofstream f(p, std::ios::binary);
    f << text;
}

inline const std::string kSource = KILN_SOURCE_DIR;

/// A scene with a PLY placed once (world triangles), an OBJ placed twice and another placed
/// twice (two Blas), analytic shapes and an environment map; the parameters are the edits.
struct SceneEdit {
    float eye_x = 0.0f;
    float red = 0.85f;
    float tetra_x = -3.0f;
    std::string quad = kSource + "/scenes/instancing/quad.obj";
    std::string quad_material = "light";
};

inline std::string scene_text(const SceneEdit& e) {
    const std::string tetra = kSource + "/scenes/instancing/tetra.obj";
    const std::string ply = kSource + "/tests/data/scenes/meshes/tetra.ply";
    const std::string hdr = kSource + "/tests/data/scenes/env_placeholder.hdr";
    return R"({"Materials": {
  "light": {"TYPE": "Emitting", "RGB": [1, 0.9, 0.8], "EMITTANCE": 12.0},
  "white": {"TYPE": "Diffuse", "RGB": [0.8, 0.8, 0.8]},
  "red": {"TYPE": "Diffuse", "RGB": [)" + std::to_string(e.red) + R"(, 0.3, 0.3]}},
 "Camera": {"RES": [16, 16], "FOVY": 40.0, "ITERATIONS": 4, "DEPTH": 4, "FILE": "cache_scene",
            "EYE": [)" + std::to_string(e.eye_x) + R"(, 5, 11], "LOOKAT": [0, 3.5, 0], "UP": [0, 1, 0]},
 "Objects": [
  {"TYPE": "mesh", "FILE": ")" + e.quad + R"(", "MATERIAL": ")" + e.quad_material + R"(", "TRANS": [-2, 9.9, 0], "ROTAT": [0, 0, 0], "SCALE": [2.5, 1, 2.5]},
  {"TYPE": "mesh", "FILE": ")" + e.quad + R"(", "MATERIAL": ")" + e.quad_material + R"(", "TRANS": [2.5, 9.9, -1], "ROTAT": [0, 30, 0], "SCALE": [2, 1, 3]},
  {"TYPE": "cube", "MATERIAL": "white", "TRANS": [0, 0, 0], "ROTAT": [0, 0, 0], "SCALE": [12, 0.01, 12]},
  {"TYPE": "sphere", "MATERIAL": "red", "TRANS": [3, 1, 3], "ROTAT": [0, 0, 0], "SCALE": [1, 1, 1]},
  {"TYPE": "mesh", "FILE": ")" + tetra + R"(", "MATERIAL": "white", "TRANS": [)" + std::to_string(e.tetra_x) + R"(, 0.01, 1], "ROTAT": [0, 20, 0], "SCALE": [2, 2, 2]},
  {"TYPE": "mesh", "FILE": ")" + tetra + R"(", "MATERIAL": "red", "TRANS": [3, 0.01, 1], "ROTAT": [0, -20, 0], "SCALE": [-2, 2, 2]},
  {"TYPE": "mesh", "FILE": ")" + ply + R"(", "MATERIAL": "red", "TRANS": [0, 2, -2], "ROTAT": [0, 0, 0], "SCALE": [1, 1, 1]}
 ],
 "EnvironmentMap": {"FILE": ")" + hdr + R"(", "INTENSITY": 0.5}}
)";
}

/// Compiles `scene` (text) to `out` (in `dir`, unless absolute) with the cache at `cache` (empty:
/// none) and `base`'s other options; returns the report.
inline CompileReport compile(const TempDir& dir, const std::string& scene, const std::string& out, const std::string& cache,
                             const CompileOptions& base = {}) {
    const fs::path json = dir.path() / "scene.json";
    write_text(json, scene);
    CompileOptions options = base;
    options.input = json.string();
    options.output = out.starts_with('/') ? out : (dir.path() / out).string(); // a path as is (/dev/fd/N)
    options.cache_dir = cache;
    options.threads = 2;
    CompileReport report;
    const kiln::Status s = kiln::compiler::compile_scene(options, report);
    EXPECT_TRUE(s.ok()) << s.message();
    return report;
}

inline const kiln::compiler::CacheCounts& counts(const CompileReport& r, CacheKind k) { return r.cache.kinds[static_cast<size_t>(k)]; }

/// SOURCE_DATE_EPOCH set for the scope: BvhInfo::build_seconds is written as 0, so compiles with
/// and without the cache can be compared byte for byte.
struct ReproducibleScope {
    ReproducibleScope() { ::setenv("SOURCE_DATE_EPOCH", "0", 1); }
    ~ReproducibleScope() { ::unsetenv("SOURCE_DATE_EPOCH"); }
};

/// The entry files of `kind` under the cache folder `cache`.
inline std::vector<fs::path> entries_of(const fs::path& cache, CacheKind kind) {
    std::vector<fs::path> out;
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(cache / kiln::compiler::cache_version_folder() /
                                                    kiln::compiler::cache_kind_name(kind), ec))
        out.push_back(e.path());
    return out;
}

/// Removes every blas-sections entry under `cache`, so that the next compile reads (or builds)
/// each Blas from its lower entries: its rows (mesh-triangles), tree (blas-tree) and layouts.
inline void remove_blas_sections(const fs::path& cache) {
    for (const fs::path& e : entries_of(cache, CacheKind::BlasSections)) fs::remove(e);
}

/// The entries a warm compile of the scene `cold` compiled reads: every one it stored but each
/// Blas's rows, tree and layouts (mesh-triangles, blas-tree, tree-layouts), which its
/// blas-sections entry stands for (the world tree of these scenes is too small for layouts).
inline uint64_t warm_hits(const CompileReport& cold) {
    return cold.cache.total().stored - counts(cold, CacheKind::MeshTriangles).stored -
           counts(cold, CacheKind::BlasTree).stored - counts(cold, CacheKind::TreeLayouts).stored;
}

} // namespace kiln::test::cache
