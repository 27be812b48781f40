#include "compiler/compile_cache.h"

#include "format/checksum.h"

#define XXH_INLINE_ALL // XXH3 for content_hash
#include <xxhash.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <iterator>

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

namespace kiln::compiler {

namespace fs = std::filesystem;

namespace {

constexpr char kMagic[8] = {'K', 'I', 'L', 'N', 'C', 'C', 'H', '1'};
constexpr const char* kKindNames[] = {"world-tree", "blas-tree", "texture-image", "texture-mips", "env-image",
                                      "env-tables", "tree-layouts", "mesh-triangles", "mesh-file", "blas-sections"};
static_assert(std::size(kKindNames) == static_cast<size_t>(CacheKind::Count));
/// Temporary files older than this belong to a compile that was killed: evict() removes them.
constexpr auto kStaleTemporary = std::chrono::hours(1);

/// The fixed header in front of every entry's payload.
struct EntryHeader {
    char magic[8];
    uint32_t format_version;
    uint32_t kind;
    uint64_t key_lo, key_hi;
    uint64_t payload_size;
    uint64_t payload_hash; ///< content_hash of the payload
    uint64_t header_hash;  ///< xxHash64 of the fields above
};
static_assert(sizeof(EntryHeader) == kEntryHeaderBytes);

uint64_t header_hash(const EntryHeader& h) { return format::xxhash64(&h, offsetof(EntryHeader, header_hash)); }

} // namespace

std::string cache_version_folder() {
    std::string name = std::to_string(kCacheFormatVersion);
    name.insert(name.begin(), 'v'); // not "v" + ...: g++ 12 warns falsely (-Wrestrict) on that
    return name;
}

namespace {

/// The compiler's build id: the running executable's file identity (device, inode, size,
/// modification and status-change times in ns), so any rebuild (a changed builder, importer or
/// filter) gets fresh keys even when KILN_VERSION stays the same. ccache checks its compiler the
/// same way by default (compiler_check=mtime); reading and hashing the 3 MB executable instead
/// cost 3-10 ms of every compile. Safe because a rebuilt or replaced executable always differs in
/// one field: the linker writes a new file (new inode or new times), and writing a file in place
/// sets its ctime, which no tool can set back. A copy elsewhere only misses (a new inode).
uint64_t build_id() {
    static const uint64_t id = [] {
        const std::string version = std::string(KILN_VERSION) + " " + __DATE__ + " " + __TIME__;
        const uint64_t seed = format::xxhash64(version.data(), version.size());
        struct stat st {};
        if (::stat("/proc/self/exe", &st) != 0) return seed;
        const int64_t fields[] = {static_cast<int64_t>(st.st_dev),          static_cast<int64_t>(st.st_ino),
                                  static_cast<int64_t>(st.st_size),         static_cast<int64_t>(st.st_mtim.tv_sec),
                                  static_cast<int64_t>(st.st_mtim.tv_nsec), static_cast<int64_t>(st.st_ctim.tv_sec),
                                  static_cast<int64_t>(st.st_ctim.tv_nsec)};
        return format::xxhash64(fields, sizeof(fields), seed);
    }();
    return id;
}

/// A name no other process or thread uses for its temporary file.
std::string temporary_name(const CacheKey& key) {
    static std::atomic<uint64_t> counter{0};
    return key.hex() + "." + std::to_string(::getpid()) + "." + std::to_string(counter++) + ".tmp";
}

bool write_all(int fd, const void* data, size_t size) {
    const auto* p = static_cast<const uint8_t*>(data);
    while (size > 0) {
        const ssize_t n = ::write(fd, p, size);
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) return false;
        p += n;
        size -= static_cast<size_t>(n);
    }
    return true;
}

/// Reads up to `size` bytes at the start of `fd` into `out`; returns how many it got.
size_t read_some(int fd, void* out, size_t size) {
    auto* p = static_cast<uint8_t*>(out);
    size_t done = 0;
    while (done < size) {
        const ssize_t n = ::read(fd, p + done, size - done);
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) break;
        done += static_cast<size_t>(n);
    }
    return done;
}

