#pragma once
/// \file
/// Checkpoints of long renders (kiln-render --checkpoint / --resume, docs/kiln-render.md): the
/// backend's accumulation buffers and counters, written atomically, plus what identifies the render
/// they belong to (the xxHash64 of the .kiln bytes, every setting that changes the image, the
/// kiln-render version). A checkpoint of another scene, version or settings is refused with a
/// message saying which.
///
/// Also the two things kiln-render's render loop needs to stop and save cleanly: a SIGINT/SIGTERM
/// flag (the handler only sets it) and timers for the periodic writes.

#include "format/status.h"
#include "runtime/app/backend.h"

#include <cstdint>
#include <initializer_list>
#include <string>
#include <utility>

namespace kiln::app {

/// Checkpoint file version: bump on any change of the byte layout or of what a stored buffer
/// means. 2: the albedo sums hold the denoiser albedo (base colour in [0, 1], not emission).
/// 3: the adaptive-sampling state (odd-sample radiance sums, stop words) after the AOVs.
/// 4: the adaptive state also holds each pixel's ray sum (the mean goal's cost per sample).
/// 5: that sum is in cost units (runtime/core/path.h path_cost_units), no longer rays.
inline constexpr uint32_t kCheckpointVersion = 5;

/// Everything a checkpoint file holds.
struct Checkpoint {
    uint64_t scene_hash = 0;  ///< xxHash64 (seed 0) of the whole .kiln file
    uint64_t scene_bytes = 0; ///< size of the .kiln file
    std::string tool_version; ///< KILN_VERSION of the writer
    /// Every setting that changes the image, as "key=value" lines (render_settings_key()).
    std::string settings;
    uint32_t width = 0;
    uint32_t height = 0;
    uint32_t spp_target = 0;    ///< the --spp of the run that wrote it (informational)
    double render_seconds = 0.0; ///< render time of every run so far
    AccumulationState state;
};

/// The canonical text of the image-affecting settings, one "key=value\n" per entry, in the order
/// given. Backend options that do not change the image (threads, tile size) stay out.
std::string render_settings_key(std::initializer_list<std::pair<const char*, std::string>> entries);

/// Writes `c` to `path` atomically (temporary file + fsync + rename): an interrupted or failed
/// write (full disk, signal) leaves the previous checkpoint in place and no partial file.
Status write_checkpoint(const std::string& path, const Checkpoint& c);

/// Reads and checks a checkpoint file: magic, layout version, trailing xxHash64, buffer sizes.
Status read_checkpoint(const std::string& path, Checkpoint& out);

/// Refuses `c` unless it was written by this kiln-render version for the same .kiln bytes and the
/// same settings; the message names what differs.
Status check_checkpoint_matches(const Checkpoint& c, const std::string& path, uint64_t scene_hash,
                                uint64_t scene_bytes, const std::string& settings);

/// Installs SIGINT and SIGTERM handlers that only record the signal (async-signal-safe); the
/// render loop polls stop_signal() between passes.
void install_stop_handlers();
/// The signal that asked to stop (SIGINT, SIGTERM), or 0.
int stop_signal();

/// Turns a SIGBUS (the mapped `scene_path` was truncated by another process while it was being
/// rendered) into a clear message and exit status 1 instead of a crash. The .kiln mapping is
/// MAP_PRIVATE and validated at open; a file replaced by rename (as kiln-compile writes) keeps the
/// old bytes mapped and is safe, only rewriting it in place is not (docs/kiln-render.md).
void install_mapping_fault_handler(const std::string& scene_path);

/// Fires every `period_s` seconds (never when period_s <= 0).
class PeriodicTimer {
  public:
    explicit PeriodicTimer(double period_s) : period_s_(period_s) {}
    /// True once `now_s` has passed the next due time; then schedules the next one.
    bool due(double now_s) {
        if (period_s_ <= 0.0 || now_s < next_s_) return false;
        next_s_ = now_s + period_s_;
        return true;
    }
    /// Starts the first period at `now_s`.
    void start(double now_s) { next_s_ = now_s + period_s_; }

  private:
    double period_s_;
    double next_s_ = 0.0;
};

} // namespace kiln::app
