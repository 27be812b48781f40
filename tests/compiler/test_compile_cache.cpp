// The compile cache (issue 18 part 2): entries checked and rebuilt, eviction, and compiles whose
// output is byte-identical with and without the cache while edits reuse what they did not touch.

#include "compiler/compile.h"
#include "compiler/compile_cache.h"
#include "compiler/compile_cache_products.h"
#include "compiler/mesh_import.h"
#include "compiler/scene_ir.h"
#include "tests/compiler/compile_cache_test_support.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <thread>
#include <vector>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

namespace fs = std::filesystem;
using kiln::compiler::CacheInfo;
using kiln::compiler::CacheKey;
using kiln::compiler::CacheKeyBuilder;
using kiln::compiler::CacheKind;
using kiln::compiler::CompileCache;
using kiln::compiler::CompileOptions;
using kiln::compiler::CompileReport;

namespace {

using namespace kiln::test::cache;

CacheKey key_of(int n) { return CacheKeyBuilder(CacheKind::WorldTree).value(n).key(); }

std::vector<uint8_t> bytes_of(size_t n, uint8_t seed) {
    std::vector<uint8_t> v(n);
    for (size_t i = 0; i < n; ++i) v[i] = static_cast<uint8_t>(seed + i * 7);
    return v;
}

std::unique_ptr<CompileCache> open_cache(const fs::path& dir, uint64_t limit = kiln::compiler::kDefaultCacheSizeLimit) {
    std::string why;
    auto cache = CompileCache::open(dir.string(), limit, why);
    EXPECT_NE(cache, nullptr) << why;
    return cache;
}

/// The only entry file of `kind` under `dir`.
fs::path only_entry(const fs::path& dir, CacheKind kind) {
    std::vector<fs::path> found;
    for (const auto& e : fs::directory_iterator(dir / kiln::compiler::cache_version_folder() / kiln::compiler::cache_kind_name(kind))) found.push_back(e.path());
    EXPECT_EQ(found.size(), 1u);
    return found.empty() ? fs::path() : found[0];
}

// --- entries ---

TEST(CompileCache, StoredEntryLoadsBackExactly) {
    TempDir dir;
    auto cache = open_cache(dir.path());
    const std::vector<uint8_t> payload = bytes_of(1000, 3);
    cache->store(CacheKind::WorldTree, key_of(1), payload);
    std::vector<uint8_t> back;
    ASSERT_TRUE(cache->load(CacheKind::WorldTree, key_of(1), back));
    EXPECT_EQ(back, payload);
    EXPECT_FALSE(cache->load(CacheKind::WorldTree, key_of(2), back)); // another key: a miss
    EXPECT_FALSE(cache->load(CacheKind::BlasTree, key_of(1), back));  // another kind: a miss
    const auto c = cache->stats().total();
    EXPECT_EQ(c.hits, 1u);
    EXPECT_EQ(c.misses, 2u);
    EXPECT_EQ(c.stored, 1u);
    EXPECT_EQ(c.rebuilt, 0u);
    EXPECT_TRUE(cache->take_warnings().empty());
}

TEST(CompileCache, KeysDependOnEveryInput) {
    const uint32_t a = 1, b = 2;
    EXPECT_NE(CacheKeyBuilder(CacheKind::WorldTree).value(a).key().hex(), CacheKeyBuilder(CacheKind::WorldTree).value(b).key().hex());
    EXPECT_NE(CacheKeyBuilder(CacheKind::WorldTree).value(a).key().hex(), CacheKeyBuilder(CacheKind::BlasTree).value(a).key().hex());
    const std::vector<uint8_t> x = bytes_of(64, 1), y = bytes_of(64, 2);
    EXPECT_NE(CacheKeyBuilder(CacheKind::TextureImage).bytes(x.data(), x.size()).key().hex(),
              CacheKeyBuilder(CacheKind::TextureImage).bytes(y.data(), y.size()).key().hex());
    EXPECT_EQ(CacheKeyBuilder(CacheKind::TextureImage).bytes(x.data(), x.size()).key().hex(),
              CacheKeyBuilder(CacheKind::TextureImage).bytes(x.data(), x.size()).key().hex());
}

TEST(CompileCache, PayloadInPartsLoadsBackWithAlignedArrays) {
    // A payload stored as parts (its large arrays written from where they are) is the payload
    // PayloadWriter would lay out with the padding before each aligned array; read back streamed
    // (its hash from the file, its pages mapped lazily) the arrays are views at 64-byte offsets
    // of the entry file.
    TempDir dir;
    auto cache = open_cache(dir.path());
    const std::vector<uint8_t> big = bytes_of(300000, 5); // more than one 256 KiB verify chunk
    std::vector<kiln::format::BvhNode> nodes(100);
    for (size_t i = 0; i < nodes.size(); ++i) nodes[i].first = static_cast<uint32_t>(i * 3);
    kiln::compiler::PayloadParts w;
    w.value(uint32_t{42});
    w.aligned_array(std::span<const uint8_t>(big));
    w.value(uint8_t{7}); // leaves the next array unaligned unless padded
    w.aligned_array(std::span<const kiln::format::BvhNode>(nodes));
    w.aligned_array(std::span<const uint32_t>());
    cache->store(CacheKind::BlasSections, key_of(3), w.parts());
    for (const CompileCache::Read read : {CompileCache::Read::Mapped, CompileCache::Read::Streamed}) {
        kiln::compiler::CachedPayload payload;
        ASSERT_TRUE(cache->load(CacheKind::BlasSections, key_of(3), payload, read));
        EXPECT_EQ(payload.bytes().size(), w.size());
        kiln::compiler::PayloadReader r(payload);
        uint32_t v = 0;
        uint8_t small = 0;
        std::span<const uint8_t> big_back;
        std::span<const kiln::format::BvhNode> nodes_back;
        std::span<const uint32_t> empty;
        ASSERT_TRUE(r.value(v) && r.aligned_view(big_back, big.size()) && r.value(small) &&
                    r.aligned_view(nodes_back, nodes.size()) && r.aligned_view(empty, 0) && r.done());
        EXPECT_EQ(v, 42u);
        EXPECT_EQ(small, 7u);
        EXPECT_TRUE(std::equal(big.begin(), big.end(), big_back.begin()));
        EXPECT_TRUE(std::equal(nodes.begin(), nodes.end(), nodes_back.begin()));
        const auto* base = payload.bytes().data() - kiln::compiler::kEntryHeaderBytes; // the file's first byte
        EXPECT_EQ((reinterpret_cast<const uint8_t*>(nodes_back.data()) - base) % 64, 0);
        const kiln::format::SectionPiece piece = payload.piece(big_back);
        EXPECT_GE(piece.fd, 0);
        EXPECT_EQ(piece.offset % 64, 0u);
    }
    EXPECT_EQ(cache->stats().total().hits, 2u);
}

/// Damages the only world-tree entry with `damage`, then expects a miss, a rebuilt count, a
/// warning naming the entry and the file gone, whether the entry is read mapped or streamed.
void expect_bad_entry_rebuilt(void (*damage)(const fs::path&), const char* why) {
    for (const CompileCache::Read read : {CompileCache::Read::Mapped, CompileCache::Read::Streamed}) {
        TempDir dir;
        auto cache = open_cache(dir.path());
        cache->store(CacheKind::WorldTree, key_of(7), bytes_of(4096, 9));
        const fs::path entry = only_entry(dir.path(), CacheKind::WorldTree);
        damage(entry);
        kiln::compiler::CachedPayload back;
        EXPECT_FALSE(cache->load(CacheKind::WorldTree, key_of(7), back, read)) << why;
        EXPECT_TRUE(back.bytes().empty()) << why;
        EXPECT_EQ(cache->stats().total().rebuilt, 1u) << why;
        const auto warnings = cache->take_warnings();
        ASSERT_EQ(warnings.size(), 1u) << why;
        EXPECT_NE(warnings[0].find(entry.filename().string()), std::string::npos) << warnings[0];
        EXPECT_NE(warnings[0].find("rebuilt"), std::string::npos) << warnings[0];
        EXPECT_FALSE(fs::exists(entry)) << why;
    }
}

TEST(CompileCache, FlippedPayloadByteIsRebuilt) {
    expect_bad_entry_rebuilt(
        [](const fs::path& p) {
            std::fstream f(p, std::ios::in | std::ios::out | std::ios::binary);
            f.seekp(1000);
            f.put('\x5a');
        },
        "flipped byte");
}

TEST(CompileCache, TruncatedEntryIsRebuilt) {
    expect_bad_entry_rebuilt([](const fs::path& p) { fs::resize_file(p, fs::file_size(p) - 100); }, "truncated");
    expect_bad_entry_rebuilt([](const fs::path& p) { fs::resize_file(p, 20); }, "shorter than the header");
    expect_bad_entry_rebuilt([](const fs::path& p) { fs::resize_file(p, 0); }, "empty");
}

TEST(CompileCache, DamagedHeaderIsRebuilt) {
    expect_bad_entry_rebuilt(
        [](const fs::path& p) {
            std::fstream f(p, std::ios::in | std::ios::out | std::ios::binary);
            f.seekp(30); // inside the payload size
            f.put('\x01');
        },
        "header");
}

TEST(CompileCache, EvictionRemovesLeastRecentlyUsedFirst) {
    TempDir dir;
    const uint64_t entry_bytes = 1000 + 56; // payload + header
    auto cache = open_cache(dir.path(), 3 * entry_bytes);
    for (int i = 0; i < 5; ++i) cache->store(CacheKind::WorldTree, key_of(i), bytes_of(1000, static_cast<uint8_t>(i)));
    // Distinct ages, entry 0 the oldest; then a hit on entry 1 makes it the most recent.
    const fs::path folder = dir.path() / kiln::compiler::cache_version_folder() / "world-tree";
    for (int i = 0; i < 5; ++i) {
        const std::string p = (folder / (key_of(i).hex() + ".entry")).string();
        const timespec times[2] = {{1000000 + i * 10, 0}, {1000000 + i * 10, 0}};
        ASSERT_EQ(::utimensat(AT_FDCWD, p.c_str(), times, 0), 0);
    }
    std::vector<uint8_t> back;
    ASSERT_TRUE(cache->load(CacheKind::WorldTree, key_of(1), back));
    cache->evict();
    CacheInfo info;
    ASSERT_TRUE(kiln::compiler::read_cache_info(dir.path().string(), info).ok());
    EXPECT_LE(info.total_bytes, 3 * entry_bytes);
    EXPECT_EQ(info.total_entries, 3u);
    EXPECT_EQ(cache->stats().evicted, 2u);
    // Entries 0 and 2 were the least recently used.
    EXPECT_FALSE(cache->load(CacheKind::WorldTree, key_of(0), back));
    EXPECT_TRUE(cache->load(CacheKind::WorldTree, key_of(1), back));
    EXPECT_FALSE(cache->load(CacheKind::WorldTree, key_of(2), back));
    EXPECT_TRUE(cache->load(CacheKind::WorldTree, key_of(3), back));
    EXPECT_TRUE(cache->load(CacheKind::WorldTree, key_of(4), back));
}

TEST(CompileCache, UnusableFolderIsRefusedWithAReason) {
    TempDir dir;
    write_text(dir.path() / "file", "not a folder");
    std::string why;
    EXPECT_EQ(CompileCache::open((dir.path() / "file" / "cache").string(), 1 << 20, why), nullptr);
    EXPECT_NE(why.find("compiling without it"), std::string::npos) << why;
}

TEST(CompileCache, DefaultFolderFollowsTheEnvironment) {
    const char* saved[3] = {std::getenv("KILN_CACHE_DIR"), std::getenv("XDG_CACHE_HOME"), std::getenv("HOME")};
    const std::string keep[3] = {saved[0] ? saved[0] : "", saved[1] ? saved[1] : "", saved[2] ? saved[2] : ""};
    ::setenv("KILN_CACHE_DIR", "/a/kiln-cache", 1);
    ::setenv("XDG_CACHE_HOME", "/b/xdg", 1);
    ::setenv("HOME", "/c/home", 1);
    EXPECT_EQ(kiln::compiler::default_cache_dir(), "/a/kiln-cache");
    ::unsetenv("KILN_CACHE_DIR");
    EXPECT_EQ(kiln::compiler::default_cache_dir(), "/b/xdg/kiln");
    ::unsetenv("XDG_CACHE_HOME");
    EXPECT_EQ(kiln::compiler::default_cache_dir(), "/c/home/.cache/kiln");
    ::unsetenv("HOME");
    EXPECT_EQ(kiln::compiler::default_cache_dir(), "");
    const char* names[3] = {"KILN_CACHE_DIR", "XDG_CACHE_HOME", "HOME"};
    for (int i = 0; i < 3; ++i)
        if (saved[i] != nullptr) ::setenv(names[i], keep[i].c_str(), 1);
}

// --- compiles ---

TEST(CompileWithCache, OutputIsByteIdenticalColdWarmAndWithout) {
    TempDir dir;
    const std::string cache = (dir.path() / "cache").string();
    const std::string scene = scene_text({});
    {
        // Cold and warm with the cache: identical, build_seconds included (a hit keeps the
        // stored build time).
        const CompileReport cold = compile(dir, scene, "cold.kiln", cache);
        EXPECT_GT(cold.cache.total().stored, 0u);
        EXPECT_EQ(cold.cache.total().hits, 0u);
        EXPECT_EQ(cold.unique_meshes, 2u);
        EXPECT_EQ(cold.environments, 1u);
        const CompileReport warm = compile(dir, scene, "warm.kiln", cache);
        EXPECT_EQ(warm.cache.total().misses, 0u);
        EXPECT_EQ(warm.cache.total().hits, warm_hits(cold));
        EXPECT_EQ(counts(warm, CacheKind::BlasSections).hits, 2u);
        EXPECT_EQ(warm.cache.total().stored, 0u);
        EXPECT_TRUE(warm.warnings.empty());
        EXPECT_EQ(read_bytes(dir.path() / "cold.kiln"), read_bytes(dir.path() / "warm.kiln"));
    }
    ReproducibleScope reproducible;
    compile(dir, scene, "none.kiln", "");
    compile(dir, scene, "cold2.kiln", (dir.path() / "cache2").string());
    compile(dir, scene, "warm2.kiln", (dir.path() / "cache2").string());
    const std::string none = read_bytes(dir.path() / "none.kiln");
    EXPECT_GT(none.size(), 1000u);
    EXPECT_EQ(none, read_bytes(dir.path() / "cold2.kiln"));
    EXPECT_EQ(none, read_bytes(dir.path() / "warm2.kiln"));
}

TEST(CompileWithCache, CameraAndMaterialEditsReuseEverything) {
    TempDir dir;
    const std::string cache = (dir.path() / "cache").string();
    const CompileReport cold = compile(dir, scene_text({}), "a.kiln", cache);
    SceneEdit camera;
    camera.eye_x = 2.0f;
    const CompileReport after_camera = compile(dir, scene_text(camera), "b.kiln", cache);
    EXPECT_EQ(after_camera.cache.total().misses, 0u);
    EXPECT_EQ(after_camera.cache.total().hits, warm_hits(cold));
    SceneEdit material;
    material.red = 0.5f;
    const CompileReport after_material = compile(dir, scene_text(material), "c.kiln", cache);
    EXPECT_EQ(after_material.cache.total().misses, 0u);
    EXPECT_EQ(after_material.cache.total().hits, warm_hits(cold));
    EXPECT_NE(read_bytes(dir.path() / "a.kiln"), read_bytes(dir.path() / "c.kiln"));
}

TEST(CompileWithCache, MovedObjectRebuildsOnlyTheWorldTree) {
    TempDir dir;
    const std::string cache = (dir.path() / "cache").string();
    compile(dir, scene_text({}), "a.kiln", cache);
    SceneEdit moved;
    moved.tetra_x = -2.0f;
    const CompileReport r = compile(dir, scene_text(moved), "b.kiln", cache);
    EXPECT_EQ(counts(r, CacheKind::WorldTree).misses, 1u);
    EXPECT_EQ(counts(r, CacheKind::BlasSections).hits, 2u); // each Blas as the file stores it
    EXPECT_EQ(counts(r, CacheKind::BlasSections).misses, 0u);
    EXPECT_EQ(counts(r, CacheKind::BlasTree).hits + counts(r, CacheKind::BlasTree).misses, 0u); // not read
    EXPECT_EQ(counts(r, CacheKind::EnvironmentTables).hits, 1u);
}

TEST(CompileWithCache, ChangedMeshMissesOnlyThatMesh) {
    TempDir dir;
    const std::string cache = (dir.path() / "cache").string();
    compile(dir, scene_text({}), "a.kiln", cache);
    SceneEdit mesh;
    mesh.quad = (dir.path() / "quad2.obj").string();
    write_text(mesh.quad, "v -0.5 0 -0.5\nv 0.5 0 -0.5\nv 0.5 0 0.6\nv -0.5 0 0.5\nf 1 2 3\nf 1 3 4\n");
    const CompileReport r = compile(dir, scene_text(mesh), "b.kiln", cache);
    EXPECT_EQ(counts(r, CacheKind::BlasSections).misses, 1u);
    EXPECT_EQ(counts(r, CacheKind::BlasSections).hits, 1u);
    EXPECT_EQ(counts(r, CacheKind::BlasTree).misses, 1u); // the other Blas's tree is not read
    EXPECT_EQ(counts(r, CacheKind::BlasTree).hits, 0u);
    EXPECT_EQ(counts(r, CacheKind::EnvironmentImage).hits, 1u);
}

TEST(CompileWithCache, CorruptedEntryWarnsRebuildsAndGivesTheSameFile) {
    TempDir dir;
    const fs::path cache = dir.path() / "cache";
    const std::string scene = scene_text({});
    compile(dir, scene, "a.kiln", cache.string());
    remove_blas_sections(cache); // so that the Blas trees are read
    // Damage every Blas tree entry: one truncated, the other with a flipped byte.
    std::vector<fs::path> entries;
    for (const auto& e : fs::directory_iterator(cache / kiln::compiler::cache_version_folder() / "blas-tree")) entries.push_back(e.path());
    ASSERT_EQ(entries.size(), 2u);
    fs::resize_file(entries[0], fs::file_size(entries[0]) / 2);
    {
        std::fstream f(entries[1], std::ios::in | std::ios::out | std::ios::binary);
        f.seekp(static_cast<std::streamoff>(fs::file_size(entries[1]) - 3));
        f.put('\x7f');
    }
    const CompileReport r = compile(dir, scene, "b.kiln", cache.string());
    EXPECT_EQ(counts(r, CacheKind::BlasTree).rebuilt, 2u);
    EXPECT_EQ(counts(r, CacheKind::BlasTree).stored, 2u);
    ASSERT_EQ(r.warnings.size(), 2u);
    for (const std::string& w : r.warnings) EXPECT_NE(w.find("removed and rebuilt"), std::string::npos) << w;
    EXPECT_EQ(read_bytes(dir.path() / "a.kiln"), read_bytes(dir.path() / "b.kiln"));
    const CompileReport again = compile(dir, scene, "c.kiln", cache.string());
    EXPECT_EQ(again.cache.total().misses, 0u);
    EXPECT_TRUE(again.warnings.empty());
}

TEST(CompileWithCache, WarmCompileReusesEachInstancedMeshsTriangles) {
    TempDir dir;
    const std::string cache = (dir.path() / "cache").string();
    const CompileReport cold = compile(dir, scene_text({}), "a.kiln", cache);
    EXPECT_EQ(counts(cold, CacheKind::MeshTriangles).stored, 2u); // the quad and the tetrahedron
    remove_blas_sections(cache); // so that the rows are read back
    SceneEdit camera;
    camera.eye_x = 1.0f;
    const CompileReport warm = compile(dir, scene_text(camera), "b.kiln", cache);
    EXPECT_EQ(counts(warm, CacheKind::MeshTriangles).hits, 2u);
    EXPECT_EQ(counts(warm, CacheKind::MeshTriangles).misses, 0u);
}

TEST(CompileWithCache, MeshTrianglesKeyHoldsThePartMaterial) {
    // The rows carry each triangle's material: the same OBJ read with another MATERIAL must not
    // reuse the rows of the first (the file would name the old material).
    TempDir dir;
    const std::string cache = (dir.path() / "cache").string();
    ReproducibleScope reproducible;
    compile(dir, scene_text({}), "a.kiln", cache);
    SceneEdit white;
    white.quad_material = "white";
    const CompileReport r = compile(dir, scene_text(white), "b.kiln", cache);
    EXPECT_EQ(counts(r, CacheKind::MeshTriangles).misses, 1u);
    EXPECT_EQ(counts(r, CacheKind::MeshTriangles).hits, 0u); // the tetrahedron's sections hit
    EXPECT_EQ(counts(r, CacheKind::BlasSections).misses, 1u);
    EXPECT_EQ(counts(r, CacheKind::BlasTree).hits, 1u); // the quad's positions did not change
    compile(dir, scene_text(white), "none.kiln", "");
    EXPECT_EQ(read_bytes(dir.path() / "b.kiln"), read_bytes(dir.path() / "none.kiln"));
}

TEST(CompileWithCache, MeshTrianglesKeyHoldsTheTrianglesSceneMaterialIds) {
    // An OBJ's usemtl materials become scene materials whose ids depend on the scene's Materials
    // list: one more material before them renumbers its triangles' materials, so the mesh's rows
    // may not come from the entry of the first compile (they did: the file named the old ids).
    TempDir dir;
    write_text(dir.path() / "two.mtl", "newmtl a\nKd 0.8 0.1 0.1\nnewmtl b\nKd 0.1 0.8 0.1\n");
    write_text(dir.path() / "two.obj", "mtllib two.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nusemtl a\nf 1 2 3\n"
                                       "usemtl b\nf 2 4 3\n");
    const auto scene = [&](const std::string& extra) {
        const std::string obj = (dir.path() / "two.obj").string();
        return R"({"Materials": {)" + extra + R"("white": {"TYPE": "Diffuse", "RGB": [0.8, 0.8, 0.8]}},
 "Camera": {"RES": [16, 16], "FOVY": 40.0, "ITERATIONS": 4, "DEPTH": 4, "FILE": "obj", "EYE": [0, 0, 5], "LOOKAT": [0, 0, 0], "UP": [0, 1, 0]},
 "Objects": [{"TYPE": "mesh", "FILE": ")" + obj + R"(", "TRANS": [0, 0, 0], "ROTAT": [0, 0, 0], "SCALE": [1, 1, 1]},
  {"TYPE": "mesh", "FILE": ")" + obj + R"(", "TRANS": [2, 0, 0], "ROTAT": [0, 0, 0], "SCALE": [1, 1, 1]},
  {"TYPE": "sphere", "MATERIAL": "white", "TRANS": [0, 3, 0], "ROTAT": [0, 0, 0], "SCALE": [1, 1, 1]}]})";
    };
    const std::string cache = (dir.path() / "cache").string();
    ReproducibleScope reproducible;
    const CompileReport first = compile(dir, scene(""), "a.kiln", cache);
    ASSERT_EQ(first.unique_meshes, 1u);
    const std::string more = R"("extra": {"TYPE": "Diffuse", "RGB": [0.2, 0.2, 0.2]}, )";
    const CompileReport r = compile(dir, scene(more), "b.kiln", cache);
    EXPECT_EQ(counts(r, CacheKind::BlasSections).hits, 0u); // keyed on them as the rows are
    EXPECT_EQ(counts(r, CacheKind::MeshTriangles).hits, 0u);
    EXPECT_EQ(counts(r, CacheKind::BlasTree).hits, 1u); // the positions did not change
    compile(dir, scene(more), "none.kiln", "");
    EXPECT_TRUE(read_bytes(dir.path() / "b.kiln") == read_bytes(dir.path() / "none.kiln"));
}

