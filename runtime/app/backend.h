#pragma once
/// \file
/// The renderers kiln-render drives, behind one small host-side interface: the CPU thread pool and
/// the CUDA backend (both run the same runtime/core integrator).

#include "format/status.h"
#include "runtime/app/stats.h"
#include "runtime/core/adaptive_rule.h"
#include "runtime/core/integrator.h"
#include "runtime/core/scene_view.h"
#include "runtime/host/aov.h"

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace kiln::app {

/// What a backend has accumulated: sums (not means) and counters. A checkpoint stores it; loading
/// it into a fresh backend of the same scene and settings continues the render exactly where it
/// stopped (both backends add a pixel's samples in index order, so the sums do not depend on how
/// the samples were split into passes or runs).
struct AccumulationState {
    uint32_t samples_done = 0;  ///< samples [0, samples_done) of every pixel are in the sums
    uint64_t samples = 0;       ///< pixel samples traced
    uint64_t rays = 0;          ///< rays traced
    uint64_t nonfinite = 0;     ///< samples whose radiance was not finite (CPU)
    std::vector<float> radiance;                 ///< 3 floats per pixel
    std::vector<float> aovs[host::kAovCount];    ///< per enabled AOV (MaterialId: sample 0's value)
    /// Adaptive renders only (empty otherwise, runtime/core/adaptive.h): the odd-index samples'
    /// radiance sums (3 floats per pixel), each pixel's stop word (0 = still sampling) and its
    /// cost units over its samples (runtime/core/path.h path_cost_units).
    std::vector<float> radiance_odd;
    std::vector<uint32_t> stopped_at;
    std::vector<uint32_t> cost_sum;
};

class RenderBackend {
  public:
    virtual ~RenderBackend() = default;
    virtual const char* name() const = 0;
    /// Traces samples [samples_done(), end) of every pixel.
    virtual Status render_samples(uint32_t end) = 0;
    /// Adds samples [first, end) of every pixel to the sums without moving samples_done() (for
    /// runtime/app/multi_device.h and the MPI ranks, which track which samples the sums hold).
    virtual Status render_range(uint32_t first, uint32_t end) = 0;
    virtual uint32_t samples_done() const = 0;
    virtual uint64_t samples_traced() const = 0;
    virtual uint64_t rays_traced() const = 0;
    virtual uint64_t nonfinite_samples() const = 0;
    virtual uint32_t thread_count() const = 0;
    /// Per-pixel means: each pixel's sums over its own sample count (0 for a pixel without samples).
    virtual Status mean_radiance(std::vector<float>& out) const = 0;
    /// As mean_radiance for one AOV; empty for an AOV this render does not record (the spp AOV is
    /// always there).
    virtual Status mean_aov(host::Aov aov, std::vector<float>& out) const = 0;
    /// Copies the sums and counters out (radiance and every enabled AOV).
    virtual Status save_state(AccumulationState& out) const = 0;
    /// Replaces the sums and counters of a backend that has not rendered yet; the buffer sizes must
    /// match the image size and the enabled AOVs.
    virtual Status load_state(const AccumulationState& in) = 0;
    /// Adaptive renders (BackendOptions::adaptive): the radiance sums and the odd-index samples'
    /// sums, 3 floats per pixel each, for the stopping rule (runtime/app/adaptive.h).
    virtual Status radiance_halves(std::vector<float>& sum, std::vector<float>& odd_sum) const {
        (void)sum;
        (void)odd_sum;
        return Status::error(std::string(name()) + " backend: no adaptive sampling");
    }
    /// Adaptive renders: each pixel's cost units over its samples (path_cost_units; its cost per
    /// sample once divided by its count).
    virtual Status cost_sums(std::vector<uint32_t>& out) const {
        (void)out;
        return Status::error(std::string(name()) + " backend: no adaptive sampling");
    }
    /// Adaptive renders: replaces every pixel's stop word; stopped pixels take no more samples
    /// and their means divide by their own count.
    virtual Status set_stopped(const std::vector<uint32_t>& stopped_at) {
        (void)stopped_at;
        return Status::error(std::string(name()) + " backend: no adaptive sampling");
    }
    /// Adaptive renders: runs the stopping rule at `samples_done` on the backend's own sums and
    /// stop words where the backend can (CUDA: kernels, so only a count crosses the bus), making
    /// the decisions the host's rule makes from the same sums (runtime/core/adaptive_rule.h).
    /// `decided` false: it cannot, and the caller runs the rule on the host (radiance_halves,
    /// cost_sums, set_stopped). `stopped_now`: the pixels it stopped.
    virtual Status decide_stops(const StopRule& rule, uint32_t samples_done, uint64_t& stopped_now, bool& decided) {
        (void)rule;
        (void)samples_done;
        stopped_now = 0;
        decided = false;
        return Status::success();
    }
    /// Adaptive renders: every pixel's stop word as the backend holds it.
    virtual Status stop_words(std::vector<uint32_t>& out) const {
        (void)out;
        return Status::error(std::string(name()) + " backend: no adaptive sampling");
    }
    /// Adds backend-specific figures (device, upload, stage times) to the statistics; call it
    /// after rendering.
    virtual void fill_stats(RenderStats&) const {}
};

struct BackendOptions {
    std::string kind = "auto"; ///< auto, cpu or cuda
    uint32_t threads = 0;      ///< CPU
    uint32_t tile_size = 16;   ///< CPU
    uint32_t aov_mask = 0;
    bool adaptive = false;     ///< keep the adaptive-sampling state (--target-noise)
    bool verbose = true;       ///< say which backend auto picked
    std::string pipeline = "megakernel"; ///< CUDA: megakernel or wavefront
    bool sort = false;         ///< CUDA wavefront: material sort
    bool per_class = false;    ///< CUDA wavefront with sort: one shading kernel per material class
    bool compact = true;       ///< CUDA wavefront: stream compaction
    uint32_t samples_per_wave = 4; ///< CUDA wavefront: most samples of every pixel per wave
    bool hardware_textures = true; ///< CUDA: texture objects (else the CPU's sampler on device)
    bool wide_bvh = false;     ///< CUDA: closest-hit rays traverse WideBvhNodes when the file has them (--gpu-bvh)
    bool trace_bvh = true;     ///< CUDA: rays traverse TraceBvhNodes when the file has them (--gpu-bvh trace)
    bool path_regen = true;    ///< CUDA megakernel: path regeneration (--path-regen)
    std::string spread_samples = "auto"; ///< CUDA megakernel: auto, on or off (--spread-samples)
    uint32_t spread_buffer_samples = 0;  ///< CUDA: CudaRenderOptions::spread_buffer_samples (tests)
    bool wide_ordered = true;  ///< CUDA wide traversal: visit children by ray octant (--gpu-bvh-order)
    bool cpu_wide_bvh = true;  ///< CPU: the wide tree derived at load (else the reference traversal; --cpu-bvh)
    int device = 0;            ///< CUDA device index (--gpus, MPI local rank)
    bool device_decisions = true; ///< CUDA: adaptive sampling's rule on the device (tests: false, the host's)
};

/// Creates and initialises the backend `options.kind` names; auto takes CUDA when a device is
/// present and the backend is built, else the CPU.
Status make_backend(const SceneView& scene, const RenderSettings& settings,
                    const BackendOptions& options, std::unique_ptr<RenderBackend>& out);

/// True when make_backend with this kind renders on the CPU (cpu, or auto without a device).
bool backend_resolves_to_cpu(const std::string& kind);

/// "cpu" or "cpu, cuda".
std::string built_backends();

} // namespace kiln::app
