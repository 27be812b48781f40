#pragma once
/// \file
/// The compile cache (issue 18, incremental recompile): the expensive products of a compile (a BVH
/// tree, a decoded image, a texture's mip chain, an environment map's texels and sampling tables,
/// a unique mesh's object-space rows and its share of the file, a parsed PLY file) stored on disk
/// under a 128-bit hash of everything they depend on, and reused when a later compile asks for the
/// same key.
/// docs/kiln-compile.md ("Compile cache") describes the layout.
///
/// Safety: an entry is written to a temporary file in the cache folder and renamed into place, so
/// readers see a whole entry or none; every entry starts with a header (magic, cache format
/// version, kind, key, payload size, payload hash, header hash) checked before its payload is
/// used. A bad entry is removed and rebuilt with a warning. Concurrent compiles on one folder only
/// ever rename whole files over each other (same key, same bytes). The folder is kept under a
/// size limit by removing the least recently used entries (a hit refreshes an entry's mtime).

#include "format/section_piece.h"
#include "format/status.h"

#include <cstdint>
#include <cstring>
#include <memory>
#include <mutex>
#include <span>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

namespace kiln::compiler {

/// Bumped whenever an entry's payload layout changes: part of every key and of the folder name.
/// 2: payload hashes and key inputs are content_hash (XXH3); decoded images carry their pixels' hash.
/// 3: the blas-sections kind (a folder more).
inline constexpr uint32_t kCacheFormatVersion = 3;

/// The size of the header in front of every entry's payload in its file.
inline constexpr size_t kEntryHeaderBytes = 56;

/// Where PayloadParts::aligned_array starts an array in the entry file.
inline constexpr size_t kPayloadArrayAlignment = 64;

/// The hash of large content in cache keys and entry payloads, and of the compiler's own
/// deduplication (meshes, textures): XXH3 64-bit, 1.5x xxHash64's speed on the 2-core VM (30
/// against 20 GB/s). Never written into a .kiln, whose checksums stay xxHash64
/// (format/checksum.h).
uint64_t content_hash(const void* data, size_t size, uint64_t seed = 0);

/// The folder of this cache format's entries inside a cache folder: "v" and kCacheFormatVersion.
std::string cache_version_folder();

/// `--cache-size` default: 4 GiB.
inline constexpr uint64_t kDefaultCacheSizeLimit = uint64_t{4} << 30;

/// What a cache entry holds (its subfolder under the cache's version folder).
enum class CacheKind : uint32_t {
    WorldTree = 0,         ///< the world BVH (BvhBuildResult) over the world geometry
    BlasTree = 1,          ///< one unique mesh's BVH (BvhBuildResult)
    TextureImage = 2,      ///< an encoded image decoded to RGBA8
    TextureMips = 3,       ///< the mip levels below level 0 of an RGBA8 texture
    EnvironmentImage = 4,  ///< an HDR file decoded to RGB float texels
    EnvironmentTables = 5, ///< an environment's mip chain and sampling CDFs (BakedEnvironment)
    TreeLayouts = 6,       ///< a tree's TraceBvhNodes and WideBvhNodes (TreeLayouts)
    MeshTriangles = 7,     ///< a unique mesh's object-space triangle rows (TriangleArrays)
    MeshFile = 8,          ///< a PLY file parsed (MeshData), keyed on the file's stable identity
    BlasSections = 9,      ///< a unique mesh's rows in leaf order and its trees' nodes (BlasSections)
    Count = 10,
};

/// "world-tree", "blas-tree", "texture-image", "texture-mips", "env-image", "env-tables",
/// "tree-layouts", "mesh-triangles", "mesh-file", "blas-sections".
const char* cache_kind_name(CacheKind kind);

/// The folder used when `--cache` is not given: $KILN_CACHE_DIR, else $XDG_CACHE_HOME/kiln, else
/// $HOME/.cache/kiln; empty when none of them is set.
std::string default_cache_dir();

struct CacheKey {
    uint64_t lo = 0, hi = 0;
    std::string hex() const; ///< 32 hex digits, the entry's file name
};

/// Gathers what an entry depends on. Every key starts with the cache format version, the
/// compiler's version and its build id (a hash of the running executable), so an upgraded or
/// rebuilt compiler never reads entries of another one. Large inputs go in by hash (`bytes`).
class CacheKeyBuilder {
  public:
    explicit CacheKeyBuilder(CacheKind kind);
    /// Appends `size` bytes verbatim (small settings).
    CacheKeyBuilder& raw(const void* data, size_t size);
    template <class T> CacheKeyBuilder& value(const T& v) {
        static_assert(std::is_trivially_copyable_v<T>);
        return raw(&v, sizeof(T));
    }
    CacheKeyBuilder& text(std::string_view s);
    /// Appends the size and the content_hash of `size` bytes (file contents, geometry arrays).
    CacheKeyBuilder& bytes(const void* data, size_t size);
    /// What bytes() appends, for `size` bytes whose content_hash (seed 0) the caller already has.
    CacheKeyBuilder& hashed_bytes(uint64_t size, uint64_t hash);
    template <class T> CacheKeyBuilder& array(std::span<const T> a) { return bytes(a.data(), a.size_bytes()); }
    CacheKey key() const;