/// An entry file as opened: its header (copied out of the mapping) and its size on disk.
struct EntryFile {
    EntryHeader header{};
    uint64_t file_size = 0;
    size_t header_bytes = 0; ///< < sizeof(EntryHeader): the file is shorter than a header
};

/// Entry files CachedPayload holds open now (kMaxKeptEntryFiles).
std::atomic<int> kept_entry_files{0};

/// What pread-ing an entry's payload hashes at a time: within a core's L2 cache.
constexpr size_t kVerifyChunkBytes = size_t{256} << 10;

/// content_hash of `size` bytes of `fd` from `offset`, read through a small buffer; false when
/// the file does not hold them.
bool hash_from_file(int fd, uint64_t offset, uint64_t size, uint64_t& hash) {
    std::vector<uint8_t> buffer(static_cast<size_t>(std::min<uint64_t>(size, kVerifyChunkBytes)));
    XXH3_state_t state;
    XXH3_64bits_reset(&state);
    while (size > 0) {
        const size_t want = static_cast<size_t>(std::min<uint64_t>(size, buffer.size()));
        const ssize_t n = ::pread(fd, buffer.data(), want, static_cast<off_t>(offset));
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) return false;
        XXH3_64bits_update(&state, buffer.data(), static_cast<size_t>(n));
        offset += static_cast<uint64_t>(n);
        size -= static_cast<uint64_t>(n);
    }
    hash = XXH3_64bits_digest(&state);
    return true;
}

/// Opens `path` (false: no entry, a miss), maps the whole file read-only into `mapping` (its pages
/// read in one go, MAP_POPULATE, when `populate`) and copies out its header. A file shorter than
/// a header is not mapped; a failed mapping reads as an empty file (reported as truncated). With
/// `streamed_hash`, the payload's hash is taken from the file (hash_from_file) into it, or
/// `hashed` is left false when that read fails. A mapped file stays open in `kept` while fewer
/// than kMaxKeptEntryFiles are (else `kept` is -1).
bool map_entry(const std::string& path, bool populate, EntryFile& entry, void*& mapping, size_t& mapping_size,
               int& kept, uint64_t* streamed_hash, bool& hashed) {
    hashed = false;
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) return false;
    struct stat st {};
    const bool ok = ::fstat(fd, &st) == 0 && S_ISREG(st.st_mode);
    if (ok) {
        entry.file_size = static_cast<uint64_t>(st.st_size);
        if (entry.file_size < sizeof(EntryHeader)) {
            entry.header_bytes = read_some(fd, &entry.header, sizeof(EntryHeader));
        } else {
            const auto size = static_cast<size_t>(entry.file_size);
            void* m = ::mmap(nullptr, size, PROT_READ, MAP_PRIVATE | (populate ? MAP_POPULATE : 0), fd, 0);
            if (m == MAP_FAILED) {
                entry.file_size = 0;
            } else {
                mapping = m;
                mapping_size = size;
                std::memcpy(&entry.header, m, sizeof(EntryHeader));
                entry.header_bytes = sizeof(EntryHeader);
                if (streamed_hash != nullptr)
                    hashed = hash_from_file(fd, sizeof(EntryHeader), entry.file_size - sizeof(EntryHeader), *streamed_hash);
                if (kept_entry_files.fetch_add(1) < kMaxKeptEntryFiles) {
                    kept = fd;
                    return true;
                }
                kept_entry_files.fetch_sub(1);
            }
        }
    }
    ::close(fd);
    return ok;
}

int64_t mtime_of(const fs::directory_entry& e) {
    struct stat st {};
    return ::stat(e.path().c_str(), &st) == 0 ? static_cast<int64_t>(st.st_mtim.tv_sec) * 1000000000 + st.st_mtim.tv_nsec
                                               : 0;
}

} // namespace

bool stable_file_identity(const std::string& path, FileIdentity& out) {
    struct stat st {};
    struct timespec now {};
    if (::stat(path.c_str(), &st) != 0 || !S_ISREG(st.st_mode) || ::clock_gettime(CLOCK_REALTIME, &now) != 0)
        return false;
    const auto ns = [](const struct timespec& t) { return int64_t{t.tv_sec} * 1000000000 + t.tv_nsec; };
    const int64_t newest = std::max(ns(st.st_mtim), ns(st.st_ctim));
    if (ns(now) - newest < kStableFileNanoseconds) return false;
    out.device = static_cast<int64_t>(st.st_dev);
    out.inode = static_cast<int64_t>(st.st_ino);
    out.size = static_cast<int64_t>(st.st_size);
    out.mtime_sec = st.st_mtim.tv_sec;
    out.mtime_nsec = st.st_mtim.tv_nsec;
    out.ctime_sec = st.st_ctim.tv_sec;
    out.ctime_nsec = st.st_ctim.tv_nsec;
    return true;
}

