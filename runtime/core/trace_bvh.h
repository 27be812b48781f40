#pragma once
/// \file
/// Traversal of the binary BVH in the GPU trace layout (format::TraceNode, section TraceBvhNodes):
/// both children's boxes come with one node fetch (Aila and Laine, "Understanding the Efficiency
/// of Ray Traversal on GPUs", HPG 2009), a while-while loop descends interior nodes until it
/// reaches a leaf, the nearer child is taken and the farther one waits on a stack sized by the
/// tree depth the compiler records. The slab test works on per-ray constants (inverse direction,
/// origin times it, the near plane per axis), with a margin that keeps it conservative, and the
/// primitives are tested by intersect.h's watertight tests, so this traversal returns the hits of
/// the reference traversal (traverse.h) up to the order among equal-t hits. Templated on the
/// stack size and on statistics (the instrumented variant for heat maps and --stats); compiled as
/// host code too, where tests check it against brute force. docs/bvh.md ("GPU trace layout").

#include "format/kiln_format.h"
#include "format/platform.h"
#include "runtime/core/instance.h"
#include "runtime/core/intersect.h"
#include "runtime/core/math.h"
#include "runtime/core/ray.h"
#include "runtime/core/scene_view.h"
#include "runtime/core/traverse.h"

#include <cstdint>

namespace kiln {

/// A ray prepared for trace-layout slab tests: t = plane * inv_direction - offset per axis, with
/// the near plane chosen once per ray. `near_offset` / `far_offset` are origin * inv_direction
/// moved outward by a bound on their rounding error, so the computed interval holds the exact one.
struct TraceRay {
    PreparedRay prepared; ///< for the primitive tests
    Vec3 inv_direction;   ///< 1 / direction, zero components replaced by +-kTraceMinDirection
    Vec3 near_offset;
    Vec3 far_offset;
    bool negative[3];     ///< direction[k] < 0: the box max is the near plane along k
};

/// Direction components smaller than this (in magnitude) are treated as this, so the inverse stays
/// finite (2^-64: a ray that parallel to an axis moves 2^-64 per unit of t across it).
inline constexpr float kTraceMinDirection = 0x1p-64f;

KILN_HD KILN_INLINE float trace_inverse(float d) {
    const float a = fabsf(d) < kTraceMinDirection ? copysignf(kTraceMinDirection, d) : d;
    return 1.0f / a;
}

KILN_HD KILN_INLINE TraceRay prepare_trace_ray(const Ray& ray) {
    TraceRay r;
    r.prepared = prepare_ray(ray);
    r.inv_direction = {trace_inverse(ray.direction.x), trace_inverse(ray.direction.y), trace_inverse(ray.direction.z)};
    for (int k = 0; k < 3; ++k) {
        const float inv = r.inv_direction[k];
        const float offset = ray.origin[k] * inv;
        // |error of offset| <= u |offset|; 4u covers it, the rounding of offset +- margin, and
        // leaves the fma's own rounding to the relative slack of the final comparison.
        const float margin = fabsf(offset) * 0x1p-22f;
        r.negative[k] = inv < 0.0f;
        // Near plane: t is lowered by the margin; far plane: raised.
        r.near_offset[k] = offset + margin;
        r.far_offset[k] = offset - margin;
    }
    return r;
}

/// Slab test of one child box against (0, t_max): true when the ray may enter it; `t_entry` is a
/// lower bound of the entry distance (>= 0). NaN plane distances (overflow of huge coordinates)
/// keep the running bounds, which widens the interval.
KILN_HD KILN_INLINE bool trace_box(const TraceRay& r, const float* lo, const float* hi, float t_max, float& t_entry) {
    float t_near = 0.0f;
    float t_far = t_max;
    for (int k = 0; k < 3; ++k) {
        const float near_plane = r.negative[k] ? hi[k] : lo[k];
        const float far_plane = r.negative[k] ? lo[k] : hi[k];
        const float tn = fmaf(near_plane, r.inv_direction[k], -r.near_offset[k]);
        const float tf = fmaf(far_plane, r.inv_direction[k], -r.far_offset[k]);
        t_near = tn > t_near ? tn : t_near;
        t_far = tf < t_far ? tf : t_far;
    }
    t_entry = t_near;
    return t_near <= t_far * kSlabRobustScale;
}

/// Reads trace node `i`: four 16-byte read-only loads on the device, a plain copy on the host.
KILN_HD KILN_INLINE format::TraceNode load_trace_node(const format::TraceNode* nodes, uint32_t i) {
#if defined(__CUDA_ARCH__)
    // Field by field from the four loads, so the node stays in registers (a memcpy of a float4
    // array would go through local memory).
    const float4* p = reinterpret_cast<const float4*>(nodes + i);
    const float4 a = __ldg(p), b = __ldg(p + 1), c = __ldg(p + 2), d = __ldg(p + 3);
    format::TraceNode n;
    n.child_min[0][0] = a.x;
    n.child_min[0][1] = a.y;
    n.child_min[0][2] = a.z;
    n.child_min[1][0] = a.w;
    n.child_min[1][1] = b.x;
    n.child_min[1][2] = b.y;
    n.child_max[0][0] = b.z;
    n.child_max[0][1] = b.w;
    n.child_max[0][2] = c.x;
    n.child_max[1][0] = c.y;
    n.child_max[1][1] = c.z;
    n.child_max[1][2] = c.w;
    n.child[0] = __float_as_uint(d.x);
    n.child[1] = __float_as_uint(d.y);
    n.count[0] = __float_as_uint(d.z);
    n.count[1] = __float_as_uint(d.w);
    return n;
#else
    return nodes[i];
#endif
}

/// A child reference: TraceNode::child and TraceNode::count of one slot.
struct TraceRef {
    uint32_t child;
    uint32_t count;

