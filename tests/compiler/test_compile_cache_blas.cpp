// The compile cache's blas-sections entries (compiler/compile_cache_blas.h): each instanced mesh
// as the .kiln stores it, written to a warm compile's output from the entry file, byte-identical
// to the file compiled without the cache; bad entries rebuilt with a warning.

#include "compiler/compile.h"
#include "compiler/compile_cache.h"
#include "format/reader.h"
#include "tests/compiler/compile_cache_test_support.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <thread>
#include <tuple>
#include <utility>

#include <fcntl.h>
#include <unistd.h>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

namespace {

using namespace kiln::test::cache;
using kiln::compiler::CacheKey;
using kiln::compiler::CompileCache;

/// SOURCE_DATE_EPOCH set for the scope (BvhInfo::build_seconds written as 0).
struct Reproducible {
    Reproducible() { ::setenv("SOURCE_DATE_EPOCH", "0", 1); }
    ~Reproducible() { ::unsetenv("SOURCE_DATE_EPOCH"); }
};

/// Compiles `scene` without the cache, cold into `cache` and warm from it, expecting the three
/// files identical and the warm compile to have read every Blas from its blas-sections entry;
/// returns the warm report.
CompileReport expect_identical(const TempDir& dir, const std::string& scene, const fs::path& cache,
                               const CompileOptions& options = {}, const char* what = "") {
    const CompileReport none = compile(dir, scene, "none.kiln", "", options);
    const CompileReport cold = compile(dir, scene, "cold.kiln", cache.string(), options);
    const CompileReport warm = compile(dir, scene, "warm.kiln", cache.string(), options);
    EXPECT_GE(cold.unique_meshes, 1u) << what;
    EXPECT_EQ(counts(cold, CacheKind::BlasSections).stored, cold.unique_meshes) << what;
    EXPECT_EQ(counts(warm, CacheKind::BlasSections).hits, cold.unique_meshes) << what;
    EXPECT_EQ(warm.cache.total().misses, 0u) << what;
    EXPECT_EQ(warm.cache.total().hits, warm_hits(cold)) << what;
    EXPECT_TRUE(warm.warnings.empty()) << what;
    EXPECT_EQ(warm.lights, none.lights) << what;
    EXPECT_EQ(warm.stored_triangles, none.stored_triangles) << what;
    EXPECT_EQ(warm.effective_triangles, none.effective_triangles) << what;
    const std::string none_bytes = read_bytes(dir.path() / "none.kiln");
    EXPECT_GT(none_bytes.size(), 1000u) << what;
    EXPECT_TRUE(none_bytes == read_bytes(dir.path() / "cold.kiln")) << what;
    EXPECT_TRUE(none_bytes == read_bytes(dir.path() / "warm.kiln")) << what;
    return warm;
}

TEST(CompileCacheBlas, WarmInstancedMeshesComeWholeFromTheirSectionsEntries) {
    // Camera edit: the quad (emissive: its triangles are lights in every placement) and the
    // tetrahedron (placed mirrored) come from their entries; their rows, trees and layouts are
    // not read.
    TempDir dir;
    const fs::path cache = dir.path() / "cache";
    Reproducible reproducible;
    const CompileReport warm = expect_identical(dir, scene_text({}), cache);
    EXPECT_EQ(warm.unique_meshes, 2u);
    EXPECT_GT(warm.lights, 2u);
    for (const CacheKind k : {CacheKind::MeshTriangles, CacheKind::BlasTree, CacheKind::TreeLayouts})
        EXPECT_EQ(counts(warm, k).hits + counts(warm, k).misses, 0u) << kiln::compiler::cache_kind_name(k);
    SceneEdit camera;
    camera.eye_x = 1.5f;
    const CompileReport edited = compile(dir, scene_text(camera), "camera.kiln", cache.string());
    EXPECT_EQ(edited.cache.total().misses, 0u);
    compile(dir, scene_text(camera), "camera-none.kiln", "");
    EXPECT_TRUE(read_bytes(dir.path() / "camera.kiln") == read_bytes(dir.path() / "camera-none.kiln"));
}

TEST(CompileCacheBlas, BuilderAndLayoutOptionsAreByteIdentical) {
    // SBVH (triangles copied into several leaves: the entry keeps which copy is the first), no
    // wide tree, compressed sections (the pieces joined for zstd): each with its own entries.
    TempDir dir;
    Reproducible reproducible;
    CompileOptions sbvh;
    sbvh.bvh_builder = "sbvh";
    CompileOptions narrow;
    narrow.wide_bvh = false;
    CompileOptions compressed;
    compressed.compress = true;
    int n = 0;
    for (const auto& [options, what] : {std::pair{sbvh, "sbvh"}, std::pair{narrow, "no wide bvh"},
                                        std::pair{compressed, "compress"}})
        expect_identical(dir, scene_text({}), dir.path() / ("cache" + std::to_string(n++)), options, what);
}

/// Writes a glTF quad with a second uv set read by its base colour texture and a normal map (both
/// `image`, copied in), so that its rows have second uvs and tangents.
fs::path write_uv1_quad(const fs::path& dir, const fs::path& image) {
    fs::copy_file(image, dir / "uv1.png", fs::copy_options::overwrite_existing);
    const float positions[12] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0};
    const float uv0[8] = {0, 0, 1, 0, 1, 1, 0, 1};
    const float uv1[8] = {0.5f, 0, 1, 0, 1, 0.5f, 0.5f, 0.5f};
    const uint16_t indices[6] = {0, 1, 2, 0, 2, 3};
    std::vector<char> bin(sizeof(positions) + sizeof(uv0) + sizeof(uv1) + sizeof(indices));
    std::memcpy(bin.data(), positions, sizeof(positions));
    std::memcpy(bin.data() + 48, uv0, sizeof(uv0));
    std::memcpy(bin.data() + 80, uv1, sizeof(uv1));
    std::memcpy(bin.data() + 112, indices, sizeof(indices));
    std::ofstream(dir / "uv1.bin", std::ios::binary).write(bin.data(), static_cast<std::streamsize>(bin.size()));
    const fs::path p = dir / "uv1.gltf";
    std::ofstream(p) << R"({"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
 "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "TEXCOORD_0": 1, "TEXCOORD_1": 2}, "indices": 3, "material": 0}]}],
 "materials": [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0, "texCoord": 1}}, "normalTexture": {"index": 0}}],
 "buffers": [{"uri": "uv1.bin", "byteLength": 124}],
 "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 112}, {"buffer": 0, "byteOffset": 112, "byteLength": 12}],
 "accessors": [{"bufferView": 0, "byteOffset": 0, "componentType": 5126, "count": 4, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]},
  {"bufferView": 0, "byteOffset": 48, "componentType": 5126, "count": 4, "type": "VEC2"},
  {"bufferView": 0, "byteOffset": 80, "componentType": 5126, "count": 4, "type": "VEC2"},
  {"bufferView": 1, "byteOffset": 0, "componentType": 5123, "count": 6, "type": "SCALAR"}],
 "images": [{"uri": "uv1.png"}], "textures": [{"source": 0}]})";
    return p;
}

