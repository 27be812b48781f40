#pragma once
/// \file
/// The binned-SAH build over PrimRefs (internal to the compiler; used by bvh_builder.cpp):
/// Wald, "On fast Construction of SAH-based Bounding Volume Hierarchies", 2007. Centroid bins on
/// all three axes, task-parallel subtrees, a depth guard that falls back to median splits.

#include "compiler/bvh_build_types.h"
#include "compiler/bvh_task_queue.h"
#include "format/kiln_format.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <memory>
#include <utility>
#include <vector>

namespace kiln::compiler::bvh {

/// Subtrees with more primitives than this become their own task.
inline constexpr uint32_t kParallelMinPrims = 32 * 1024;
inline constexpr uint32_t kMaxBins = 256;
/// Nodes this small are split by a full SAH sweep over sorted centroids instead of bins: cheaper
/// than clearing and sweeping the bins, and exact.
inline constexpr uint32_t kSweepMaxPrims = 16;

/// Edges a balanced split of n primitives needs below a node until every leaf holds <= leaf_size.
inline uint32_t levels_needed(uint32_t n, uint32_t leaf_size) {
    const uint64_t leaves = (uint64_t{n} + leaf_size - 1) / leaf_size;
    uint32_t levels = 0;
    while ((uint64_t{1} << levels) < leaves) ++levels;
    return levels;
}

/// Maps centroids to bins: floor((c - cmin) * bins / extent), clamped to [0, bins), with every
/// term halved first so that huge coordinates cannot overflow. Unusable axes map to bin 0.
struct BinMap {
    V4 cmin_half;
    V4 scale;
    bool usable[3];
    int32_t last;

    BinMap(const Box4& centroids, uint32_t bins) {
        const V4 half_extent = centroids.half_extent();
        cmin_half = centroids.lo * splat(0.5f);
        last = static_cast<int32_t>(bins) - 1;
        scale = splat(0.0f);
        for (int k = 0; k < 3; ++k) {
            const float s = half_extent[k] > 0.0f ? static_cast<float>(bins) / half_extent[k] : 0.0f;
            usable[k] = half_extent[k] > 0.0f && std::isfinite(s);
            scale[k] = usable[k] ? s : 0.0f;
        }
    }
    V4i bins_of(V4 centroid) const {
        const V4 x = vmax((centroid * splat(0.5f) - cmin_half) * scale, splat(0.0f));
        const V4i b = __builtin_convertvector(x, V4i);
        const V4i top = V4i{last, last, last, last};
        return b < top ? b : top;
    }
};

struct Split {
    bool valid = false;
    int axis = 0;
    int32_t bin = 0;   ///< PrimRefs whose bin is < bin go left (sweep: how many go left)
    bool sweep = false; ///< found by sweep_split: sort by centroid along `axis`, split at `bin`
    float cost = 0.0f; ///< C_t + C_i * (A_L N_L + A_R N_R) / A
};

class BinnedSahBuilder {
  public:
    BinnedSahBuilder(std::vector<PrimRef>& refs, uint32_t bins, uint32_t leaf_size, float ct, float ci)
        : refs_(refs), nodes_(std::make_unique_for_overwrite<BuildNode[]>(2 * refs.size() + 2)), next_node_(1), bins_(bins), leaf_size_(leaf_size),
          ct_(ct), ci_(ci) {}

    /// Builds the whole tree; nodes()[0] is the root.
    void build(uint32_t threads) {
        const uint32_t n = static_cast<uint32_t>(refs_.size());
        Box4 box = Box4::empty(), centroids = Box4::empty();
        bounds(0, n, box, centroids);
        if (threads > 1 && n > kParallelMinPrims) {
            queue_ = &tasks_;
            tasks_.push([this, n, box, centroids] { build_node(0, 0, n, 0, box, centroids); });
            tasks_.run(threads);
        } else {
            build_node(0, 0, n, 0, box, centroids);
        }
    }
    const BuildNode* nodes() const { return nodes_.get(); }
    /// Nodes in the tree including the unused slot 1 (the emitted layout has the same count).
    uint32_t node_count() const { return next_node_.load() + 1; }

  private:
    void bounds(uint32_t begin, uint32_t end, Box4& box, Box4& centroids) const {
        for (uint32_t i = begin; i < end; ++i) {
            const PrimRef& r = refs_[i];
            box.grow(r.lo_xyz(), r.hi_xyz());
            const V4 c = r.centroid();
            centroids.grow(c, c);
        }
    }

    /// Allocates a sibling pair; returns the even index of its first node.
    uint32_t allocate_pair() { return next_node_.fetch_add(2, std::memory_order_relaxed) + 1; }

