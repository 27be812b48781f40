#pragma once
/// \file
/// One render over several renderers of one process (`kiln-render --gpus all`: a CudaRenderer per
/// device over the same SceneView, a host thread each). Each pass's samples are handed out in
/// batches from one counter, so faster devices take more batches; each device adds its batches in
/// increasing sample order and the host adds the devices' sums (runtime/app/accumulation.h states
/// the summation-order bound; with one device the image equals the plain render bit for bit).

#include "format/status.h"
#include "runtime/app/accumulation.h"
#include "runtime/app/backend.h"

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace kiln::app {

/// A RenderBackend over several others that render disjoint sample ranges of the same image.
class MultiDeviceBackend final : public RenderBackend {
  public:
    /// `batches_per_device`: each pass is cut into about this many batches per device (more: better
    /// balance at the end of a pass, more launches).
    explicit MultiDeviceBackend(std::vector<std::unique_ptr<RenderBackend>> devices,
                                uint32_t batches_per_device = 8);

    const char* name() const override { return devices_.front()->name(); }
    Status render_samples(uint32_t end) override;
    Status render_range(uint32_t first, uint32_t end) override;
    uint32_t samples_done() const override { return samples_done_; }
    uint64_t samples_traced() const override;
    uint64_t rays_traced() const override;
    uint64_t nonfinite_samples() const override;
    uint32_t thread_count() const override;
    Status mean_radiance(std::vector<float>& out) const override;
    Status mean_aov(host::Aov aov, std::vector<float>& out) const override;
    Status save_state(AccumulationState& out) const override;
    /// Keeps `in` (a checkpoint) as a part of its own; the devices start from zero.
    Status load_state(const AccumulationState& in) override;
    void fill_stats(RenderStats& s) const override { devices_.front()->fill_stats(s); }

    uint32_t device_count() const { return static_cast<uint32_t>(devices_.size()); }
    /// Batches each device has rendered so far.
    const std::vector<uint64_t>& batches() const { return batches_; }

  private:
    std::vector<std::unique_ptr<RenderBackend>> devices_;
    std::vector<uint64_t> batches_;
    uint32_t batches_per_device_ = 8;
    uint32_t samples_done_ = 0;
    bool have_base_ = false;
    AccumulationState base_; ///< a loaded checkpoint's sums
};

/// Parses --gpus: "all" (every device) or a count; `available` devices exist. 0 on error.
Status parse_gpu_count(const std::string& text, int available, uint32_t& count);

/// The backend of `kiln-render --gpus TEXT` in one process: a CUDA renderer on each of the first
/// `count` devices (initialised in parallel), behind one MultiDeviceBackend.
Status make_multi_device_backend(const SceneView& scene, const RenderSettings& settings,
                                 const BackendOptions& options, const std::string& gpus,
                                 std::unique_ptr<RenderBackend>& out);

} // namespace kiln::app
