#pragma once
/// \file
/// Shading data at a hit: position, normals, texture coordinates and material, computed after
/// traversal from the Hit record.

#include "format/kiln_format.h"
#include "format/platform.h"
#include "runtime/core/instance.h"
#include "runtime/core/math.h"
#include "runtime/core/ray.h"
#include "runtime/core/scene_view.h"

#include <cstdint>

namespace kiln {

struct SurfacePoint {
    Vec3 position;
    /// Unit outward normal of the primitive (triangles: the winding p0, p1, p2), never flipped
    /// toward the ray.
    Vec3 geometric_normal;
    /// Unit; interpolated vertex normals for triangles, the geometric normal for analytics.
    Vec3 shading_normal;
    /// Texture coordinates. A sphere's are left 0 in a scene without textures, where nothing reads
    /// them (analytic_surface_point).
    Vec2 uv;
    /// The second uv set (TriangleUvSet1); equals `uv` without that section and for analytic shapes.
    Vec2 uv1;
    uint32_t material = 0;
    /// Vertex colour (glTF COLOR_0, linear RGBA), 1 without a TriangleColors section.
    float color[4] = {1.0f, 1.0f, 1.0f, 1.0f};
    /// Interpolated tangent (not normalised) and bitangent sign; sign 0 = no tangent frame.
    Vec3 tangent;
    float tangent_sign = 0.0f;
    /// 0.5 log2(uv area / world area) of the triangle: the geometry's part of the ray-cone texture
    /// level of detail (docs/textures.md). 0 for analytic shapes, which carry no textures.
    float lod_uv = 0.0f;
    /// lod_uv of the second uv set (equals lod_uv without TriangleUvSet1).
    float lod_uv1 = 0.0f;
    /// The primitive hit (Hit::kind, Hit::primitive and Hit::instance): finds the light of an emissive hit.
    uint32_t hit_kind = 0;
    uint32_t primitive = 0;
    uint32_t instance = kNoInstance;
};

/// Normalises `n`, or returns `fallback` when `n` has no usable direction.
KILN_HD KILN_INLINE Vec3 normalize_or(Vec3 n, Vec3 fallback) {
    const float len2 = length_squared(n);
    if (!(len2 > 0.0f) || !isfinite(len2)) return fallback;
    return n * (1.0f / sqrtf(len2));
}

/// 0.5 log2(uv area / world area) of a triangle with corner uvs a, b, c and `world_area` = |cross|
/// (twice the world area, like the uv cross product): see SurfacePoint::lod_uv.
KILN_HD KILN_INLINE float triangle_lod_uv(const float* a, const float* b, const float* c, float world_area) {
    const float uv_area = fabsf((b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]));
    // A triangle without a uv extent samples one texel everywhere: the finest level.
    return uv_area > 0.0f && world_area > 0.0f ? 0.5f * log2f(uv_area / world_area) : -64.0f;
}