bool read_whole_file(const std::string& path, std::vector<uint8_t>& out) {
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) return false;
    struct stat st {};
    bool ok = ::fstat(fd, &st) == 0 && S_ISREG(st.st_mode);
    if (ok) {
        out.resize(static_cast<size_t>(st.st_size));
        ok = read_some(fd, out.data(), out.size()) == out.size();
    }
    ::close(fd);
    return ok;
}

const char* cache_kind_name(CacheKind kind) {
    const size_t k = static_cast<size_t>(kind);
    return k < std::size(kKindNames) ? kKindNames[k] : "unknown";
}

std::string default_cache_dir() {
    const auto env = [](const char* name) {
        const char* v = std::getenv(name);
        return v != nullptr ? std::string(v) : std::string();
    };
    if (std::string d = env("KILN_CACHE_DIR"); !d.empty()) return d;
    if (std::string d = env("XDG_CACHE_HOME"); !d.empty()) return (fs::path(d) / "kiln").string();
    if (std::string d = env("HOME"); !d.empty()) return (fs::path(d) / ".cache" / "kiln").string();
    return {};
}

std::string CacheKey::hex() const {
    char text[33];
    std::snprintf(text, sizeof(text), "%016llx%016llx", static_cast<unsigned long long>(hi),
                  static_cast<unsigned long long>(lo));
    return text;
}

uint64_t content_hash(const void* data, size_t size, uint64_t seed) { return XXH3_64bits_withSeed(data, size, seed); }

CacheKeyBuilder::CacheKeyBuilder(CacheKind kind) {
    value(kCacheFormatVersion);
    text(KILN_VERSION);
    value(build_id());
    value(kind);
}

CacheKeyBuilder& CacheKeyBuilder::raw(const void* data, size_t size) {
    material_.append(static_cast<const char*>(data), size);
    return *this;
}

CacheKeyBuilder& CacheKeyBuilder::text(std::string_view s) {
    value(uint64_t{s.size()});
    return raw(s.data(), s.size());
}

CacheKeyBuilder& CacheKeyBuilder::bytes(const void* data, size_t size) {
    return hashed_bytes(size, content_hash(data, size));
}

CacheKeyBuilder& CacheKeyBuilder::hashed_bytes(uint64_t size, uint64_t hash) {
    value(size);
    return value(hash);
}

CacheKey CacheKeyBuilder::key() const {
    // Two independently seeded hashes of the same material: a 128-bit name.
    return {format::xxhash64(material_.data(), material_.size(), 0x6b696c6e),
            format::xxhash64(material_.data(), material_.size(), 0x63616368)};
}

void PayloadWriter::append(const void* data, size_t size) {
    const auto* p = static_cast<const uint8_t*>(data);
    bytes_.insert(bytes_.end(), p, p + size);
}

void PayloadParts::append(const void* data, size_t size) {
    if (size == 0) return;
    if (parts_.empty() || !parts_.back().referenced.empty()) parts_.emplace_back();
    const auto* p = static_cast<const uint8_t*>(data);
    parts_.back().copied.insert(parts_.back().copied.end(), p, p + size);
    size_ += size;
}

std::vector<std::span<const uint8_t>> PayloadParts::parts() const {
    std::vector<std::span<const uint8_t>> out;
    for (const Part& p : parts_) out.push_back(p.referenced.empty() ? std::span<const uint8_t>(p.copied) : p.referenced);
    return out;
}

bool PayloadReader::take(void* out, size_t size) {
    if (size > bytes_.size() - offset_) return false;
    if (size != 0) std::memcpy(out, bytes_.data() + offset_, size);
    offset_ += size;
    return true;
}