TEST(CompileWithCache, CorruptedMeshTrianglesAreRebuiltToTheSameFile) {
    TempDir dir;
    const fs::path cache = dir.path() / "cache";
    const std::string scene = scene_text({});
    compile(dir, scene, "a.kiln", cache.string());
    remove_blas_sections(cache); // so that the rows are read
    std::vector<fs::path> entries;
    for (const auto& e : fs::directory_iterator(cache / kiln::compiler::cache_version_folder() / "mesh-triangles")) entries.push_back(e.path());
    ASSERT_EQ(entries.size(), 2u);
    fs::resize_file(entries[0], 20); // shorter than an entry header
    {
        std::fstream f(entries[1], std::ios::in | std::ios::out | std::ios::binary);
        f.seekp(static_cast<std::streamoff>(fs::file_size(entries[1]) / 2));
        f.put('\x55');
    }
    const CompileReport r = compile(dir, scene, "b.kiln", cache.string());
    EXPECT_EQ(counts(r, CacheKind::MeshTriangles).rebuilt, 2u);
    EXPECT_EQ(counts(r, CacheKind::MeshTriangles).stored, 2u);
    ASSERT_EQ(r.warnings.size(), 2u);
    for (const std::string& w : r.warnings) EXPECT_NE(w.find("removed and rebuilt"), std::string::npos) << w;
    EXPECT_EQ(read_bytes(dir.path() / "a.kiln"), read_bytes(dir.path() / "b.kiln"));
}

