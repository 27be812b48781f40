#include "bench/trace/trace_gpu.h"

#include "runtime/cuda/cuda_check.h"
#include "runtime/cuda/trace_kernels.h"

#include <cuda_runtime.h>

#include <algorithm>
#include <cstring>

namespace kiln::bench {

struct GpuTracer::Impl {
    SceneView device;
    std::vector<void*> allocations;
    std::string name;

    ~Impl() {
        for (void* p : allocations) cudaFree(p);
    }
    Status alloc(void** p, size_t bytes) {
        KILN_CUDA_TRY(cudaMalloc(p, bytes == 0 ? 1 : bytes));
        allocations.push_back(*p);
        return Status::success();
    }
    template <class T> Status upload(const T* host, uint64_t count, const T*& out) {
        out = nullptr;
        if (host == nullptr || count == 0) return Status::success();
        void* d = nullptr;
        KILN_TRY(alloc(&d, sizeof(T) * count));
        KILN_CUDA_TRY(cudaMemcpy(d, host, sizeof(T) * count, cudaMemcpyHostToDevice));
        out = static_cast<const T*>(d);
        return Status::success();
    }
};

GpuTracer::GpuTracer() : impl_(std::make_unique<Impl>()) {}
GpuTracer::~GpuTracer() = default;

Status GpuTracer::probe() {
    int count = 0;
    if (cudaGetDeviceCount(&count) != cudaSuccess || count == 0) {
        cudaGetLastError();
        return Status::error("no CUDA device");
    }
    return Status::success();
}

Status GpuTracer::init(const SceneView& host) {
    KILN_TRY(probe());
    impl_ = std::make_unique<Impl>(); // a new scene: free the previous one's buffers
    cudaDeviceProp prop{};
    KILN_CUDA_TRY(cudaGetDeviceProperties(&prop, 0));
    impl_->name = prop.name;
    Impl& m = *impl_;
    SceneView& d = m.device;
    d = host;
    KILN_TRY(m.upload(host.settings, 1, d.settings));
    KILN_TRY(m.upload(host.materials, host.material_count, d.materials));
    KILN_TRY(m.upload(host.nodes, host.node_count, d.nodes));
    KILN_TRY(m.upload(host.trace_nodes, host.trace_node_count, d.trace_nodes));
    KILN_TRY(m.upload(host.wide_nodes, host.wide_node_count, d.wide_nodes));
    KILN_TRY(m.upload(host.triangle_positions, host.triangle_count, d.triangle_positions));
    KILN_TRY(m.upload(host.analytics, host.analytic_count, d.analytics));
    KILN_TRY(m.upload(host.instances, host.instance_count, d.instances));
    KILN_TRY(m.upload(host.blases, host.blas_count, d.blases));
    // Alpha coverage reads materials, uvs, colours and base-colour textures (software sampling).
    const bool alpha = (host.flags & kSceneAlphaTested) != 0u;
    KILN_TRY(m.upload(host.triangle_attributes, alpha ? host.triangle_count : 0, d.triangle_attributes));
    KILN_TRY(m.upload(host.triangle_uv1, alpha && host.triangle_uv1 ? host.triangle_count : 0, d.triangle_uv1));
    KILN_TRY(m.upload(host.triangle_colors, alpha && host.triangle_colors ? host.triangle_count : 0, d.triangle_colors));
    KILN_TRY(m.upload(host.textures.infos, alpha ? host.textures.count : 0, d.textures.infos));
    KILN_TRY(m.upload(host.textures.pixels, alpha ? host.textures.pixel_bytes : 0, d.textures.pixels));
    d.textures.objects = nullptr;
    d.lights = nullptr;
    d.light_alias = nullptr;
    d.environments = nullptr;
    d.environment_data = nullptr;
    d.triangle_tangents = nullptr;
    return Status::success();
}

bool GpuTracer::has(GpuLayout layout) const {
    if (layout == GpuLayout::Trace) return impl_->device.trace_node_count != 0;
    if (layout == GpuLayout::Wide) return impl_->device.wide_node_count != 0;
    return impl_->device.node_count != 0;
}

std::string GpuTracer::device_name() const { return impl_->name; }

Status GpuTracer::run(GpuLayout layout, bool loose_registers, const RaySet& set, uint64_t min_launch_rays, int repeats,
                      GpuRun& out) {
    const uint64_t n = set.rays.size();
    if (n == 0) return Status::error("empty ray set");
    const uint64_t copies = std::max<uint64_t>(1, (min_launch_rays + n - 1) / n);
    const uint64_t total = n * copies;
    if (total > 0xffffffffull) return Status::error("too many rays for one launch");
    std::vector<float4> o(total), dir(total);
    for (uint64_t i = 0; i < total; ++i) {
        const Ray& r = set.rays[i % n];
        o[i] = make_float4(r.origin.x, r.origin.y, r.origin.z, r.t_max);
        float seed;
        static_assert(sizeof(seed) == sizeof(r.alpha_seed));
        std::memcpy(&seed, &r.alpha_seed, sizeof(seed));
        dir[i] = make_float4(r.direction.x, r.direction.y, r.direction.z, seed);
    }
    // Per-run buffers, freed at the end of the run.
    struct Buffers {
        void* p[3] = {nullptr, nullptr, nullptr};
        ~Buffers() {
            for (void* q : p) cudaFree(q);
        }
    } b;
    KILN_CUDA_TRY(cudaMalloc(&b.p[0], total * sizeof(float4)));
    KILN_CUDA_TRY(cudaMalloc(&b.p[1], total * sizeof(float4)));
    KILN_CUDA_TRY(cudaMalloc(&b.p[2], total * (set.any_hit ? sizeof(uint32_t) : sizeof(TraceHit))));
    KILN_CUDA_TRY(cudaMemcpy(b.p[0], o.data(), total * sizeof(float4), cudaMemcpyHostToDevice));
    KILN_CUDA_TRY(cudaMemcpy(b.p[1], dir.data(), total * sizeof(float4), cudaMemcpyHostToDevice));
    cuda::TraceRayBuffers rays{static_cast<const float4*>(b.p[0]), static_cast<const float4*>(b.p[1]),
                               static_cast<uint32_t>(total)};
    const auto cl = static_cast<cuda::TraceLayout>(layout);
    const auto q = set.any_hit ? cuda::TraceQuery::Any : cuda::TraceQuery::Closest;
    const auto regs = loose_registers ? cuda::TraceRegisters::Loose : cuda::TraceRegisters::Capped;
    cuda::TraceKernelInfo info;
    KILN_TRY(cuda::trace_kernel_info(impl_->device, cl, q, regs, info));
    out.registers = info.registers;
    out.local_bytes = info.local_bytes;
    out.warps_per_sm = info.warps_per_sm;
    out.max_warps_per_sm = info.max_warps_per_sm;
    out.launch_rays = total;
    auto* hits = set.any_hit ? nullptr : static_cast<TraceHit*>(b.p[2]);
    auto* occ = set.any_hit ? static_cast<uint32_t*>(b.p[2]) : nullptr;
    cudaEvent_t e0, e1;
    KILN_CUDA_TRY(cudaEventCreate(&e0));
    KILN_CUDA_TRY(cudaEventCreate(&e1));
    Status st = Status::success();
    out.ms.clear();
    for (int r = 0; r <= repeats && st.ok(); ++r) { // launch 0 warms up
        cudaEventRecord(e0);
        st = cuda::launch_trace(impl_->device, cl, q, rays, hits, occ, regs);
        cudaEventRecord(e1);
        if (cudaError_t err = cudaEventSynchronize(e1); err != cudaSuccess && st.ok()) {
            st = Status::error(std::string("trace kernel: ") + cudaGetErrorString(err));
        }
        float ms = 0.0f;
        cudaEventElapsedTime(&ms, e0, e1);
        if (r > 0) out.ms.push_back(ms);
    }
    cudaEventDestroy(e0);
    cudaEventDestroy(e1);
    KILN_TRY(st);
    if (set.any_hit) {
        out.occluded.resize(n);
        KILN_CUDA_TRY(cudaMemcpy(out.occluded.data(), occ, n * sizeof(uint32_t), cudaMemcpyDeviceToHost));
    } else {
        out.hits.resize(n);
        KILN_CUDA_TRY(cudaMemcpy(out.hits.data(), hits, n * sizeof(TraceHit), cudaMemcpyDeviceToHost));
    }
    return Status::success();
}

} // namespace kiln::bench
