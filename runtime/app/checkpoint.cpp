#include "runtime/app/checkpoint.h"

#include "format/writer.h"

#define XXH_INLINE_ALL
#include <xxhash.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstring>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <vector>

namespace kiln::app {

namespace {

// Layout (little-endian, as written by x86-64 and aarch64 hosts):
//   "KILNCKPT" | u32 version | u32 flags (0)
//   u64 scene_hash | u64 scene_bytes | u32 width | u32 height | u32 samples_done | u32 spp_target
//   u64 samples | u64 rays | u64 nonfinite | f64 render_seconds
//   u32 n + tool_version bytes | u32 n + settings bytes
//   u32 aov_mask | u64 n + radiance floats | per AOV bit set: u64 n + floats
//   u32 adaptive (0 or 1) | if 1: u64 n + odd-sample radiance floats | u64 n + u32 stop words
//                                 | u64 n + u32 cost sums
//   u64 xxHash64 (seed 0) of every byte before it
constexpr char kMagic[8] = {'K', 'I', 'L', 'N', 'C', 'K', 'P', 'T'};
constexpr uint32_t kMaxString = 1u << 16;

/// Streams bytes to an AtomicFile and hashes them on the way. Small fields gather in a buffer that
/// is hashed and written together with the next large block.
class HashedWriter {
  public:
    explicit HashedWriter(format::AtomicFile& f) : file_(f) { XXH64_reset(&state_, 0); }
    void bytes(const void* p, size_t n) {
        const auto* b = static_cast<const uint8_t*>(p);
        pending_.insert(pending_.end(), b, b + n);
    }
    template <class T> void value(T v) { bytes(&v, sizeof(v)); }
    void string(const std::string& s) {
        value(static_cast<uint32_t>(s.size()));
        bytes(s.data(), s.size());
    }
    template <class T> Status array(const std::vector<T>& v) {
        value(static_cast<uint64_t>(v.size()));
        KILN_TRY(flush());
        return block(v.data(), v.size() * sizeof(T));
    }
    Status floats(const std::vector<float>& v) { return array(v); }
    Status finish() {
        KILN_TRY(flush());
        const uint64_t digest = XXH64_digest(&state_);
        return file_.write({reinterpret_cast<const uint8_t*>(&digest), sizeof(digest)});
    }

  private:
    Status block(const void* p, size_t n) {
        XXH64_update(&state_, p, n);
        return file_.write({static_cast<const uint8_t*>(p), n});
    }
    Status flush() {
        KILN_TRY(block(pending_.data(), pending_.size()));
        pending_.clear();
        return Status::success();
    }
    format::AtomicFile& file_;
    XXH64_state_t state_;
    std::vector<uint8_t> pending_;
};

/// Bounds-checked reads from a file image.
class Cursor {
  public:
    Cursor(const std::vector<uint8_t>& b, size_t end) : b_(b), end_(end) {}
    bool bytes(void* out, size_t n) {
        if (n > end_ - pos_) return false;
        std::memcpy(out, b_.data() + pos_, n);
        pos_ += n;
        return true;
    }
    template <class T> bool value(T& v) { return bytes(&v, sizeof(v)); }
    bool string(std::string& s) {
        uint32_t n = 0;
        if (!value(n) || n > kMaxString || n > end_ - pos_) return false;
        s.assign(reinterpret_cast<const char*>(b_.data() + pos_), n);
        pos_ += n;
        return true;
    }
    template <class T> bool array(std::vector<T>& v, uint64_t expected) {
        uint64_t n = 0;
        if (!value(n) || n != expected || n > (end_ - pos_) / sizeof(T)) return false;
        v.resize(n);
        return bytes(v.data(), n * sizeof(T));
    }
    bool floats(std::vector<float>& v, uint64_t expected) { return array(v, expected); }
    bool at_end() const { return pos_ == end_; }

  private:
    const std::vector<uint8_t>& b_;
    size_t end_;
    size_t pos_ = 0;
};

Status read_whole_file(const std::string& path, std::vector<uint8_t>& out) {
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) return Status::error(path + ": cannot open checkpoint: " + std::strerror(errno));
    struct stat st {};
    if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
        ::close(fd);
        return Status::error(path + ": not a regular file");
    }
    out.resize(static_cast<size_t>(st.st_size));
    size_t done = 0;
    while (done < out.size()) {
        const ssize_t n = ::read(fd, out.data() + done, out.size() - done);
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) {
            const int err = errno;
            ::close(fd);
            return Status::error(path + ": cannot read checkpoint: " + (n == 0 ? "truncated" : std::strerror(err)));
        }
        done += static_cast<size_t>(n);
    }
    ::close(fd);
    return Status::success();
}