TEST(CompileWithCache, PlyParseIsReusedFromTheFilesIdentity) {
    TempDir dir;
    const std::string cache = (dir.path() / "cache").string();
    const CompileReport cold = compile(dir, scene_text({}), "a.kiln", cache); // tetra.ply: a file of the repository
    EXPECT_EQ(counts(cold, CacheKind::MeshFile).stored, 1u);
    const CompileReport warm = compile(dir, scene_text({}), "b.kiln", cache);
    EXPECT_EQ(counts(warm, CacheKind::MeshFile).hits, 1u);
    EXPECT_EQ(read_bytes(dir.path() / "a.kiln"), read_bytes(dir.path() / "b.kiln"));
}

/// A scene placing the PLY file `ply` twice (one Blas) beside a floor.
std::string ply_scene(const std::string& ply) {
    return R"({"Materials": {"white": {"TYPE": "Diffuse", "RGB": [0.8, 0.8, 0.8]}},
 "Camera": {"RES": [16, 16], "FOVY": 40.0, "ITERATIONS": 4, "DEPTH": 4, "FILE": "ply", "EYE": [0, 2, 6], "LOOKAT": [0, 0, 0], "UP": [0, 1, 0]},
 "Objects": [{"TYPE": "cube", "MATERIAL": "white", "TRANS": [0, -1, 0], "ROTAT": [0, 0, 0], "SCALE": [5, 0.1, 5]},
  {"TYPE": "mesh", "FILE": ")" + ply + R"(", "MATERIAL": "white", "TRANS": [-1, 0, 0], "ROTAT": [0, 0, 0], "SCALE": [1, 1, 1]},
  {"TYPE": "mesh", "FILE": ")" + ply + R"(", "MATERIAL": "white", "TRANS": [1, 0, 0], "ROTAT": [0, 0, 0], "SCALE": [1, 1, 1]}]})";
}

