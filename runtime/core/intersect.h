#pragma once
/// \file
/// Ray/primitive and ray/box tests shared by BVH traversal, brute-force reference loops and both
/// backends. Every test reports hits with t in (0, t_max) only; t is in the ray's own parameter
/// (world units times |direction|), also for analytic shapes, which are intersected in object space.

#include "format/kiln_format.h"
#include "format/platform.h"
#include "runtime/core/math.h"
#include "runtime/core/ray.h"

#include <cstdint>

namespace kiln {

/// Scale for the far slab distance that makes the ray/box test conservative under float rounding
/// (1 + 2 * gamma(3), gamma(n) = n u / (1 - n u), u = 2^-24): Ize, "Robust BVH Ray Traversal",
/// JCGT 2013.
inline constexpr float kSlabRobustScale = 1.0f + 2.0f * (3.0f * 0x1p-24f / (1.0f - 3.0f * 0x1p-24f));

/// gamma(n) = n u / (1 - n u), u = 2^-24: the bound on the relative error of n float operations.
inline constexpr float kGamma2 = 2.0f * 0x1p-24f / (1.0f - 2.0f * 0x1p-24f);
inline constexpr float kGamma3 = 3.0f * 0x1p-24f / (1.0f - 3.0f * 0x1p-24f);
inline constexpr float kGamma5 = 5.0f * 0x1p-24f / (1.0f - 5.0f * 0x1p-24f);

/// A ray with everything the tests precompute once: the inverse direction for slab tests and the
/// shear constants of the watertight triangle test.
struct PreparedRay {
    Vec3 origin;
    Vec3 direction;
    Vec3 inv_direction; ///< 1 / direction per axis, +-inf for zero components
    int kx = 0, ky = 1, kz = 2; ///< kz: dominant axis of the direction; kx, ky keep the winding
    float sx = 0.0f, sy = 0.0f, sz = 1.0f; ///< shear so that the ray becomes the +z axis
    uint32_t alpha_seed = 0; ///< Ray::alpha_seed
};

/// The ray with its inverse direction only, the shear left at its defaults: what the slab and
/// analytic tests read. For a scene without triangles, where no triangle test reads the shear: two
/// divisions and the axis choice fewer per ray.
KILN_HD KILN_INLINE PreparedRay prepare_ray_slabs(const Ray& ray) {
    PreparedRay r;
    r.origin = ray.origin;
    r.direction = ray.direction;
    r.alpha_seed = ray.alpha_seed;
    r.inv_direction = {1.0f / ray.direction.x, 1.0f / ray.direction.y, 1.0f / ray.direction.z};
    return r;
}

KILN_HD KILN_INLINE PreparedRay prepare_ray(const Ray& ray) {
    PreparedRay r = prepare_ray_slabs(ray);
    r.kz = max_dimension(vabs(ray.direction));
    r.kx = r.kz == 2 ? 0 : r.kz + 1;
    r.ky = r.kx == 2 ? 0 : r.kx + 1;
    if (ray.direction[r.kz] < 0.0f) {
        const int k = r.kx;
        r.kx = r.ky;
        r.ky = k;
    }
    r.sx = ray.direction[r.kx] / ray.direction[r.kz];
    r.sy = ray.direction[r.ky] / ray.direction[r.kz];
    r.sz = r.inv_direction[r.kz]; // 1 / direction[kz], already divided
    return r;
}

/// prepare_ray, or prepare_ray_slabs where the scene has no triangles (`triangles` false).
KILN_HD KILN_INLINE PreparedRay prepare_ray(const Ray& ray, bool triangles) {
    return triangles ? prepare_ray(ray) : prepare_ray_slabs(ray);
}

/// A product the compiler may not fuse into an FMA: the triangle edge functions must be exact
/// negations of each other for the two triangles sharing an edge. Host builds use ISO C++
/// (-ffp-contract=off); nvcc contracts by default, hence the intrinsic.
KILN_HD KILN_INLINE float mul_no_fma(float a, float b) {
#if defined(__CUDA_ARCH__)
    return __fmul_rn(a, b);
#else
    return a * b;
#endif
}

/// a * b - c * d to within 1.5 ulp, exactly 0 when the exact value is 0 (Kahan's algorithm with
/// FMA), so its sign is the sign of the exact value.
KILN_HD KILN_INLINE float difference_of_products(float a, float b, float c, float d) {
    const float cd = c * d;
    const float err = fmaf(-c, d, cd);
    const float dop = fmaf(a, b, -cd);
    return dop + err;
}

/// Robust ray/AABB slab test (Ize 2013). A zero direction component gives +-inf slab distances;
/// the NaN of 0 * inf (origin exactly on a slab plane) is ignored, which treats the origin as
/// inside that slab. On a hit, `t_entry` is the entry distance clamped to >= 0.
KILN_HD KILN_INLINE bool intersect_aabb(const PreparedRay& r, const float* lo, const float* hi, float t_max,
                                        float& t_entry) {
    float t_near = 0.0f;
    float t_far = t_max;
    for (int k = 0; k < 3; ++k) {
        const float inv = r.inv_direction[k];
        const float o = r.origin[k];
        const float t0 = (lo[k] - o) * inv;
        const float t1 = (hi[k] - o) * inv;
        const float slab_near = inv >= 0.0f ? t0 : t1;
        const float slab_far = inv >= 0.0f ? t1 : t0;
        // Comparisons are false for NaN, so a NaN slab bound keeps the running bound.
        t_near = slab_near > t_near ? slab_near : t_near;
        t_far = slab_far < t_far ? slab_far : t_far;
    }
    t_entry = t_near;
    return t_near <= t_far * kSlabRobustScale;
}

/// Watertight ray/triangle test: Woop, Benthin and Wald, "Watertight Ray/Triangle Intersection",
/// JCGT 2013. Edges and vertices shared by two triangles are never missed by both. Where an edge
/// function rounds to 0 it is recomputed with an error-free difference of products instead of the
/// paper's double-precision fallback. `u`, `v`: barycentric weights of p1 and p2.
KILN_HD KILN_INLINE bool intersect_triangle(const PreparedRay& r, const format::TrianglePositions& tri,
                                            float t_max, float& t, float& u, float& v) {
    const Vec3 a = make_vec3(tri.p0) - r.origin;
    const Vec3 b = make_vec3(tri.p1) - r.origin;
    const Vec3 c = make_vec3(tri.p2) - r.origin;
    const float ax = a[r.kx] - r.sx * a[r.kz], ay = a[r.ky] - r.sy * a[r.kz];
    const float bx = b[r.kx] - r.sx * b[r.kz], by = b[r.ky] - r.sy * b[r.kz];
    const float cx = c[r.kx] - r.sx * c[r.kz], cy = c[r.ky] - r.sy * c[r.kz];
    float e0 = mul_no_fma(cx, by) - mul_no_fma(cy, bx);
    float e1 = mul_no_fma(ax, cy) - mul_no_fma(ay, cx);
    float e2 = mul_no_fma(bx, ay) - mul_no_fma(by, ax);
    if (e0 == 0.0f || e1 == 0.0f || e2 == 0.0f) {
        e0 = difference_of_products(cx, by, cy, bx);
        e1 = difference_of_products(ax, cy, ay, cx);
        e2 = difference_of_products(bx, ay, by, ax);
    }
    if ((e0 < 0.0f || e1 < 0.0f || e2 < 0.0f) && (e0 > 0.0f || e1 > 0.0f || e2 > 0.0f)) return false;
    const float det = e0 + e1 + e2;
    if (det == 0.0f) return false;
    const float az = r.sz * a[r.kz], bz = r.sz * b[r.kz], cz = r.sz * c[r.kz];
    const float t_scaled = e0 * az + e1 * bz + e2 * cz;
    const float inv_det = 1.0f / det;
    const float t_hit = t_scaled * inv_det;
    if (!(t_hit > 0.0f && t_hit < t_max)) return false;
    // Reject hits whose t is not conservatively above 0: its rounding-error bound (pbrt-v4, Pharr,
    // Jakob and Humphreys, "Physically Based Rendering", 4th ed., 6.8.7) exceeds it. Such hits are
    // the ray's own starting surface; rejecting them also keeps every accepted t within its error
    // bound of the true distance, which the box culling of traversal relies on.
    const float max_zt = maxf(fabsf(az), maxf(fabsf(bz), fabsf(cz)));
    const float max_xt = maxf(fabsf(ax), maxf(fabsf(bx), fabsf(cx)));
    const float max_yt = maxf(fabsf(ay), maxf(fabsf(by), fabsf(cy)));
    const float delta_z = kGamma3 * max_zt;
    const float delta_x = kGamma5 * (max_xt + max_zt);
    const float delta_y = kGamma5 * (max_yt + max_zt);
    const float delta_e = 2.0f * (kGamma2 * max_xt * max_yt + delta_y * max_xt + delta_x * max_yt);
    const float max_e = maxf(fabsf(e0), maxf(fabsf(e1), fabsf(e2)));
    const float delta_t = 3.0f * (kGamma3 * max_e * max_zt + delta_e * max_zt + delta_z * max_e) * fabsf(inv_det);
    if (t_hit <= delta_t) return false;
    t = t_hit;
    u = e1 * inv_det;
    v = e2 * inv_det;
    return true;
}

/// Picks the nearer root in (0, t_max), else the farther one (rays starting inside a shape).
KILN_HD KILN_INLINE bool pick_root(float t0, float t1, float t_max, float& t) {
    const float t_near = t0 < t1 ? t0 : t1;
    const float t_far = t0 < t1 ? t1 : t0;
    if (t_near > 0.0f && t_near < t_max) {
        t = t_near;
        return true;
    }
    if (t_far > 0.0f && t_far < t_max) {
        t = t_far;
        return true;
    }
    return false;
}

/// Ray against the object-space sphere of radius 0.5 at the origin (`o`, `d` already in object
/// space). The discriminant is formed from the closest point to the centre (Haines et al.,
/// "Precision Improvements for Ray/Sphere Intersection", Ray Tracing Gems, 2019) and the roots
/// with the numerically stable pair q / a, c / q.
KILN_HD KILN_INLINE bool intersect_unit_sphere(Vec3 o, Vec3 d, float t_max, float& t) {
    constexpr float kRadius2 = 0.25f;
    const float a = dot(d, d);
    if (!(a > 0.0f)) return false;
    const float b = -dot(o, d); // a * (parameter of the closest point)
    const Vec3 closest = o + d * (b / a);
    const float disc = kRadius2 - dot(closest, closest);
    if (disc < 0.0f) return false;
    const float q = b + copysignf(sqrtf(a * disc), b);
    if (q == 0.0f) return false; // grazing the sphere at the ray origin
    const float c = dot(o, o) - kRadius2;
    return pick_root(c / q, q / a, t_max, t);
}

/// Ray against the object-space cube [-0.5, 0.5]^3; rays starting inside report the exit.
KILN_HD KILN_INLINE bool intersect_unit_box(Vec3 o, Vec3 d, float t_max, float& t) {
    float t_near = -kInfinity;
    float t_far = kInfinity;
    for (int k = 0; k < 3; ++k) {
        const float inv = 1.0f / d[k];
        const float t0 = (-0.5f - o[k]) * inv;
        const float t1 = (0.5f - o[k]) * inv;
        const float slab_near = inv >= 0.0f ? t0 : t1;
        const float slab_far = inv >= 0.0f ? t1 : t0;
        t_near = slab_near > t_near ? slab_near : t_near;
        t_far = slab_far < t_far ? slab_far : t_far;
    }
    if (!(t_near <= t_far)) return false;
    if (t_near > 0.0f && t_near < t_max) {
        t = t_near;
        return true;
    }
    if (t_far > 0.0f && t_far < t_max) {
        t = t_far;
        return true;
    }
    return false;
}

/// The object-space test of intersect_analytic (below), without the box's world-bounds test: for
/// a caller that knows intersect_aabb(r, prim.bounds_min, prim.bounds_max, t_max) passes, the same
/// result in fewer operations. The CPU wide BVH gives each primitive of a small analytic leaf a
/// slot of its own whose box is these bounds, so its eight-lane slab test (the same operations)
/// has passed them before the primitive is reached (runtime/cpu/cpu_bvh.h).
KILN_HD KILN_INLINE bool intersect_analytic_in_bounds(const PreparedRay& r,
                                                      const format::AnalyticPrimitive& prim,
                                                      float t_max, float& t) {
    const Vec3 o = transform_point(prim.object_from_world, r.origin);
    const Vec3 d = transform_vector(prim.object_from_world, r.direction);
    if (prim.type == static_cast<uint32_t>(format::AnalyticType::Box))
        return intersect_unit_box(o, d, t_max, t);
    if (prim.type == static_cast<uint32_t>(format::AnalyticType::Sphere))
        return intersect_unit_sphere(o, d, t_max, t);
    return false;
}

/// Ray against a sphere or box: the ray is moved into object space by object_from_world; the
/// direction is transformed too (not renormalised), so t is the world ray's parameter.
/// A box is first tested against its world-space bounds, a slab test on the prepared ray without
/// the transform and the three divisions of the object-space test: for an axis-aligned box (the
/// walls of a Cornell box) the bounds are the box itself, so every miss is caught that cheaply.
/// These are the bounds the BVH is built from and this is the test a binary-BVH leaf holding only
/// this box gets: it culls no hit the traversal would keep there. Spheres go straight to their own
/// test, which rejects about as cheaply (with the slab test, mats took 2.7 % more instructions).
KILN_HD KILN_INLINE bool intersect_analytic(const PreparedRay& r,
                                            const format::AnalyticPrimitive& prim, float t_max,
                                            float& t) {
    float t_entry;
    if (prim.type == static_cast<uint32_t>(format::AnalyticType::Box) &&
        !intersect_aabb(r, prim.bounds_min, prim.bounds_max, t_max, t_entry))
        return false;
    return intersect_analytic_in_bounds(r, prim, t_max, t);
}

} // namespace kiln