    KILN_HD KILN_INLINE bool leaf() const { return (child & format::kTraceLeafBit) != 0u; }
    /// The leaf as a binary node, for traverse.h's leaf routines.
    KILN_HD KILN_INLINE format::BvhNode as_leaf() const {
        format::BvhNode n{};
        n.first = child & format::kTraceIndexMask;
        n.count = count;
        return n;
    }
};

/// Slot 1 (`second`) or slot 0 of node `n` as a reference, chosen by selects. Indexing the node's
/// arrays with a run-time slot (`n.child[s]`) made nvcc keep the node in local memory; in
/// render_spread_kernel on instanced scenes (sm_90, nvcc 13.0) compute-sanitizer caught that load
/// reading a misaligned local address (docs/cuda-backend.md "Known fault").
KILN_HD KILN_INLINE TraceRef trace_slot(const format::TraceNode& n, bool second) {
    return {second ? n.child[1] : n.child[0], second ? n.count[1] : n.count[0]};
}

/// Stack entries for trace_closest / trace_any of a tree `depth` levels deep.
KILN_HD KILN_INLINE constexpr uint32_t trace_stack_size(uint32_t depth) { return depth > 0u ? depth : 1u; }

/// Tests both children of node `n`: which ones the ray enters and which is nearer.
KILN_HD KILN_INLINE void trace_children(const TraceRay& r, const format::TraceNode& n, float t_max, bool& hit0,
                                        bool& hit1, bool& first_near, float& t0, float& t1) {
    hit0 = trace_box(r, n.child_min[0], n.child_max[0], t_max, t0);
    hit1 = trace_box(r, n.child_min[1], n.child_max[1], t_max, t1);
    first_near = t0 <= t1;
}

KILN_HD KILN_INLINE uint32_t trace_float_bits(float f) {
    uint32_t u;
    __builtin_memcpy(&u, &f, sizeof(u));
    return u;
}
KILN_HD KILN_INLINE float trace_bits_float(uint32_t u) {
    float f;
    __builtin_memcpy(&f, &u, sizeof(f));
    return f;
}

template <uint32_t kStack, bool kStats, bool kTop>
KILN_HD KILN_INLINE bool trace_closest_tree(const SceneView& scene, const Ray& ray, uint32_t root, uint32_t instance,
                                            float& closest, Hit& hit, TraversalStats* stats);
template <uint32_t kStack, bool kStats, bool kTop>
KILN_HD KILN_INLINE bool trace_any_tree(const SceneView& scene, const Ray& ray, uint32_t root, uint32_t instance,
                                        TraversalStats* stats);

/// One bottom-level traversal of the trace layout (instance.h's Bottom), with the world tree's
/// stack size (BvhInfo::depth bounds every tree).
template <uint32_t kStack, bool kStats>
struct TraceBottom {
    KILN_HD static bool closest(const SceneView& scene, const format::Blas& blas, const Ray& ray, uint32_t instance,
                                float& closest, Hit& hit, TraversalStats* stats) {
        return trace_closest_tree<kStack, kStats, false>(scene, ray, blas.trace_root, instance, closest, hit, stats);
    }
    KILN_HD static bool any(const SceneView& scene, const format::Blas& blas, const Ray& ray, uint32_t instance,
                            TraversalStats* stats) {
        return trace_any_tree<kStack, kStats, false>(scene, ray, blas.trace_root, instance, stats);
    }
};

/// Tests one leaf reached by the trace traversal: primitives, or (world tree) instances.
template <uint32_t kStack, bool kStats, bool kTop>
KILN_HD KILN_INLINE bool trace_leaf_closest(const SceneView& scene, const PreparedRay& r, const TraceRef& ref,
                                            uint32_t instance, float& closest, Hit& hit, TraversalStats* stats) {
    if constexpr (kTop) {
        if ((ref.count & format::kLeafInstanceBit) != 0u)
            return intersect_instances_closest<TraceBottom<kStack, kStats>>(scene, r, ref.as_leaf(), closest, hit, stats);
    }
    return intersect_leaf_closest(scene, r, ref.as_leaf(), closest, hit, kStats ? stats : nullptr, instance);
}

template <uint32_t kStack, bool kStats, bool kTop>
KILN_HD KILN_INLINE bool trace_leaf_any(const SceneView& scene, const PreparedRay& r, const TraceRef& ref,
                                        uint32_t instance, float t_max, TraversalStats* stats) {
    if constexpr (kTop) {
        if ((ref.count & format::kLeafInstanceBit) != 0u)
            return intersect_instances_any<TraceBottom<kStack, kStats>>(scene, r, ref.as_leaf(), t_max, stats);
    }
    return intersect_leaf_any(scene, r, ref.as_leaf(), t_max, kStats ? stats : nullptr, instance);
}

/// Closest hit with t in (0, closest) in the trace-layout tree rooted at interior node `root`
/// (present, validated): the world tree (kTop; instance leaves descend into their meshes) or a
/// Blas's, the ray then in its object space and `instance` its placement. kStack: the stack
/// entries (>= trace_stack_size of the tree's depth); kStats: count nodes and primitives. A stack
/// entry is one 8-byte TraceRef whose count word holds, for an interior child, the bits of its
/// entry distance (its count is 0 anyway), so a pop skips subtrees beyond the closest hit.
template <uint32_t kStack, bool kStats, bool kTop>
KILN_HD KILN_INLINE bool trace_closest_tree(const SceneView& scene, const Ray& ray, uint32_t root, uint32_t instance,
                                            float& closest, Hit& hit, TraversalStats* stats) {
    const TraceRay r = prepare_trace_ray(ray);
    TraceRef stack[kStack];
    uint32_t size = 0;
    TraceRef ref{root, 0u}; // an interior node
    bool found = false;
    for (;;) {
        // Descend interior nodes to a leaf; the farther child of each waits on the stack.
        while (!ref.leaf()) {
            if (kStats) ++stats->nodes_visited;
            const format::TraceNode n = load_trace_node(scene.trace_nodes, ref.child);
            bool hit0, hit1, first_near;
            float t0, t1;
            trace_children(r, n, closest, hit0, hit1, first_near, t0, t1);
            if (hit0 && hit1) {
                const TraceRef far = trace_slot(n, first_near);
                ref = trace_slot(n, !first_near);
                if (size < kStack) {
                    const bool far_leaf = (far.child & format::kTraceLeafBit) != 0u;
                    stack[size++] = {far.child, far_leaf ? far.count : trace_float_bits(first_near ? t1 : t0)};
                }
            } else if (hit0 || hit1) {
                ref = trace_slot(n, !hit0);
            } else {
                ref.child = format::kNone; // nothing entered: pop below
                break;
            }
        }
        if (ref.child != format::kNone) {
            if (kStats) ++stats->nodes_visited;
            found |= trace_leaf_closest<kStack, kStats, kTop>(scene, r.prepared, ref, instance, closest, hit, stats);
        }
        // Pop the next leaf, or interior subtree that can still hold a closer hit.
        bool popped = false;
        while (size > 0) {
            const TraceRef e = stack[--size];
            if (e.leaf()) {
                ref = e;
                popped = true;
                break;
            }
            if (trace_bits_float(e.count) <= closest * kSlabRobustScale) {
                ref = {e.child, 0u};
                popped = true;
                break;
            }
        }
        if (!popped) return found;
    }
}

/// Whether anything is hit with t in (0, ray.t_max) in the trace-layout tree rooted at `root` (see
/// trace_closest_tree); stops at the first hit.
template <uint32_t kStack, bool kStats, bool kTop>
KILN_HD KILN_INLINE bool trace_any_tree(const SceneView& scene, const Ray& ray, uint32_t root, uint32_t instance,
                                        TraversalStats* stats) {
    const TraceRay r = prepare_trace_ray(ray);
    const float t_max = ray.t_max;
    TraceRef stack[kStack];
    uint32_t size = 0;
    TraceRef ref{root, 0u};
    for (;;) {
        while (!ref.leaf()) {
            if (kStats) ++stats->nodes_visited;
            const format::TraceNode n = load_trace_node(scene.trace_nodes, ref.child);
            bool hit0, hit1, first_near;
            float t0, t1;
            trace_children(r, n, t_max, hit0, hit1, first_near, t0, t1);
            if (hit0 && hit1) {
                ref = trace_slot(n, !first_near);
                if (size < kStack) stack[size++] = trace_slot(n, first_near);
            } else if (hit0 || hit1) {
                ref = trace_slot(n, !hit0);
            } else {
                ref.child = format::kNone;
                break;
            }
        }
        if (ref.child != format::kNone) {
            if (kStats) ++stats->nodes_visited;
            if (trace_leaf_any<kStack, kStats, kTop>(scene, r.prepared, ref, instance, t_max, stats)) return true;
        }
        if (size == 0) return false;
        ref = stack[--size];
    }
}

/// Closest hit with t in (0, ray.t_max) over `scene.trace_nodes`, instances included.
template <uint32_t kStack, bool kStats>
KILN_HD KILN_INLINE bool trace_closest(const SceneView& scene, const Ray& ray, Hit& hit, TraversalStats* stats) {
    float closest = ray.t_max;
    return trace_closest_tree<kStack, kStats, true>(scene, ray, 0u, kNoInstance, closest, hit, stats);
}

/// Whether anything is hit with t in (0, ray.t_max) (shadow rays); stops at the first hit.
template <uint32_t kStack, bool kStats>
KILN_HD KILN_INLINE bool trace_any(const SceneView& scene, const Ray& ray, TraversalStats* stats) {
    return trace_any_tree<kStack, kStats, true>(scene, ray, 0u, kNoInstance, stats);
}

/// A closest hit as trace kernels write it: `primitive` is kNone on a miss, else the primitive
/// index with kTraceHitAnalytic set for analytic primitives; `instance` is Hit::instance.
struct TraceHit {
    float t;
    uint32_t primitive;
    float u;
    float v;
    uint32_t instance;
};
inline constexpr uint32_t kTraceHitAnalytic = 0x80000000u;

KILN_HD KILN_INLINE TraceHit pack_hit(bool found, const Hit& hit) {
    if (!found) return {kInfinity, format::kNone, 0.0f, 0.0f, kNoInstance};
    const bool analytic = hit.kind == static_cast<uint32_t>(HitKind::Analytic);
    return {hit.t, hit.primitive | (analytic ? kTraceHitAnalytic : 0u), hit.u, hit.v, hit.instance};
}

/// Stack sizes the trace traversal is instantiated with; a tree uses the smallest that holds
/// trace_stack_size(depth).
inline constexpr uint32_t kTraceShortStack = 32;
inline constexpr uint32_t kTraceLongStack = format::kMaxBvhDepth;

/// Closest hit over the trace layout, the stack size picked from scene.trace_depth.
KILN_HD KILN_INLINE bool scene_trace_closest(const SceneView& scene, const Ray& ray, Hit& hit, TraversalStats* stats) {
    const bool short_stack = trace_stack_size(scene.trace_depth) <= kTraceShortStack;
    if (stats != nullptr) {
        return short_stack ? trace_closest<kTraceShortStack, true>(scene, ray, hit, stats)
                           : trace_closest<kTraceLongStack, true>(scene, ray, hit, stats);
    }
    return short_stack ? trace_closest<kTraceShortStack, false>(scene, ray, hit, nullptr)
                       : trace_closest<kTraceLongStack, false>(scene, ray, hit, nullptr);
}

/// Any hit over the trace layout, the stack size picked from scene.trace_depth.
KILN_HD KILN_INLINE bool scene_trace_any(const SceneView& scene, const Ray& ray, TraversalStats* stats) {
    const bool short_stack = trace_stack_size(scene.trace_depth) <= kTraceShortStack;
    if (stats != nullptr) {
        return short_stack ? trace_any<kTraceShortStack, true>(scene, ray, stats)
                           : trace_any<kTraceLongStack, true>(scene, ray, stats);
    }
    return short_stack ? trace_any<kTraceShortStack, false>(scene, ray, nullptr)
                       : trace_any<kTraceLongStack, false>(scene, ray, nullptr);
}

} // namespace kiln