std::string ply_triangle(const char* third_vertex) {
    return std::string("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
                       "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n") +
           third_vertex + "\n3 0 1 2\n";
}

TEST(CompileWithCache, PlyFileRewrittenWithItsOldModificationTimeIsParsedAgain) {
    // What stands for a PLY file's bytes in its key is its stat identity, taken only for a file
    // that has not changed for 2 s: a rewrite that keeps the size and puts the modification time
    // back (cp -p, rsync -t) still changes the status-change time, so it is read again.
    TempDir dir;
    const fs::path ply = dir.path() / "tri.ply";
    write_text(ply, ply_triangle("0 1 0"));
    const std::string cache = (dir.path() / "cache").string();
    ReproducibleScope reproducible;
    const CompileReport fresh = compile(dir, ply_scene(ply.string()), "fresh.kiln", cache);
    EXPECT_EQ(counts(fresh, CacheKind::MeshFile).stored, 0u) << "a file changed within 2 s is not vouched for";
    EXPECT_EQ(counts(fresh, CacheKind::MeshFile).misses, 0u);
    std::this_thread::sleep_for(std::chrono::milliseconds(2100));
    const CompileReport old = compile(dir, ply_scene(ply.string()), "a.kiln", cache);
    EXPECT_EQ(counts(old, CacheKind::MeshFile).stored, 1u);
    struct stat before {};
    ASSERT_EQ(::stat(ply.c_str(), &before), 0);
    write_text(ply, ply_triangle("0 2 0")); // same size, other geometry
    const struct timespec times[2] = {before.st_atim, before.st_mtim};
    ASSERT_EQ(::utimensat(AT_FDCWD, ply.c_str(), times, 0), 0);
    const CompileReport rewritten = compile(dir, ply_scene(ply.string()), "b.kiln", cache);
    EXPECT_EQ(counts(rewritten, CacheKind::MeshFile).hits, 0u);
    compile(dir, ply_scene(ply.string()), "none.kiln", "");
    EXPECT_EQ(read_bytes(dir.path() / "b.kiln"), read_bytes(dir.path() / "none.kiln"));
    EXPECT_NE(read_bytes(dir.path() / "a.kiln"), read_bytes(dir.path() / "b.kiln"));
}

