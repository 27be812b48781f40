#pragma once
/// \file
/// The BVH builder's in-memory layout (internal to the compiler): 4-wide float boxes, primitive
/// references and build nodes. Build layout, not traversal layout: bvh_builder.cpp emits
/// format::BvhNode from these.

#include "format/kiln_format.h"

#include <algorithm>
#include <atomic>
#include <bit>
#include <cmath>
#include <cstdint>
#include <memory>
#include <new>
#include <type_traits>

#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace kiln::compiler::bvh {

/// Asks for transparent huge pages over the 2 MiB-aligned interior of [p, p + bytes) before it is
/// first touched: page faults on fresh memory cost more than the build's inner loops on some VMs.
/// A hint only; nothing changes where the kernel says no.
inline void advise_huge_pages(void* p, size_t bytes) {
#if defined(__linux__) && defined(MADV_HUGEPAGE)
    constexpr uintptr_t kHuge = uintptr_t{2} << 20;
    const uintptr_t begin = (reinterpret_cast<uintptr_t>(p) + kHuge - 1) & ~(kHuge - 1);
    const uintptr_t end = (reinterpret_cast<uintptr_t>(p) + bytes) & ~(kHuge - 1);
    if (end > begin) madvise(reinterpret_cast<void*>(begin), end - begin, MADV_HUGEPAGE);
#else
    (void)p;
    (void)bytes;
#endif
}

/// Faults in [p, p + bytes) (fresh memory about to be written) on `threads` threads at once, so
/// that the kernel zeroes its pages in parallel instead of on the one thread that writes first,
/// and without one page-fault exception per small page (costly on VMs). The whole range, the
/// partial huge pages at its ends included, in 2 MiB steps. A hint only: does nothing where
/// MADV_POPULATE_WRITE is unknown (Linux < 5.14).
template <class ParallelFor> void prefault_parallel(void* p, size_t bytes, uint32_t threads, const ParallelFor& parallel_for) {
#if defined(__linux__) && defined(MADV_POPULATE_WRITE)
    constexpr uintptr_t kStep = uintptr_t{2} << 20;
    constexpr uintptr_t kPage = 4096;
    if (bytes == 0) return;
    const uintptr_t begin = reinterpret_cast<uintptr_t>(p) & ~(kPage - 1);
    const uintptr_t end = (reinterpret_cast<uintptr_t>(p) + bytes + kPage - 1) & ~(kPage - 1);
    const uintptr_t first_step = begin & ~(kStep - 1);
    const uint32_t steps = static_cast<uint32_t>((end - first_step + kStep - 1) / kStep);
    auto populate = [&](uint32_t i) {
        const uintptr_t lo = std::max(begin, first_step + i * kStep);
        const uintptr_t hi = std::min(end, first_step + (i + 1) * kStep);
        if (hi > lo) madvise(reinterpret_cast<void*>(lo), hi - lo, MADV_POPULATE_WRITE);
    };
    if (threads < 2 || steps < 2) {
        for (uint32_t i = 0; i < steps; ++i) populate(i);
        return;
    }
    parallel_for(threads, steps, populate);
#else
    (void)p;
    (void)bytes;
    (void)threads;
    (void)parallel_for;
#endif
}

/// Deletes a big_array.
struct BigArrayFree {
    std::align_val_t align;
    void operator()(void* p) const { ::operator delete[](p, align); }
};

/// Uninitialised storage for `count` T (an implicit-lifetime type), 64-byte aligned, and aligned
/// to 2 MiB when at least that large (so that every page of it can be a huge page, advised as
/// such, instead of small pages at its ends).
template <class T> std::unique_ptr<T[], BigArrayFree> big_array(size_t count) {
    static_assert(std::is_trivially_default_constructible_v<T> && std::is_trivially_destructible_v<T>);
    const size_t bytes = std::max<size_t>(count, 1) * sizeof(T);
    const std::align_val_t align{bytes >= (size_t{2} << 20) ? size_t{2} << 20 : size_t{64}};
    std::unique_ptr<T[], BigArrayFree> a(static_cast<T*>(::operator new[](bytes, align)), BigArrayFree{align});
    advise_huge_pages(a.get(), bytes);
    return a;
}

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

/// Primitive kinds of a PrimRef (lane 3 of `hi`). Instances (world tree only) build like analytic
/// primitives (never split, never duplicated) but never share a leaf with them.
enum class PrimKind : uint32_t { Triangle = 0, Analytic = 1, Instance = 2 };

