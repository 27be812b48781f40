#pragma once
/// \file
/// Closest- and any-hit traversal of the CPU wide BVH (cpu_bvh.h), written once over a child-box
/// test `Boxes` and instantiated twice: with the scalar test (cpu_traverse_scalar.cpp) and with the
/// AVX2 test in a file compiled for AVX2 + FMA (cpu_traverse_avx2.cpp). Include it only from those
/// two files, with `Boxes` in an anonymous namespace, so every instantiation has internal linkage
/// and no AVX2 code can stand in for a function the scalar path calls.
///
/// `Boxes` provides `RayData prepare(const PreparedRay&)` and `uint32_t test(const CpuWideNode&,
/// const RayData&, float t_max, float* t_near)`: the mask of the children whose box the ray enters
/// before t_max, and each child's entry distance, computed exactly as intersect_aabb does. It also
/// provides `leaf_closest` and `leaf_any` with the signatures of intersect_leaf_closest and
/// intersect_leaf_any (traverse.h), which they must equal hit for hit; the leaf they get is the
/// wide slot's (a triangle leaf's `first` is its first TriangleBlock4). The scalar policy forwards
/// to the reference loops with the leaf's BvhNode::first, the AVX2 one tests a TriangleBlock4 (four
/// triangles) at a time with the same operations.
///
/// Leaves are the binary tree's leaves; instance leaves go through instance.h, so a ray's closest t
/// is the reference traversal's.

#include "runtime/core/instance.h"
#include "runtime/core/traverse.h"
#include "runtime/cpu/cpu_bvh.h"

#include <cmath>
#include <cstdint>