TEST(CompileWithCache, UnusableCacheWarnsAndCompiles) {
    TempDir dir;
    write_text(dir.path() / "file", "x");
    ReproducibleScope reproducible;
    const CompileReport r = compile(dir, scene_text({}), "a.kiln", (dir.path() / "file" / "cache").string());
    ASSERT_EQ(r.warnings.size(), 1u);
    EXPECT_NE(r.warnings[0].find("compiling without it"), std::string::npos) << r.warnings[0];
    EXPECT_TRUE(r.cache_dir.empty());
    compile(dir, scene_text({}), "b.kiln", "");
    EXPECT_EQ(read_bytes(dir.path() / "a.kiln"), read_bytes(dir.path() / "b.kiln"));
}

TEST(CompileWithCache, TexturedGltfIsByteIdentical) {
    const fs::path gltf = fs::path(KILN_SHARED_ASSETS_DIR) / "gltf/BoxTextured/BoxTextured.gltf";
    if (!fs::exists(gltf)) GTEST_SKIP() << "SKIP: " << gltf << " missing (shared assets)";
    TempDir dir;
    const std::string scene = R"({"Materials": {"white": {"TYPE": "Diffuse", "RGB": [0.8, 0.8, 0.8]}},
 "Camera": {"RES": [16, 16], "FOVY": 40.0, "ITERATIONS": 4, "DEPTH": 4, "FILE": "box",
            "EYE": [0, 1, 4], "LOOKAT": [0, 0, 0], "UP": [0, 1, 0]},
 "Objects": [{"TYPE": "cube", "MATERIAL": "white", "TRANS": [0, -1, 0], "ROTAT": [0, 0, 0], "SCALE": [5, 0.1, 5]}],
 "GLTF": [{"PATH": ")" + gltf.string() + R"("}]})";
    const std::string cache = (dir.path() / "cache").string();
    ReproducibleScope reproducible;
    const CompileReport cold = compile(dir, scene, "cold.kiln", cache);
    EXPECT_GE(cold.textures, 1u);
    EXPECT_GE(counts(cold, CacheKind::TextureImage).stored, 1u);
    EXPECT_GE(counts(cold, CacheKind::TextureMips).stored, 1u);
    const CompileReport warm = compile(dir, scene, "warm.kiln", cache);
    EXPECT_EQ(warm.cache.total().misses, 0u);
    EXPECT_EQ(counts(warm, CacheKind::TextureMips).hits, counts(cold, CacheKind::TextureMips).stored);
    compile(dir, scene, "none.kiln", "");
    const std::string none = read_bytes(dir.path() / "none.kiln");
    EXPECT_EQ(none, read_bytes(dir.path() / "cold.kiln"));
    EXPECT_EQ(none, read_bytes(dir.path() / "warm.kiln"));
}

