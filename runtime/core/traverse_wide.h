#pragma once
/// \file
/// Closest-hit and any-hit traversal of the 8-wide compressed BVH (format::WideBvhNode), after
/// Ylitie, Karras and Laine, "Efficient Incoherent Ray Traversal on GPUs Through Compressed Wide
/// BVHs", HPG 2017: the stack holds node groups (a node's child base, its interior mask and the
/// bits of its interior children still to visit), one entry per level, so kMaxBvhDepth entries
/// suffice. Leaf children are tested as soon as their node is, with traverse.h's leaf routines
/// (the same primitive tests and alpha coverage hook), so both trees return the same hits.
/// Children are visited in slot order j ^ octant(ray direction) (front to back by the compiler's
/// slot assignment) unless the scene has kSceneWideUnordered.

#include "format/kiln_format.h"
#include "format/platform.h"
#include "runtime/core/intersect.h"
#include "runtime/core/math.h"
#include "runtime/core/ray.h"
#include "runtime/core/scene_view.h"
#include "runtime/core/traverse.h"

#include <cstdint>

namespace kiln {

/// 2^e as a float for a wide node exponent e in [-126, 127] (built from its bits).
KILN_HD KILN_INLINE float wide_scale(int8_t e) {
    const uint32_t bits = static_cast<uint32_t>(static_cast<int32_t>(e) + 127) << 23;
    float f;
    __builtin_memcpy(&f, &bits, sizeof(f));
    return f;
}

/// A quantized box plane: origin + q * scale. q * scale is exact (an 8-bit integer times a power
/// of two), so a fused multiply-add rounds the same as the separate operations: the compiler's
/// conservative rounding check and the traversal see the same float.
KILN_HD KILN_INLINE float wide_decode(float origin, float scale, uint8_t q) {
    return origin + static_cast<float>(q) * scale;
}

/// A wide node as traversal holds it: its 80 bytes as 20 words, the byte fields taken out with
/// shifts. Every field is then a register on the device (a node copied into the struct with its
/// byte arrays, indexed at run time, lived in local memory). Words: 0-2 origin, 3 exponent x, y, z
/// and imask (bytes 0-3), 4 child_base, 5 primitive_base, 6-7 meta, 8-9 q_lo_x, 10-11 q_lo_y,
/// 12-13 q_lo_z, 14-15 q_hi_x, 16-17 q_hi_y, 18-19 q_hi_z (format::WideBvhNode, little-endian).
struct WideNodeWords {
    uint32_t w[20];
};
static_assert(sizeof(WideNodeWords) == sizeof(format::WideBvhNode));

/// Byte `k` (0-3) of `word`.
KILN_HD KILN_INLINE uint32_t wide_byte(uint32_t word, uint32_t k) { return (word >> (8u * k)) & 0xffu; }

/// Byte `s` (0-7) of the 8-byte array at words `first`, `first + 1` (s may be a run-time value).
KILN_HD KILN_INLINE uint32_t wide_slot_byte(const WideNodeWords& n, uint32_t first, uint32_t s) {
    return wide_byte(s < 4u ? n.w[first] : n.w[first + 1u], s & 3u);
}

/// Reads wide node `i`: five 16-byte read-only loads on the device, a plain copy on the host.
KILN_HD KILN_INLINE WideNodeWords load_wide_node(const format::WideBvhNode* nodes, uint32_t i) {
    WideNodeWords n;
#if defined(__CUDA_ARCH__)
    const float4* p = reinterpret_cast<const float4*>(nodes + i);
#pragma unroll
    for (int k = 0; k < 5; ++k) {
        const float4 v = __ldg(p + k);
        n.w[4 * k] = __float_as_uint(v.x);
        n.w[4 * k + 1] = __float_as_uint(v.y);
        n.w[4 * k + 2] = __float_as_uint(v.z);
        n.w[4 * k + 3] = __float_as_uint(v.w);
    }
#else
    __builtin_memcpy(&n, nodes + i, sizeof(n));
#endif
    return n;
}

KILN_HD KILN_INLINE float wide_word_float(uint32_t u) {
    float f;
    __builtin_memcpy(&f, &u, sizeof(f));
    return f;
}

KILN_HD KILN_INLINE uint32_t wide_popcount(uint32_t x) {
#if defined(__CUDA_ARCH__)
    return static_cast<uint32_t>(__popc(x));
#else
    return static_cast<uint32_t>(__builtin_popcount(x));
#endif
}

KILN_HD KILN_INLINE uint32_t wide_lowest_bit(uint32_t x) {
#if defined(__CUDA_ARCH__)
    return static_cast<uint32_t>(__ffs(static_cast<int>(x)) - 1);
#else
    return static_cast<uint32_t>(__builtin_ctz(x));
#endif
}

/// The slot order mask of a ray: bit k set when direction[k] < 0 (0 when unordered).
KILN_HD KILN_INLINE uint32_t wide_ray_order(const SceneView& scene, const Ray& ray) {
    if ((scene.flags & kSceneWideUnordered) != 0u) return 0u;
    return (ray.direction.x < 0.0f ? 1u : 0u) | (ray.direction.y < 0.0f ? 2u : 0u) | (ray.direction.z < 0.0f ? 4u : 0u);
}

/// Slot `s`'s decoded box.
KILN_HD KILN_INLINE void wide_child_box(const format::WideBvhNode& n, uint32_t s, float lo[3], float hi[3]) {
    const float sx = wide_scale(n.exponent[0]), sy = wide_scale(n.exponent[1]), sz = wide_scale(n.exponent[2]);
    lo[0] = wide_decode(n.origin[0], sx, n.q_lo_x[s]);
    lo[1] = wide_decode(n.origin[1], sy, n.q_lo_y[s]);
    lo[2] = wide_decode(n.origin[2], sz, n.q_lo_z[s]);
    hi[0] = wide_decode(n.origin[0], sx, n.q_hi_x[s]);
    hi[1] = wide_decode(n.origin[1], sy, n.q_hi_y[s]);
    hi[2] = wide_decode(n.origin[2], sz, n.q_hi_z[s]);
}

/// Box-tests every child of `n` against (0, t_max). Hit bits are in visit order: slot s sets
/// bit s ^ order of `interior` or `leaves`.
KILN_HD KILN_INLINE void wide_test_children(const PreparedRay& r, const WideNodeWords& n, float t_max,
                                            uint32_t order, uint32_t& interior, uint32_t& leaves) {
    interior = 0;
    leaves = 0;
    const float origin[3] = {wide_word_float(n.w[0]), wide_word_float(n.w[1]), wide_word_float(n.w[2])};
    const float scale[3] = {wide_scale(static_cast<int8_t>(wide_byte(n.w[3], 0))),
                            wide_scale(static_cast<int8_t>(wide_byte(n.w[3], 1))),
                            wide_scale(static_cast<int8_t>(wide_byte(n.w[3], 2)))};
    const uint32_t imask = wide_byte(n.w[3], 3);
#if defined(__CUDA_ARCH__)
#pragma unroll
#endif
    for (uint32_t s = 0; s < format::kWideBvhWidth; ++s) {
        if (wide_slot_byte(n, 6, s) == 0u) continue;
        float lo[3], hi[3], t_entry;
        for (uint32_t k = 0; k < 3; ++k) {
            lo[k] = wide_decode(origin[k], scale[k], static_cast<uint8_t>(wide_slot_byte(n, 8 + 2 * k, s)));
            hi[k] = wide_decode(origin[k], scale[k], static_cast<uint8_t>(wide_slot_byte(n, 14 + 2 * k, s)));
        }
        if (!intersect_aabb(r, lo, hi, t_max, t_entry)) continue;
        const uint32_t bit = 1u << (s ^ order);
        if ((imask >> s & 1u) != 0) {
            interior |= bit;
        } else {
            leaves |= bit;
        }
    }
}

/// Slot `s` of node `n` (a leaf slot) as a binary leaf for traverse.h's leaf tests.
KILN_HD KILN_INLINE format::BvhNode wide_leaf(const WideNodeWords& n, uint32_t s) {
    const uint32_t meta = wide_slot_byte(n, 6, s);
    format::BvhNode leaf{};
    leaf.first = (n.w[5] & format::kWidePrimitiveBaseMask) + (meta & 31u);
    leaf.count = (meta >> 5) | ((n.w[5] & format::kWideLeafAnalyticBit) != 0 ? format::kLeafAnalyticBit : 0u) |
                 ((n.w[5] & format::kWideLeafInstanceBit) != 0 ? format::kLeafInstanceBit : 0u);
    return leaf;
}

/// Slot `s` of `n` as a binary leaf (first, count | kLeafAnalyticBit or kLeafInstanceBit) for
/// traverse.h's leaf tests.
KILN_HD KILN_INLINE format::BvhNode wide_leaf(const format::WideBvhNode& n, uint32_t s) {
    format::BvhNode leaf{};
    leaf.first = (n.primitive_base & format::kWidePrimitiveBaseMask) + (n.meta[s] & 31u);
    leaf.count = static_cast<uint32_t>(n.meta[s] >> 5) |
                 ((n.primitive_base & format::kWideLeafAnalyticBit) != 0 ? format::kLeafAnalyticBit : 0u) |
                 ((n.primitive_base & format::kWideLeafInstanceBit) != 0 ? format::kLeafInstanceBit : 0u);
    return leaf;
}

/// A node group: the interior children of one node still to visit.
struct WideGroup {
    uint32_t base = 0;  ///< the node's child_base
    uint32_t imask = 0; ///< the node's imask
    uint32_t hits = 0;  ///< interior children to visit, in visit order
};

/// Next node of group `g` (which must have hits), removing it from the group.
KILN_HD KILN_INLINE uint32_t wide_group_next(WideGroup& g, uint32_t order) {
    const uint32_t b = wide_lowest_bit(g.hits);
    g.hits &= g.hits - 1u;
    const uint32_t s = b ^ order;
    return g.base + wide_popcount(g.imask & ((1u << s) - 1u));
}

template <bool kTop>
KILN_HD inline bool wide_closest(const SceneView& scene, uint32_t root, const Ray& ray, uint32_t instance,
                                 float& closest, Hit& hit, TraversalStats* stats);
template <bool kTop>
KILN_HD inline bool wide_any(const SceneView& scene, uint32_t root, const Ray& ray, uint32_t instance,
                             TraversalStats* stats);

/// One bottom-level traversal through the wide tree (instance.h's Bottom); a Blas without one
/// (wide_root kNone) is traversed in the reference tree.
struct WideBottom {
    KILN_HD static bool closest(const SceneView& scene, const format::Blas& blas, const Ray& ray, uint32_t instance,
                                float& closest, Hit& hit, TraversalStats* stats) {
        if (blas.wide_root == format::kNone)
            return bvh_closest<false>(scene, blas.node_root, ray, instance, closest, hit, stats);
        return wide_closest<false>(scene, blas.wide_root, ray, instance, closest, hit, stats);
    }
    KILN_HD static bool any(const SceneView& scene, const format::Blas& blas, const Ray& ray, uint32_t instance,
                            TraversalStats* stats) {
        if (blas.wide_root == format::kNone) return bvh_any<false>(scene, blas.node_root, ray, instance, stats);
        return wide_any<false>(scene, blas.wide_root, ray, instance, stats);
    }
};

/// Tests one leaf slot of a wide node: primitives, or (world tree) instances.
template <bool kTop>
KILN_HD KILN_INLINE bool wide_leaf_closest(const SceneView& scene, const PreparedRay& r, const format::BvhNode& leaf,
                                           uint32_t instance, float& closest, Hit& hit, TraversalStats* stats) {
    if constexpr (kTop) {
        if ((leaf.count & format::kLeafInstanceBit) != 0u)
            return intersect_instances_closest<WideBottom>(scene, r, leaf, closest, hit, stats);
    }
    return intersect_leaf_closest(scene, r, leaf, closest, hit, stats, instance);
}

template <bool kTop>
KILN_HD KILN_INLINE bool wide_leaf_any(const SceneView& scene, const PreparedRay& r, const format::BvhNode& leaf,
                                       uint32_t instance, float t_max, TraversalStats* stats) {
    if constexpr (kTop) {
        if ((leaf.count & format::kLeafInstanceBit) != 0u)
            return intersect_instances_any<WideBottom>(scene, r, leaf, t_max, stats);
    }
    return intersect_leaf_any(scene, r, leaf, t_max, stats, instance);
}

/// Closest hit with t in (0, closest) in the wide tree rooted at `root`: the world tree (kTop;
/// instance leaves descend into their meshes) or a Blas's (the ray in its object space, `instance`
/// its placement). The same hit as bvh_closest over the binary tree (up to primitives hit at
/// exactly the same t).
template <bool kTop>
KILN_HD inline bool wide_closest(const SceneView& scene, uint32_t root, const Ray& ray, uint32_t instance,
                                 float& closest, Hit& hit, TraversalStats* stats) {
    const PreparedRay r = prepare_ray(ray);
    const uint32_t order = wide_ray_order(scene, ray);
    bool found = false;
    WideGroup stack[format::kMaxBvhDepth];
    uint32_t size = 0;
    WideGroup g;
    uint32_t node = root;
    for (;;) {
        if (stats != nullptr) ++stats->nodes_visited;
        const WideNodeWords n = load_wide_node(scene.wide_nodes, node);
        uint32_t interior, leaves;
        wide_test_children(r, n, closest, order, interior, leaves);
        while (leaves != 0u) {
            const uint32_t s = wide_lowest_bit(leaves) ^ order;
            leaves &= leaves - 1u;
            found |= wide_leaf_closest<kTop>(scene, r, wide_leaf(n, s), instance, closest, hit, stats);
        }
        if (interior != 0u) {
            if (g.hits != 0u && size < format::kMaxBvhDepth) stack[size++] = g;
            g.base = n.w[4];
            g.imask = wide_byte(n.w[3], 3);
            g.hits = interior;
        }
        while (g.hits == 0u) {
            if (size == 0) return found;
            g = stack[--size];
        }
        node = wide_group_next(g, order);
    }
}

/// Whether anything is hit with t in (0, ray.t_max) in the wide tree rooted at `root` (see
/// wide_closest); stops at the first hit.
template <bool kTop>
KILN_HD inline bool wide_any(const SceneView& scene, uint32_t root, const Ray& ray, uint32_t instance,
                             TraversalStats* stats) {
    const PreparedRay r = prepare_ray(ray);
    const uint32_t order = wide_ray_order(scene, ray);
    const float t_max = ray.t_max;
    WideGroup stack[format::kMaxBvhDepth];
    uint32_t size = 0;
    WideGroup g;
    uint32_t node = root;
    for (;;) {
        if (stats != nullptr) ++stats->nodes_visited;
        const WideNodeWords n = load_wide_node(scene.wide_nodes, node);
        uint32_t interior, leaves;
        wide_test_children(r, n, t_max, order, interior, leaves);
        while (leaves != 0u) {
            const uint32_t s = wide_lowest_bit(leaves) ^ order;
            leaves &= leaves - 1u;
            if (wide_leaf_any<kTop>(scene, r, wide_leaf(n, s), instance, t_max, stats)) return true;
        }
        if (interior != 0u) {
            if (g.hits != 0u && size < format::kMaxBvhDepth) stack[size++] = g;
            g.base = n.w[4];
            g.imask = wide_byte(n.w[3], 3);
            g.hits = interior;
        }
        while (g.hits == 0u) {
            if (size == 0) return false;
            g = stack[--size];
        }
        node = wide_group_next(g, order);
    }
}

/// Closest hit with t in (0, ray.t_max) through scene.wide_nodes, instances included.
KILN_HD inline bool intersect_closest_wide(const SceneView& scene, const Ray& ray, Hit& hit,
                                           TraversalStats* stats = nullptr) {
    if (scene.wide_node_count == 0) return false;
    float closest = ray.t_max;
    return wide_closest<true>(scene, 0u, ray, kNoInstance, closest, hit, stats);
}

/// Whether anything is hit with t in (0, ray.t_max) through scene.wide_nodes; stops at the first hit.
KILN_HD inline bool intersect_any_wide(const SceneView& scene, const Ray& ray, TraversalStats* stats = nullptr) {
    if (scene.wide_node_count == 0) return false;
    return wide_any<true>(scene, 0u, ray, kNoInstance, stats);
}

} // namespace kiln