CacheCounts CacheStats::total() const {
    CacheCounts t;
    for (const CacheCounts& c : kinds) {
        t.hits += c.hits;
        t.misses += c.misses;
        t.stored += c.stored;
        t.rebuilt += c.rebuilt;
        t.bytes_read += c.bytes_read;
        t.bytes_written += c.bytes_written;
    }
    return t;
}

std::unique_ptr<CompileCache> CompileCache::open(const std::string& dir, uint64_t size_limit, std::string& why) {
    std::error_code ec;
    const fs::path root = fs::path(dir) / cache_version_folder();
    for (size_t k = 0; k < static_cast<size_t>(CacheKind::Count); ++k) {
        fs::create_directories(root / kKindNames[k], ec);
        if (ec) {
            why = "cannot use the compile cache " + dir + " (" + ec.message() + "); compiling without it";
            return nullptr;
        }
    }
    fs::create_directories(root / "tmp", ec);
    if (ec || ::access(root.c_str(), W_OK) != 0) {
        why = "cannot write to the compile cache " + dir + "; compiling without it";
        return nullptr;
    }
    return std::unique_ptr<CompileCache>(new CompileCache(dir, size_limit));
}

std::string CompileCache::entry_path(CacheKind kind, const CacheKey& key) const {
    return (fs::path(dir_) / cache_version_folder() / cache_kind_name(kind) / (key.hex() + ".entry")).string();
}

void CompileCache::warn_once(const std::string& message) {
    if (write_warned_) return;
    write_warned_ = true;
    warnings_.push_back(message);
}

void CompileCache::bad_entry(CacheKind kind, const CacheKey& key, const std::string& why) {
    const std::string path = entry_path(kind, key);
    ::unlink(path.c_str()); // another compile may have removed or replaced it already
    std::lock_guard lock(mutex_);
    CacheCounts& c = stats_.kinds[static_cast<size_t>(kind)];
    ++c.rebuilt;
    warnings_.push_back("compile cache entry " + path + " is " + why + "; removed and rebuilt");
}

bool CachedPayload::matches_hash() const {
    uint64_t hash = 0;
    if (fd_ >= 0) return hash_from_file(fd_, sizeof(EntryHeader), bytes_.size(), hash) && hash == payload_hash_;
    return content_hash(bytes_.data(), bytes_.size()) == payload_hash_;
}

format::SectionPiece CachedPayload::piece(std::span<const uint8_t> part) const {
    if (fd_ < 0 || part.empty()) return part;
    return {part, fd_, static_cast<uint64_t>(part.data() - static_cast<const uint8_t*>(map_))};
}

void CachedPayload::reset() {
    if (map_ != nullptr) ::munmap(map_, map_size_);
    if (fd_ >= 0) {
        ::close(fd_);
        kept_entry_files.fetch_sub(1);
    }
    fd_ = -1;
    map_ = nullptr;
    map_size_ = 0;
    bytes_ = {};
}

bool CompileCache::load(CacheKind kind, const CacheKey& key, std::vector<uint8_t>& payload) {
    CachedPayload mapped;
    const bool hit = load(kind, key, mapped);
    payload.assign(mapped.bytes().begin(), mapped.bytes().end());
    return hit;
}

