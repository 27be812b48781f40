#pragma once
/// \file
/// Instancing (format minor 5): a world-tree leaf may hold Instances, each placing a bottom-level
/// mesh (format::Blas) with a 3x4 affine transform. Traversal carries the ray into the mesh's
/// object space with the inverse transform, the direction not renormalised, so a hit's t is the
/// same in both spaces and closest-hit culling works across levels unchanged. Shading and light
/// sampling take an instanced triangle back to world space here: positions by world_from_object,
/// normals by its inverse transpose, tangents as vectors. docs/bvh.md ("Instancing").

#include "format/kiln_format.h"
#include "format/platform.h"
#include "runtime/core/intersect.h"
#include "runtime/core/math.h"
#include "runtime/core/ray.h"
#include "runtime/core/scene_view.h"

#include <cstdint>

namespace kiln {

/// The material a triangle shows in instance `instance` (kNoInstance: a world triangle): the
/// instance's override when it has one, else the triangle's own.
KILN_HD KILN_INLINE uint32_t placed_material(const SceneView& scene, uint32_t instance, uint32_t own) {
    if (instance == kNoInstance) return own;
    const uint32_t m = scene.instances[instance].material;
    return m == format::kNone ? own : m;
}

/// `r` in the object space of instance `inst`, searched up to `t_max` (a world t, equal to the
/// object t because the direction keeps its transformed length).
KILN_HD KILN_INLINE Ray instance_ray(const format::Instance& inst, const PreparedRay& r, float t_max) {
    Ray local;
    local.origin = transform_point(inst.object_from_world, r.origin);
    local.direction = transform_vector(inst.object_from_world, r.direction);
    local.t_max = t_max;
    local.alpha_seed = r.alpha_seed;
    return local;
}

/// Whether the ray may hit instance `inst` before `t_max`: its world box, the cheap test before the
/// transform and the bottom-level traversal.
KILN_HD KILN_INLINE bool instance_box_hit(const format::Instance& inst, const PreparedRay& r, float t_max) {
    float t_entry;
    return intersect_aabb(r, inst.bounds_min, inst.bounds_max, t_max, t_entry);
}

/// Closest hit over the instances of a world-tree leaf (`leaf` has kLeafInstanceBit). `Bottom`
/// runs one traversal of a Blas: `Bottom::closest(scene, blas, ray, instance, closest, hit, stats)`
/// returns whether it found a hit nearer than `closest` (and then shrank it and filled `hit`,
/// Hit::instance included).
template <class Bottom>
KILN_HD KILN_INLINE bool intersect_instances_closest(const SceneView& scene, const PreparedRay& r,
                                                     const format::BvhNode& leaf, float& closest, Hit& hit,
                                                     TraversalStats* stats) {
    const uint32_t count = leaf.count & format::kLeafCountMask;
    bool found = false;
    for (uint32_t i = leaf.first; i < leaf.first + count; ++i) {
        const format::Instance& inst = scene.instances[i];
        if (!instance_box_hit(inst, r, closest)) continue;
        const Ray local = instance_ray(inst, r, closest);
        found |= Bottom::closest(scene, scene.blases[inst.blas], local, i, closest, hit, stats);
    }
    return found;
}

/// Whether any instance of a world-tree leaf is hit before `t_max`; `Bottom::any(scene, blas, ray,
/// instance, stats)` runs one any-hit traversal of a Blas.
template <class Bottom>
KILN_HD KILN_INLINE bool intersect_instances_any(const SceneView& scene, const PreparedRay& r,
                                                 const format::BvhNode& leaf, float t_max, TraversalStats* stats) {
    const uint32_t count = leaf.count & format::kLeafCountMask;
    for (uint32_t i = leaf.first; i < leaf.first + count; ++i) {
        const format::Instance& inst = scene.instances[i];
        if (!instance_box_hit(inst, r, t_max)) continue;
        if (Bottom::any(scene, scene.blases[inst.blas], instance_ray(inst, r, t_max), i, stats)) return true;
    }
    return false;
}

/// The corners of triangle `prim` where instance `instance` places it (kNoInstance: as stored).
KILN_HD KILN_INLINE void placed_triangle(const SceneView& scene, uint32_t instance, uint32_t prim, Vec3& p0, Vec3& p1,
                                         Vec3& p2) {
    const format::TrianglePositions& t = scene.triangle_positions[prim];
    p0 = make_vec3(t.p0);
    p1 = make_vec3(t.p1);
    p2 = make_vec3(t.p2);
    if (instance == kNoInstance) return;
    const float* m = scene.instances[instance].world_from_object;
    p0 = transform_point(m, p0);
    p1 = transform_point(m, p1);
    p2 = transform_point(m, p2);
}

/// The instance a light's triangle is placed by (LightKind::InstanceTriangle), else kNoInstance.
KILN_HD KILN_INLINE uint32_t light_instance(const format::Light& light) {
    return (light.kind & format::kLightKindMask) == static_cast<uint32_t>(format::LightKind::InstanceTriangle)
               ? light.kind >> format::kLightInstanceShift
               : kNoInstance;
}

/// Whether a light is a triangle (world or instanced) rather than an analytic shape.
KILN_HD KILN_INLINE bool light_is_triangle(const format::Light& light) {
    return (light.kind & format::kLightKindMask) != static_cast<uint32_t>(format::LightKind::Analytic);
}

} // namespace kiln