/// Shading data of a triangle hit in the triangle's stored space (object space for an instanced one).
KILN_HD KILN_INLINE SurfacePoint stored_triangle_surface_point(const SceneView& scene, const Hit& hit) {
    const format::TrianglePositions& tri = scene.triangle_positions[hit.primitive];
    const Vec3 p0 = make_vec3(tri.p0), p1 = make_vec3(tri.p1), p2 = make_vec3(tri.p2);
    const float b0 = 1.0f - hit.u - hit.v;
    SurfacePoint sp;
    sp.position = p0 * b0 + p1 * hit.u + p2 * hit.v;
    // Degenerate triangles are dropped at compile time; the fallback only keeps the result finite.
    sp.geometric_normal = normalize_or(cross(p1 - p0, p2 - p0), Vec3{0.0f, 0.0f, 1.0f});
    sp.shading_normal = sp.geometric_normal;
    sp.uv = {hit.u, hit.v};
    sp.uv1 = sp.uv;
    if (scene.triangle_attributes != nullptr) {
        const format::TriangleAttributes& at = scene.triangle_attributes[hit.primitive];
        const Vec3 n = make_vec3(at.n0) * b0 + make_vec3(at.n1) * hit.u + make_vec3(at.n2) * hit.v;
        sp.shading_normal = normalize_or(n, sp.geometric_normal);
        sp.uv = {at.uv0[0] * b0 + at.uv1[0] * hit.u + at.uv2[0] * hit.v,
                 at.uv0[1] * b0 + at.uv1[1] * hit.u + at.uv2[1] * hit.v};
        sp.material = at.material;
        sp.uv1 = sp.uv;
        const float world_area = scene.textures.count > 0u ? length(cross(p1 - p0, p2 - p0)) : 0.0f;
        if (scene.textures.count > 0u) sp.lod_uv = triangle_lod_uv(at.uv0, at.uv1, at.uv2, world_area);
        sp.lod_uv1 = sp.lod_uv;
        if (scene.triangle_uv1 != nullptr) {
            const format::TriangleUvSet1& t1 = scene.triangle_uv1[hit.primitive];
            sp.uv1 = {t1.uv0[0] * b0 + t1.uv1[0] * hit.u + t1.uv2[0] * hit.v,
                      t1.uv0[1] * b0 + t1.uv1[1] * hit.u + t1.uv2[1] * hit.v};
            if (scene.textures.count > 0u) sp.lod_uv1 = triangle_lod_uv(t1.uv0, t1.uv1, t1.uv2, world_area);
        }
    }
    if (scene.triangle_colors != nullptr) {
        const format::TriangleColors& c = scene.triangle_colors[hit.primitive];
        for (int k = 0; k < 4; ++k) sp.color[k] = c.c0[k] * b0 + c.c1[k] * hit.u + c.c2[k] * hit.v;
    }
    if (scene.triangle_tangents != nullptr) {
        const format::TriangleTangents& t = scene.triangle_tangents[hit.primitive];
        // A vertex without a frame has w = 0; the triangle's sign is that of its first framed vertex.
        sp.tangent_sign = t.t0[3] != 0.0f ? t.t0[3] : (t.t1[3] != 0.0f ? t.t1[3] : t.t2[3]);
        sp.tangent = Vec3{t.t0[0], t.t0[1], t.t0[2]} * b0 + Vec3{t.t1[0], t.t1[1], t.t1[2]} * hit.u +
                     Vec3{t.t2[0], t.t2[1], t.t2[2]} * hit.v;
    }
    return sp;
}

/// `sum b_i normalize(M x_i)` over a triangle's three corner vectors `x` (barycentrics b0, u, v),
/// with M the linear part of `m`, or its inverse transpose when `m` is the inverse and `normals`:
/// what the flattened file holds at the hit, its per-corner vectors unit length in world space.
KILN_HD KILN_INLINE Vec3 placed_corner_blend(const float* x0, const float* x1, const float* x2, float b0, float u,
                                             float v, const float* m, bool normals) {
    const float* x[3] = {x0, x1, x2};
    const float w[3] = {b0, u, v};
    Vec3 sum{};
    for (int k = 0; k < 3; ++k) {
        const Vec3 y = normals ? transform_normal(m, make_vec3(x[k])) : transform_vector(m, make_vec3(x[k]));
        sum = sum + normalize_or(y, Vec3{}) * w[k];
    }
    return sum;
}

/// Takes the shading data of a triangle hit in an instance from object to world space: positions
/// by world_from_object; the geometric normal and each corner's normal by its inverse transpose
/// (so a mirrored placement keeps them outward) and each corner's tangent by it, renormalised per
/// corner before interpolation exactly as the compiler stores a flattened mesh (an instance and
/// the same mesh flattened shade alike, whatever the scale); the bitangent sign flipped under a
/// mirror; the texture level of detail corrected by the change of the triangle's area.
KILN_HD KILN_INLINE void place_surface_point(const SceneView& scene, const Hit& hit, SurfacePoint& sp) {
    const format::Instance& inst = scene.instances[hit.instance];
    const float* m = inst.world_from_object;
    const float* inv = inst.object_from_world;
    const float b0 = 1.0f - hit.u - hit.v;
    sp.position = transform_point(m, sp.position);
    sp.geometric_normal = normalize_or(transform_normal(inv, sp.geometric_normal), sp.geometric_normal);
    sp.shading_normal = sp.geometric_normal;
    if (scene.triangle_attributes != nullptr) {
        const format::TriangleAttributes& at = scene.triangle_attributes[hit.primitive];
        const Vec3 n = placed_corner_blend(at.n0, at.n1, at.n2, b0, hit.u, hit.v, inv, true);
        sp.shading_normal = normalize_or(n, sp.geometric_normal);
        sp.material = placed_material(scene, hit.instance, at.material);
    }
    if (scene.triangle_tangents != nullptr) {
        const format::TriangleTangents& t = scene.triangle_tangents[hit.primitive];
        sp.tangent = placed_corner_blend(t.t0, t.t1, t.t2, b0, hit.u, hit.v, m, false);
        if ((inst.flags & format::kInstanceMirrored) != 0u) sp.tangent_sign = -sp.tangent_sign;
    }
    if (scene.textures.count > 0u) {
        const format::TrianglePositions& t = scene.triangle_positions[hit.primitive];
        const Vec3 e1 = make_vec3(t.p1) - make_vec3(t.p0), e2 = make_vec3(t.p2) - make_vec3(t.p0);
        const float object_area = length(cross(e1, e2));
        const float world_area = length(cross(transform_vector(m, e1), transform_vector(m, e2)));
        if (object_area > 0.0f && world_area > 0.0f) {
            const float shift = 0.5f * log2f(world_area / object_area);
            sp.lod_uv -= shift;
            sp.lod_uv1 -= shift;
        }
    }
}

