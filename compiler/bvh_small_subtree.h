#pragma once
/// \file
/// Exact-SAH builder for the subtree of one small node (at most kSmallMaxPrims primitives;
/// internal to the compiler, used by bvh_binned_builder.h). The centroids are sorted once per
/// axis; every node below then sweeps each axis in that order and hands each child its members in
/// the same orders by a stable filter, so a level costs O(n) per axis instead of a sort per node
/// (the presorted sweep of Wald, Boulos and Shirley, "Ray Tracing Deformable Scenes using Dynamic
/// Bounding Volume Hierarchies", 2007). Split choice, leaf rule, depth guard and median fallback
/// are the binned builder's.

#include "compiler/bvh_build_types.h"

#include <cstdint>

namespace kiln::compiler::bvh {

/// The most primitives SmallSubtree takes. The binned builder hands it every node of at most
/// kSmallExactPrims, and nodes up to kSmallMaxPrims where their SAH weight is high
/// (BinnedSahBuilder::kFineShare): the exact sweep is quadratic in the node's size at its root.
inline constexpr uint32_t kSmallMaxPrims = 64;
inline constexpr uint32_t kSmallExactPrims = 32;

class SmallSubtree {
  public:
    /// Builds the subtree of node `index` (its box already set) over refs[begin, end) at `depth`,
    /// 1 <= end - begin <= kSmallMaxPrims: writes the refs back in leaf order and returns the
    /// number of nodes in the subtree, `index` included. Sibling pairs come from `pairs`.
    static uint32_t build(PrimRef* refs, uint32_t begin, uint32_t end, uint32_t depth, uint32_t index,
                          NodeArena& nodes, PairCursor& pairs, uint32_t leaf_size, float ct, float ci) {
        SmallSubtree t(refs, begin, end, nodes, pairs, leaf_size, ct, ci);
        Set root;
        root.m = end - begin;
        for (uint32_t i = 0; i < root.m; ++i) root.o[3][i] = static_cast<uint8_t>(i);
        for (int k = 0; k < 3; ++k) t.sort_axis(k, root.m, root.o[k]);
        Box4 box;
        for (int k = 0; k < 3; ++k) {
            box.lo[k] = nodes[index].lo[k];
            box.hi[k] = nodes[index].hi[k];
        }
        box.lo[3] = box.hi[3] = 0.0f;
        return t.node(index, root, depth, box);
    }

  private:
    /// The members of one node: o[k] (k < 3) sorted by centroid k, o[3] in array order (the
    /// order a median split of equal centroids halves).
    struct Set {
        uint8_t o[4][kSmallMaxPrims + 1]; ///< + 1: the branchless filter writes one past the end
        uint32_t m;
    };

    SmallSubtree(PrimRef* refs, uint32_t begin, uint32_t end, NodeArena& nodes, PairCursor& pairs,
                 uint32_t leaf_size, float ct, float ci)
        : refs_(refs), cursor_(begin), nodes_(nodes), pairs_(pairs), leaf_size_(leaf_size), ct_(ct), ci_(ci) {
        for (uint32_t i = 0; i < end - begin; ++i) {
            loc_[i] = refs[begin + i];
            lo_[i] = loc_[i].lo_xyz();
            hi_[i] = loc_[i].hi_xyz();
            cen_[i] = loc_[i].centroid();
            for (int k = 0; k < 3; ++k) key_[k][i] = cen_[i][k];
        }
        for (uint32_t i = end - begin; i < kSmallMaxPrims; ++i) { // pads sort after every key
            for (int k = 0; k < 3; ++k) key_[k][i] = __builtin_huge_valf();
        }
    }

    /// o = the refs in increasing order of centroid k, ties in index order: each ref's rank is
    /// the number of refs before it in that order (counted four at a time, no branches).
    void sort_axis(int k, uint32_t m, uint8_t* o) const {
        const float* key = key_[k];
        for (uint32_t i = 0; i < m; ++i) {
            const V4 ki = splat(key[i]);
            V4i rank = V4i{0, 0, 0, 0};
            for (uint32_t j = 0; j < m; j += 4) {
                const V4 kj = V4{key[j], key[j + 1], key[j + 2], key[j + 3]};
                const V4i jv = V4i{static_cast<int32_t>(j), static_cast<int32_t>(j + 1), static_cast<int32_t>(j + 2),
                                   static_cast<int32_t>(j + 3)};
                const V4i before = (kj < ki) | ((kj == ki) & (jv < static_cast<int32_t>(i)));
                rank -= before; // true lanes are -1
            }
            o[rank[0] + rank[1] + rank[2] + rank[3]] = static_cast<uint8_t>(i);
        }
    }

    /// Box4::scaled_area for a box that is not empty (lane 3 ignored): the same value, fewer steps.
    static float area(V4 lo, V4 hi, float sc) {
        const V4 e = (hi * splat(0.5f) - lo * splat(0.5f)) * splat(sc);
        return e[0] * e[1] + e[1] * e[2] + e[2] * e[0];
    }