    void build_node(uint32_t index, uint32_t begin, uint32_t end, uint32_t depth, const Box4& box,
                    const Box4& centroids) {
        nodes_[index].set_box(box);
        const uint32_t n = end - begin;
        // Depth guard: SAH splits only while a balanced (median) subtree below each child still
        // fits kMaxBvhDepth (+1 for a split by primitive type at the leaves).
        const bool sah_allowed = depth + levels_needed(n, leaf_size_) + 2 <= format::kMaxBvhDepth;
        Split split;
        if (sah_allowed && n > 1) split = n <= kSweepMaxPrims ? sweep_split(begin, end, box, centroids) : find_split(begin, end, box, centroids);
        if (n <= leaf_size_ && (!split.valid || split.cost >= ci_ * static_cast<float>(n))) {
            make_leaf(index, begin, end);
            return;
        }
        Box4 lbox = Box4::empty(), lcen = Box4::empty(), rbox = Box4::empty(), rcen = Box4::empty();
        uint32_t mid = begin;
        if (split.valid && split.sweep) {
            mid = begin + static_cast<uint32_t>(split.bin);
            bounds(begin, mid, lbox, lcen);
            bounds(mid, end, rbox, rcen);
        } else if (split.valid) {
            mid = partition(begin, end, BinMap(centroids, bins_), split, lbox, lcen, rbox, rcen);
        }
        if (mid == begin || mid == end) {
            mid = median_split(begin, end, centroids);
            lbox = lcen = rbox = rcen = Box4::empty();
            bounds(begin, mid, lbox, lcen);
            bounds(mid, end, rbox, rcen);
        }
        const uint32_t pair = allocate_pair();
        nodes_[index].first = pair;
        nodes_[index].count = 0;
        if (queue_ != nullptr && end - mid > kParallelMinPrims) {
            queue_->push([this, pair, mid, end, depth, rbox, rcen] {
                build_node(pair + 1, mid, end, depth + 1, rbox, rcen);
            });
            build_node(pair, begin, mid, depth + 1, lbox, lcen);
        } else {
            build_node(pair, begin, mid, depth + 1, lbox, lcen);
            build_node(pair + 1, mid, end, depth + 1, rbox, rcen);
        }
    }

    /// Two-pointer partition by split bin, accumulating both sides' bounds on the way.
    uint32_t partition(uint32_t begin, uint32_t end, const BinMap& map, const Split& split, Box4& lbox,
                       Box4& lcen, Box4& rbox, Box4& rcen) {
        PrimRef* refs = refs_.data();
        auto left_of = [&](const PrimRef& r) { return map.bins_of(r.centroid())[split.axis] < split.bin; };
        auto add = [](const PrimRef& r, Box4& b, Box4& c) {
            b.grow(r.lo_xyz(), r.hi_xyz());
            const V4 ce = r.centroid();
            c.grow(ce, ce);
        };
        uint32_t i = begin, j = end;
        for (;;) {
            while (i < j && left_of(refs[i])) add(refs[i++], lbox, lcen);
            while (i < j && !left_of(refs[j - 1])) add(refs[--j], rbox, rcen);
            if (i >= j) break;
            std::swap(refs[i], refs[j - 1]);
            add(refs[i++], lbox, lcen);
            add(refs[--j], rbox, rcen);
        }
        return i;
    }

    /// Splits [begin, end) at its middle: by centroid along the widest centroid axis when the
    /// centroids differ, else just in the middle of the index range.
    uint32_t median_split(uint32_t begin, uint32_t end, const Box4& centroids) {
        const uint32_t mid = begin + (end - begin) / 2;
        const V4 e = centroids.half_extent();
        int axis = 0;
        for (int k = 1; k < 3; ++k) {
            if (e[k] > e[axis]) axis = k;
        }
        if (e[axis] > 0.0f) {
            std::nth_element(refs_.data() + begin, refs_.data() + mid, refs_.data() + end,
                             [axis](const PrimRef& a, const PrimRef& b) {
                                 return a.centroid()[axis] < b.centroid()[axis];
                             });
        }
        return mid;
    }

    /// A leaf, or two leaves under a new interior node when the range mixes primitive types.
    void make_leaf(uint32_t index, uint32_t begin, uint32_t end) {
        uint32_t analytic = 0;
        for (uint32_t i = begin; i < end; ++i) analytic += refs_[i].analytic() ? 1u : 0u;
        const uint32_t n = end - begin;
        if (analytic == 0 || analytic == n) {
            nodes_[index].first = begin;
            nodes_[index].count = n | (analytic != 0 ? format::kLeafAnalyticBit : 0u);
            return;
        }
        std::stable_partition(refs_.data() + begin, refs_.data() + end,
                              [](const PrimRef& r) { return !r.analytic(); });
        const uint32_t mid = end - analytic;
        const uint32_t pair = allocate_pair();
        nodes_[index].first = pair;
        nodes_[index].count = 0;
        typed_leaf(pair, begin, mid, 0);
        typed_leaf(pair + 1, mid, end, format::kLeafAnalyticBit);
    }

    void typed_leaf(uint32_t index, uint32_t begin, uint32_t end, uint32_t bit) {
        Box4 box = Box4::empty(), centroids = Box4::empty();
        bounds(begin, end, box, centroids);
        nodes_[index].set_box(box);
        nodes_[index].first = begin;
        nodes_[index].count = (end - begin) | bit;
    }

