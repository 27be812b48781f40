#pragma once
/// \file
/// Stack-based traversal of the binary BVH (format::BvhNode) for closest-hit and any-hit queries.
/// The fixed stack holds kMaxBvhDepth entries, which is enough for every tree the builder emits and
/// the reader accepts (a node at depth d has at most d entries on the stack below it).

#include "format/kiln_format.h"
#include "format/platform.h"
#include "runtime/core/alpha.h"
#include "runtime/core/instance.h"
#include "runtime/core/intersect.h"
#include "runtime/core/math.h"
#include "runtime/core/ray.h"
#include "runtime/core/scene_view.h"

#include <cstdint>

namespace kiln {

/// Reads node `i`. On the device: two 16-byte read-only loads (nodes are 32 bytes and device
/// allocations 256-byte aligned) instead of eight 4-byte ones; on the host a plain copy.
KILN_HD KILN_INLINE format::BvhNode load_node(const format::BvhNode* nodes, uint32_t i) {
#if defined(__CUDA_ARCH__)
    const float4* p = reinterpret_cast<const float4*>(nodes + i);
    const float4 a = __ldg(p);
    const float4 b = __ldg(p + 1);
    format::BvhNode n;
    n.bounds_min[0] = a.x;
    n.bounds_min[1] = a.y;
    n.bounds_min[2] = a.z;
    n.first = __float_as_uint(a.w);
    n.bounds_max[0] = b.x;
    n.bounds_max[1] = b.y;
    n.bounds_max[2] = b.z;
    n.count = __float_as_uint(b.w);
    return n;
#else
    return nodes[i];
#endif
}

/// Reads triangle `i` (three 16-byte read-only loads on the device; see load_node).
KILN_HD KILN_INLINE format::TrianglePositions load_triangle(const format::TrianglePositions* tris, uint32_t i) {
#if defined(__CUDA_ARCH__)
    const float4* p = reinterpret_cast<const float4*>(tris + i);
    const float4 a = __ldg(p), b = __ldg(p + 1), c = __ldg(p + 2);
    return {{a.x, a.y, a.z}, a.w, {b.x, b.y, b.z}, b.w, {c.x, c.y, c.z}, c.w};
#else
    return tris[i];
#endif
}

/// Makes analytic primitive `i`, hit at `t`, the closest hit so far (world-level: no instance).
KILN_HD KILN_INLINE void record_analytic_hit(uint32_t i, float t, float& closest, Hit& hit) {
    closest = t;
    hit.t = t;
    hit.kind = static_cast<uint32_t>(HitKind::Analytic);
    hit.primitive = i;
    hit.u = 0.0f;
    hit.v = 0.0f;
    hit.instance = kNoInstance;
}

/// Tests the primitives of one leaf (triangles or analytic shapes, not instances), shrinking
/// `closest` and filling `hit` on every nearer hit. `instance` places the leaf's triangles (a
/// bottom-level tree's leaf, the ray in its object space) or is kNoInstance.
KILN_HD KILN_INLINE bool intersect_leaf_closest(const SceneView& scene, const PreparedRay& r,
                                                const format::BvhNode& leaf, float& closest, Hit& hit,
                                                TraversalStats* stats, uint32_t instance = kNoInstance) {
    const uint32_t count = leaf.count & format::kLeafCountMask;
    bool found = false;
    if (stats != nullptr) stats->primitives_tested += count;
    if ((leaf.count & format::kLeafAnalyticBit) != 0) {
        for (uint32_t i = leaf.first; i < leaf.first + count; ++i) {
            float t;
            if (intersect_analytic(r, scene.analytics[i], closest, t)) {
                record_analytic_hit(i, t, closest, hit);
                found = true;
            }
        }
    } else {
        for (uint32_t i = leaf.first; i < leaf.first + count; ++i) {
            float t, u, v;
            if (intersect_triangle(r, load_triangle(scene.triangle_positions, i), closest, t, u, v)) {
                if ((scene.flags & kSceneAlphaTested) != 0u && !triangle_covers(scene, i, u, v, r.alpha_seed, instance))
                    continue;
                closest = t;
                hit.t = t;
                hit.kind = static_cast<uint32_t>(HitKind::Triangle);
                hit.primitive = i;
                hit.u = u;
                hit.v = v;
                hit.instance = instance;
                found = true;
            }
        }
    }
    return found;
}

/// True when any primitive of the leaf (not an instance leaf) is hit with t in (0, t_max).
KILN_HD KILN_INLINE bool intersect_leaf_any(const SceneView& scene, const PreparedRay& r,
                                            const format::BvhNode& leaf, float t_max, TraversalStats* stats,
                                            uint32_t instance = kNoInstance) {
    const uint32_t count = leaf.count & format::kLeafCountMask;
    const bool analytic = (leaf.count & format::kLeafAnalyticBit) != 0;
    for (uint32_t i = leaf.first; i < leaf.first + count; ++i) {
        if (stats != nullptr) ++stats->primitives_tested;
        float t, u, v;
        if (analytic) {
            if (intersect_analytic(r, scene.analytics[i], t_max, t)) return true;
        } else if (intersect_triangle(r, load_triangle(scene.triangle_positions, i), t_max, t, u, v)) {
            if ((scene.flags & kSceneAlphaTested) == 0u || triangle_covers(scene, i, u, v, r.alpha_seed, instance))
                return true;
        }
    }
    return false;
}

template <bool kTop>
KILN_HD inline bool bvh_closest(const SceneView& scene, uint32_t root, const Ray& ray, uint32_t instance,
                                float& closest, Hit& hit, TraversalStats* stats);
template <bool kTop>
KILN_HD inline bool bvh_any(const SceneView& scene, uint32_t root, const Ray& ray, uint32_t instance,
                            TraversalStats* stats);

/// One bottom-level traversal of the reference tree (instance.h's Bottom).
struct BvhBottom {
    KILN_HD static bool closest(const SceneView& scene, const format::Blas& blas, const Ray& ray, uint32_t instance,
                                float& closest, Hit& hit, TraversalStats* stats) {
        return bvh_closest<false>(scene, blas.node_root, ray, instance, closest, hit, stats);
    }
    KILN_HD static bool any(const SceneView& scene, const format::Blas& blas, const Ray& ray, uint32_t instance,
                            TraversalStats* stats) {
        return bvh_any<false>(scene, blas.node_root, ray, instance, stats);
    }
};

/// Closest hit with t in (0, closest) in the tree rooted at node `root`: the world tree (root 0,
/// kTop: instance leaves descend into their meshes) or a Blas's (the ray in its object space,
/// `instance` the placement). Children are visited nearer entry distance first; the farther one
/// waits on the stack with its entry distance and is skipped when a closer hit has been found
/// meanwhile. Counts the nodes visited (and primitives tested) in `stats`.
template <bool kTop>
KILN_HD inline bool bvh_closest(const SceneView& scene, uint32_t root, const Ray& ray, uint32_t instance,
                                float& closest, Hit& hit, TraversalStats* stats) {
    const PreparedRay r = prepare_ray(ray, scene.triangle_count != 0u);
    float t_entry;
    if (!intersect_aabb(r, scene.nodes[root].bounds_min, scene.nodes[root].bounds_max, closest, t_entry)) {
        if (stats != nullptr) ++stats->nodes_visited;
        return false;
    }
    uint32_t stack[format::kMaxBvhDepth];
    float stack_entry[format::kMaxBvhDepth];
    uint32_t size = 0;
    uint32_t node = root;
    bool found = false;
    for (;;) {
        if (stats != nullptr) ++stats->nodes_visited;
        const format::BvhNode n = load_node(scene.nodes, node);
        if (n.count == 0) {
            const format::BvhNode c0 = load_node(scene.nodes, n.first);
            const format::BvhNode c1 = load_node(scene.nodes, n.first + 1);
            float t0, t1;
            const bool hit0 = intersect_aabb(r, c0.bounds_min, c0.bounds_max, closest, t0);
            const bool hit1 = intersect_aabb(r, c1.bounds_min, c1.bounds_max, closest, t1);
            if (hit0 && hit1) {
                const bool first_near = t0 <= t1;
                node = first_near ? n.first : n.first + 1;
                if (size < format::kMaxBvhDepth) {
                    stack[size] = first_near ? n.first + 1 : n.first;
                    stack_entry[size] = first_near ? t1 : t0;
                    ++size;
                }
                continue;
            }
            if (hit0 || hit1) {
                node = hit0 ? n.first : n.first + 1;
                continue;
            }
        } else if (kTop && (n.count & format::kLeafInstanceBit) != 0u) {
            if constexpr (kTop) found |= intersect_instances_closest<BvhBottom>(scene, r, n, closest, hit, stats);
        } else {
            found |= intersect_leaf_closest(scene, r, n, closest, hit, stats, instance);
        }
        // Pop the next subtree that can still hold a closer hit.
        bool popped = false;
        while (size > 0) {
            --size;
            if (stack_entry[size] <= closest * kSlabRobustScale) {
                node = stack[size];
                popped = true;
                break;
            }
        }
        if (!popped) break;
    }
    return found;
}

/// Whether anything is hit with t in (0, ray.t_max) in the tree rooted at `root` (see
/// bvh_closest); stops at the first hit.
template <bool kTop>
KILN_HD inline bool bvh_any(const SceneView& scene, uint32_t root, const Ray& ray, uint32_t instance,
                            TraversalStats* stats) {
    const PreparedRay r = prepare_ray(ray, scene.triangle_count != 0u);
    const float t_max = ray.t_max;
    float t_entry;
    if (stats != nullptr) ++stats->nodes_visited;
    if (!intersect_aabb(r, scene.nodes[root].bounds_min, scene.nodes[root].bounds_max, t_max, t_entry)) return false;
    uint32_t stack[format::kMaxBvhDepth];
    uint32_t size = 0;
    uint32_t node = root;
    for (;;) {
        const format::BvhNode n = load_node(scene.nodes, node);
        if (n.count == 0) {
            const format::BvhNode c0 = load_node(scene.nodes, n.first);
            const format::BvhNode c1 = load_node(scene.nodes, n.first + 1);
            float t0, t1;
            const bool hit0 = intersect_aabb(r, c0.bounds_min, c0.bounds_max, t_max, t0);
            const bool hit1 = intersect_aabb(r, c1.bounds_min, c1.bounds_max, t_max, t1);
            if (hit0 || hit1) {
                node = hit0 ? n.first : n.first + 1;
                if (hit0 && hit1 && size < format::kMaxBvhDepth) stack[size++] = n.first + 1;
                if (stats != nullptr) ++stats->nodes_visited;
                continue;
            }
        } else if (kTop && (n.count & format::kLeafInstanceBit) != 0u) {
            if constexpr (kTop) {
                if (intersect_instances_any<BvhBottom>(scene, r, n, t_max, stats)) return true;
            }
        } else if (intersect_leaf_any(scene, r, n, t_max, stats, instance)) {
            return true;
        }
        if (size == 0) return false;
        node = stack[--size];
        if (stats != nullptr) ++stats->nodes_visited;
    }
}

/// Closest hit with t in (0, ray.t_max) over the reference tree, instances included.
KILN_HD inline bool intersect_closest(const SceneView& scene, const Ray& ray, Hit& hit,
                                      TraversalStats* stats = nullptr) {
    if (scene.node_count == 0) return false;
    float closest = ray.t_max;
    return bvh_closest<true>(scene, 0u, ray, kNoInstance, closest, hit, stats);
}

/// Whether anything is hit with t in (0, ray.t_max) (shadow rays). Stops at the first hit.
KILN_HD inline bool intersect_any(const SceneView& scene, const Ray& ray, TraversalStats* stats = nullptr) {
    if (scene.node_count == 0) return false;
    return bvh_any<true>(scene, 0u, ray, kNoInstance, stats);
}

} // namespace kiln