std::atomic<int> g_stop_signal{0};
static_assert(std::atomic<int>::is_always_lock_free, "the signal handler needs a lock-free flag");

void on_stop_signal(int sig) { g_stop_signal.store(sig, std::memory_order_relaxed); }

/// The first line where two "key=value" lists differ, for the refusal message.
std::string first_difference(const std::string& saved, const std::string& now) {
    size_t a = 0, b = 0;
    while (a < saved.size() || b < now.size()) {
        const size_t ea = std::min(saved.find('\n', a), saved.size());
        const size_t eb = std::min(now.find('\n', b), now.size());
        const std::string la = saved.substr(a, ea - a), lb = now.substr(b, eb - b);
        if (la != lb) {
            return "the checkpoint has '" + (la.empty() ? std::string("(nothing)") : la) + "', this render '" +
                   (lb.empty() ? std::string("(nothing)") : lb) + "'";
        }
        a = ea + 1;
        b = eb + 1;
    }
    return "they differ";
}

} // namespace

std::string render_settings_key(std::initializer_list<std::pair<const char*, std::string>> entries) {
    std::string out;
    for (const auto& [key, value] : entries) {
        out += key;
        out += '=';
        out += value;
        out += '\n';
    }
    return out;
}

Status write_checkpoint(const std::string& path, const Checkpoint& c) {
    const AccumulationState& s = c.state;
    uint32_t aov_mask = 0;
    for (uint32_t i = 0; i < host::kAovCount; ++i) aov_mask |= s.aovs[i].empty() ? 0u : (1u << i);
    format::AtomicFile file;
    KILN_TRY(file.open(path));
    HashedWriter w(file);
    w.bytes(kMagic, sizeof(kMagic));
    w.value(kCheckpointVersion);
    w.value(uint32_t{0});
    w.value(c.scene_hash);
    w.value(c.scene_bytes);
    w.value(c.width);
    w.value(c.height);
    w.value(s.samples_done);
    w.value(c.spp_target);
    w.value(s.samples);
    w.value(s.rays);
    w.value(s.nonfinite);
    w.value(c.render_seconds);
    w.string(c.tool_version);
    w.string(c.settings);
    w.value(aov_mask);
    KILN_TRY(w.floats(s.radiance));
    for (uint32_t i = 0; i < host::kAovCount; ++i) {
        if (aov_mask & (1u << i)) KILN_TRY(w.floats(s.aovs[i]));
    }
    const bool adaptive = !s.stopped_at.empty();
    w.value(uint32_t{adaptive ? 1u : 0u});
    if (adaptive) {
        KILN_TRY(w.floats(s.radiance_odd));
        KILN_TRY(w.array(s.stopped_at));
        KILN_TRY(w.array(s.cost_sum));
    }
    KILN_TRY(w.finish());
    return file.commit();
}