namespace kiln::cpu {

/// The CpuWideBvh that `scene`'s host traversal hook points to.
inline const CpuWideBvh& wide_tree(const SceneView& scene) {
    return *static_cast<const CpuWideBvh*>(scene.host_traversal->context);
}

template <class Boxes> struct WideTraversal {
    struct Entry {
        uint32_t child;
        uint32_t count; ///< 0: `child` is a wide node, else the leaf's BvhNode::count
        float t;        ///< entry distance of its box
    };
    /// Each level pushes at most 7 entries more than it pops; trees are at most kMaxBvhDepth deep.
    static constexpr uint32_t kStackSize = kCpuWideWidth * format::kMaxBvhDepth;

    static const CpuWideBvh& tree(const SceneView& scene) { return wide_tree(scene); }

    static format::BvhNode leaf_node(const Entry& e) {
        format::BvhNode n{};
        n.first = e.child;
        n.count = e.count;
        return n;
    }

    /// Whether the ray's origin and direction are finite. A non-finite one makes NaN slab
    /// distances, which pass every slot test, the empty slots' too (child 0, count 0: a root), so
    /// this traversal would cycle; such rays take the reference traversal, whose binary tree has
    /// no empty slots, and so still get its answer (a fuzzed file's camera found this).
    static bool finite_ray(const Ray& ray) {
        return std::isfinite(ray.origin.x) && std::isfinite(ray.origin.y) &&
               std::isfinite(ray.origin.z) && std::isfinite(ray.direction.x) &&
               std::isfinite(ray.direction.y) && std::isfinite(ray.direction.z);
    }

    /// One bottom-level traversal (instance.h's Bottom).
    struct Bottom {
        static bool closest(const SceneView& scene, const format::Blas& blas, const Ray& ray,
                            uint32_t instance, float& closest_t, Hit& hit, TraversalStats* stats) {
            if (!finite_ray(ray))
                return BvhBottom::closest(scene, blas, ray, instance, closest_t, hit, stats);
            const uint32_t root =
                tree(scene).blas_root(static_cast<uint32_t>(&blas - scene.blases));
            return WideTraversal::closest<false>(scene, root, ray, instance, closest_t, hit, stats);
        }
        static bool any(const SceneView& scene, const format::Blas& blas, const Ray& ray,
                        uint32_t instance, TraversalStats* stats) {
            if (!finite_ray(ray))
                return BvhBottom::any(scene, blas, ray, instance, stats);
            const uint32_t root =
                tree(scene).blas_root(static_cast<uint32_t>(&blas - scene.blases));
            return WideTraversal::any<false>(scene, root, ray, instance, stats);
        }
    };

    /// The nearest of the children in `mask`, to visit next; the others are pushed by insertion
    /// so that the next nearest is on top. Equal distances go higher slot first. The nearest is
    /// kept out of the stack (no push and pop straight back), and a child nearer than all before
    /// it (often the case for the second of two) takes no insertion: the one it displaces is
    /// the nearest waiting entry and goes on top.
    static Entry visit_hit_children(const CpuWideNode& node, uint32_t mask, const float* t_near,
                                    Entry* stack, uint32_t& size) {
        uint32_t s = static_cast<uint32_t>(__builtin_ctz(mask));
        Entry near{node.child[s], node.count[s], t_near[s]};
        const uint32_t base = size;
        for (mask &= mask - 1; mask != 0; mask &= mask - 1) {
            s = static_cast<uint32_t>(__builtin_ctz(mask));
            const Entry e{node.child[s], node.count[s], t_near[s]};
            if (e.t <= near.t) {
                stack[size++] = near;
                near = e;
                continue;
            }
            uint32_t j = size++;
            for (; j > base && stack[j - 1].t < e.t; --j)
                stack[j] = stack[j - 1];
            stack[j] = e;
        }
        return near;
    }

    /// Closest hit with t in (0, closest_t) in the tree from wide node `root` (kTop: the world
    /// tree, whose instance leaves descend into Blas trees). Children are visited nearest entry
    /// first; a waiting entry is skipped once a hit nearer than its box (with the slab test's
    /// margin) is found, as in the reference traversal.
    template <bool kTop>
    static bool closest(const SceneView& scene, uint32_t root, const Ray& ray, uint32_t instance,
                        float& closest_t, Hit& hit, TraversalStats* stats) {
        const PreparedRay r = prepare_ray(ray, scene.triangle_count != 0u);
        const typename Boxes::RayData rd = Boxes::prepare(r);
        const CpuWideNode* nodes = tree(scene).nodes().data();
        Entry stack[kStackSize];
        uint32_t size = 0;
        Entry cur{root, 0u, 0.0f};
        bool found = false;
        for (;;) {
            if (stats != nullptr)
                ++stats->nodes_visited;
            if (cur.count == 0) {
                const CpuWideNode& node = nodes[cur.child];
                alignas(32) float t_near[kCpuWideWidth];
                const uint32_t mask = Boxes::test(node, rd, closest_t, t_near);
                if (mask != 0) {
                    cur = visit_hit_children(node, mask, t_near, stack, size);
                    continue;
                }
            } else if (kTop && (cur.count & format::kLeafInstanceBit) != 0u) {
                if constexpr (kTop)
                    found |= intersect_instances_closest<Bottom>(scene, r, leaf_node(cur),
                                                                 closest_t, hit, stats);
            } else {
                found |=
                    Boxes::leaf_closest(scene, r, leaf_node(cur), closest_t, hit, stats, instance);
            }
            // The next waiting entry that can still hold a closer hit.
            for (;;) {
                if (size == 0)
                    return found;
                cur = stack[--size];
                if (cur.t <= closest_t * kSlabRobustScale)
                    break;
            }
        }
    }

    /// Whether anything is hit with t in (0, ray.t_max) in the tree from wide node `root`; stops at
    /// the first hit, children in stored order.
    template <bool kTop>
    static bool any(const SceneView& scene, uint32_t root, const Ray& ray, uint32_t instance,
                    TraversalStats* stats) {
        const PreparedRay r = prepare_ray(ray, scene.triangle_count != 0u);
        const typename Boxes::RayData rd = Boxes::prepare(r);
        const float t_max = ray.t_max;
        const CpuWideNode* nodes = tree(scene).nodes().data();
        Entry stack[kStackSize];
        uint32_t size = 0;
        Entry cur{root, 0u, 0.0f};
        for (;;) {
            if (stats != nullptr)
                ++stats->nodes_visited;
            if (cur.count == 0) {
                const CpuWideNode& node = nodes[cur.child];
                alignas(32) float t_near[kCpuWideWidth];
                uint32_t mask = Boxes::test(node, rd, t_max, t_near);
                if (mask != 0) {
                    const uint32_t s = static_cast<uint32_t>(__builtin_ctz(mask));
                    cur = {node.child[s], node.count[s], 0.0f};
                    for (mask &= mask - 1; mask != 0; mask &= mask - 1) {
                        const uint32_t o = static_cast<uint32_t>(__builtin_ctz(mask));
                        stack[size++] = {node.child[o], node.count[o], 0.0f};
                    }
                    continue;
                }
            } else if (kTop && (cur.count & format::kLeafInstanceBit) != 0u) {
                if constexpr (kTop) {
                    if (intersect_instances_any<Bottom>(scene, r, leaf_node(cur), t_max, stats))
                        return true;
                }
            } else if (Boxes::leaf_any(scene, r, leaf_node(cur), t_max, stats, instance)) {
                return true;
            }
            if (size == 0)
                return false;
            cur = stack[--size];
        }
    }

    static bool world_closest(const SceneView& scene, const Ray& ray, Hit& hit,
                              TraversalStats* stats) {
        if (tree(scene).empty())
            return false;
        if (!finite_ray(ray))
            return intersect_closest(scene, ray, hit, stats);
        float closest_t = ray.t_max;
        return closest<true>(scene, tree(scene).world_root(), ray, kNoInstance, closest_t, hit,
                             stats);
    }

    static bool world_any(const SceneView& scene, const Ray& ray, TraversalStats* stats) {
        if (tree(scene).empty())
            return false;
        if (!finite_ray(ray))
            return intersect_any(scene, ray, stats);
        return any<true>(scene, tree(scene).world_root(), ray, kNoInstance, stats);
    }
};

} // namespace kiln::cpu
