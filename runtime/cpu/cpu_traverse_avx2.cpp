/// \file
/// The CPU wide BVH's traversal with the AVX2 child-box test (one instruction per box plane over
/// the eight children) and the watertight triangle test on a leaf's TriangleBlock4s (two blocks,
/// eight triangles, per test, loaded without a transpose). This file alone is compiled with -mavx2
/// -mfma (runtime/cpu/CMakeLists.txt, x86-64 only) and -ffp-contract=off, so products stay unfused
/// as in the reference tests and the hits are the same bits; it is called only after cpu_has_avx2()
/// (cpu_bvh.cpp).

#include "runtime/cpu/cpu_traverse.h"

#include <immintrin.h>

namespace kiln::cpu {

namespace {

/// Lanes of one triangle test: two TriangleBlock4s, one in each 128-bit half of a register.
constexpr uint32_t kTriangleLanes = 2 * kTriangleBlockLanes;

/// Eight triangles' corners, one register per coordinate of each corner, relative to the ray
/// origin and permuted to the ray's (kx, ky, kz) axes.
struct Corners8 {
    __m256 a[3], b[3], c[3]; ///< [0]: the kx coordinate, [1]: ky, [2]: kz
};

/// Four floats of `lo` and four of `hi` as one register (one load and one insert).
__m256 load_halves(const float* lo, const float* hi) {
    return _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_load_ps(lo)), _mm_load_ps(hi), 1);
}

/// Blocks `lo` and `hi` (the same block when a leaf has only one left) as Corners8: lanes 0-3 are
/// `lo`'s, 4-7 `hi`'s. One 8-lane test costs what a 4-lane one does on AVX2, so a leaf of up to
/// eight triangles (kMergedLeafMax) takes one test instead of two.
Corners8 load_corners(const TriangleBlock4& lo, const TriangleBlock4& hi, const PreparedRay& r) {
    const int axis[3] = {r.kx, r.ky, r.kz};
    Corners8 out;
    for (int k = 0; k < 3; ++k) {
        const __m256 o = _mm256_set1_ps(r.origin[axis[k]]);
        out.a[k] = _mm256_sub_ps(load_halves(lo.corner[0][axis[k]], hi.corner[0][axis[k]]), o);
        out.b[k] = _mm256_sub_ps(load_halves(lo.corner[1][axis[k]], hi.corner[1][axis[k]]), o);
        out.c[k] = _mm256_sub_ps(load_halves(lo.corner[2][axis[k]], hi.corner[2][axis[k]]), o);
    }
    return out;
}

/// difference_of_products (runtime/core/intersect.h) per lane: the fused operations round as fmaf.
__m256 difference_of_products8(__m256 a, __m256 b, __m256 c, __m256 d) {
    const __m256 cd = _mm256_mul_ps(c, d);
    const __m256 err = _mm256_fnmadd_ps(c, d, cd);
    const __m256 dop = _mm256_fmsub_ps(a, b, cd);
    return _mm256_add_ps(dop, err);
}

__m256 abs8(__m256 x) {
    return _mm256_andnot_ps(_mm256_set1_ps(-0.0f), x);
}
__m256 max3(__m256 a, __m256 b, __m256 c) {
    return _mm256_max_ps(a, _mm256_max_ps(b, c));
}
/// The SSE comparisons the 4-lane test used (cmpeq/lt/gt/neq), spelled as AVX predicates.
__m256 eq8(__m256 a, __m256 b) {
    return _mm256_cmp_ps(a, b, _CMP_EQ_OQ);
}
__m256 lt8(__m256 a, __m256 b) {
    return _mm256_cmp_ps(a, b, _CMP_LT_OS);
}
__m256 gt8(__m256 a, __m256 b) {
    return _mm256_cmp_ps(a, b, _CMP_GT_OS);
}