Status read_checkpoint(const std::string& path, Checkpoint& out) {
    out = Checkpoint{};
    std::vector<uint8_t> b;
    KILN_TRY(read_whole_file(path, b));
    auto bad = [&](const std::string& what) { return Status::error(path + ": not a usable checkpoint: " + what); };
    if (b.size() < sizeof(kMagic) + 8 || std::memcmp(b.data(), kMagic, sizeof(kMagic)) != 0) {
        return bad("no kiln-render checkpoint magic");
    }
    uint32_t version = 0;
    std::memcpy(&version, b.data() + sizeof(kMagic), sizeof(version));
    if (version != kCheckpointVersion) {
        return bad("layout version " + std::to_string(version) + ", this kiln-render reads version " +
                   std::to_string(kCheckpointVersion));
    }
    uint64_t digest = 0;
    std::memcpy(&digest, b.data() + b.size() - sizeof(digest), sizeof(digest));
    if (XXH64(b.data(), b.size() - sizeof(digest), 0) != digest) return bad("checksum mismatch (truncated or corrupted)");

    Cursor r(b, b.size() - sizeof(digest));
    char magic[8];
    uint32_t flags = 0, aov_mask = 0;
    AccumulationState& s = out.state;
    bool ok = r.bytes(magic, sizeof(magic)) && r.value(version) && r.value(flags) && r.value(out.scene_hash) &&
              r.value(out.scene_bytes) && r.value(out.width) && r.value(out.height) && r.value(s.samples_done) &&
              r.value(out.spp_target) && r.value(s.samples) && r.value(s.rays) && r.value(s.nonfinite) &&
              r.value(out.render_seconds) && r.string(out.tool_version) && r.string(out.settings) &&
              r.value(aov_mask);
    if (!ok) return bad("truncated header");
    if (out.width == 0 || out.height == 0 || out.width > 65536 || out.height > 65536 || (aov_mask & ~host::kAllAovs)) {
        return bad("invalid image size or AOV mask");
    }
    const uint64_t pixels = uint64_t{out.width} * out.height;
    if (!r.floats(s.radiance, pixels * 3)) return bad("radiance buffer does not match " + std::to_string(pixels) + " pixels");
    for (uint32_t i = 0; i < host::kAovCount; ++i) {
        if ((aov_mask & (1u << i)) && !r.floats(s.aovs[i], pixels * host::kAovDescs[i].channels)) {
            return bad(std::string("AOV ") + host::kAovDescs[i].name + " buffer does not match the image size");
        }
    }
    uint32_t adaptive = 0;
    if (!r.value(adaptive) || adaptive > 1) return bad("truncated or invalid adaptive-sampling flag");
    if (adaptive == 1 && (!r.floats(s.radiance_odd, pixels * 3) || !r.array(s.stopped_at, pixels) ||
                          !r.array(s.cost_sum, pixels))) {
        return bad("adaptive-sampling buffers do not match the image size");
    }
    for (const uint32_t stop : s.stopped_at) { // a stopped pixel holds at most every sample done
        if (stop > s.samples_done) return bad("a pixel's stop count is past the samples done");
    }
    if (!r.at_end()) return bad("trailing bytes");
    return Status::success();
}

Status check_checkpoint_matches(const Checkpoint& c, const std::string& path, uint64_t scene_hash,
                                uint64_t scene_bytes, const std::string& settings) {
    const std::string refuse = path + ": refusing to resume: ";
    if (c.tool_version != KILN_VERSION) {
        return Status::error(refuse + "written by kiln-render " + c.tool_version + ", this is " KILN_VERSION);
    }
    if (c.scene_hash != scene_hash || c.scene_bytes != scene_bytes) {
        return Status::error(refuse + "it belongs to another .kiln file (xxHash64 " + std::to_string(c.scene_hash) +
                             ", " + std::to_string(c.scene_bytes) + " bytes; this scene: " + std::to_string(scene_hash) +
                             ", " + std::to_string(scene_bytes) + " bytes)");
    }
    if (c.settings != settings) {
        return Status::error(refuse + "the render settings differ: " + first_difference(c.settings, settings));
    }
    return Status::success();
}

void install_stop_handlers() {
    struct sigaction sa {};
    sa.sa_handler = on_stop_signal;
    sigemptyset(&sa.sa_mask);
    sa.sa_flags = SA_RESTART | SA_RESETHAND; // a second Ctrl-C ends the process at once
    sigaction(SIGINT, &sa, nullptr);
    sigaction(SIGTERM, &sa, nullptr);
    // Past RLIMIT_FSIZE a write should fail with EFBIG (a clear error, the temporary file
    // removed), not kill the process with SIGXFSZ half-way through an atomic write.
    std::signal(SIGXFSZ, SIG_IGN);
}

int stop_signal() { return g_stop_signal.load(std::memory_order_relaxed); }

namespace {

char g_bus_message[1024];
size_t g_bus_message_size = 0;

void on_bus_error(int) {
    // Only async-signal-safe calls: the message was formatted at install time.
    ssize_t ignored = ::write(STDERR_FILENO, g_bus_message, g_bus_message_size);
    (void)ignored;
    ::_exit(1);
}

} // namespace

void install_mapping_fault_handler(const std::string& scene_path) {
    const std::string m = "kiln-render: " + scene_path +
                          ": the scene file shrank while mapped (SIGBUS): it was truncated or rewritten in place "
                          "during the render; replace .kiln files by rename, as kiln-compile does\n";
    g_bus_message_size = std::min(m.size(), sizeof(g_bus_message));
    std::memcpy(g_bus_message, m.data(), g_bus_message_size);
    struct sigaction sa {};
    sa.sa_handler = on_bus_error;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGBUS, &sa, nullptr);
}

} // namespace kiln::app