TEST(CompileWithCache, WarmTextureChainIsWrittenFromTheMappedEntries) {
    // A hit on both a texture's decoded image and its mip chain keeps the two entries mapped and
    // the chain as their pieces (level 0, padding, the levels below): nothing copied, the same
    // bytes as the chain built cold.
    const fs::path gltf = fs::path(KILN_SHARED_ASSETS_DIR) / "gltf/BoxTextured/BoxTextured.gltf";
    if (!fs::exists(gltf)) GTEST_SKIP() << "SKIP: " << gltf << " missing (shared assets)";
    TempDir dir;
    std::string why;
    const std::unique_ptr<CompileCache> cache =
        CompileCache::open((dir.path() / "cache").string(), kiln::compiler::kDefaultCacheSizeLimit, why);
    ASSERT_NE(cache, nullptr) << why;
    kiln::compiler::SceneIR cold, warm;
    for (kiln::compiler::SceneIR* scene : {&cold, &warm}) {
        scene->cache = cache.get();
        const kiln::Status s = kiln::compiler::import_mesh(gltf.string(), glm::mat4(1.0f), kiln::format::kNone, "", *scene);
        ASSERT_TRUE(s.ok()) << s.message();
    }
    ASSERT_GE(cold.textures.size(), 1u);
    ASSERT_EQ(cold.textures.size(), warm.textures.size());
    for (size_t i = 0; i < cold.textures.size(); ++i) {
        const kiln::compiler::TextureIR& c = cold.textures[i];
        const kiln::compiler::TextureIR& w = warm.textures[i];
        EXPECT_TRUE(c.pieces.empty()); // built: one owned chain
        EXPECT_TRUE(w.pixels.empty());
        ASSERT_EQ(w.pieces.size(), 3u);
        EXPECT_EQ(w.backing.size(), 2u);
        std::vector<uint8_t> joined;
        for (const std::span<const uint8_t> p : w.chain()) joined.insert(joined.end(), p.begin(), p.end());
        EXPECT_EQ(joined, c.pixels);
        EXPECT_EQ(w.chain_size(), c.chain_size());
        EXPECT_EQ(w.byte_at(c.chain_size() - 1), c.pixels.back());
        // Level 0 and the levels below name their entry files, which the writer copies them from
        // (the padding between is in memory only); the file holds the same bytes at that offset.
        for (const size_t k : {size_t{0}, size_t{2}}) {
            const kiln::format::SectionPiece& p = w.pieces[k];
            ASSERT_GE(p.fd, 0) << "piece " << k;
            std::vector<uint8_t> in_file(p.bytes.size());
            ASSERT_EQ(::pread(p.fd, in_file.data(), in_file.size(), static_cast<off_t>(p.offset)),
                      static_cast<ssize_t>(in_file.size()));
            EXPECT_TRUE(std::equal(in_file.begin(), in_file.end(), p.bytes.begin())) << "piece " << k;
        }
        EXPECT_LT(w.pieces[1].fd, 0);
    }
}