/// intersect_triangle (runtime/core/intersect.h) on eight triangles, operation for operation and
/// in the same order, so every lane's t, u and v are the scalar test's bits. Returns the mask of
/// lanes hit with t in (0, t_max). maxps differs from fmaxf only on NaN, which every lane that
/// passes the earlier tests is free of.
uint32_t intersect_triangles8(const PreparedRay& r, const Corners8& p, float t_max, __m256& t_out,
                              __m256& u_out, __m256& v_out) {
    const __m256 sx = _mm256_set1_ps(r.sx), sy = _mm256_set1_ps(r.sy), sz = _mm256_set1_ps(r.sz);
    const __m256 ax = _mm256_sub_ps(p.a[0], _mm256_mul_ps(sx, p.a[2])),
                 ay = _mm256_sub_ps(p.a[1], _mm256_mul_ps(sy, p.a[2]));
    const __m256 bx = _mm256_sub_ps(p.b[0], _mm256_mul_ps(sx, p.b[2])),
                 by = _mm256_sub_ps(p.b[1], _mm256_mul_ps(sy, p.b[2]));
    const __m256 cx = _mm256_sub_ps(p.c[0], _mm256_mul_ps(sx, p.c[2])),
                 cy = _mm256_sub_ps(p.c[1], _mm256_mul_ps(sy, p.c[2]));
    __m256 e0 = _mm256_sub_ps(_mm256_mul_ps(cx, by), _mm256_mul_ps(cy, bx));
    __m256 e1 = _mm256_sub_ps(_mm256_mul_ps(ax, cy), _mm256_mul_ps(ay, cx));
    __m256 e2 = _mm256_sub_ps(_mm256_mul_ps(bx, ay), _mm256_mul_ps(by, ax));
    const __m256 zero = _mm256_setzero_ps();
    const __m256 redo = _mm256_or_ps(_mm256_or_ps(eq8(e0, zero), eq8(e1, zero)), eq8(e2, zero));
    if (_mm256_movemask_ps(redo) != 0) {
        e0 = _mm256_blendv_ps(e0, difference_of_products8(cx, by, cy, bx), redo);
        e1 = _mm256_blendv_ps(e1, difference_of_products8(ax, cy, ay, cx), redo);
        e2 = _mm256_blendv_ps(e2, difference_of_products8(bx, ay, by, ax), redo);
    }
    const __m256 any_negative =
        _mm256_or_ps(_mm256_or_ps(lt8(e0, zero), lt8(e1, zero)), lt8(e2, zero));
    const __m256 any_positive =
        _mm256_or_ps(_mm256_or_ps(gt8(e0, zero), gt8(e1, zero)), gt8(e2, zero));
    const __m256 det = _mm256_add_ps(_mm256_add_ps(e0, e1), e2);
    __m256 ok = _mm256_andnot_ps(_mm256_and_ps(any_negative, any_positive),
                                 _mm256_cmp_ps(det, zero, _CMP_NEQ_UQ));
    if (_mm256_movemask_ps(ok) == 0)
        return 0;
    const __m256 az = _mm256_mul_ps(sz, p.a[2]), bz = _mm256_mul_ps(sz, p.b[2]),
                 cz = _mm256_mul_ps(sz, p.c[2]);
    const __m256 t_scaled = _mm256_add_ps(
        _mm256_add_ps(_mm256_mul_ps(e0, az), _mm256_mul_ps(e1, bz)), _mm256_mul_ps(e2, cz));
    const __m256 inv_det = _mm256_div_ps(_mm256_set1_ps(1.0f), det);
    const __m256 t_hit = _mm256_mul_ps(t_scaled, inv_det);
    ok = _mm256_and_ps(ok, _mm256_and_ps(gt8(t_hit, zero), lt8(t_hit, _mm256_set1_ps(t_max))));
    if (_mm256_movemask_ps(ok) == 0)
        return 0;
    // The rounding-error bound on t (intersect_triangle's comment).
    const __m256 max_zt = max3(abs8(az), abs8(bz), abs8(cz));
    const __m256 max_xt = max3(abs8(ax), abs8(bx), abs8(cx));
    const __m256 max_yt = max3(abs8(ay), abs8(by), abs8(cy));
    const __m256 delta_z = _mm256_mul_ps(_mm256_set1_ps(kGamma3), max_zt);
    const __m256 delta_x = _mm256_mul_ps(_mm256_set1_ps(kGamma5), _mm256_add_ps(max_xt, max_zt));
    const __m256 delta_y = _mm256_mul_ps(_mm256_set1_ps(kGamma5), _mm256_add_ps(max_yt, max_zt));
    const __m256 e_sum = _mm256_add_ps(
        _mm256_add_ps(_mm256_mul_ps(_mm256_mul_ps(_mm256_set1_ps(kGamma2), max_xt), max_yt),
                      _mm256_mul_ps(delta_y, max_xt)),
        _mm256_mul_ps(delta_x, max_yt));
    const __m256 delta_e = _mm256_mul_ps(_mm256_set1_ps(2.0f), e_sum);
    const __m256 max_e = max3(abs8(e0), abs8(e1), abs8(e2));
    const __m256 t_sum = _mm256_add_ps(
        _mm256_add_ps(_mm256_mul_ps(_mm256_mul_ps(_mm256_set1_ps(kGamma3), max_e), max_zt),
                      _mm256_mul_ps(delta_e, max_zt)),
        _mm256_mul_ps(delta_z, max_e));
    const __m256 delta_t = _mm256_mul_ps(_mm256_mul_ps(_mm256_set1_ps(3.0f), t_sum), abs8(inv_det));
    ok = _mm256_and_ps(ok, _mm256_cmp_ps(t_hit, delta_t, _CMP_NLE_UQ));
    t_out = t_hit;
    u_out = _mm256_mul_ps(e1, inv_det);
    v_out = _mm256_mul_ps(e2, inv_det);
    return static_cast<uint32_t>(_mm256_movemask_ps(ok));
}