TEST(CompileCacheBlas, MeshesWithAndWithoutTangentsColoursAndSecondUvsAreByteIdentical) {
    // Tangents, colours and second uvs are written for every triangle once any mesh has them:
    // a Blas without them gets fill rows (zeros, white) beside the entries' own rows. One
    // placement of the quad overrides its material with an emissive one (its lights are read
    // from the entry's rows).
    const fs::path assets = KILN_SHARED_ASSETS_DIR;
    const fs::path colours = assets / "gltf/BoxVertexColors/BoxVertexColors.gltf";
    const fs::path png = assets / "gltf/BoxTextured/CesiumLogoFlat.png";
    for (const fs::path& p : {colours, png})
        if (!fs::exists(p)) GTEST_SKIP() << "SKIP: " << p << " missing (shared assets)";
    TempDir dir;
    const fs::path uv1 = write_uv1_quad(dir.path(), png);
    const auto placed = [](const fs::path& file, const char* type, const char* material, int x) {
        return std::string(R"({"TYPE": ")") + type + R"(", "FILE": ")" + file.string() + R"(", )" +
               (material[0] != 0 ? std::string(R"("MATERIAL": ")") + material + R"(", )" : std::string()) +
               R"("TRANS": [)" + std::to_string(x) + R"(, 0, 0], "ROTAT": [0, 30, 0], "SCALE": [1, 1, 1]})";
    };
    const std::string quad = kSource + "/scenes/instancing/quad.obj";
    const std::string tetra = kSource + "/scenes/instancing/tetra.obj";
    std::string objects;
    for (int copy = 0; copy < 2; ++copy) {
        const int x = 15 * copy;
        objects += placed(colours, "gltf", "", x) + ",\n" + placed(uv1, "gltf", "", x + 4) + ",\n" +
                   placed(tetra, "mesh", "white", x + 8) + ",\n" +
                   placed(quad, "mesh", copy == 0 ? "white" : "light", x + 12) + ",\n";
    }
    const std::string scene = R"({"Materials": {
  "light": {"TYPE": "Emitting", "RGB": [1, 0.9, 0.8], "EMITTANCE": 5.0},
  "white": {"TYPE": "Diffuse", "RGB": [0.8, 0.8, 0.8]}},
 "Camera": {"RES": [16, 16], "FOVY": 40.0, "ITERATIONS": 4, "DEPTH": 4, "FILE": "mixed",
            "EYE": [15, 5, 30], "LOOKAT": [15, 0, 0], "UP": [0, 1, 0]},
 "Objects": [)" + objects + R"({"TYPE": "cube", "MATERIAL": "white", "TRANS": [0, -1, 0], "ROTAT": [0, 0, 0], "SCALE": [60, 0.1, 60]}]})";
    Reproducible reproducible;
    const CompileReport warm = expect_identical(dir, scene, dir.path() / "cache");
    EXPECT_EQ(warm.unique_meshes, 4u) << "every mesh placed twice is one Blas";
    EXPECT_GE(warm.lights, 2u) << "the quad placed with the emissive material";
    kiln::format::KilnFile file; // validated on open
    const kiln::Status s = kiln::format::KilnFile::open((dir.path() / "warm.kiln").string(), file);
    ASSERT_TRUE(s.ok()) << s.message();
    const size_t rows = file.section<kiln::format::TrianglePositions>(kiln::format::SectionKind::TrianglePositions).size();
    EXPECT_EQ(file.section<kiln::format::TriangleTangents>(kiln::format::SectionKind::TriangleTangents).size(), rows);
    EXPECT_EQ(file.section<kiln::format::TriangleColors>(kiln::format::SectionKind::TriangleColors).size(), rows);
    EXPECT_EQ(file.section<kiln::format::TriangleUvSet1>(kiln::format::SectionKind::TriangleUvSet1).size(), rows);
    CompileOptions sbvh;
    sbvh.bvh_builder = "sbvh";
    expect_identical(dir, scene, dir.path() / "cache-sbvh", sbvh, "sbvh");
}

