#pragma once
/// \file
/// The end-of-render statistics of kiln-render: printed for --stats, written as JSON for
/// --stats-json (by hand: the runtime carries no JSON library).

#include "format/status.h"
#include "runtime/cuda/cuda_renderer.h"

#include <cstdint>
#include <string>
#include <vector>

namespace kiln::app {

/// The decision points of an adaptive render and their seconds (the GPU waits for them).
struct DecisionTimes {
    uint32_t decisions = 0; ///< decision points run
    uint32_t on_device = 0; ///< of them, decided by the backend (RenderBackend::decide_stops)
    double read_s = 0.0;    ///< host rule: the backend's sums (a device download on CUDA)
    double rule_s = 0.0;    ///< host rule: the error maps and the stopping rule
    double write_s = 0.0;   ///< host rule: the new stop words to the backend
    double device_s = 0.0;  ///< backend rule: its kernels and the count read back
};

/// How many samples the pixels of an adaptive render got (runtime/app/adaptive.h).
struct SppDistribution {
    uint32_t min = 0, max = 0;
    double mean = 0.0, median = 0.0, p90 = 0.0;
    double stopped_early = 0.0; ///< share of pixels with fewer samples than --spp
    DecisionTimes timing;
};

struct RenderStats {
    std::string scene;
    std::vector<std::string> outputs;
    std::string backend;
    uint32_t threads = 0;
    uint32_t width = 0;
    uint32_t height = 0;
    uint32_t spp_requested = 0;
    uint32_t spp_rendered = 0;
    uint32_t max_depth = 0;
    uint32_t seed = 0;
    bool russian_roulette = true;
    bool time_limit_hit = false;
    uint64_t samples = 0;
    uint64_t rays = 0;
    uint64_t nonfinite_samples = 0;
    double map_validate_s = 0.0; ///< open: map + validate
    /// CUDA context creation run beside map + validate (cuda::ContextPrewarm), 0 when not run.
    double context_prewarm_s = 0.0;
    double scene_view_s = 0.0;
    double render_s = 0.0;
    double write_s = 0.0;
    double total_s = 0.0;
    double time_to_first_sample_s = 0.0; ///< process start to the end of the first pass
    uint64_t peak_rss_bytes = 0;
    uint64_t scene_bytes = 0; ///< bytes of scene data the renderer reads
    uint64_t file_bytes = 0;  ///< size of the .kiln file
    // CUDA backend only (cuda.device_name empty otherwise): the backend's own records, not copies.
    cuda::CudaStartStats cuda;
    cuda::StageTimes stage_ms;       ///< per-stage GPU milliseconds (CUDA events), summed
    std::string pipeline;            ///< wavefront or megakernel
    bool sort = false, compact = false;
    // Adaptive sampling (--target-noise; target_noise 0 otherwise).
    double target_noise = 0.0;
    uint32_t min_spp = 0;
    std::string adaptive_goal; ///< "mean" or "pixel" (--adaptive-goal)
    SppDistribution spp;
    double rays_per_second() const { return render_s > 0.0 ? static_cast<double>(rays) / render_s : 0.0; }
};

/// Peak resident set size of this process (getrusage), in bytes.
uint64_t peak_rss_bytes();

/// The human-readable summary (several lines).
std::string format_stats(const RenderStats& stats);

/// The statistics as one JSON object.
std::string stats_json(const RenderStats& stats);

} // namespace kiln::app
