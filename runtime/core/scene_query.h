#pragma once
/// \file
/// The scene's ray queries as the integrator calls them: the tree a backend picked through
/// SceneView::flags. kSceneWideBvh: the 8-wide compressed tree (traverse_wide.h); kSceneTraceBvh:
/// the binary tree in the GPU trace layout (trace_bvh.h); otherwise the reference traversal of
/// BvhNodes (traverse.h), which every other traversal is tested against. On the host a
/// SceneView::host_traversal comes first: the CPU backend's wide tree (runtime/cpu/cpu_bvh.h),
/// which device code never sees.

#include "format/platform.h"
#include "runtime/core/ray.h"
#include "runtime/core/scene_view.h"
#include "runtime/core/trace_bvh.h"
#include "runtime/core/traverse.h"
#include "runtime/core/traverse_wide.h"

namespace kiln {

/// Closest hit with t in (0, ray.t_max), over the tree the scene's flags pick.
KILN_HD KILN_INLINE bool scene_intersect_closest(const SceneView& scene, const Ray& ray, Hit& hit,
                                                 TraversalStats* stats = nullptr) {
#if !defined(__CUDA_ARCH__)
    if (scene.host_traversal != nullptr) return scene.host_traversal->closest(scene, ray, hit, stats);
#endif
    if ((scene.flags & kSceneWideBvh) != 0u && scene.wide_node_count != 0u)
        return intersect_closest_wide(scene, ray, hit, stats);
    if ((scene.flags & kSceneTraceBvh) != 0u && scene.trace_node_count != 0u)
        return scene_trace_closest(scene, ray, hit, stats);
    return intersect_closest(scene, ray, hit, stats);
}

/// Whether anything is hit with t in (0, ray.t_max), over the tree the scene's flags pick.
KILN_HD KILN_INLINE bool scene_intersect_any(const SceneView& scene, const Ray& ray, TraversalStats* stats = nullptr) {
#if !defined(__CUDA_ARCH__)
    if (scene.host_traversal != nullptr) return scene.host_traversal->any(scene, ray, stats);
#endif
    if ((scene.flags & kSceneWideBvh) != 0u && scene.wide_node_count != 0u) return intersect_any_wide(scene, ray, stats);
    if ((scene.flags & kSceneTraceBvh) != 0u && scene.trace_node_count != 0u) return scene_trace_any(scene, ray, stats);
    return intersect_any(scene, ray, stats);
}

} // namespace kiln
