#pragma once
/// \file
/// Adaptive sampling's stopping rule on the device (runtime/app/adaptive.h says what the rule is).
/// The host's rule reads every pixel's sums back (6 floats, 2 words), runs a 3x3 pass and writes
/// the stop words: at 512x512 on an H100's host that was 1.5 ms of download and 1-2 ms of rule per
/// decision point while the GPU waited, as long as a few samples of a cheap scene. Here the same
/// per-pixel arithmetic and the same order of sums (runtime/core/adaptive_rule.h) run as kernels
/// over the film, and only the count of pixels stopped (and, for the mean goals, one double per
/// 4096 pixels) crosses the bus. No CUDA types, so CudaRenderer's Impl holds one without nvcc
/// headers.

#include "format/status.h"
#include "runtime/core/adaptive_rule.h"
#include "runtime/core/film.h"

#include <cstddef>
#include <cstdint>
#include <vector>

namespace kiln::cuda {

class DeviceDecisions {
  public:
    DeviceDecisions() = default;
    ~DeviceDecisions();
    DeviceDecisions(const DeviceDecisions&) = delete;
    DeviceDecisions& operator=(const DeviceDecisions&) = delete;

    /// Allocates, on the current device, the buffers of a width x height image: the spread or
    /// error map, the cost map, the list of pixels still sampling, the blocks' sums and the
    /// selection's scratch (about 12 bytes per pixel: allocated_bytes()).
    Status init(uint32_t width, uint32_t height);
    uint64_t allocated_bytes() const { return allocated_; }

    /// The rule at `samples_done` (a decision point) over the film's sums, its stop words
    /// (`stopped`, the device words film.stopped_at reads) and cost sums: every pixel still
    /// sampling that the rule stops gets `samples_done`; `stopped_now` counts them. The same
    /// pixels the host's rule (AdaptiveSampler) stops from the same sums.
    Status decide(const FilmView& film, uint32_t* stopped, const StopRule& rule, uint32_t samples_done,
                  uint64_t& stopped_now);

    /// The pixels still sampling (stopped null: every pixel), in index order, into the device list
    /// active(); `expected`: how many there must be (an error otherwise).
    Status list_sampling(const uint32_t* stopped, uint32_t expected);
    const uint32_t* active() const { return active_; }

  private:
    uint32_t width_ = 0, height_ = 0;
    size_t pixels_ = 0, blocks_ = 0;
    float* map_ = nullptr;    ///< error (pixel goal) or spread (mean goals) per pixel
    float* cost_ = nullptr;   ///< cost per sample per pixel (mean goal)
    uint32_t* active_ = nullptr;
    double* block_sums_ = nullptr;
    uint32_t* block_counts_ = nullptr;
    unsigned long long* counter_ = nullptr; ///< pixels stopped by a decision, then selected
    void* select_temp_ = nullptr;
    size_t select_bytes_ = 0;
    uint64_t allocated_ = 0;
    std::vector<double> host_sums_;     ///< the blocks' sums read back (mean goals)
    std::vector<uint32_t> host_counts_;
};

} // namespace kiln::cuda
