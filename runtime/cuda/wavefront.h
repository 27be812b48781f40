#pragma once
/// \file
/// The wavefront pipeline of the CUDA backend (internal to runtime/cuda): a wave of paths, several
/// sample indices of every pixel, advanced one stage per kernel: generate camera rays -> closest
/// hit -> optional material sort -> shade -> optional compaction of ended paths -> (loop while
/// paths remain) -> accumulate. Every stage calls the runtime/core functions the CPU backend and
/// the megakernel call (path_begin, path_intersect, path_shade, path_miss, film_add), so the three
/// produce the same samples.

#include "format/status.h"
#include "runtime/core/film.h"
#include "runtime/core/integrator.h"
#include "runtime/core/path.h"
#include "runtime/core/scene_view.h"
#include "runtime/cuda/cuda_renderer.h"

#include <cuda_runtime.h>

#include <cstddef>
#include <cstdint>

namespace kiln::cuda {

class Wavefront {
  public:
    ~Wavefront();

    /// Allocates the path queues for `pixels` pixels: as many samples per pixel per wave as
    /// `free_bytes_budget` allows (at least one), at most `max_samples_per_wave`.
    /// `per_class` (with `sort`): one shading kernel per material class instead of one for all.
    Status init(const SceneView& device_scene, const RenderSettings& settings, const Camera& camera,
                const FilmView& film, bool first_hit_channels, bool sort, bool per_class, bool compact,
                size_t free_bytes_budget, uint32_t max_samples_per_wave);

    /// Traces samples [first, end) of every pixel and adds them to the film.
    Status render(uint32_t first, uint32_t end);

    uint64_t rays() const { return rays_; }
    const StageTimes& times() const { return times_; }
    uint64_t path_capacity() const { return capacity_; }
    uint64_t queue_bytes() const { return queue_bytes_; }

  private:
    Status wave(uint32_t first, uint32_t samples);
    Status allocate(void** p, size_t bytes);

    SceneView scene_;
    RenderSettings settings_;
    Camera camera_;
    FilmView film_;
    bool first_hit_channels_ = false;
    bool sort_ = false;
    bool per_class_ = false;
    bool compact_ = true;
    uint32_t pixels_ = 0;
    uint32_t samples_per_wave_ = 1;
    uint64_t capacity_ = 0;
    uint64_t queue_bytes_ = 0;
    uint32_t key_bits_ = 4;
    uint32_t material_bits_ = 1;
    uint32_t* class_counts_ = nullptr;       ///< device: queue entries per material class (+ misses)
    uint32_t class_sizes_[format::kMaterialTypeCount + 1] = {};

    PathState* states_ = nullptr;
    Hit* hits_ = nullptr;
    PixelSample* firsts_ = nullptr; ///< first-hit channels per path, when enabled
    uint32_t* queue_[2] = {nullptr, nullptr};
    uint32_t* keys_[2] = {nullptr, nullptr};
    uint32_t* counter_ = nullptr;            ///< paths left after compaction / active paths
    unsigned long long* ray_counter_ = nullptr;
    void* cub_temp_ = nullptr;
    size_t cub_temp_bytes_ = 0;
    void* allocations_[16] = {};
    int allocation_count_ = 0;

    cudaEvent_t events_[2] = {nullptr, nullptr};
    uint64_t rays_ = 0;
    StageTimes times_;
};

} // namespace kiln::cuda