/// One primitive: world bounds in lanes 0..2; lane 3 of `lo` holds the id (bit pattern), lane 3
/// of `hi` its PrimKind (0.0 triangle, 1.0 analytic, 2.0 instance).
struct alignas(16) PrimRef {
    V4 lo;
    V4 hi;
    uint32_t id() const { return std::bit_cast<uint32_t>(lo[3]); }
    /// Not a triangle: an analytic primitive or an instance (both whole, by their bounds).
    bool analytic() const { return hi[3] != 0.0f; }
    PrimKind kind() const { return static_cast<PrimKind>(static_cast<uint32_t>(hi[3])); }
    V4 lo_xyz() const { return xyz(lo); }
    V4 hi_xyz() const { return xyz(hi); }
    /// Centroid in lanes 0..2 (each bound halved first: no overflow), 0 in lane 3.
    V4 centroid() const { return lo_xyz() * splat(0.5f) + hi_xyz() * splat(0.5f); }

    static PrimRef make(const float* plo, const float* phi, uint32_t id, bool analytic) {
        return make(plo, phi, id, analytic ? PrimKind::Analytic : PrimKind::Triangle);
    }
    static PrimRef make(const float* plo, const float* phi, uint32_t id, PrimKind kind) {
        return {V4{plo[0], plo[1], plo[2], std::bit_cast<float>(id)},
                V4{phi[0], phi[1], phi[2], static_cast<float>(static_cast<uint32_t>(kind))}};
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

/// Bounds and centroid bounds of refs[begin, end).
inline void ref_bounds(const PrimRef* refs, uint32_t begin, uint32_t end, Box4& box, Box4& centroids) {
    for (uint32_t i = begin; i < end; ++i) {
        box.grow(refs[i].lo_xyz(), refs[i].hi_xyz());
        const V4 c = refs[i].centroid();
        centroids.grow(c, c);
    }
}

/// The build nodes of one tree: node 0 the root, slot 1 unused, sibling pairs from an atomic
/// counter (any allocation order; the emitter writes the depth-first layout). Allocated once,
/// uninitialised, as a big_array (a sibling pair fills one cache line), for at most `capacity`
/// nodes.
class NodeArena {
  public:
    explicit NodeArena(size_t capacity) : nodes_(big_array<BuildNode>(capacity)), capacity_(capacity), next_(1) {}
    BuildNode& operator[](uint32_t i) { return nodes_[i]; }
    const BuildNode* data() const { return nodes_.get(); }
    size_t capacity() const { return capacity_; }
    /// Nodes in the tree including the unused slot 1 (the emitted layout has the same count).
    uint32_t node_count() const { return next_.load() + 1; }
    /// Allocates a sibling pair; returns the even index of its first node.
    uint32_t allocate_pair() { return allocate_pairs(1); }
    /// Allocates `count` consecutive sibling pairs; returns the even index of the first node.
    uint32_t allocate_pairs(uint32_t count) { return next_.fetch_add(2 * count, std::memory_order_relaxed) + 1; }

    void set_interior(uint32_t index, uint32_t pair) {
        nodes_[index].first = pair;
        nodes_[index].count = 0;
    }

    /// Makes refs[begin, end) (boxed by nodes_[index]'s box, already set) a leaf, or leaves of one
    /// kind each under `index` when the range mixes kinds (triangles first, then analytic
    /// primitives, then instances; the order within each kind is kept; pairs from
    /// pairs.allocate_pair()). Instance leaves carry kLeafAnalyticBit here, like analytic ones:
    /// build_bvh tells them apart by id when it writes the file's leaves.
    template <class Pairs> void make_leaf(uint32_t index, PrimRef* refs, uint32_t begin, uint32_t end, Pairs& pairs) {
        uint32_t analytic = 0, instance = 0;
        for (uint32_t i = begin; i < end; ++i) {
            analytic += refs[i].kind() == PrimKind::Analytic ? 1u : 0u;
            instance += refs[i].kind() == PrimKind::Instance ? 1u : 0u;
        }
        const uint32_t n = end - begin;
        const uint32_t other = analytic + instance;
        if ((other == 0 || other == n) && (analytic == 0 || instance == 0)) {
            nodes_[index].first = begin;
            nodes_[index].count = n | (other != 0 ? format::kLeafAnalyticBit : 0u);
            return;
        }
        std::stable_partition(refs + begin, refs + end, [](const PrimRef& r) { return !r.analytic(); });
        std::stable_partition(refs + end - other, refs + end,
                              [](const PrimRef& r) { return r.kind() == PrimKind::Analytic; });
        const uint32_t triangles_end = end - other, analytic_end = end - instance;
        if (triangles_end == begin || analytic_end == triangles_end || analytic_end == end) {
            // Two kinds: one leaf each.
            const uint32_t mid = triangles_end == begin ? analytic_end : triangles_end;
            const uint32_t pair = pairs.allocate_pair();
            set_interior(index, pair);
            typed_leaf(pair, refs, begin, mid, triangles_end == begin ? format::kLeafAnalyticBit : 0u);
            typed_leaf(pair + 1, refs, mid, end, format::kLeafAnalyticBit);
            return;
        }
        // All three: the triangles, and an interior node over the analytic and the instance leaf.
        const uint32_t pair = pairs.allocate_pair();
        set_interior(index, pair);
        typed_leaf(pair, refs, begin, triangles_end, 0);
        Box4 box = Box4::empty(), centroids = Box4::empty();
        ref_bounds(refs, triangles_end, end, box, centroids);
        nodes_[pair + 1].set_box(box);
        const uint32_t inner = pairs.allocate_pair();
        set_interior(pair + 1, inner);
        typed_leaf(inner, refs, triangles_end, analytic_end, format::kLeafAnalyticBit);
        typed_leaf(inner + 1, refs, analytic_end, end, format::kLeafAnalyticBit);
    }
    void make_leaf(uint32_t index, PrimRef* refs, uint32_t begin, uint32_t end) { make_leaf(index, refs, begin, end, *this); }
    /// Nodes make_leaf put at `index`: 1, 3 (two kinds) or 5 (three kinds).
    uint32_t leaf_subtree_nodes(uint32_t index) const {
        if (nodes_[index].count != 0) return 1;
        const uint32_t pair = nodes_[index].first;
        return 1 + leaf_subtree_nodes(pair) + leaf_subtree_nodes(pair + 1);
    }

  private:
    void typed_leaf(uint32_t index, const PrimRef* refs, uint32_t begin, uint32_t end, uint32_t bit) {
        Box4 box = Box4::empty(), centroids = Box4::empty();
        ref_bounds(refs, begin, end, box, centroids);
        nodes_[index].set_box(box);
        nodes_[index].first = begin;
        nodes_[index].count = (end - begin) | bit;
    }

    std::unique_ptr<BuildNode[], BigArrayFree> nodes_;
    size_t capacity_;
    std::atomic<uint32_t> next_;
};

/// One thread's sibling-pair allocator over a NodeArena: pairs come from blocks of kBlockPairs
/// taken from the arena's counter, so that threads building at once neither contend on the
/// counter nor write nodes on each other's cache lines. Each cursor leaves at most one block
/// partly unused: an arena shared by T cursors needs T * kBlockNodes nodes beyond the tree's.
class alignas(64) PairCursor {
  public:
    static constexpr uint32_t kBlockPairs = 64;
    static constexpr uint32_t kBlockNodes = 2 * kBlockPairs;

    explicit PairCursor(NodeArena& arena) : arena_(&arena) {}
    uint32_t allocate_pair() {
        if (next_ == end_) {
            next_ = arena_->allocate_pairs(kBlockPairs);
            end_ = next_ + kBlockNodes;
        }
        const uint32_t pair = next_;
        next_ += 2;
        return pair;
    }

  private:
    NodeArena* arena_;
    uint32_t next_ = 0, end_ = 0;
};

/// Edges a balanced split of n primitives needs below a node until every leaf holds <= leaf_size.
inline uint32_t levels_needed(uint32_t n, uint32_t leaf_size) {
    const uint64_t leaves = (uint64_t{n} + leaf_size - 1) / leaf_size;
    uint32_t levels = 0;
    while ((uint64_t{1} << levels) < leaves) ++levels;
    return levels;
}

/// Whether an SAH split may be used at `depth` for n primitives: only while a balanced (median)
/// subtree below each child still fits kMaxBvhDepth (+1 for a split by primitive type).
inline bool sah_allowed(uint32_t depth, uint32_t n, uint32_t leaf_size) {
    return depth + levels_needed(n, leaf_size) + 2 <= format::kMaxBvhDepth;
}

/// Splits refs[begin, end) at its middle: by centroid along the widest centroid axis when the
/// centroids differ (nth_element, ties by id so the result is unique), else in the middle of
/// the index range.
inline uint32_t median_split(PrimRef* refs, uint32_t begin, uint32_t end, const Box4& centroids) {
    const uint32_t mid = begin + (end - begin) / 2;
    const V4 e = centroids.half_extent();
    int axis = 0;
    for (int k = 1; k < 3; ++k) {
        if (e[k] > e[axis]) axis = k;
    }
    if (e[axis] > 0.0f) {
        std::nth_element(refs + begin, refs + mid, refs + end, [axis](const PrimRef& a, const PrimRef& b) {
            const float ca = a.centroid()[axis], cb = b.centroid()[axis];
            return ca < cb || (ca == cb && a.id() < b.id());
        });
    }
    return mid;
}

} // namespace kiln::compiler::bvh
