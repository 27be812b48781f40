/// \file
/// The CPU wide BVH's traversal with the AVX2 child-box test (one instruction per box plane over
/// the eight children) and the watertight triangle test on a leaf's TriangleBlock4s (four triangles
/// at a time, loaded without a transpose). This file alone is compiled with -mavx2 -mfma
/// (runtime/cpu/CMakeLists.txt, x86-64 only) and -ffp-contract=off, so products stay unfused as in
/// the reference tests and the hits are the same bits; it is called only after cpu_has_avx2()
/// (cpu_bvh.cpp).

#include "runtime/cpu/cpu_traverse.h"

#include <immintrin.h>

namespace kiln::cpu {

namespace {

/// Four triangles' corners, one register per coordinate of each corner, relative to the ray origin
/// and permuted to the ray's (kx, ky, kz) axes.
struct Corners4 {
    __m128 a[3], b[3], c[3]; ///< [0]: the kx coordinate, [1]: ky, [2]: kz
};

/// A TriangleBlock4's corners as Corners4: the registers the transposing load gave, one load each.
Corners4 load_corners(const TriangleBlock4& block, const PreparedRay& r) {
    const int axis[3] = {r.kx, r.ky, r.kz};
    Corners4 out;
    for (int k = 0; k < 3; ++k) {
        const __m128 o = _mm_set1_ps(r.origin[axis[k]]);
        out.a[k] = _mm_sub_ps(_mm_load_ps(block.corner[0][axis[k]]), o);
        out.b[k] = _mm_sub_ps(_mm_load_ps(block.corner[1][axis[k]]), o);
        out.c[k] = _mm_sub_ps(_mm_load_ps(block.corner[2][axis[k]]), o);
    }
    return out;
}

/// difference_of_products (runtime/core/intersect.h) per lane: the fused operations round as fmaf.
__m128 difference_of_products4(__m128 a, __m128 b, __m128 c, __m128 d) {
    const __m128 cd = _mm_mul_ps(c, d);
    const __m128 err = _mm_fnmadd_ps(c, d, cd);
    const __m128 dop = _mm_fmsub_ps(a, b, cd);
    return _mm_add_ps(dop, err);
}

__m128 abs4(__m128 x) {
    return _mm_andnot_ps(_mm_set1_ps(-0.0f), x);
}
__m128 max3(__m128 a, __m128 b, __m128 c) {
    return _mm_max_ps(a, _mm_max_ps(b, c));
}

/// intersect_triangle (runtime/core/intersect.h) on four triangles, operation for operation and in
/// the same order, so every lane's t, u and v are the scalar test's bits. Returns the mask of
/// lanes hit with t in (0, t_max). maxps differs from fmaxf only on NaN, which every lane that
/// passes the earlier tests is free of.
uint32_t intersect_triangles4(const PreparedRay& r, const Corners4& p, float t_max, __m128& t_out,
                              __m128& u_out, __m128& v_out) {
    const __m128 sx = _mm_set1_ps(r.sx), sy = _mm_set1_ps(r.sy), sz = _mm_set1_ps(r.sz);
    const __m128 ax = _mm_sub_ps(p.a[0], _mm_mul_ps(sx, p.a[2])),
                 ay = _mm_sub_ps(p.a[1], _mm_mul_ps(sy, p.a[2]));
    const __m128 bx = _mm_sub_ps(p.b[0], _mm_mul_ps(sx, p.b[2])),
                 by = _mm_sub_ps(p.b[1], _mm_mul_ps(sy, p.b[2]));
    const __m128 cx = _mm_sub_ps(p.c[0], _mm_mul_ps(sx, p.c[2])),
                 cy = _mm_sub_ps(p.c[1], _mm_mul_ps(sy, p.c[2]));
    __m128 e0 = _mm_sub_ps(_mm_mul_ps(cx, by), _mm_mul_ps(cy, bx));
    __m128 e1 = _mm_sub_ps(_mm_mul_ps(ax, cy), _mm_mul_ps(ay, cx));
    __m128 e2 = _mm_sub_ps(_mm_mul_ps(bx, ay), _mm_mul_ps(by, ax));
    const __m128 zero = _mm_setzero_ps();
    const __m128 redo = _mm_or_ps(_mm_or_ps(_mm_cmpeq_ps(e0, zero), _mm_cmpeq_ps(e1, zero)),
                                  _mm_cmpeq_ps(e2, zero));
    if (_mm_movemask_ps(redo) != 0) {
        e0 = _mm_blendv_ps(e0, difference_of_products4(cx, by, cy, bx), redo);
        e1 = _mm_blendv_ps(e1, difference_of_products4(ax, cy, ay, cx), redo);
        e2 = _mm_blendv_ps(e2, difference_of_products4(bx, ay, by, ax), redo);
    }
    const __m128 any_negative = _mm_or_ps(_mm_or_ps(_mm_cmplt_ps(e0, zero), _mm_cmplt_ps(e1, zero)),
                                          _mm_cmplt_ps(e2, zero));
    const __m128 any_positive = _mm_or_ps(_mm_or_ps(_mm_cmpgt_ps(e0, zero), _mm_cmpgt_ps(e1, zero)),
                                          _mm_cmpgt_ps(e2, zero));
    const __m128 det = _mm_add_ps(_mm_add_ps(e0, e1), e2);
    __m128 ok = _mm_andnot_ps(_mm_and_ps(any_negative, any_positive), _mm_cmpneq_ps(det, zero));
    if (_mm_movemask_ps(ok) == 0)
        return 0;
    const __m128 az = _mm_mul_ps(sz, p.a[2]), bz = _mm_mul_ps(sz, p.b[2]),
                 cz = _mm_mul_ps(sz, p.c[2]);
    const __m128 t_scaled =
        _mm_add_ps(_mm_add_ps(_mm_mul_ps(e0, az), _mm_mul_ps(e1, bz)), _mm_mul_ps(e2, cz));
    const __m128 inv_det = _mm_div_ps(_mm_set1_ps(1.0f), det);
    const __m128 t_hit = _mm_mul_ps(t_scaled, inv_det);
    ok = _mm_and_ps(ok,
                    _mm_and_ps(_mm_cmpgt_ps(t_hit, zero), _mm_cmplt_ps(t_hit, _mm_set1_ps(t_max))));
    if (_mm_movemask_ps(ok) == 0)
        return 0;
    // The rounding-error bound on t (intersect_triangle's comment).
    const __m128 max_zt = max3(abs4(az), abs4(bz), abs4(cz));
    const __m128 max_xt = max3(abs4(ax), abs4(bx), abs4(cx));
    const __m128 max_yt = max3(abs4(ay), abs4(by), abs4(cy));
    const __m128 delta_z = _mm_mul_ps(_mm_set1_ps(kGamma3), max_zt);
    const __m128 delta_x = _mm_mul_ps(_mm_set1_ps(kGamma5), _mm_add_ps(max_xt, max_zt));
    const __m128 delta_y = _mm_mul_ps(_mm_set1_ps(kGamma5), _mm_add_ps(max_yt, max_zt));
    const __m128 e_sum =
        _mm_add_ps(_mm_add_ps(_mm_mul_ps(_mm_mul_ps(_mm_set1_ps(kGamma2), max_xt), max_yt),
                              _mm_mul_ps(delta_y, max_xt)),
                   _mm_mul_ps(delta_x, max_yt));
    const __m128 delta_e = _mm_mul_ps(_mm_set1_ps(2.0f), e_sum);
    const __m128 max_e = max3(abs4(e0), abs4(e1), abs4(e2));
    const __m128 t_sum =
        _mm_add_ps(_mm_add_ps(_mm_mul_ps(_mm_mul_ps(_mm_set1_ps(kGamma3), max_e), max_zt),
                              _mm_mul_ps(delta_e, max_zt)),
                   _mm_mul_ps(delta_z, max_e));
    const __m128 delta_t = _mm_mul_ps(_mm_mul_ps(_mm_set1_ps(3.0f), t_sum), abs4(inv_det));
    ok = _mm_and_ps(ok, _mm_cmp_ps(t_hit, delta_t, _CMP_NLE_UQ));
    t_out = t_hit;
    u_out = _mm_mul_ps(e1, inv_det);
    v_out = _mm_mul_ps(e2, inv_det);
    return static_cast<uint32_t>(_mm_movemask_ps(ok));
}

/// The lanes of `mask` below n (the others repeat the last triangle).
uint32_t lanes_below(uint32_t mask, uint32_t n) {
    return mask & ((1u << n) - 1u);
}

/// Lanes of a leaf's block that starts `base` triangles into its `count`.
uint32_t block_lanes(uint32_t base, uint32_t count) {
    return count - base < kTriangleBlockLanes ? count - base : kTriangleBlockLanes;
}

/// intersect_leaf_closest for a triangle leaf, one TriangleBlock4 per test from `blocks`; hits are
/// taken in primitive order with the shrinking `closest`, exactly as the scalar loop takes them.
bool triangles_closest(const SceneView& scene, const PreparedRay& r, const TriangleBlock4* blocks,
                       uint32_t count, float& closest, Hit& hit, uint32_t instance) {
    bool found = false;
    for (uint32_t base = 0; base < count; base += kTriangleBlockLanes, ++blocks) {
        alignas(16) float t[4], u[4], v[4];
        __m128 tv, uv, vv;
        uint32_t mask =
            lanes_below(intersect_triangles4(r, load_corners(*blocks, r), closest, tv, uv, vv),
                        block_lanes(base, count));
        if (mask == 0)
            continue;
        _mm_store_ps(t, tv);
        _mm_store_ps(u, uv);
        _mm_store_ps(v, vv);
        for (; mask != 0; mask &= mask - 1) {
            const uint32_t l = static_cast<uint32_t>(__builtin_ctz(mask));
            const uint32_t i = blocks->first + l;
            if (!(t[l] < closest))
                continue;
            if ((scene.flags & kSceneAlphaTested) != 0u &&
                !triangle_covers(scene, i, u[l], v[l], r.alpha_seed, instance))
                continue;
            closest = t[l];
            hit.t = t[l];
            hit.kind = static_cast<uint32_t>(HitKind::Triangle);
            hit.primitive = i;
            hit.u = u[l];
            hit.v = v[l];
            hit.instance = instance;
            found = true;
        }
    }
    return found;
}

/// intersect_leaf_any for a triangle leaf, one TriangleBlock4 per test.
bool triangles_any(const SceneView& scene, const PreparedRay& r, const TriangleBlock4* blocks,
                   uint32_t count, float t_max, uint32_t instance) {
    for (uint32_t base = 0; base < count; base += kTriangleBlockLanes, ++blocks) {
        __m128 tv, uv, vv;
        uint32_t mask =
            lanes_below(intersect_triangles4(r, load_corners(*blocks, r), t_max, tv, uv, vv),
                        block_lanes(base, count));
        if (mask == 0)
            continue;
        if ((scene.flags & kSceneAlphaTested) == 0u)
            return true;
        alignas(16) float u[4], v[4];
        _mm_store_ps(u, uv);
        _mm_store_ps(v, vv);
        for (; mask != 0; mask &= mask - 1) {
            const uint32_t l = static_cast<uint32_t>(__builtin_ctz(mask));
            if (triangle_covers(scene, blocks->first + l, u[l], v[l], r.alpha_seed, instance))
                return true;
        }
    }
    return false;
}

/// intersect_aabb (runtime/core/intersect.h) on eight children at once, operation for operation:
/// maxps / minps return their second operand when either is NaN, as the scalar `a > b ? a : b`
/// keeps the running bound.
struct Avx2Boxes {
    struct RayData {
        __m256 origin[3];
        __m256 inv[3];
        uint32_t near_row[3]; ///< CpuWideNode::box row of the plane the ray enters by, per axis
        uint32_t far_row[3];
    };

