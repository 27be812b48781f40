#pragma once
/// \file
/// Dedicated CUDA trace kernels: closest-hit and any-hit queries over a buffer of rays, one kernel
/// per tree layout and query, register-capped with __launch_bounds__ and free of shading, AOV and
/// statistics code (runtime/core/trace_bvh.h for the trace layout; the reference and the wide
/// traversals of runtime/core for comparison). bench/trace measures them; the wavefront pipeline
/// traces its queues with the same traversal (wavefront.cu). docs/cuda-backend.md ("Trace kernels").

#include "format/status.h"
#include "runtime/core/ray.h"
#include "runtime/core/scene_view.h"
#include "runtime/core/trace_bvh.h"

#include <cuda_runtime.h>

#include <cstdint>

namespace kiln::cuda {

/// Which tree a trace kernel traverses.
enum class TraceLayout : uint32_t {
    Reference = 0, ///< BvhNodes with runtime/core/traverse.h (what the CPU backend runs)
    Trace = 1,     ///< TraceBvhNodes with runtime/core/trace_bvh.h (the CUDA default)
    Wide = 2,      ///< WideBvhNodes with runtime/core/traverse_wide.h
};

enum class TraceQuery : uint32_t {
    Closest = 0, ///< nearest hit: TraceHit per ray
    Any = 1,     ///< occlusion: one uint32 per ray, 1 when anything is hit in (0, t_max)
};

/// The register budget a trace kernel is compiled for (__launch_bounds__ minimum blocks per SM).
enum class TraceRegisters : uint32_t {
    Capped = 0, ///< at most 64 per thread: 8 blocks of 128 threads (32 of 64 warps) per SM (the default)
    Loose = 1,  ///< at most 128: 4 blocks (16 warps) per SM; measured against the cap in bench/trace
};

/// A ray in the trace kernels' structure-of-arrays form: two float4 per ray.
struct TraceRayBuffers {
    const float4* origin_tmax = nullptr;     ///< origin xyz, t_max
    const float4* direction_seed = nullptr;  ///< direction xyz, alpha seed (bits)
    uint32_t count = 0;
};

/// Register use, local memory and occupancy of one trace kernel (cudaFuncGetAttributes and the
/// occupancy API, for the benchmark's table).
struct TraceKernelInfo {
    int registers = 0;
    int local_bytes = 0;   ///< per-thread local memory (the traversal stack)
    int block_size = 0;
    int blocks_per_sm = 0; ///< resident blocks per SM at that block size
    int warps_per_sm = 0;
    int max_warps_per_sm = 0;
};

/// Launches the kernel for (layout, query) over `rays` on the default stream: closest hits go to
/// `hits` (rays.count entries), any-hit results to `occluded`. The scene must hold the layout's
/// nodes on the device. Asynchronous: errors of the kernel itself surface at the next sync.
Status launch_trace(const SceneView& device_scene, TraceLayout layout, TraceQuery query, const TraceRayBuffers& rays,
                    TraceHit* hits, uint32_t* occluded, TraceRegisters regs = TraceRegisters::Capped);

/// The kernel launch_trace would use for (layout, query) on this scene, described.
Status trace_kernel_info(const SceneView& device_scene, TraceLayout layout, TraceQuery query, TraceRegisters regs,
                         TraceKernelInfo& info);

} // namespace kiln::cuda