  private:
    std::string material_;
};

/// An entry's payload: trivially copyable values and arrays, each array prefixed by its count.
class PayloadWriter {
  public:
    template <class T> void value(const T& v) {
        static_assert(std::is_trivially_copyable_v<T>);
        append(&v, sizeof(T));
    }
    template <class T> void array(std::span<const T> a) {
        static_assert(std::is_trivially_copyable_v<T>);
        value(uint64_t{a.size()});
        append(a.data(), a.size_bytes());
    }
    template <class T> void array(const std::vector<T>& a) { array(std::span<const T>(a)); }
    const std::vector<uint8_t>& bytes() const { return bytes_; }

  private:
    void append(const void* data, size_t size);
    std::vector<uint8_t> bytes_;
};

/// A payload laid out as PayloadWriter lays it out, kept as a list of parts so that large arrays
/// are written into the entry from where they are, not copied into one buffer first.
/// aligned_array starts an array at a multiple of kPayloadArrayAlignment in the entry file
/// (after its count and the count of padding bytes before it), where a mapped entry's bytes can
/// be read as any format struct (PayloadReader::aligned_view).
class PayloadParts {
  public:
    template <class T> void value(const T& v) {
        static_assert(std::is_trivially_copyable_v<T>);
        append(&v, sizeof(T));
    }
    template <class T> void array(std::span<const T> a) {
        static_assert(std::is_trivially_copyable_v<T>);
        value(uint64_t{a.size()});
        append(a.data(), a.size_bytes());
    }
    /// `a` by reference: it must outlive parts().
    template <class T> void aligned_array(std::span<const T> a) {
        static_assert(std::is_trivially_copyable_v<T> && kPayloadArrayAlignment % alignof(T) == 0);
        value(uint64_t{a.size()});
        const uint64_t at = kEntryHeaderBytes + size_ + sizeof(uint64_t);
        const uint64_t padding = (kPayloadArrayAlignment - at % kPayloadArrayAlignment) % kPayloadArrayAlignment;
        value(padding);
        static constexpr uint8_t kZeros[kPayloadArrayAlignment] = {};
        append(kZeros, static_cast<size_t>(padding));
        if (a.empty()) return;
        parts_.push_back({{}, {reinterpret_cast<const uint8_t*>(a.data()), a.size_bytes()}});
        size_ += a.size_bytes();
    }
    /// The payload's bytes in order (valid while this object and the arrays given by reference are).
    std::vector<std::span<const uint8_t>> parts() const;
    uint64_t size() const { return size_; }

  private:
    struct Part {
        std::vector<uint8_t> copied;           ///< small values, or
        std::span<const uint8_t> referenced;   ///< an array given by reference
    };
    void append(const void* data, size_t size);
    std::vector<Part> parts_;
    uint64_t size_ = 0;
};

/// Reads what PayloadWriter wrote, in the same order; every read checks the remaining size, and
/// false means the payload does not have the expected shape (the caller rebuilds).
class PayloadReader {
  public:
    explicit PayloadReader(std::span<const uint8_t> bytes) : bytes_(bytes) {}
    template <class T> bool value(T& v) {
        static_assert(std::is_trivially_copyable_v<T>);
        return take(&v, sizeof(T));
    }
    template <class T> bool array(std::vector<T>& a, uint64_t max_count = UINT64_MAX) {
        uint64_t n = 0;
        if (!value(n) || n > max_count || n > (bytes_.size() - offset_) / sizeof(T)) return false;
        a.resize(static_cast<size_t>(n));
        return take(a.data(), static_cast<size_t>(n) * sizeof(T));
    }
    /// A byte array as array() reads it, but as a view into the payload (no copy): valid while
    /// the payload is.
    bool bytes_view(std::span<const uint8_t>& a) {
        uint64_t n = 0;
        if (!value(n) || n > bytes_.size() - offset_) return false;
        a = bytes_.subspan(offset_, static_cast<size_t>(n));
        offset_ += static_cast<size_t>(n);
        return true;
    }
    /// An array PayloadParts::aligned_array wrote, as a view into the payload (no copy): false
    /// unless it holds `expected` elements (when not ~0) and its bytes are aligned for T.
    template <class T> bool aligned_view(std::span<const T>& a, uint64_t expected = UINT64_MAX) {
        uint64_t n = 0, padding = 0;
        if (!value(n) || !value(padding) || padding >= kPayloadArrayAlignment || padding > bytes_.size() - offset_)
            return false;
        offset_ += static_cast<size_t>(padding);
        if ((expected != UINT64_MAX && n != expected) || n > (bytes_.size() - offset_) / sizeof(T)) return false;
        const uint8_t* p = bytes_.data() + offset_;
        if (reinterpret_cast<uintptr_t>(p) % alignof(T) != 0) return false;
        a = {reinterpret_cast<const T*>(p), static_cast<size_t>(n)};
        offset_ += static_cast<size_t>(n) * sizeof(T);
        return true;
    }
    /// The whole payload was read.
    bool done() const { return offset_ == bytes_.size(); }