    uint32_t node(uint32_t index, const Set& s, uint32_t depth, const Box4& box) {
        const uint32_t m = s.m;
        Box4 cb = Box4::empty();
        for (uint32_t i = 0; i < m; ++i) cb.grow(cen_[s.o[3][i]], cen_[s.o[3][i]]);
        bool valid = false;
        int axis = 0;
        uint32_t pos = 0;
        float cost = 0.0f;
        if (sah_allowed(depth, m, leaf_size_) && m > 1 && cb.max_half_extent() > 0.0f) {
            const float sc = 1.0f / box.max_half_extent();
            const float node_area = box.scaled_area(sc);
            if (std::isfinite(sc) && node_area > 0.0f) {
                float best = __builtin_huge_valf();
                for (int k = 0; k < 3; ++k) {
                    const uint8_t* o = s.o[k];
                    float right[kSmallMaxPrims];
                    V4 alo = lo_[o[m - 1]], ahi = hi_[o[m - 1]];
                    right[m - 1] = area(alo, ahi, sc);
                    for (uint32_t i = m - 2; i > 0; --i) {
                        alo = vmin(alo, lo_[o[i]]);
                        ahi = vmax(ahi, hi_[o[i]]);
                        right[i] = area(alo, ahi, sc) * static_cast<float>(m - i);
                    }
                    V4 llo = lo_[o[0]], lhi = hi_[o[0]];
                    for (uint32_t i = 1; i < m; ++i) {
                        if (i > 1) {
                            llo = vmin(llo, lo_[o[i - 1]]);
                            lhi = vmax(lhi, hi_[o[i - 1]]);
                        }
                        const float c = area(llo, lhi, sc) * static_cast<float>(i) + right[i];
                        if (c < best) {
                            best = c;
                            valid = true;
                            axis = k;
                            pos = i;
                        }
                    }
                }
                if (valid) cost = ct_ + ci_ * best / node_area;
            }
        }
        if (m <= leaf_size_ && (!valid || cost >= ci_ * static_cast<float>(m))) {
            for (uint32_t i = 0; i < m; ++i) refs_[cursor_ + i] = loc_[s.o[3][i]];
            nodes_.make_leaf(index, refs_, cursor_, cursor_ + m, pairs_);
            cursor_ += m;
            return nodes_.leaf_subtree_nodes(index);
        }
        // The list whose prefix of `pos` members goes left: the SAH axis, else a median split
        // along the widest centroid axis, else the middle of the array order.
        int src = axis;
        if (!valid) {
            pos = m / 2;
            const V4 e = cb.half_extent();
            int a = 0;
            for (int k = 1; k < 3; ++k) {
                if (e[k] > e[a]) a = k;
            }
            src = e[a] > 0.0f ? a : 3;
        }
        bool is_left[kSmallMaxPrims];
        for (uint32_t i = 0; i < m; ++i) is_left[s.o[src][i]] = i < pos;
        Set l, r;
        l.m = pos;
        r.m = m - pos;
        for (int k = 0; k < 4; ++k) {
            const uint8_t* from = s.o[k == 3 ? src : k];
            uint32_t nl = 0, nr = 0;
            for (uint32_t i = 0; i < m; ++i) { // branchless stable filter
                const uint8_t v = from[i];
                const uint32_t goes_left = is_left[v] ? 1u : 0u;
                l.o[k][nl] = v;
                r.o[k][nr] = v;
                nl += goes_left;
                nr += 1u - goes_left;
            }
        }
        Box4 lbox = Box4::empty(), rbox = Box4::empty();
        for (uint32_t i = 0; i < l.m; ++i) lbox.grow(lo_[l.o[3][i]], hi_[l.o[3][i]]);
        for (uint32_t i = 0; i < r.m; ++i) rbox.grow(lo_[r.o[3][i]], hi_[r.o[3][i]]);
        const uint32_t pair = pairs_.allocate_pair();
        nodes_.set_interior(index, pair);
        nodes_[pair].set_box(lbox);
        nodes_[pair + 1].set_box(rbox);
        const uint32_t left_size = node(pair, l, depth + 1, lbox);
        return 1 + left_size + node(pair + 1, r, depth + 1, rbox);
    }

    PrimRef* refs_;
    uint32_t cursor_; ///< where the next leaf's refs go
    NodeArena& nodes_;
    PairCursor& pairs_;
    uint32_t leaf_size_;
    float ct_, ci_;
    PrimRef loc_[kSmallMaxPrims];
    V4 lo_[kSmallMaxPrims], hi_[kSmallMaxPrims], cen_[kSmallMaxPrims];
    float key_[3][kSmallMaxPrims]; ///< centroid k of ref i, padded with +inf to a multiple of 4
    static_assert(kSmallMaxPrims % 4 == 0);
};

} // namespace kiln::compiler::bvh
