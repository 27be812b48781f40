#pragma once
/// \file
/// The CUDA side of bench/trace: the scene's geometry on the device and the trace kernels of
/// runtime/cuda/trace_kernels.h timed with CUDA events (kernel time only). Without the CUDA
/// backend built, init reports so and nothing else runs.

#include "bench/trace/trace_rays.h"
#include "format/status.h"
#include "runtime/core/scene_view.h"
#include "runtime/core/trace_bvh.h"

#include <memory>
#include <string>
#include <vector>

namespace kiln::bench {

/// Which device traversal a run uses (runtime/cuda/trace_kernels.h TraceLayout, same values).
enum class GpuLayout : uint32_t { Reference = 0, Trace = 1, Wide = 2 };

struct GpuRun {
    std::vector<double> ms; ///< kernel milliseconds of every timed launch
    uint64_t launch_rays = 0;
    int registers = 0;
    int local_bytes = 0;
    int warps_per_sm = 0;
    int max_warps_per_sm = 0;
    std::vector<TraceHit> hits;      ///< closest hits of the set (first copy), for the check
    std::vector<uint32_t> occluded;  ///< any-hit results
};

class GpuTracer {
  public:
    GpuTracer();
    ~GpuTracer();
    /// Whether a CUDA device can be used (not built, no device: the reason).
    static Status probe();
    /// Uploads the sections traversal reads (trees, primitives, and what alpha coverage needs).
    Status init(const SceneView& host);
    bool has(GpuLayout layout) const;
    /// Traces `set` repeated to at least `min_launch_rays` per launch, `repeats` timed launches
    /// after one warm-up, and copies the first copy's results back.
    /// `loose_registers`: the kernel compiled for up to 128 registers instead of the 64 cap.
    Status run(GpuLayout layout, bool loose_registers, const RaySet& set, uint64_t min_launch_rays, int repeats,
               GpuRun& out);
    std::string device_name() const;

  private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

} // namespace kiln::bench