  private:
    bool take(void* out, size_t size);
    std::span<const uint8_t> bytes_;
    size_t offset_ = 0;
};

/// A loaded entry's payload: the entry file mapped read-only, so a large entry is neither copied
/// into a buffer nor zero-filled first (PayloadReader copies each array out once, or views it:
/// a decoded image and its mip chain keep their entries mapped, held by shared_ptr, until the
/// output is written). Entries are
/// never written in place (CompileCache::store renames a whole new file over the old one, evict
/// unlinks), so the mapped bytes cannot change or shrink under a compile.
class CachedPayload {
  public:
    CachedPayload() = default;
    ~CachedPayload() { reset(); }
    CachedPayload(const CachedPayload&) = delete;
    CachedPayload& operator=(const CachedPayload&) = delete;
    std::span<const uint8_t> bytes() const { return bytes_; }
    operator std::span<const uint8_t>() const { return bytes_; }
    /// Unmaps the file; bytes() is empty afterwards.
    void reset();
    /// `part` of bytes() as a piece for the .kiln writer, which copies it from the entry file
    /// (kept open while the payload is, up to kMaxKeptEntryFiles at once) rather than from the
    /// mapping: see format/section_piece.h for why.
    format::SectionPiece piece(std::span<const uint8_t> part) const;
    /// Whether bytes() hash to the payload hash the entry's header gives (read from the file
    /// through a small buffer, or from the mapping where the file was not kept open): the check a
    /// load with CompileCache::Read::Deferred leaves to its caller. Thread-safe.
    bool matches_hash() const;

  private:
    friend class CompileCache;
    void* map_ = nullptr;
    size_t map_size_ = 0;
    int fd_ = -1;
    uint64_t payload_hash_ = 0;
    std::span<const uint8_t> bytes_;
};

/// The most entry files CachedPayload keeps open at once (a piece of a payload past it is written
/// from the mapping), far below the usual 1024-descriptor limit.
inline constexpr int kMaxKeptEntryFiles = 256;

/// Per kind: what one compile did with the cache.
struct CacheCounts {
    uint64_t hits = 0;
    uint64_t misses = 0;
    uint64_t stored = 0;
    uint64_t rebuilt = 0; ///< misses where a bad entry was found and removed
    uint64_t bytes_read = 0;
    uint64_t bytes_written = 0;
};

struct CacheStats {
    CacheCounts kinds[static_cast<size_t>(CacheKind::Count)];
    uint64_t evicted = 0; ///< entries removed to stay under the size limit
    CacheCounts total() const;
};

/// One compile's handle on the cache folder. Thread-safe.
class CompileCache {
  public:
    /// Opens `dir` (created when missing) with a size limit in bytes. On failure returns null and
    /// sets `why`: the compile then goes on without a cache.
    static std::unique_ptr<CompileCache> open(const std::string& dir, uint64_t size_limit, std::string& why);

    /// How load reads an entry's pages.
    enum class Read {
        /// All at once when it maps the file (MAP_POPULATE), and the payload hash is taken from
        /// the mapping: for a payload that is parsed or copied out whole.
        Mapped,
        /// Its payload hash from the file through a small buffer (pread), the mapping left to
        /// fault in only the pages that are read: for a payload whose large arrays go to the
        /// output as pieces copied from the file (decoded images, mip chains), which the mapping
        /// would otherwise have to page in and hash at a third of the speed on the 2-core VM.
        Streamed,
        /// As Streamed, but the payload hash is not checked: its header, key and size are, and
        /// the caller checks the hash (CachedPayload::matches_hash, on another thread while the
        /// output is written) before anything it made from the payload is kept, and reports a
        /// mismatch with stale() (blas-sections: compiler/compile_cache_blas.h).
        Deferred,
    };
    /// The payload stored under `key`, after checking the entry's header and payload hash. A
    /// missing entry is a miss; a bad one is removed, counted as rebuilt and warned about.
    bool load(CacheKind kind, const CacheKey& key, CachedPayload& payload, Read read = Read::Mapped);
    /// load into a vector (a copy of the mapped payload).
    bool load(CacheKind kind, const CacheKey& key, std::vector<uint8_t>& payload);

