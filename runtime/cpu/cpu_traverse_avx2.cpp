/// \file
/// The CPU wide BVH's traversal with the AVX2 child-box test: one instruction per box plane over
/// the eight children. This file alone is compiled with -mavx2 -mfma (runtime/cpu/CMakeLists.txt,
/// x86-64 only) and -ffp-contract=off, so products stay unfused as in the reference tests and the
/// hits are the same bits; it is called only after cpu_has_avx2() (cpu_bvh.cpp).

#include "runtime/cpu/cpu_traverse.h"

#include <immintrin.h>

namespace kiln::cpu {

namespace {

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

    static uint32_t test(const CpuWideNode& node, const RayData& d, float t_max, float* t_near_out) {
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
};

using Avx2 = WideTraversal<Avx2Boxes>;

} // namespace

bool cpu_wide_closest_avx2(const SceneView& scene, const Ray& ray, Hit& hit, TraversalStats* stats) {
    return Avx2::world_closest(scene, ray, hit, stats);
}

bool cpu_wide_any_avx2(const SceneView& scene, const Ray& ray, TraversalStats* stats) {
    return Avx2::world_any(scene, ray, stats);
}

} // namespace kiln::cpu