/// The key of the entry file `entry` (its name is the key's 32 hex digits, high half first).
CacheKey key_of_entry(const fs::path& entry) {
    const std::string hex = entry.stem().string();
    CacheKey key;
    key.hi = std::stoull(hex.substr(0, 16), nullptr, 16);
    key.lo = std::stoull(hex.substr(16, 16), nullptr, 16);
    return key;
}

/// Flips a byte in the middle of the file `p` (inside the rows of a blas-sections entry).
void flip_middle_byte(const fs::path& p) {
    std::fstream f(p, std::ios::in | std::ios::out | std::ios::binary);
    const auto at = static_cast<std::streamoff>(fs::file_size(p) / 2);
    f.seekg(at);
    const int c = f.get();
    f.seekp(at);
    f.put(static_cast<char>(c ^ 0x10));
}

/// The two blas-sections entries in `cache`, the smaller file first.
std::pair<fs::path, fs::path> small_and_large_entries(const fs::path& cache) {
    std::vector<fs::path> e = entries_of(cache, CacheKind::BlasSections);
    EXPECT_EQ(e.size(), 2u);
    if (e.size() != 2) return {};
    if (fs::file_size(e[0]) > fs::file_size(e[1])) std::swap(e[0], e[1]);
    return {e[0], e[1]};
}

/// An ASCII PLY grid of n x n vertices (2 (n - 1)^2 triangles) over a bumpy height field.
std::string grid_ply(int n, float bump) {
    std::string out = "ply\nformat ascii 1.0\nelement vertex " + std::to_string(n * n) +
                      "\nproperty float x\nproperty float y\nproperty float z\nelement face " +
                      std::to_string(2 * (n - 1) * (n - 1)) + "\nproperty list uchar int vertex_indices\nend_header\n";
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i)
            out += std::to_string(i * 0.05f) + " " + std::to_string(bump * std::sin(i * 0.3f) * std::cos(j * 0.2f)) + " " +
                   std::to_string(j * 0.05f) + "\n";
    for (int j = 0; j + 1 < n; ++j) {
        for (int i = 0; i + 1 < n; ++i) {
            const int v = j * n + i;
            out += "3 " + std::to_string(v) + " " + std::to_string(v + 1) + " " + std::to_string(v + n) + "\n";
            out += "3 " + std::to_string(v + 1) + " " + std::to_string(v + n + 1) + " " + std::to_string(v + n) + "\n";
        }
    }
    return out;
}

