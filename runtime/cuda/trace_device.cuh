#pragma once
/// \file
/// Device side of the trace kernels (internal to runtime/cuda): the per-layout closest and any
/// queries the kernels of trace_kernels.cu and wavefront.cu instantiate, and their launch bounds.

#include "runtime/core/scene_view.h"
#include "runtime/core/trace_bvh.h"
#include "runtime/core/traverse.h"
#include "runtime/core/traverse_wide.h"
#include "runtime/cuda/trace_kernels.h"

namespace kiln::cuda {

/// Threads per block of every trace kernel, and the blocks per SM they must fit: 128 x 8 = 1024
/// threads, so at most 64 registers per thread (half the SM's threads, 32 of 64 warps on sm_90).
inline constexpr int kTraceBlock = 128;
inline constexpr int kTraceMinBlocks = 8;
/// TraceRegisters::Loose: 4 blocks, at most 128 registers.
inline constexpr int kTraceLooseMinBlocks = 4;

/// Closest hit over the tree `kLayout` names. kStack: the trace layout's stack entries.
template <TraceLayout kLayout, uint32_t kStack>
__device__ __forceinline__ bool trace_closest_query(const SceneView& scene, const Ray& ray, Hit& hit) {
    if constexpr (kLayout == TraceLayout::Trace) return trace_closest<kStack, false>(scene, ray, hit, nullptr);
    if constexpr (kLayout == TraceLayout::Wide) return intersect_closest_wide(scene, ray, hit, nullptr);
    return intersect_closest(scene, ray, hit, nullptr);
}

template <TraceLayout kLayout, uint32_t kStack>
__device__ __forceinline__ bool trace_any_query(const SceneView& scene, const Ray& ray) {
    if constexpr (kLayout == TraceLayout::Trace) return trace_any<kStack, false>(scene, ray, nullptr);
    if constexpr (kLayout == TraceLayout::Wide) return intersect_any_wide(scene, ray, nullptr);
    return intersect_any(scene, ray, nullptr);
}

/// The layout a scene's flags select (scene_query.h's order: wide, trace, reference).
inline TraceLayout scene_layout(const SceneView& scene) {
    if ((scene.flags & kSceneWideBvh) != 0u && scene.wide_node_count != 0u) return TraceLayout::Wide;
    if ((scene.flags & kSceneTraceBvh) != 0u && scene.trace_node_count != 0u) return TraceLayout::Trace;
    return TraceLayout::Reference;
}

inline bool short_trace_stack(const SceneView& scene) { return trace_stack_size(scene.trace_depth) <= kTraceShortStack; }

} // namespace kiln::cuda