/// Shading data of a triangle hit, in world space.
KILN_HD KILN_INLINE SurfacePoint triangle_surface_point(const SceneView& scene, const Hit& hit) {
    SurfacePoint sp = stored_triangle_surface_point(scene, hit);
    if (hit.instance != kNoInstance) place_surface_point(scene, hit, sp);
    return sp;
}

/// Spheres: the object-space radial direction; uv = (phi / 2pi, theta / pi) with the polar axis
/// +y (the scenes are y-up), theta measured from +y and phi = atan2(z, x) in [0, 2pi). Only
/// texture lookups read uv (shading.h slot_uv), so a scene without textures skips the atan2f and
/// acosf: about a tenth of the CPU time of a scene of spheres.
/// Boxes: the normal of the face the object-space point lies on (largest |coordinate|); uv are the
/// other two object coordinates in axis order, shifted into [0, 1].
KILN_HD KILN_INLINE SurfacePoint analytic_surface_point(const SceneView& scene, const Ray& ray,
                                                        const Hit& hit) {
    const format::AnalyticPrimitive& prim = scene.analytics[hit.primitive];
    SurfacePoint sp;
    sp.position = ray.origin + ray.direction * hit.t;
    sp.material = prim.material;
    const Vec3 p = transform_point(prim.object_from_world, sp.position);
    Vec3 n_object;
    if (static_cast<format::AnalyticType>(prim.type) == format::AnalyticType::Sphere) {
        n_object = normalize_or(p, Vec3{0.0f, 1.0f, 0.0f});
        if (scene.textures.count > 0u) {
            float phi = atan2f(n_object.z, n_object.x);
            if (phi < 0.0f) phi += kTwoPi;
            const float theta = acosf(clampf(n_object.y, -1.0f, 1.0f));
            sp.uv = {clampf(phi * (1.0f / kTwoPi), 0.0f, 1.0f), theta * kInvPi};
        }
    } else {
        const Vec3 a = vabs(p);
        const int axis = max_dimension(a);
        n_object = Vec3{};
        n_object[axis] = p[axis] < 0.0f ? -1.0f : 1.0f;
        const int ua = axis == 0 ? 1 : 0;
        const int va = axis == 2 ? 1 : 2;
        sp.uv = {clampf(p[ua] + 0.5f, 0.0f, 1.0f), clampf(p[va] + 0.5f, 0.0f, 1.0f)};
    }
    sp.geometric_normal = normalize_or(transform_normal(prim.object_from_world, n_object), n_object);
    sp.shading_normal = sp.geometric_normal;
    sp.uv1 = sp.uv;
    return sp;
}

/// The material of a hit without the rest of its shading data (wavefront material sorting).
KILN_HD KILN_INLINE uint32_t hit_material(const SceneView& scene, const Hit& hit) {
    return hit.kind == static_cast<uint32_t>(HitKind::Triangle)
               ? placed_material(scene, hit.instance, scene.triangle_attributes[hit.primitive].material)
               : scene.analytics[hit.primitive].material;
}

/// Shading data for a valid hit of `ray` (the same ray traversal was given).
KILN_HD KILN_INLINE SurfacePoint surface_point(const SceneView& scene, const Ray& ray, const Hit& hit) {
    SurfacePoint sp = hit.kind == static_cast<uint32_t>(HitKind::Analytic) ? analytic_surface_point(scene, ray, hit)
                                                                            : triangle_surface_point(scene, hit);
    sp.hit_kind = hit.kind;
    sp.primitive = hit.primitive;
    sp.instance = hit.instance;
    return sp;
}

} // namespace kiln