bool CompileCache::load(CacheKind kind, const CacheKey& key, CachedPayload& payload, Read read) {
    const std::string path = entry_path(kind, key);
    EntryFile entry;
    payload.reset();
    uint64_t streamed_hash = 0;
    bool hashed = false;
    const bool found = map_entry(path, read == Read::Mapped, entry, payload.map_, payload.map_size_, payload.fd_,
                                 read == Read::Streamed ? &streamed_hash : nullptr, hashed);
    payload.payload_hash_ = entry.header.payload_hash;
    if (payload.map_ != nullptr)
        payload.bytes_ = {static_cast<const uint8_t*>(payload.map_) + sizeof(EntryHeader),
                          payload.map_size_ - sizeof(EntryHeader)};
    {
        std::lock_guard lock(mutex_);
        ++stats_.kinds[static_cast<size_t>(kind)].misses; // undone below on a hit
    }
    if (!found) return false;
    const EntryHeader& h = entry.header;
    std::string why;
    if (entry.header_bytes < sizeof(EntryHeader)) {
        why = "truncated (" + std::to_string(entry.file_size) + " bytes, shorter than its header)";
    } else if (std::memcmp(h.magic, kMagic, sizeof(kMagic)) != 0 || h.header_hash != header_hash(h)) {
        why = "corrupt (bad header)";
    } else if (h.format_version != kCacheFormatVersion || h.kind != static_cast<uint32_t>(kind) || h.key_lo != key.lo ||
               h.key_hi != key.hi) {
        why = "another entry's (its header names another key, kind or version)";
    } else if (h.payload_size != entry.file_size - sizeof(EntryHeader) || payload.bytes().size() != h.payload_size) {
        why = "truncated (" + std::to_string(entry.file_size - sizeof(EntryHeader)) + " of " +
              std::to_string(h.payload_size) + " payload bytes)";
    } else if (read == Read::Streamed && !hashed) {
        why = "unreadable (a read of its payload failed)";
    } else if (read != Read::Deferred &&
               (hashed ? streamed_hash : content_hash(payload.bytes().data(), payload.bytes().size())) !=
                   h.payload_hash) {
        why = "corrupt (its payload checksum does not match)";
    }
    if (!why.empty()) {
        payload.reset();
        bad_entry(kind, key, why);
        return false;
    }
    ::utimensat(AT_FDCWD, path.c_str(), nullptr, 0); // least recently used: a hit is a use
    std::lock_guard lock(mutex_);
    CacheCounts& c = stats_.kinds[static_cast<size_t>(kind)];
    --c.misses;
    ++c.hits;
    c.bytes_read += entry.file_size;
    return true;
}

void CompileCache::stale(CacheKind kind, const CacheKey& key, const std::string& why) {
    {
        std::lock_guard lock(mutex_);
        retry_ = true;
    }
    bad_entry(kind, key, why);
}

bool CompileCache::retry_requested() const {
    std::lock_guard lock(mutex_);
    return retry_;
}

void CompileCache::begin_retry() {
    std::lock_guard lock(mutex_);
    retry_ = false;
    for (CacheCounts& c : stats_.kinds) c = CacheCounts{0, 0, 0, c.rebuilt, 0, 0};
    stats_.evicted = 0;
}

void CompileCache::reject(CacheKind kind, const CacheKey& key, const std::string& why) {
    {
        std::lock_guard lock(mutex_);
        CacheCounts& c = stats_.kinds[static_cast<size_t>(kind)];
        --c.hits;
        ++c.misses;
    }
    bad_entry(kind, key, why);
}

void CompileCache::store(CacheKind kind, const CacheKey& key, std::span<const uint8_t> payload) {
    const std::span<const uint8_t> parts[1] = {payload};
    store(kind, key, parts);
}

