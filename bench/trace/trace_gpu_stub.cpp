#include "bench/trace/trace_gpu.h"

namespace kiln::bench {

struct GpuTracer::Impl {};
GpuTracer::GpuTracer() = default;
GpuTracer::~GpuTracer() = default;
Status GpuTracer::probe() { return Status::error("the CUDA backend is not built (no nvcc at configure time)"); }
Status GpuTracer::init(const SceneView&) { return Status::error("the CUDA backend is not built (no nvcc at configure time)"); }
bool GpuTracer::has(GpuLayout) const { return false; }
Status GpuTracer::run(GpuLayout, bool, const RaySet&, uint64_t, int, GpuRun&) { return Status::error("CUDA not built"); }
std::string GpuTracer::device_name() const { return ""; }

} // namespace kiln::bench
