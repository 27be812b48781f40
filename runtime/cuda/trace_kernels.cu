#include "runtime/cuda/trace_kernels.h"

#include "runtime/cuda/cuda_check.h"
#include "runtime/cuda/trace_device.cuh"

namespace kiln::cuda {

namespace {

__device__ __forceinline__ Ray load_ray(const TraceRayBuffers& rays, uint32_t i) {
    const float4 a = __ldg(rays.origin_tmax + i);
    const float4 b = __ldg(rays.direction_seed + i);
    Ray r;
    r.origin = {a.x, a.y, a.z};
    r.t_max = a.w;
    r.direction = {b.x, b.y, b.z};
    r.alpha_seed = __float_as_uint(b.w);
    return r;
}

template <TraceLayout kLayout, uint32_t kStack, int kMinBlocks>
__global__ void __launch_bounds__(kTraceBlock, kMinBlocks)
    closest_kernel(SceneView scene, TraceRayBuffers rays, TraceHit* hits) {
    const uint32_t i = blockIdx.x * blockDim.x + threadIdx.x;
    if (i >= rays.count) return;
    Hit hit;
    const bool found = trace_closest_query<kLayout, kStack>(scene, load_ray(rays, i), hit);
    hits[i] = pack_hit(found, hit);
}

template <TraceLayout kLayout, uint32_t kStack, int kMinBlocks>
__global__ void __launch_bounds__(kTraceBlock, kMinBlocks)
    any_kernel(SceneView scene, TraceRayBuffers rays, uint32_t* occluded) {
    const uint32_t i = blockIdx.x * blockDim.x + threadIdx.x;
    if (i >= rays.count) return;
    occluded[i] = trace_any_query<kLayout, kStack>(scene, load_ray(rays, i)) ? 1u : 0u;
}

using ClosestFn = void (*)(SceneView, TraceRayBuffers, TraceHit*);
using AnyFn = void (*)(SceneView, TraceRayBuffers, uint32_t*);

template <TraceLayout kLayout, int kMinBlocks> const void* kernel_of(TraceQuery query, bool short_stack) {
    if (query == TraceQuery::Closest) {
        const ClosestFn f = short_stack ? closest_kernel<kLayout, kTraceShortStack, kMinBlocks>
                                        : closest_kernel<kLayout, kTraceLongStack, kMinBlocks>;
        return reinterpret_cast<const void*>(f);
    }
    const AnyFn f = short_stack ? any_kernel<kLayout, kTraceShortStack, kMinBlocks> : any_kernel<kLayout, kTraceLongStack, kMinBlocks>;
    return reinterpret_cast<const void*>(f);
}

/// The kernel of (layout, query, register cap). Only the trace layout's stack depends on the tree
/// (the reference and wide traversals size theirs by kMaxBvhDepth); kTraceLooseMinBlocks lets the
/// compiler use up to 128 registers (the measured alternative to the 64-register cap).
const void* kernel_for(const SceneView& scene, TraceLayout layout, TraceQuery query, TraceRegisters regs) {
    const bool short_stack = layout != TraceLayout::Trace || short_trace_stack(scene);
    const bool capped = regs == TraceRegisters::Capped;
    switch (layout) {
    case TraceLayout::Trace:
        return capped ? kernel_of<TraceLayout::Trace, kTraceMinBlocks>(query, short_stack)
                      : kernel_of<TraceLayout::Trace, kTraceLooseMinBlocks>(query, short_stack);
    case TraceLayout::Wide:
        return capped ? kernel_of<TraceLayout::Wide, kTraceMinBlocks>(query, true)
                      : kernel_of<TraceLayout::Wide, kTraceLooseMinBlocks>(query, true);
    case TraceLayout::Reference: break;
    }
    return capped ? kernel_of<TraceLayout::Reference, kTraceMinBlocks>(query, true)
                  : kernel_of<TraceLayout::Reference, kTraceLooseMinBlocks>(query, true);
}

Status check_layout(const SceneView& scene, TraceLayout layout) {
    if (layout == TraceLayout::Trace && scene.trace_node_count == 0) return Status::error("the scene has no TraceBvhNodes on the device");
    if (layout == TraceLayout::Wide && scene.wide_node_count == 0) return Status::error("the scene has no WideBvhNodes on the device");
    if (scene.node_count == 0) return Status::error("the scene has no BvhNodes on the device");
    return Status::success();
}

} // namespace

Status launch_trace(const SceneView& scene, TraceLayout layout, TraceQuery query, const TraceRayBuffers& rays,
                    TraceHit* hits, uint32_t* occluded, TraceRegisters regs) {
    KILN_TRY(check_layout(scene, layout));
    if (rays.count == 0) return Status::success();
    // In 64 bits: a count within kTraceBlock of 2^32 would wrap to 0 blocks in 32.
    const uint32_t blocks = static_cast<uint32_t>((uint64_t{rays.count} + kTraceBlock - 1) / kTraceBlock);
    const void* fn = kernel_for(scene, layout, query, regs);
    SceneView s = scene;
    TraceRayBuffers r = rays;
    void* args[3] = {&s, &r, query == TraceQuery::Closest ? static_cast<void*>(&hits) : static_cast<void*>(&occluded)};
    KILN_CUDA_KERNEL_TRY(cudaLaunchKernel(fn, dim3(blocks), dim3(kTraceBlock), args, 0, nullptr), "trace kernel");
    return Status::success();
}

Status trace_kernel_info(const SceneView& scene, TraceLayout layout, TraceQuery query, TraceRegisters regs,
                         TraceKernelInfo& info) {
    KILN_TRY(check_layout(scene, layout));
    const void* fn = kernel_for(scene, layout, query, regs);
    cudaFuncAttributes attr{};
    KILN_CUDA_TRY(cudaFuncGetAttributes(&attr, fn));
    int device = 0, max_threads = 0, blocks = 0;
    KILN_CUDA_TRY(cudaGetDevice(&device));
    KILN_CUDA_TRY(cudaDeviceGetAttribute(&max_threads, cudaDevAttrMaxThreadsPerMultiProcessor, device));
    KILN_CUDA_TRY(cudaOccupancyMaxActiveBlocksPerMultiprocessor(&blocks, fn, kTraceBlock, 0));
    info.registers = attr.numRegs;
    info.local_bytes = static_cast<int>(attr.localSizeBytes);
    info.block_size = kTraceBlock;
    info.blocks_per_sm = blocks;
    info.warps_per_sm = blocks * kTraceBlock / 32;
    info.max_warps_per_sm = max_threads / 32;
    return Status::success();
}

} // namespace kiln::cuda
