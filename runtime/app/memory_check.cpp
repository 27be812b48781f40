#include "runtime/app/memory_check.h"

#include <algorithm>
#include <cinttypes>
#include <cstdio>
#include <cstring>
#include <sys/resource.h>
#include <sys/sysinfo.h>
#include <unistd.h>

namespace kiln::app {
namespace {

constexpr uint64_t kFloat = sizeof(float);
constexpr uint64_t kRgbFloats = 3;

/// MemAvailable in bytes, or 0 when /proc/meminfo cannot be read.
uint64_t meminfo_available() {
    std::FILE* f = std::fopen("/proc/meminfo", "r");
    if (f == nullptr)
        return 0;
    char line[256];
    uint64_t kib = 0;
    while (std::fgets(line, sizeof(line), f) != nullptr) {
        if (std::sscanf(line, "MemAvailable: %" SCNu64 " kB", &kib) == 1)
            break;
    }
    std::fclose(f);
    return kib * 1024u;
}

/// Virtual memory this process maps now (/proc/self/statm), or 0.
uint64_t mapped_bytes() {
    std::FILE* f = std::fopen("/proc/self/statm", "r");
    if (f == nullptr)
        return 0;
    uint64_t pages = 0;
    if (std::fscanf(f, "%" SCNu64, &pages) != 1)
        pages = 0;
    std::fclose(f);
    return pages * static_cast<uint64_t>(sysconf(_SC_PAGESIZE));
}

/// What a soft resource limit leaves, or UINT64_MAX when it is unlimited.
uint64_t limit_left(int resource) {
    rlimit lim{};
    if (getrlimit(resource, &lim) != 0 || lim.rlim_cur == RLIM_INFINITY)
        return UINT64_MAX;
    const uint64_t used = mapped_bytes();
    return lim.rlim_cur > used ? lim.rlim_cur - used : 0;
}

} // namespace

HostMemoryNeed host_memory_need(uint32_t width, uint32_t height, uint32_t aov_floats, bool cpu_film,
                                bool exr, uint32_t state_copies) {
    const uint64_t pixels = uint64_t{width} * height;
    const uint64_t floats = kRgbFloats + aov_floats;
    HostMemoryNeed need;
    need.film = cpu_film ? pixels * floats * kFloat : 0;
    // The means (radiance and each AOV) are held together while the files are written.
    need.output = pixels * floats * kFloat;
    if (exr) {
        // write_exr copies every channel into its own plane, and tinyexr's compressed image is
        // at most about as large again.
        need.output += 2 * pixels * floats * kFloat;
    } else {
        // 8-bit levels and the encoded PNG of one image at a time (3 bytes per pixel each).
        need.output += 2 * pixels * 3;
    }
    need.checkpoint = state_copies * pixels * floats * kFloat;
    return need;
}

uint64_t available_host_memory(std::string& source) {
    uint64_t bytes = meminfo_available();
    source = "MemAvailable in /proc/meminfo";
    if (bytes == 0) {
        struct sysinfo info {};
        if (sysinfo(&info) == 0) {
            bytes = (uint64_t{info.freeram} + info.bufferram) * info.mem_unit;
            source = "free memory (sysinfo)";
        } else {
            bytes = UINT64_MAX;
            source = "unknown";
        }
    }
    for (const int resource : {RLIMIT_AS, RLIMIT_DATA}) {
        const uint64_t left = limit_left(resource);
        if (left < bytes) {
            bytes = left;
            source = resource == RLIMIT_AS ? "left under RLIMIT_AS (ulimit -v)"
                                           : "left under RLIMIT_DATA (ulimit -d)";
        }
    }
    return bytes;
}

std::string format_bytes(uint64_t bytes) {
    char buf[64];
    std::snprintf(buf, sizeof(buf), "%.1f GiB",
                  static_cast<double>(bytes) / (1024.0 * 1024.0 * 1024.0));
    return buf;
}

Status check_host_memory(const HostMemoryNeed& need, uint64_t available, const std::string& source,
                         const std::string& what) {
    if (need.total() <= available)
        return Status::success();
    std::string parts;
    auto part = [&](const char* name, uint64_t bytes) {
        if (bytes == 0)
            return;
        parts += (parts.empty() ? "" : ", ") + std::string(name) + " " + format_bytes(bytes);
    };
    part("film sums", need.film);
    part("output buffers", need.output);
    part("checkpoint copies", need.checkpoint);
    return Status::error(what + " needs " + std::to_string(need.total()) + " bytes (" +
                         format_bytes(need.total()) + ": " + parts + ") of host memory, but only " +
                         std::to_string(available) + " bytes (" + format_bytes(available) +
                         ") are available (" + source + "); lower --res or drop AOVs");
}

} // namespace kiln::app