/// The lanes of `mask` below n (the others repeat a leaf's last triangle or its last block).
uint32_t lanes_below(uint32_t mask, uint32_t n) {
    return n >= 32 ? mask : mask & ((1u << n) - 1u);
}

/// One test of the (up to) eight triangles of a leaf that start `base` triangles into its
/// `count`, from its block `blocks`: the mask of lanes hit before t_max, lane l being the leaf's
/// triangle base + l. A last lone block is loaded into both halves (its upper lanes are masked).
uint32_t test_triangles(const PreparedRay& r, const TriangleBlock4* blocks, uint32_t base,
                        uint32_t count, float t_max, __m256& t, __m256& u, __m256& v) {
    const TriangleBlock4& lo = blocks[0];
    const TriangleBlock4& hi = count - base > kTriangleBlockLanes ? blocks[1] : blocks[0];
    return lanes_below(intersect_triangles8(r, load_corners(lo, hi, r), t_max, t, u, v),
                       count - base);
}

/// intersect_leaf_closest for a triangle leaf, eight triangles (two TriangleBlock4s) per test
/// from `blocks`; hits are taken in primitive order with the shrinking `closest`, exactly as the
/// scalar loop takes them (a lane tested against an older, larger closest t is dropped here when
/// it is no longer below the current one, as the scalar loop would have dropped it).
bool triangles_closest(const SceneView& scene, const PreparedRay& r, const TriangleBlock4* blocks,
                       uint32_t count, float& closest, Hit& hit, uint32_t instance) {
    bool found = false;
    for (uint32_t base = 0; base < count; base += kTriangleLanes, blocks += 2) {
        alignas(32) float t[kTriangleLanes], u[kTriangleLanes], v[kTriangleLanes];
        __m256 tv, uv, vv;
        uint32_t mask = test_triangles(r, blocks, base, count, closest, tv, uv, vv);
        if (mask == 0)
            continue;
        _mm256_store_ps(t, tv);
        _mm256_store_ps(u, uv);
        _mm256_store_ps(v, vv);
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

/// intersect_leaf_any for a triangle leaf, eight triangles per test.
bool triangles_any(const SceneView& scene, const PreparedRay& r, const TriangleBlock4* blocks,
                   uint32_t count, float t_max, uint32_t instance) {
    for (uint32_t base = 0; base < count; base += kTriangleLanes, blocks += 2) {
        __m256 tv, uv, vv;
        uint32_t mask = test_triangles(r, blocks, base, count, t_max, tv, uv, vv);
        if (mask == 0)
            continue;
        if ((scene.flags & kSceneAlphaTested) == 0u)
            return true;
        alignas(32) float u[kTriangleLanes], v[kTriangleLanes];
        _mm256_store_ps(u, uv);
        _mm256_store_ps(v, vv);
        for (; mask != 0; mask &= mask - 1) {
            const uint32_t l = static_cast<uint32_t>(__builtin_ctz(mask));
            if (triangle_covers(scene, blocks->first + l, u[l], v[l], r.alpha_seed, instance))
                return true;
        }
    }
    return false;
}

/// The lanes of analytic primitives first .. first + 7 whose world bounds (CpuWideBvh's SoA rows)
/// the ray enters before t_max: intersect_aabb operation for operation, as Avx2Boxes::test, so a
/// box the scalar test enters is never left out (a lane of any other shape is always in).
uint32_t analytic_lanes(const CpuWideBvh& tree, const PreparedRay& r, uint32_t first,
                        float t_max) {
    __m256 t_near = _mm256_setzero_ps();
    __m256 t_far = _mm256_set1_ps(t_max);
    for (uint32_t a = 0; a < 3; ++a) {
        const __m256 o = _mm256_set1_ps(r.origin[static_cast<int>(a)]);
        const __m256 inv = _mm256_set1_ps(r.inv_direction[static_cast<int>(a)]);
        const __m256 t0 = _mm256_mul_ps(
            _mm256_sub_ps(_mm256_loadu_ps(tree.analytic_bounds(kBoxLoX + a) + first), o), inv);
        const __m256 t1 = _mm256_mul_ps(
            _mm256_sub_ps(_mm256_loadu_ps(tree.analytic_bounds(kBoxHiX + a) + first), o), inv);
        const __m256 positive = _mm256_cmp_ps(inv, _mm256_setzero_ps(), _CMP_GE_OQ);
        t_near = _mm256_max_ps(_mm256_blendv_ps(t1, t0, positive), t_near);
        t_far = _mm256_min_ps(_mm256_blendv_ps(t0, t1, positive), t_far);
    }
    const __m256 limit = _mm256_mul_ps(t_far, _mm256_set1_ps(kSlabRobustScale));
    return static_cast<uint32_t>(_mm256_movemask_ps(_mm256_cmp_ps(t_near, limit, _CMP_LE_OQ)));
}

/// intersect_leaf_closest for an analytic leaf: the bounds of eight primitives per test, then
/// intersect_analytic (its own bounds test included) on the lanes entered, in primitive order
/// with the shrinking closest t, so the hits are the scalar loop's.
bool analytic_closest(const SceneView& scene, const PreparedRay& r, uint32_t first,
                      uint32_t count, float& closest, Hit& hit) {
    const CpuWideBvh& tree = wide_tree(scene);
    bool found = false;
    for (uint32_t base = 0; base < count; base += kCpuWideWidth) {
        uint32_t mask = lanes_below(analytic_lanes(tree, r, first + base, closest), count - base);
        for (; mask != 0; mask &= mask - 1) {
            const uint32_t i = first + base + static_cast<uint32_t>(__builtin_ctz(mask));
            float t;
            if (!intersect_analytic(r, scene.analytics[i], closest, t))
                continue;
            record_analytic_hit(i, t, closest, hit);
            found = true;
        }
    }
    return found;
}

/// intersect_leaf_any for an analytic leaf, eight bounds per test; counts the primitives the
/// scalar loop would have tested (up to the one hit).
bool analytic_any(const SceneView& scene, const PreparedRay& r, uint32_t first, uint32_t count,
                  float t_max, TraversalStats* stats) {
    const CpuWideBvh& tree = wide_tree(scene);
    for (uint32_t base = 0; base < count; base += kCpuWideWidth) {
        uint32_t mask = lanes_below(analytic_lanes(tree, r, first + base, t_max), count - base);
        for (; mask != 0; mask &= mask - 1) {
            const uint32_t lane = base + static_cast<uint32_t>(__builtin_ctz(mask));
            float t;
            if (intersect_analytic(r, scene.analytics[first + lane], t_max, t)) {
                if (stats != nullptr)
                    stats->primitives_tested += lane + 1;
                return true;
            }
        }
    }
    if (stats != nullptr)
        stats->primitives_tested += count;
    return false;
}

/// intersect_leaf_closest for an analytic leaf of one primitive in a slot whose box is its world
/// bounds (cpu_bvh.h): the node's test entered that box before the closest t of then, and the
/// traversal reaches the slot only while its entry distance is within the slab margin of the
/// closest t of now, which together are intersect_aabb's test at the closest t of now (its far
/// bound is min(t_max, the slabs' far distances) times the margin). So intersect_analytic's own
/// bounds test would pass, and only its object-space test runs.
bool analytic_single_closest(const SceneView& scene, const PreparedRay& r, uint32_t i,
                             float& closest, Hit& hit, TraversalStats* stats) {
    if (stats != nullptr)
        ++stats->primitives_tested;
    float t;
    if (!intersect_analytic_in_bounds(r, scene.analytics[i], closest, t))
        return false;
    record_analytic_hit(i, t, closest, hit);
    return true;
}

/// intersect_aabb (runtime/core/intersect.h) on eight children at once, operation for operation:
/// maxps / minps return their second operand when either is NaN, as the scalar `a > b ? a : b`
/// keeps the running bound.
template <bool kBoxBounds> struct Avx2Boxes {
    struct RayData {
        __m256 origin[3];
        __m256 inv[3];
        /// Float offset into CpuWideNode::box of the row of the plane the ray enters by, per
        /// axis: row * 8, so the load's address needs no shift (x86 scales an index by 8 at
        /// most, and a row is 32 bytes), six instructions fewer per node.
        uint32_t near_offset[3];
        uint32_t far_offset[3];
    };

    static RayData prepare(const PreparedRay& r) {
        RayData d;
        for (int a = 0; a < 3; ++a) {
            d.origin[a] = _mm256_set1_ps(r.origin[a]);
            d.inv[a] = _mm256_set1_ps(r.inv_direction[a]);
            const bool positive = r.inv_direction[a] >= 0.0f;
            const uint32_t near = (positive ? kBoxLoX : kBoxHiX) + static_cast<uint32_t>(a);
            const uint32_t far = (positive ? kBoxHiX : kBoxLoX) + static_cast<uint32_t>(a);
            d.near_offset[a] = near * kCpuWideWidth;
            d.far_offset[a] = far * kCpuWideWidth;
        }
        return d;
    }

    static uint32_t test(const CpuWideNode& node, const RayData& d, float t_max,
                         float* t_near_out) {
        __m256 t_near = _mm256_setzero_ps();
        __m256 t_far = _mm256_set1_ps(t_max);
        for (int a = 0; a < 3; ++a) {
            const __m256 lo = _mm256_load_ps(&node.box[0][0] + d.near_offset[a]);
            const __m256 hi = _mm256_load_ps(&node.box[0][0] + d.far_offset[a]);
            const __m256 slab_near = _mm256_mul_ps(_mm256_sub_ps(lo, d.origin[a]), d.inv[a]);
            const __m256 slab_far = _mm256_mul_ps(_mm256_sub_ps(hi, d.origin[a]), d.inv[a]);
            t_near = _mm256_max_ps(slab_near, t_near);
            t_far = _mm256_min_ps(slab_far, t_far);
        }
        _mm256_store_ps(t_near_out, t_near);
        const __m256 limit = _mm256_mul_ps(t_far, _mm256_set1_ps(kSlabRobustScale));
        return static_cast<uint32_t>(_mm256_movemask_ps(_mm256_cmp_ps(t_near, limit, _CMP_LE_OQ)));
    }

    /// Triangle leaves a TriangleBlock4 at a time; an analytic leaf of one primitive (its slot's
    /// box is the primitive's bounds, which the node's test passed: cpu_bvh.h) by its object-space
    /// test alone; larger analytic leaves eight bounds at a time (kBoxBounds) or, in a scene
    /// without boxes, through the scalar loop (cpu_bvh.h).
    static bool leaf_closest(const SceneView& scene, const PreparedRay& r,
                             const format::BvhNode& leaf, float& closest, Hit& hit,
                             TraversalStats* stats, uint32_t instance) {
        const uint32_t count = leaf.count & format::kLeafCountMask;
        const bool analytic = (leaf.count & format::kLeafAnalyticBit) != 0u;
        if (analytic && count == 1)
            return analytic_single_closest(scene, r, leaf.first, closest, hit, stats);
        if (!kBoxBounds && analytic)
            return intersect_leaf_closest(scene, r, leaf, closest, hit, stats, instance);
        if (stats != nullptr)
            stats->primitives_tested += count;
        if (analytic)
            return analytic_closest(scene, r, leaf.first, count, closest, hit);
        return triangles_closest(scene, r, &wide_tree(scene).triangle_blocks()[leaf.first], count,
                                 closest, hit, instance);
    }

    static bool leaf_any(const SceneView& scene, const PreparedRay& r, const format::BvhNode& leaf,
                         float t_max, TraversalStats* stats, uint32_t instance) {
        const uint32_t count = leaf.count & format::kLeafCountMask;
        if ((leaf.count & format::kLeafAnalyticBit) != 0u) {
            if (count == 1) {
                if (stats != nullptr)
                    ++stats->primitives_tested;
                float t;
                return intersect_analytic_in_bounds(r, scene.analytics[leaf.first], t_max, t);
            }
            if (!kBoxBounds)
                return intersect_leaf_any(scene, r, leaf, t_max, stats, instance);
            return analytic_any(scene, r, leaf.first, count, t_max, stats);
        }
        if (stats != nullptr)
            stats->primitives_tested += count;
        return triangles_any(scene, r, &wide_tree(scene).triangle_blocks()[leaf.first], count,
                             t_max, instance);
    }
};

using Avx2 = WideTraversal<Avx2Boxes<true>>;
using Avx2NoBoxes = WideTraversal<Avx2Boxes<false>>;

} // namespace

bool cpu_wide_closest_avx2(const SceneView& scene, const Ray& ray, Hit& hit,
                           TraversalStats* stats) {
    return Avx2::world_closest(scene, ray, hit, stats);
}

bool cpu_wide_any_avx2(const SceneView& scene, const Ray& ray, TraversalStats* stats) {
    return Avx2::world_any(scene, ray, stats);
}

bool cpu_wide_closest_avx2_no_boxes(const SceneView& scene, const Ray& ray, Hit& hit,
                                    TraversalStats* stats) {
    return Avx2NoBoxes::world_closest(scene, ray, hit, stats);
}

bool cpu_wide_any_avx2_no_boxes(const SceneView& scene, const Ray& ray, TraversalStats* stats) {
    return Avx2NoBoxes::world_any(scene, ray, stats);
}

} // namespace kiln::cpu