    /// The caller found a payload that passed the checks but did not parse: removed and warned
    /// about like a bad entry (the hit becomes a rebuild).
    void reject(CacheKind kind, const CacheKey& key, const std::string& why);

    /// A payload loaded Read::Deferred turned out bad after the compile used it: the entry is
    /// removed and warned about like any bad one, and retry_requested() is set, for the compile
    /// to run once more without it (compile_scene does).
    void stale(CacheKind kind, const CacheKey& key, const std::string& why);
    bool retry_requested() const;
    /// Starts the compile's second run: the counts start again (rebuilt excepted) and
    /// retry_requested() is cleared; the warnings are kept.
    void begin_retry();

    /// Stores `payload` under `key` atomically (temporary file + rename). Failures warn once and
    /// leave the compile alone.
    void store(CacheKind kind, const CacheKey& key, std::span<const uint8_t> payload);
    /// store of the payload made of `parts` in order (PayloadParts), written from where they are.
    void store(CacheKind kind, const CacheKey& key, std::span<const std::span<const uint8_t>> parts);

    /// Removes the least recently used entries (oldest mtime first) until the folder is under
    /// the size limit, and temporary files left by killed compiles. Run at the end of a compile.
    void evict();

    CacheStats stats() const;
    /// The warnings so far (bad entries, failed writes), emptied.
    std::vector<std::string> take_warnings();
    const std::string& dir() const { return dir_; }

  private:
    CompileCache(std::string dir, uint64_t size_limit) : dir_(std::move(dir)), size_limit_(size_limit) {}
    std::string entry_path(CacheKind kind, const CacheKey& key) const;
    void bad_entry(CacheKind kind, const CacheKey& key, const std::string& why);
    void warn_once(const std::string& message);

    std::string dir_;      ///< the cache folder as given
    uint64_t size_limit_;
    mutable std::mutex mutex_;
    CacheStats stats_;
    std::vector<std::string> warnings_;
    bool write_warned_ = false;
    bool retry_ = false;
};

/// What `kiln-compile --cache-info` prints: the entries of the current cache format by kind.
struct CacheInfo {
    std::string dir;
    uint64_t entries[static_cast<size_t>(CacheKind::Count)] = {};
    uint64_t bytes[static_cast<size_t>(CacheKind::Count)] = {};
    uint64_t total_entries = 0, total_bytes = 0;
    uint64_t temporary_files = 0;
    uint64_t other_versions = 0; ///< folders of other cache format versions (not counted above)
    int64_t oldest_unix = 0, newest_unix = 0; ///< entry mtimes (0 without entries)
};

/// What stands for a file's bytes in a key when reading them is the cost to avoid (a mesh file's
/// parse): its device, inode, size, and modification and status-change times in ns.
struct FileIdentity {
    int64_t device = 0, inode = 0, size = 0, mtime_sec = 0, mtime_nsec = 0, ctime_sec = 0, ctime_nsec = 0;
};

/// How long ago a file must have last changed before stable_file_identity vouches for it.
inline constexpr int64_t kStableFileNanoseconds = 2'000'000'000;

/// The identity of the regular file at `path`, or false when it cannot be stat'ed or its
/// modification or status-change time is less than kStableFileNanoseconds before now. ccache's
/// direct mode keys source files the same way and refuses files that are too new for the same
/// reason. Safe: any later write to the file sets its status-change time (which no tool can set
/// back) to the time of that write, after this stat, so it can never again equal the identity
/// taken here, which is at least 2 s older; a new file at the same path, even on a reused inode,
/// gets its creation time. (A system clock set back by more than that could break this.)
bool stable_file_identity(const std::string& path, FileIdentity& out);

/// Reads the whole regular file at `path` into `out` (one read loop, no per-character stream):
/// false when it cannot be opened or read.
bool read_whole_file(const std::string& path, std::vector<uint8_t>& out);

/// Scans `dir` (a missing folder is an empty cache).
Status read_cache_info(const std::string& dir, CacheInfo& out);

} // namespace kiln::compiler