void CompileCache::store(CacheKind kind, const CacheKey& key, std::span<const std::span<const uint8_t>> parts) {
    uint64_t payload_size = 0;
    XXH3_state_t state;
    XXH3_64bits_reset(&state);
    for (const std::span<const uint8_t> p : parts) {
        payload_size += p.size();
        XXH3_64bits_update(&state, p.data(), p.size());
    }
    if (payload_size + sizeof(EntryHeader) > size_limit_) return; // it would evict everything, itself too
    EntryHeader h{};
    std::memcpy(h.magic, kMagic, sizeof(kMagic));
    h.format_version = kCacheFormatVersion;
    h.kind = static_cast<uint32_t>(kind);
    h.key_lo = key.lo;
    h.key_hi = key.hi;
    h.payload_size = payload_size;
    h.payload_hash = XXH3_64bits_digest(&state); // = content_hash of the parts joined
    h.header_hash = header_hash(h);
    // The temporary file is in the cache folder, on the entry's file system, so the rename is
    // atomic: readers see the old entry, no entry or the whole new one, never a partial file.
    // No fsync: an entry torn by a crash fails its checksum and is rebuilt.
    const std::string temp = (fs::path(dir_) / cache_version_folder() / "tmp" / temporary_name(key)).string();
    const std::string path = entry_path(kind, key);
    const int fd = ::open(temp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
    bool ok = fd >= 0;
    int error = ok ? 0 : errno;
    if (ok) {
        ok = write_all(fd, &h, sizeof(h));
        for (size_t i = 0; ok && i < parts.size(); ++i) ok = write_all(fd, parts[i].data(), parts[i].size());
        if (!ok) error = errno;
        if (::close(fd) != 0 && ok) {
            ok = false;
            error = errno;
        }
        if (ok && ::rename(temp.c_str(), path.c_str()) != 0) {
            ok = false;
            error = errno;
        }
        if (!ok) ::unlink(temp.c_str());
    }
    std::lock_guard lock(mutex_);
    if (!ok) {
        warn_once("cannot write to the compile cache " + dir_ + " (" + std::strerror(error) +
                  "); this compile's products are not cached");
        return;
    }
    CacheCounts& c = stats_.kinds[static_cast<size_t>(kind)];
    ++c.stored;
    c.bytes_written += sizeof(h) + payload_size;
}

void CompileCache::evict() {
    struct Entry {
        int64_t mtime;
        uint64_t size;
        fs::path path;
    };
    std::vector<Entry> entries;
    uint64_t total = 0;
    std::error_code ec;
    const fs::path root = fs::path(dir_) / cache_version_folder();
    for (size_t k = 0; k < static_cast<size_t>(CacheKind::Count); ++k) {
        for (const fs::directory_entry& e : fs::directory_iterator(root / kKindNames[k], ec)) {
            std::error_code size_ec;
            const uint64_t size = e.file_size(size_ec);
            if (size_ec) continue; // removed meanwhile by another compile
            entries.push_back({mtime_of(e), size, e.path()});
            total += size;
        }
    }
    const auto now = std::chrono::system_clock::now();
    for (const fs::directory_entry& e : fs::directory_iterator(root / "tmp", ec)) {
        const int64_t age_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(now.time_since_epoch()).count() -
                               mtime_of(e);
        if (age_ns > std::chrono::duration_cast<std::chrono::nanoseconds>(kStaleTemporary).count())
            fs::remove(e.path(), ec);
    }
    if (total <= size_limit_) return;
    std::sort(entries.begin(), entries.end(), [](const Entry& a, const Entry& b) { return a.mtime < b.mtime; });
    uint64_t removed = 0;
    for (const Entry& e : entries) {
        if (total <= size_limit_) break;
        fs::remove(e.path, ec); // ENOENT: another compile evicted it first; the size is gone all the same
        total -= e.size;
        ++removed;
    }
    std::lock_guard lock(mutex_);
    stats_.evicted += removed;
}

CacheStats CompileCache::stats() const {
    std::lock_guard lock(mutex_);
    return stats_;
}

std::vector<std::string> CompileCache::take_warnings() {
    std::lock_guard lock(mutex_);
    return std::exchange(warnings_, {});
}

Status read_cache_info(const std::string& dir, CacheInfo& out) {
    out = CacheInfo{};
    out.dir = dir;
    std::error_code ec;
    if (!fs::exists(dir, ec)) return Status::success();
    if (!fs::is_directory(dir, ec)) return Status::error(dir + ": the compile cache is not a folder");
    for (const fs::directory_entry& e : fs::directory_iterator(dir, ec)) {
        const std::string name = e.path().filename().string();
        if (e.is_directory(ec) && name.size() > 1 && name[0] == 'v' && name != cache_version_folder()) ++out.other_versions;
    }
    const fs::path root = fs::path(dir) / cache_version_folder();
    for (size_t k = 0; k < static_cast<size_t>(CacheKind::Count); ++k) {
        for (const fs::directory_entry& e : fs::directory_iterator(root / kKindNames[k], ec)) {
            std::error_code size_ec;
            const uint64_t size = e.file_size(size_ec);
            if (size_ec) continue;
            ++out.entries[k];
            out.bytes[k] += size;
            const int64_t seconds = mtime_of(e) / 1000000000;
            out.oldest_unix = out.total_entries == 0 ? seconds : std::min(out.oldest_unix, seconds);
            out.newest_unix = std::max(out.newest_unix, seconds);
            ++out.total_entries;
            out.total_bytes += size;
        }
    }
    for (const fs::directory_entry& e : fs::directory_iterator(root / "tmp", ec)) {
        (void)e;
        ++out.temporary_files;
    }
    return Status::success();
}

} // namespace kiln::compiler