TEST(CompileWithCache, DecodedImageBringsItsPixelsHash) {
    // The texture-image entry stores the pixels' content_hash, so a warm compile does not hash
    // level 0 again for the dedupe and the mip key: cold and warm give the hash of the pixels.
    const fs::path png = fs::path(KILN_SHARED_ASSETS_DIR) / "gltf/BoxTextured/CesiumLogoFlat.png";
    if (!fs::exists(png)) GTEST_SKIP() << "SKIP: " << png << " missing (shared assets)";
    const std::string text = read_bytes(png);
    const std::vector<uint8_t> encoded(text.begin(), text.end());
    TempDir dir;
    std::string why;
    const std::unique_ptr<CompileCache> cache =
        CompileCache::open((dir.path() / "cache").string(), kiln::compiler::kDefaultCacheSizeLimit, why);
    ASSERT_NE(cache, nullptr) << why;
    for (const char* run : {"cold", "warm"}) {
        kiln::compiler::DecodedImage image;
        const kiln::Status s = kiln::compiler::cached_decode_image(cache.get(), encoded, "logo.png", run, image);
        ASSERT_TRUE(s.ok()) << s.message();
        const std::span<const uint8_t> pixels = image.pixels();
        ASSERT_EQ(pixels.size(), uint64_t{image.width} * image.height * 4u);
        EXPECT_TRUE(image.has_pixels_hash) << run;
        EXPECT_EQ(image.pixels_hash, kiln::compiler::content_hash(pixels.data(), pixels.size())) << run;
        EXPECT_EQ(image.view.bytes.data() != nullptr, std::string(run) == "warm"); // a hit is a view
    }
    EXPECT_EQ(cache->stats().kinds[static_cast<size_t>(CacheKind::TextureImage)].hits, 1u);
}

} // namespace