/// Two grids placed twice each, whose blas-sections entries are large enough (1-2 MB) to be
/// checked on a thread of their own: the larger one white, the smaller one emissive (its rows are
/// read for its lights).
std::string grid_scene(const TempDir& dir) {
    write_text(dir.path() / "large.ply", grid_ply(80, 0.2f));
    write_text(dir.path() / "small.ply", grid_ply(70, 0.3f));
    const auto placed = [&](const char* file, const char* material, int x) {
        return R"({"TYPE": "mesh", "FILE": ")" + (dir.path() / file).string() + R"(", "MATERIAL": ")" + material +
               R"(", "TRANS": [)" + std::to_string(x) + R"(, 0, 0], "ROTAT": [0, 0, 0], "SCALE": [1, 1, 1]})";
    };
    return R"({"Materials": {"white": {"TYPE": "Diffuse", "RGB": [0.8, 0.8, 0.8]},
  "light": {"TYPE": "Emitting", "RGB": [1, 1, 1], "EMITTANCE": 2.0}},
 "Camera": {"RES": [16, 16], "FOVY": 40.0, "ITERATIONS": 4, "DEPTH": 4, "FILE": "grids", "EYE": [4, 3, 8], "LOOKAT": [4, 0, 0], "UP": [0, 1, 0]},
 "Objects": [)" + placed("large.ply", "white", 0) + "," + placed("large.ply", "white", 5) + "," +
           placed("small.ply", "light", 10) + "," + placed("small.ply", "light", 15) + R"(,
  {"TYPE": "cube", "MATERIAL": "white", "TRANS": [0, -1, 0], "ROTAT": [0, 0, 0], "SCALE": [40, 0.1, 40]}]})";
}

/// Compiles `scene` once more from `cache` after damage, expecting `bad` blas-sections entries
/// rebuilt with one warning each and the file of the first compile (a.kiln); then once more,
/// clean.
void expect_rebuilt(const TempDir& dir, const std::string& scene, const fs::path& cache, uint64_t bad,
                    const char* what) {
    const CompileReport r = compile(dir, scene, "b.kiln", cache.string());
    EXPECT_EQ(counts(r, CacheKind::BlasSections).rebuilt, bad) << what;
    EXPECT_EQ(counts(r, CacheKind::BlasSections).hits + counts(r, CacheKind::BlasSections).misses, 2u) << what;
    ASSERT_EQ(r.warnings.size(), bad) << what;
    for (const std::string& w : r.warnings) {
        EXPECT_NE(w.find("blas-sections"), std::string::npos) << w;
        EXPECT_NE(w.find("removed and rebuilt"), std::string::npos) << w;
    }
    EXPECT_TRUE(read_bytes(dir.path() / "a.kiln") == read_bytes(dir.path() / "b.kiln")) << what;
    const CompileReport again = compile(dir, scene, "c.kiln", cache.string());
    EXPECT_EQ(again.cache.total().misses, 0u) << what;
    EXPECT_TRUE(again.warnings.empty()) << what;
    EXPECT_TRUE(read_bytes(dir.path() / "a.kiln") == read_bytes(dir.path() / "c.kiln")) << what;
}

TEST(CompileCacheBlas, DamagedSmallSectionsEntriesAreRebuiltAsTheyAreOpened) {
    // Entries under 1 MiB (the quad's and the tetrahedron's) are checked whole as they are opened.
    TempDir dir;
    const fs::path cache = dir.path() / "cache";
    const std::string scene = scene_text({});
    compile(dir, scene, "a.kiln", cache.string());
    auto [quad, tetra] = small_and_large_entries(cache);
    fs::resize_file(quad, fs::file_size(quad) - 10);
    fs::resize_file(tetra, 30); // shorter than an entry header
    expect_rebuilt(dir, scene, cache, 2, "truncated");
    std::tie(quad, tetra) = small_and_large_entries(cache);
    flip_middle_byte(quad);
    flip_middle_byte(tetra);
    expect_rebuilt(dir, scene, cache, 2, "flipped bytes");
}

