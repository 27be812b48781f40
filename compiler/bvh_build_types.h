#pragma once
/// \file
/// The BVH builder's in-memory layout (internal to the compiler): 4-wide float boxes, primitive
/// references and build nodes. Build layout, not traversal layout: bvh_builder.cpp emits
/// format::BvhNode from these.

#include "format/kiln_format.h"

#include <bit>
#include <cstdint>

namespace kiln::compiler::bvh {

/// Four floats in one SSE/NEON register (GCC/Clang vector extension); lane 3 is unused by boxes.
typedef float V4 __attribute__((vector_size(16)));
typedef int32_t V4i __attribute__((vector_size(16)));

inline V4 splat(float v) { return V4{v, v, v, v}; }
inline V4 vmin(V4 a, V4 b) { return a < b ? a : b; }
inline V4 vmax(V4 a, V4 b) { return a > b ? a : b; }
/// Clears lane 3 (which PrimRef uses for its id): keeps integer bit patterns out of float math.
inline V4 xyz(V4 v) { return reinterpret_cast<V4>(reinterpret_cast<V4i>(v) & V4i{-1, -1, -1, 0}); }

/// An axis-aligned box in lanes 0..2.
struct Box4 {
    V4 lo;
    V4 hi;
    static Box4 empty() { return {splat(__builtin_huge_valf()), splat(-__builtin_huge_valf())}; }
    void grow(V4 plo, V4 phi) {
        lo = vmin(lo, plo);
        hi = vmax(hi, phi);
    }
    void grow(const Box4& b) { grow(b.lo, b.hi); }
    /// Half extents, halved before subtracting so that huge coordinates cannot overflow.
    V4 half_extent() const { return xyz(hi * splat(0.5f) - lo * splat(0.5f)); }
    float max_half_extent() const {
        const V4 e = half_extent();
        const float m = e[0] > e[1] ? e[0] : e[1];
        return m > e[2] ? m : e[2];
    }
    /// Half the surface area after scaling the extents by `s` (so that every magnitude stays in a
    /// comfortable float range); 0 for empty boxes.
    float scaled_area(float s) const {
        const V4 e = vmax(half_extent() * splat(s), splat(0.0f));
        return e[0] * e[1] + e[1] * e[2] + e[2] * e[0];
    }
};

/// One primitive: world bounds in lanes 0..2; lane 3 of `lo` holds the id (bit pattern), lane 3
/// of `hi` 1.0 for analytic primitives.
struct alignas(16) PrimRef {
    V4 lo;
    V4 hi;
    uint32_t id() const { return std::bit_cast<uint32_t>(lo[3]); }
    bool analytic() const { return hi[3] != 0.0f; }
    V4 lo_xyz() const { return xyz(lo); }
    V4 hi_xyz() const { return xyz(hi); }
    /// Centroid in lanes 0..2 (each bound halved first: no overflow), 0 in lane 3.
    V4 centroid() const { return lo_xyz() * splat(0.5f) + hi_xyz() * splat(0.5f); }

    static PrimRef make(const float* plo, const float* phi, uint32_t id, bool analytic) {
        return {V4{plo[0], plo[1], plo[2], std::bit_cast<float>(id)},
                V4{phi[0], phi[1], phi[2], analytic ? 1.0f : 0.0f}};
    }
};
static_assert(sizeof(PrimRef) == 32);

/// Build node in allocation order. Interior: count == 0, children `first` and `first + 1`.
/// Leaf: PrimRefs [first, first + (count & kLeafCountMask)), kLeafAnalyticBit for analytics.
/// 32 bytes and no default initialisation: the builder allocates one per possible node up front.
struct BuildNode {
    float lo[3];
    uint32_t first;
    float hi[3];
    uint32_t count;
    void set_box(const Box4& b) {
        for (int k = 0; k < 3; ++k) {
            lo[k] = b.lo[k];
            hi[k] = b.hi[k];
        }
    }
};
static_assert(sizeof(BuildNode) == 32);

} // namespace kiln::compiler::bvh
