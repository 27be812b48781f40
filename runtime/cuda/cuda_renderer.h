#pragma once
/// \file
/// The CUDA backend: uploads a SceneView's sections to the device through pinned staging buffers and
/// renders it with the runtime/core integrator (the same functions the CPU backend calls). This
/// header has no CUDA types, so kiln-render compiles against it with or without nvcc.

#include "format/status.h"
#include "runtime/core/adaptive_rule.h"
#include "runtime/core/integrator.h"
#include "runtime/core/scene_view.h"

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace kiln::cuda {

/// Whether the CUDA backend was compiled into this binary.
bool built();

/// Number of usable CUDA devices (0 without a driver or a GPU); `why` says why when 0.
int device_count(std::string* why = nullptr);

/// Creates device `device`'s CUDA context on a thread of its own, so it overlaps what the caller
/// does meanwhile (mapping and validating the file); join() waits for it and returns its seconds.
/// CudaRenderer::init then finds the context made. Does nothing without the CUDA backend or when
/// no device answers.
class ContextPrewarm {
  public:
    explicit ContextPrewarm(int device);
    ~ContextPrewarm();
    ContextPrewarm(const ContextPrewarm&) = delete;
    ContextPrewarm& operator=(const ContextPrewarm&) = delete;
    double join();

  private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

/// Milliseconds spent in each wavefront stage (CUDA events), summed over the render.
struct StageTimes {
    double generate_ms = 0.0;
    double intersect_ms = 0.0;
    double sort_ms = 0.0;
    double shade_ms = 0.0;
    double compact_ms = 0.0;
    double accumulate_ms = 0.0;
};

enum class Pipeline { Wavefront, Megakernel };

/// Megakernel: how samples map to threads (`kiln-render --spread-samples`). One thread per pixel
/// runs that pixel's samples one after another, which leaves the device mostly idle when fewer
/// pixels are sampling than it holds threads (a small image, or adaptive sampling's last pixels);
/// spread, each thread traces one (pixel, sample) and a second kernel adds every pixel's samples to
/// the film in index order, so the image is bit-identical either way.
enum class SpreadSamples {
    Automatic, ///< spread while fewer pixels are sampling than the device holds resident threads
    On,        ///< always spread
    Off,       ///< one thread per pixel
};

struct CudaRenderOptions {
    int device = 0;
    Pipeline pipeline = Pipeline::Megakernel; ///< fastest on the bench (bench/results)
    bool sort = false;    ///< wavefront: sort paths by material before shading
    /// wavefront with sort: one shading kernel per material class, each compiled for that BSDF
    /// alone (measured slower than one kernel: bench/results/2026-12-13-h100-per-class-kernels.md)
    bool per_class_kernels = false;
    bool compact = true;  ///< wavefront: drop ended paths from the queue after each bounce
    /// Textures through CUDA texture objects (texture units: trilinear, hardware sRGB), else the
    /// CPU's software sampler on the same bytes (bit-exact agreement; tests).
    bool hardware_textures = true;
    /// Closest-hit rays traverse the WideBvhNodes section (when the file has one) instead of the
    /// binary tree (`kiln-render --gpu-bvh wide`); `wide_ordered`: children by ray octant.
    bool wide_bvh = false;
    bool wide_ordered = true;
    /// Traverse the file's TraceBvhNodes (the GPU trace layout of the binary tree, runtime/core/
    /// trace_bvh.h) when it has them and wide_bvh is off (`--gpu-bvh trace`, the default).
    bool trace_bvh = true;
    /// Megakernel: path regeneration (a lane starts its pixel's next sample when its path ends;
    /// `--path-regen on|off`). Same image either way.
    bool regenerate = true;
    SpreadSamples spread_samples = SpreadSamples::Automatic; ///< megakernel
    /// Spread samples per launch (the results buffer); 0: about 4x the device's resident threads.
    /// Tests make it small so that one pass takes several launches.
    uint32_t spread_buffer_samples = 0;
    /// wavefront: most sample indices of every pixel in one wave (the queues hold pixels * this
    /// many paths, fewer when free device memory says so).
    uint32_t max_samples_per_wave = 4;
    /// Test hook (`KILN_CUDA_FAULT_INJECT=1` in kiln-render): the device scene's BVH pointers are
    /// replaced by an unmapped address after upload, so the first traversal faults inside the real
    /// kernel. Shows that an illegal address is reported with the kernel's name and ends cleanly.
    bool inject_fault = false;
    /// Adaptive sampling (runtime/core/adaptive.h): keep the odd samples' radiance sum and a stop
    /// word per pixel; the kernels skip stopped pixels.
    bool adaptive = false;
    bool albedo = false, normal = false, depth = false, material_id = false, metal_rough = false,
         bvh_heat = false; ///< first-hit channels to accumulate
};

/// Timings and sizes of start-up, for --stats.
struct CudaStartStats {
    std::string device_name;
    double context_seconds = 0.0;
    double upload_seconds = 0.0;
    uint64_t upload_bytes = 0;
    uint64_t device_free_before = 0, device_free_after = 0, device_total = 0;
    uint64_t scene_bytes = 0;   ///< device memory of the scene sections
    uint64_t film_bytes = 0;    ///< device memory of the accumulation buffers
    uint64_t queue_bytes = 0;   ///< device memory of the wavefront path queues (0 for megakernel)
    uint64_t path_capacity = 0; ///< paths per wave
};

class CudaRenderer {
  public:
    CudaRenderer();
    ~CudaRenderer();
    CudaRenderer(const CudaRenderer&) = delete;
    CudaRenderer& operator=(const CudaRenderer&) = delete;

    /// Creates the context, uploads the scene and allocates the film.
    Status init(const SceneView& host_scene, const RenderSettings& settings,
                const CudaRenderOptions& options);
    /// Traces samples [samples_done(), end) of every pixel (synchronous).
    Status render_samples(uint32_t end);
    /// Adds samples [first, end) of every pixel to the sums without moving samples_done() (the
    /// caller tracks which samples the sums hold: multi-device and MPI renders). Binds this
    /// renderer's device on the calling thread first, so any thread may call it.
    Status render_range(uint32_t first, uint32_t end);

    uint32_t samples_done() const;
    uint64_t rays_traced() const;
    const CudaStartStats& start_stats() const;
    /// Per-stage times of the wavefront (zeros for the megakernel, whose only stage is "render").
    StageTimes stage_times() const;

    /// Mean radiance, 3 floats per pixel, rows top to bottom.
    Status mean_radiance(std::vector<float>& out) const;
    /// Mean of one first-hit channel (by name: albedo, normal, depth, material_id, metal_rough,
    /// bvh_heat, spp); material_id is sample 0's value; empty for a channel this render does not
    /// record.
    Status mean_channel(const std::string& name, std::vector<float>& out) const;

    /// The raw sums of one channel ("radiance" or a first-hit channel name), for checkpoints.
    Status channel_sums(const std::string& name, std::vector<float>& out) const;
    /// Replaces the sums of one channel (a checkpoint's); the size must match. Before rendering.
    Status set_channel_sums(const std::string& name, const std::vector<float>& in);
    /// Continues a checkpointed render: samples [0, samples_done) are in the sums, `rays` traced.
    Status set_progress(uint32_t samples_done, uint64_t rays);

    /// Adaptive renders: replaces every pixel's stop word (the host's decision); means divide by
    /// each pixel's own count from then on. The sums of the odd samples are channel "radiance_odd".
    Status set_stopped(const std::vector<uint32_t>& stopped_at);
    /// Adaptive renders: runs the stopping rule at `samples_done` on the device's sums
    /// (runtime/cuda/adaptive_decisions.h), the decisions the host's rule makes from them;
    /// `stopped_now`: the pixels it stopped.
    Status decide_stops(const StopRule& rule, uint32_t samples_done, uint64_t& stopped_now);
    /// The stop words (empty unless adaptive), read back from the device when its decisions
    /// changed them.
    Status stop_words(std::vector<uint32_t>& out) const;
    /// Adaptive renders: each pixel's cost units over its samples (runtime/core/film.h), and
    /// their replacement from a checkpoint (before rendering; the size must match).
    Status cost_sums(std::vector<uint32_t>& out) const;
    Status set_cost_sums(const std::vector<uint32_t>& in);
    /// Pixel samples in the sums (every pixel's own count added up).
    uint64_t pixel_samples() const;

  private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

} // namespace kiln::cuda
