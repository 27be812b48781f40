#pragma once
/// \file
/// The CPU backend: renders a SceneView with the runtime/core integrator into float accumulation
/// buffers, multi-threaded over square tiles, one sample pass at a time so the caller can report
/// progress and stop between passes.
///
/// Determinism: a sample depends only on (seed, pixel, sample index), each pixel is owned by one
/// thread per pass, and its samples are added to its sums in sample-index order. Images are
/// therefore bit-identical for any thread count, tile size and split of the samples into passes.

#include "format/status.h"
#include "runtime/core/film.h"
#include "runtime/core/integrator.h"
#include "runtime/core/scene_view.h"
#include "runtime/cpu/cpu_bvh.h"
#include "runtime/host/aov.h"

#include <atomic>
#include <cstdint>
#include <vector>

namespace kiln::cpu {

/// The tree the CPU backend's rays traverse (kiln-render --cpu-bvh).
enum class CpuBvh : uint32_t {
    Wide,      ///< the 8-wide tree derived at init (cpu_bvh.h), SIMD over the children
    Reference, ///< the file's binary BvhNodes, scalar (runtime/core/traverse.h)
};

/// How the CPU backend spreads work.
struct CpuRenderOptions {
    uint32_t threads = 0;   ///< worker threads, 0 = every hardware thread
    uint32_t tile_size = 16; ///< tile edge in pixels (> 0)
    uint32_t aov_mask = 0;  ///< host::aov_bit() of every AOV to accumulate
    /// Keep the adaptive-sampling state (runtime/core/adaptive.h): the odd samples' radiance sum,
    /// the cost sum and a stop word per pixel; stopped pixels (set_stopped) take no more samples.
    bool adaptive = false;
    CpuBvh bvh = CpuBvh::Wide;
    CpuIsa isa = CpuIsa::Auto; ///< the wide tree's child-box test (Scalar: tests force it)
};

/// Counters of one render_samples call.
struct PassStats {
    uint64_t samples = 0;          ///< pixel samples traced
    uint64_t rays = 0;             ///< rays traced (PixelSample::ray_count summed)
    uint64_t nonfinite_samples = 0; ///< samples whose radiance was NaN or infinite
};

class CpuRenderer {
  public:
    /// Prepares buffers for `settings.width` x `settings.height` pixels. `scene` must outlive the
    /// renderer. Fails on an empty image, a zero tile size or a scene without settings.
    Status init(const SceneView& scene, const RenderSettings& settings,
                const CpuRenderOptions& options);

    /// Traces samples [samples_done(), end) of every pixel and adds them to the sums.
    Status render_samples(uint32_t end, PassStats* stats = nullptr);
    /// Adds samples [first, end) of every pixel to the sums without moving samples_done() (the
    /// caller tracks which samples the sums hold: multi-device and MPI renders, docs/multi-gpu.md).
    /// Ranges given in increasing order keep every pixel's samples in index order.
    Status render_range(uint32_t first, uint32_t end, PassStats* stats = nullptr);

    uint32_t samples_done() const { return samples_done_; }
    uint32_t width() const { return settings_.width; }
    uint32_t height() const { return settings_.height; }
    uint32_t thread_count() const { return threads_; }
    uint32_t aov_mask() const { return aov_mask_; }
    const RenderSettings& settings() const { return settings_; }
    const Camera& camera() const { return camera_; }
    /// The scene the rays traverse: init's, with the wide tree's hook when CpuBvh::Wide and
    /// wide_bvh_pays (cpu_bvh.h).
    const SceneView& scene() const { return *scene_; }
    /// Seconds init spent deriving the wide tree (0 when the reference traversal is used).
    double bvh_build_seconds() const { return bvh_build_seconds_; }
    /// The wide tree's child-box test after init (CpuIsa::Scalar for CpuBvh::Reference).
    CpuIsa isa() const { return wide_.isa(); }

    /// Totals over every pass so far.
    const PassStats& totals() const { return totals_; }

    /// Sum of the radiance samples, 3 floats per pixel, rows top to bottom.
    const std::vector<float>& radiance_sum() const { return radiance_; }
    /// Sum of one AOV (MaterialId: sample 0's value); empty when the AOV is not enabled.
    const std::vector<float>& aov_sum(host::Aov aov) const { return aovs_[static_cast<uint32_t>(aov)]; }
    /// Continues a render from saved sums (a checkpoint): samples [0, samples_done) of every pixel
    /// are in `radiance` and `aovs`, whose sizes must match this renderer's image and AOV mask.
    /// Only before the first render_samples call.
    Status restore(uint32_t samples_done, const PassStats& totals, const std::vector<float>& radiance,
                   const std::vector<float> (&aovs)[host::kAovCount]);
    /// Adaptive renders: the RGB sum of the odd-index samples, and each pixel's stop word (0 =
    /// still sampling, else the samples it holds); both empty otherwise.
    const std::vector<float>& radiance_odd_sum() const { return radiance_odd_; }
    const std::vector<uint32_t>& stopped_at() const { return stopped_at_; }
    /// Adaptive renders: each pixel's cost units over its samples (empty otherwise).
    const std::vector<uint32_t>& cost_sum() const { return cost_sum_; }
    /// Replaces the stop words (the stopping rule's decision, runtime/app/adaptive.h).
    Status set_stopped(const std::vector<uint32_t>& stopped_at);
    /// Continues an adaptive render from a checkpoint's odd sums, stop words and cost sums (with
    /// restore()).
    Status restore_adaptive(const std::vector<float>& radiance_odd, const std::vector<uint32_t>& stopped_at,
                            const std::vector<uint32_t>& cost_sum);
    /// Mean radiance (each pixel's sum / its own sample count), 3 floats per pixel; zeros before
    /// the first pass.
    std::vector<float> mean_radiance() const;
    /// Mean of one AOV, host::aov_desc(aov).channels floats per pixel (MaterialId: the value of
    /// sample 0; Spp: each pixel's sample count, always available); empty when not enabled.
    std::vector<float> mean_aov(host::Aov aov) const;

  private:
    void render_tile(uint32_t tile, uint32_t first, uint32_t end, PassStats& stats);
    void worker(uint32_t first, uint32_t end, PassStats& stats);

    const SceneView* scene_ = nullptr;
    SceneView wide_view_; ///< init's scene with host_traversal pointing at wide_
    CpuWideBvh wide_;
    double bvh_build_seconds_ = 0.0;
    RenderSettings settings_;
    Camera camera_;
    uint32_t threads_ = 1;
    uint32_t tile_size_ = 16;
    uint32_t tiles_x_ = 0;
    uint32_t tiles_y_ = 0;
    uint32_t aov_mask_ = 0;
    uint32_t samples_done_ = 0;
    PassStats totals_;
    std::vector<float> radiance_;
    std::vector<float> aovs_[host::kAovCount];
    std::vector<float> radiance_odd_;
    std::vector<uint32_t> stopped_at_;
    std::vector<uint32_t> cost_sum_;
    alignas(64) std::atomic_uint32_t next_tile_{0};
};

} // namespace kiln::cpu