    /// Full SAH sweep for small nodes: every split position of the centroid order on each axis.
    /// On success the range is left sorted along the chosen axis (stable: ties keep their order),
    /// so the split is at begin + bin. Degenerate centroids (all equal) give no split, as in the
    /// binned case.
    Split sweep_split(uint32_t begin, uint32_t end, const Box4& box, const Box4& centroids) {
        Split best;
        if (!(centroids.max_half_extent() > 0.0f)) return best;
        const float s = 1.0f / box.max_half_extent();
        if (!std::isfinite(s)) return best;
        const float node_area = box.scaled_area(s);
        if (!(node_area > 0.0f)) return best;
        const uint32_t n = end - begin;
        const PrimRef* refs = refs_.data() + begin;
        uint8_t order[3][kSweepMaxPrims];
        float best_cost = __builtin_huge_valf();
        for (int k = 0; k < 3; ++k) {
            float key[kSweepMaxPrims];
            uint8_t* o = order[k];
            for (uint32_t i = 0; i < n; ++i) {
                const float c = refs[i].centroid()[k];
                uint32_t j = i;
                for (; j > 0 && key[j - 1] > c; --j) { // stable insertion sort
                    key[j] = key[j - 1];
                    o[j] = o[j - 1];
                }
                key[j] = c;
                o[j] = static_cast<uint8_t>(i);
            }
            float right_cost[kSweepMaxPrims];
            Box4 acc = Box4::empty();
            for (uint32_t i = n - 1; i > 0; --i) {
                acc.grow(refs[o[i]].lo_xyz(), refs[o[i]].hi_xyz());
                right_cost[i] = acc.scaled_area(s) * static_cast<float>(n - i);
            }
            Box4 left = Box4::empty();
            for (uint32_t i = 1; i < n; ++i) {
                left.grow(refs[o[i - 1]].lo_xyz(), refs[o[i - 1]].hi_xyz());
                const float cost = left.scaled_area(s) * static_cast<float>(i) + right_cost[i];
                if (cost < best_cost) {
                    best_cost = cost;
                    best = {true, k, static_cast<int32_t>(i), true, 0.0f};
                }
            }
        }
        if (!best.valid) return best;
        best.cost = ct_ + ci_ * best_cost / node_area;
        PrimRef sorted[kSweepMaxPrims];
        for (uint32_t i = 0; i < n; ++i) sorted[i] = refs[order[best.axis][i]];
        std::copy(sorted, sorted + n, refs_.data() + begin);
        return best;
    }

    /// Binned SAH over all three axes. Invalid when no axis can be binned or the node has no area
    /// to weigh the children by.
    Split find_split(uint32_t begin, uint32_t end, const Box4& box, const Box4& centroids) const {
        Split best;
        const float s = 1.0f / box.max_half_extent();
        if (!std::isfinite(s)) return best;
        const float node_area = box.scaled_area(s);
        if (!(node_area > 0.0f)) return best;
        const BinMap map(centroids, bins_);
        if (!map.usable[0] && !map.usable[1] && !map.usable[2]) return best;

        Box4 bin_box[3][kMaxBins];
        uint32_t bin_count[3][kMaxBins];
        for (int k = 0; k < 3; ++k) {
            for (uint32_t i = 0; i < bins_; ++i) {
                bin_box[k][i] = Box4::empty();
                bin_count[k][i] = 0;
            }
        }
        for (uint32_t i = begin; i < end; ++i) {
            const PrimRef& r = refs_[i];
            const V4 lo = r.lo_xyz(), hi = r.hi_xyz();
            const V4i b = map.bins_of(r.centroid());
            for (int k = 0; k < 3; ++k) {
                bin_box[k][b[k]].grow(lo, hi);
                ++bin_count[k][b[k]];
            }
        }
        const uint32_t total = end - begin;
        float best_cost = __builtin_huge_valf();
        for (int k = 0; k < 3; ++k) {
            if (!map.usable[k]) continue;
            float right_cost[kMaxBins]; // area * count of bins [i, bins)
            Box4 acc = Box4::empty();
            uint32_t count = 0;
            for (uint32_t i = bins_ - 1; i > 0; --i) {
                acc.grow(bin_box[k][i]);
                count += bin_count[k][i];
                right_cost[i] = acc.scaled_area(s) * static_cast<float>(count);
            }
            Box4 left = Box4::empty();
            uint32_t left_count = 0;
            for (uint32_t i = 1; i < bins_; ++i) {
                left.grow(bin_box[k][i - 1]);
                left_count += bin_count[k][i - 1];
                if (left_count == 0 || left_count == total) continue;
                const float cost = left.scaled_area(s) * static_cast<float>(left_count) + right_cost[i];
                if (cost < best_cost) {
                    best_cost = cost;
                    best = {true, k, static_cast<int32_t>(i), false, 0.0f};
                }
            }
        }
        if (best.valid) best.cost = ct_ + ci_ * best_cost / node_area;
        return best;
    }

    std::vector<PrimRef>& refs_;
    std::unique_ptr<BuildNode[]> nodes_;
    std::atomic<uint32_t> next_node_;
    uint32_t bins_, leaf_size_;
    float ct_, ci_;
    TaskQueue tasks_;
    TaskQueue* queue_ = nullptr;
};

} // namespace kiln::compiler::bvh