    static RayData prepare(const PreparedRay& r) {
        RayData d;
        for (int a = 0; a < 3; ++a) {
            d.origin[a] = _mm256_set1_ps(r.origin[a]);
            d.inv[a] = _mm256_set1_ps(r.inv_direction[a]);
            const bool positive = r.inv_direction[a] >= 0.0f;
            d.near_row[a] = (positive ? kBoxLoX : kBoxHiX) + static_cast<uint32_t>(a);
            d.far_row[a] = (positive ? kBoxHiX : kBoxLoX) + static_cast<uint32_t>(a);
        }
        return d;
    }

    static uint32_t test(const CpuWideNode& node, const RayData& d, float t_max,
                         float* t_near_out) {
        __m256 t_near = _mm256_setzero_ps();
        __m256 t_far = _mm256_set1_ps(t_max);
        for (int a = 0; a < 3; ++a) {
            const __m256 lo = _mm256_load_ps(node.box[d.near_row[a]]);
            const __m256 hi = _mm256_load_ps(node.box[d.far_row[a]]);
            const __m256 slab_near = _mm256_mul_ps(_mm256_sub_ps(lo, d.origin[a]), d.inv[a]);
            const __m256 slab_far = _mm256_mul_ps(_mm256_sub_ps(hi, d.origin[a]), d.inv[a]);
            t_near = _mm256_max_ps(slab_near, t_near);
            t_far = _mm256_min_ps(slab_far, t_far);
        }
        _mm256_store_ps(t_near_out, t_near);
        const __m256 limit = _mm256_mul_ps(t_far, _mm256_set1_ps(kSlabRobustScale));
        return static_cast<uint32_t>(_mm256_movemask_ps(_mm256_cmp_ps(t_near, limit, _CMP_LE_OQ)));
    }

