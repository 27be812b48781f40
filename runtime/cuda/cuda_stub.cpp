// The CUDA backend's entry points for builds without nvcc: report that it is not built.
#include "runtime/cuda/cuda_renderer.h"

namespace kiln::cuda {

struct CudaRenderer::Impl {
    CudaStartStats start;
};

bool built() { return false; }

struct ContextPrewarm::Impl {};
ContextPrewarm::ContextPrewarm(int) {}
ContextPrewarm::~ContextPrewarm() = default;
double ContextPrewarm::join() { return 0.0; }

int device_count(std::string* why) {
    if (why != nullptr) *why = "this kiln-render was built without the CUDA backend";
    return 0;
}

CudaRenderer::CudaRenderer() : impl_(std::make_unique<Impl>()) {}
CudaRenderer::~CudaRenderer() = default;

Status CudaRenderer::init(const SceneView&, const RenderSettings&, const CudaRenderOptions&) {
    return Status::error("the CUDA backend is not built into this kiln-render");
}
Status CudaRenderer::render_samples(uint32_t) { return Status::error("CUDA backend not built"); }
Status CudaRenderer::render_range(uint32_t, uint32_t) { return Status::error("CUDA backend not built"); }
uint32_t CudaRenderer::samples_done() const { return 0; }
uint64_t CudaRenderer::rays_traced() const { return 0; }
const CudaStartStats& CudaRenderer::start_stats() const { return impl_->start; }
StageTimes CudaRenderer::stage_times() const { return {}; }
Status CudaRenderer::mean_radiance(std::vector<float>&) const { return Status::error("CUDA backend not built"); }
Status CudaRenderer::mean_channel(const std::string&, std::vector<float>&) const {
    return Status::error("CUDA backend not built");
}
Status CudaRenderer::channel_sums(const std::string&, std::vector<float>&) const {
    return Status::error("CUDA backend not built");
}
Status CudaRenderer::set_channel_sums(const std::string&, const std::vector<float>&) {
    return Status::error("CUDA backend not built");
}
Status CudaRenderer::set_progress(uint32_t, uint64_t) { return Status::error("CUDA backend not built"); }
Status CudaRenderer::set_stopped(const std::vector<uint32_t>&) { return Status::error("CUDA backend not built"); }
Status CudaRenderer::cost_sums(std::vector<uint32_t>&) const { return Status::error("CUDA backend not built"); }
Status CudaRenderer::set_cost_sums(const std::vector<uint32_t>&) { return Status::error("CUDA backend not built"); }
Status CudaRenderer::decide_stops(const StopRule&, uint32_t, uint64_t&) {
    return Status::error("CUDA backend not built");
}
Status CudaRenderer::stop_words(std::vector<uint32_t>&) const { return Status::error("CUDA backend not built"); }
uint64_t CudaRenderer::pixel_samples() const { return 0; }

} // namespace kiln::cuda
