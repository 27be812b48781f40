/// \file
/// The CPU wide BVH's traversal with a scalar child-box test: any CPU, and the path tests force to
/// check it against the AVX2 one.

#include "runtime/cpu/cpu_traverse.h"

namespace kiln::cpu {

namespace {

/// intersect_aabb (runtime/core/intersect.h) on each of the eight children in turn.
struct ScalarBoxes {
    struct RayData {
        float origin[3];
        float inv[3];
        uint32_t near_row[3]; ///< CpuWideNode::box row of the plane the ray enters by, per axis
        uint32_t far_row[3];
    };

    static RayData prepare(const PreparedRay& r) {
        RayData d;
        for (int a = 0; a < 3; ++a) {
            d.origin[a] = r.origin[a];
            d.inv[a] = r.inv_direction[a];
            const bool positive = r.inv_direction[a] >= 0.0f;
            d.near_row[a] = (positive ? kBoxLoX : kBoxHiX) + static_cast<uint32_t>(a);
            d.far_row[a] = (positive ? kBoxHiX : kBoxLoX) + static_cast<uint32_t>(a);
        }
        return d;
    }

    static uint32_t test(const CpuWideNode& node, const RayData& d, float t_max,
                         float* t_near_out) {
        uint32_t mask = 0;
        for (uint32_t s = 0; s < kCpuWideWidth; ++s) {
            float t_near = 0.0f;
            float t_far = t_max;
            for (int a = 0; a < 3; ++a) {
                const float slab_near = (node.box[d.near_row[a]][s] - d.origin[a]) * d.inv[a];
                const float slab_far = (node.box[d.far_row[a]][s] - d.origin[a]) * d.inv[a];
                t_near = slab_near > t_near ? slab_near : t_near;
                t_far = slab_far < t_far ? slab_far : t_far;
            }
            t_near_out[s] = t_near;
            mask |= (t_near <= t_far * kSlabRobustScale ? 1u : 0u) << s;
        }
        return mask;
    }

    /// The wide slot's leaf with its BvhNode::first.
    static format::BvhNode binary_leaf(const SceneView& scene, format::BvhNode leaf) {
        leaf.first = wide_tree(scene).leaf_first(leaf.first, leaf.count);
        return leaf;
    }

    static bool leaf_closest(const SceneView& scene, const PreparedRay& r,
                             const format::BvhNode& leaf, float& closest, Hit& hit,
                             TraversalStats* stats, uint32_t instance) {
        return intersect_leaf_closest(scene, r, binary_leaf(scene, leaf), closest, hit, stats,
                                      instance);
    }

    static bool leaf_any(const SceneView& scene, const PreparedRay& r, const format::BvhNode& leaf,
                         float t_max, TraversalStats* stats, uint32_t instance) {
        return intersect_leaf_any(scene, r, binary_leaf(scene, leaf), t_max, stats, instance);
    }
};

using Scalar = WideTraversal<ScalarBoxes>;

} // namespace

bool cpu_wide_closest_scalar(const SceneView& scene, const Ray& ray, Hit& hit,
                             TraversalStats* stats) {
    return Scalar::world_closest(scene, ray, hit, stats);
}

bool cpu_wide_any_scalar(const SceneView& scene, const Ray& ray, TraversalStats* stats) {
    return Scalar::world_any(scene, ray, stats);
}

} // namespace kiln::cpu
