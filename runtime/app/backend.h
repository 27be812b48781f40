#pragma once
/// \file
/// The renderers kiln-render drives, behind one small host-side interface: the CPU thread pool and
/// the CUDA backend (both run the same runtime/core integrator).

#include "format/status.h"
#include "runtime/app/stats.h"
#include "runtime/core/integrator.h"
#include "runtime/core/scene_view.h"
#include "runtime/host/aov.h"

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace kiln::app {

class RenderBackend {
  public:
    virtual ~RenderBackend() = default;
    virtual const char* name() const = 0;
    /// Traces samples [samples_done(), end) of every pixel.
    virtual Status render_samples(uint32_t end) = 0;
    virtual uint32_t samples_done() const = 0;
    virtual uint64_t samples_traced() const = 0;
    virtual uint64_t rays_traced() const = 0;
    virtual uint64_t nonfinite_samples() const = 0;
    virtual uint32_t thread_count() const = 0;
    virtual Status mean_radiance(std::vector<float>& out) const = 0;
    virtual Status mean_aov(host::Aov aov, std::vector<float>& out) const = 0;
    /// Adds backend-specific figures (device, upload, stage times) to the statistics; call it
    /// after rendering.
    virtual void fill_stats(RenderStats&) const {}
};

struct BackendOptions {
    std::string kind = "auto"; ///< auto, cpu or cuda
    uint32_t threads = 0;      ///< CPU
    uint32_t tile_size = 16;   ///< CPU
    uint32_t aov_mask = 0;
    bool verbose = true;       ///< say which backend auto picked
    std::string pipeline = "megakernel"; ///< CUDA: megakernel or wavefront
    bool sort = false;         ///< CUDA wavefront: material sort
    bool per_class = false;    ///< CUDA wavefront with sort: one shading kernel per material class
    bool compact = true;       ///< CUDA wavefront: stream compaction
    uint32_t samples_per_wave = 4; ///< CUDA wavefront: most samples of every pixel per wave
};

/// Creates and initialises the backend `options.kind` names; auto takes CUDA when a device is
/// present and the backend is built, else the CPU.
Status make_backend(const SceneView& scene, const RenderSettings& settings,
                    const BackendOptions& options, std::unique_ptr<RenderBackend>& out);

/// "cpu" or "cpu, cuda".
std::string built_backends();

} // namespace kiln::app