    /// Triangle leaves a TriangleBlock4 at a time; analytic leaves through the reference loop.
    static bool leaf_closest(const SceneView& scene, const PreparedRay& r,
                             const format::BvhNode& leaf, float& closest, Hit& hit,
                             TraversalStats* stats, uint32_t instance) {
        if ((leaf.count & format::kLeafAnalyticBit) != 0u)
            return intersect_leaf_closest(scene, r, leaf, closest, hit, stats, instance);
        const uint32_t count = leaf.count & format::kLeafCountMask;
        if (stats != nullptr)
            stats->primitives_tested += count;
        return triangles_closest(scene, r, &wide_tree(scene).triangle_blocks()[leaf.first], count,
                                 closest, hit, instance);
    }

    static bool leaf_any(const SceneView& scene, const PreparedRay& r, const format::BvhNode& leaf,
                         float t_max, TraversalStats* stats, uint32_t instance) {
        if ((leaf.count & format::kLeafAnalyticBit) != 0u)
            return intersect_leaf_any(scene, r, leaf, t_max, stats, instance);
        const uint32_t count = leaf.count & format::kLeafCountMask;
        if (stats != nullptr)
            stats->primitives_tested += count;
        return triangles_any(scene, r, &wide_tree(scene).triangle_blocks()[leaf.first], count,
                             t_max, instance);
    }
};

using Avx2 = WideTraversal<Avx2Boxes>;

} // namespace

bool cpu_wide_closest_avx2(const SceneView& scene, const Ray& ray, Hit& hit,
                           TraversalStats* stats) {
    return Avx2::world_closest(scene, ray, hit, stats);
}

bool cpu_wide_any_avx2(const SceneView& scene, const Ray& ray, TraversalStats* stats) {
    return Avx2::world_any(scene, ray, stats);
}

} // namespace kiln::cpu