TEST(CompileCacheBlas, CorruptSectionsEntryFoundAfterTheWriteIsRebuiltAndTheFileWrittenAgain) {
    // A large blas-sections entry's payload hash is checked on another thread while the output is
    // written (CompileCache::Read::Deferred), and the output is kept only once it passed: a byte
    // flipped in the rows of the white grid (whose rows nothing else reads) is found then, the
    // entry removed, and the compile runs again without it, to the same file.
    TempDir dir;
    const fs::path cache = dir.path() / "cache";
    const std::string scene = grid_scene(dir);
    compile(dir, scene, "a.kiln", cache.string());
    flip_middle_byte(small_and_large_entries(cache).second);
    expect_rebuilt(dir, scene, cache, 1, "white grid");
}

TEST(CompileCacheBlas, CorruptSectionsEntryWhoseRowsTheLightsReadIsFoundBeforeThem) {
    // The smaller grid is emissive: its rows are read for its lights, after every entry was
    // checked; the flipped byte is found there, and both damaged entries are rebuilt in the one
    // second run.
    TempDir dir;
    const fs::path cache = dir.path() / "cache";
    const std::string scene = grid_scene(dir);
    compile(dir, scene, "a.kiln", cache.string());
    flip_middle_byte(small_and_large_entries(cache).first);
    expect_rebuilt(dir, scene, cache, 1, "emissive grid");
    const auto [emissive, white] = small_and_large_entries(cache);
    flip_middle_byte(emissive);
    flip_middle_byte(white);
    expect_rebuilt(dir, scene, cache, 2, "both grids");
}

TEST(CompileCacheBlas, StreamedOutputIsCheckedBeforeItsFirstByte) {
    // A stream cannot take bytes back: with a corrupt entry nothing goes out before the check,
    // and the second run streams the right file.
    TempDir dir;
    const fs::path cache = dir.path() / "cache";
    const std::string scene = grid_scene(dir);
    compile(dir, scene, "a.kiln", cache.string());
    flip_middle_byte(small_and_large_entries(cache).second);
    const size_t size = fs::file_size(dir.path() / "a.kiln");
    int ends[2];
    ASSERT_EQ(::pipe(ends), 0);
    std::string streamed;
    std::thread reader([&] {
        char chunk[65536];
        for (ssize_t n; (n = ::read(ends[0], chunk, sizeof(chunk))) > 0;) streamed.append(chunk, static_cast<size_t>(n));
    });
    const CompileReport r = compile(dir, scene, "/dev/fd/" + std::to_string(ends[1]), cache.string());
    ::close(ends[1]);
    reader.join();
    ::close(ends[0]);
    EXPECT_EQ(counts(r, CacheKind::BlasSections).rebuilt, 1u);
    EXPECT_EQ(streamed.size(), size);
    EXPECT_TRUE(streamed == read_bytes(dir.path() / "a.kiln"));
}

TEST(CompileCacheBlas, SectionsEntryOfAnotherLayoutIsRebuilt) {
    // A whole, checksummed entry under the right key whose payload is not the layout the compiler
    // writes (another build's, or a bug's) is rejected like a damaged one.
    TempDir dir;
    const fs::path cache = dir.path() / "cache";
    const std::string scene = scene_text({});
    compile(dir, scene, "a.kiln", cache.string());
    const std::vector<fs::path> entries = entries_of(cache, CacheKind::BlasSections);
    ASSERT_EQ(entries.size(), 2u);
    {
        std::string why;
        const auto c = CompileCache::open(cache.string(), kiln::compiler::kDefaultCacheSizeLimit, why);
        ASSERT_NE(c, nullptr) << why;
        const std::vector<uint8_t> junk(200, 3);
        c->store(CacheKind::BlasSections, key_of_entry(entries[0]), junk);
    }
    const CompileReport r = compile(dir, scene, "b.kiln", cache.string());
    EXPECT_EQ(counts(r, CacheKind::BlasSections).rebuilt, 1u);
    ASSERT_EQ(r.warnings.size(), 1u);
    EXPECT_NE(r.warnings[0].find("not Blas sections of the expected layout"), std::string::npos) << r.warnings[0];
    EXPECT_TRUE(read_bytes(dir.path() / "a.kiln") == read_bytes(dir.path() / "b.kiln"));
}

} // namespace
