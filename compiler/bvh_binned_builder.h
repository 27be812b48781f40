#pragma once
/// \file
/// The binned-SAH tree builder over PrimRefs (internal to the compiler; used by bvh_builder.cpp):
/// Wald, "On fast Construction of SAH-based Bounding Volume Hierarchies", 2007. Centroid bins on
/// all three axes (dense per-axis arrays; the children's boxes come from the bins), an in-place
/// partition that only gathers the children's centroid bounds, the exact presorted sweep of
/// bvh_small_subtree.h below kSmallMaxPrims, task-parallel subtrees, data-parallel binning and
/// partitioning of the top nodes, a depth guard that falls back to median splits. Records every
/// subtree's node count for the parallel emitter. The tree never depends on the thread count.

#include "compiler/bvh_binned_sah.h"
#include "compiler/bvh_build_types.h"
#include "compiler/bvh_small_subtree.h"
#include "compiler/bvh_task_queue.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <memory>
#include <thread>
#include <utility>
#include <vector>

namespace kiln::compiler::bvh {

/// Per-axis bins, axis k's at [k * bins, (k + 1) * bins) of each array (dense, so that axes do
/// not alias each other in the store buffer the way 8 KiB-strided arrays do). While binning, lane
/// 3 of a bin's box.lo counts the refs added since the last flush (a float: one vector add instead
/// of a separate counter update, exact below 2^24, flushed well before); `count` holds the rest.
struct DenseBins {
    Box4 box[3 * kMaxBins];
    uint32_t count[3 * kMaxBins];

    /// Refs binned between flushes (far below 2^24, where float counts stop being exact).
    static constexpr uint32_t kFlushPrims = 1u << 22;

    void clear(uint32_t bins) {
        for (uint32_t i = 0; i < 3 * bins; ++i) {
            box[i] = Box4::empty();
            box[i].lo[3] = 0.0f;
            count[i] = 0;
        }
    }
    /// Moves the lane-3 counts into `count`.
    void flush(uint32_t bins) {
        for (uint32_t i = 0; i < 3 * bins; ++i) {
            count[i] += static_cast<uint32_t>(box[i].lo[3]);
            box[i].lo[3] = 0.0f;
        }
    }
    /// Merges flushed bins into flushed bins.
    void merge(const DenseBins& o, uint32_t bins) {
        for (uint32_t i = 0; i < 3 * bins; ++i) {
            box[i].grow(o.box[i]);
            count[i] += o.count[i];
        }
    }
    /// Bins refs[begin, end) into *this (cleared first).
    void fill(const BinMap& map, const PrimRef* refs, uint32_t begin, uint32_t end, uint32_t bins,
              DenseBins& scratch) {
        clear(bins);
        scratch.clear(bins);
        accumulate(map, refs, begin, end, bins, scratch);
        merge(scratch, bins);
    }
    /// Adds refs[begin, end) to *this and `scratch` (odd and even refs apart, so that runs of refs
    /// in the same bin do not wait on each other's stores) and flushes both; clears neither.
    void accumulate(const BinMap& map, const PrimRef* refs, uint32_t begin, uint32_t end, uint32_t bins,
                    DenseBins& scratch) {
        const int32_t b = static_cast<int32_t>(bins);
        const V4i offset = V4i{0, b, 2 * b, 0};
        const V4 keep_count = reinterpret_cast<V4>(V4i{0, 0, 0, 0x7f800000}); // +inf in lane 3
        const V4 one = V4{0.0f, 0.0f, 0.0f, 1.0f};
        auto add = [&](DenseBins& d, const PrimRef& r) {
            const V4 lo = r.lo_xyz(), hi = r.hi_xyz();
            const V4i i = map.bins_of(lo * splat(0.5f) + hi * splat(0.5f)) + offset;
            const V4 lo_count = reinterpret_cast<V4>(reinterpret_cast<V4i>(lo) | reinterpret_cast<V4i>(keep_count));
            for (int k = 0; k < 3; ++k) {
                Box4& x = d.box[i[k]];
                x.lo = vmin(x.lo, lo_count) + one;
                x.hi = vmax(x.hi, hi);
            }
        };
        while (begin < end) {
            const uint32_t block_end = end - begin > kFlushPrims ? begin + kFlushPrims : end;
            uint32_t i = begin;
            for (; i + 1 < block_end; i += 2) {
                add(*this, refs[i]);
                add(scratch, refs[i + 1]);
            }
            if (i < block_end) add(*this, refs[i]);
            flush(bins);
            scratch.flush(bins);
            begin = block_end;
        }
    }
};

/// The binned-SAH split over one node (box `box`) and the boxes of its two sides (unions of the
/// bins on each side: exactly the bounds of the refs that go there). Invalid when no axis can be
/// binned or the node has no area to weigh the children by.
inline Split best_dense_split(const DenseBins& b, const BinMap& map, uint32_t bins, uint32_t total,
                              const Box4& box, float ct, float ci, Box4& lbox, Box4& rbox) {
    Split best;
    const float s = 1.0f / box.max_half_extent();
    if (!std::isfinite(s)) return best;
    const float node_area = box.scaled_area(s);
    if (!(node_area > 0.0f)) return best;
    float best_cost = __builtin_huge_valf();
    for (int k = 0; k < 3; ++k) {
        if (!map.usable[k]) continue;
        const Box4* bx = b.box + k * bins;
        const uint32_t* bc = b.count + k * bins;
        float right_cost[kMaxBins]; // area * count of bins [i, bins)
        Box4 acc = Box4::empty();
        uint32_t count = 0;
        for (uint32_t i = bins - 1; i > 0; --i) {
            acc.grow(bx[i]);
            count += bc[i];
            right_cost[i] = acc.scaled_area(s) * static_cast<float>(count);
        }
        Box4 left = Box4::empty();
        uint32_t left_count = 0;
        for (uint32_t i = 1; i < bins; ++i) {
            left.grow(bx[i - 1]);
            left_count += bc[i - 1];
            if (left_count == 0 || left_count == total) continue;
            const float cost = left.scaled_area(s) * static_cast<float>(left_count) + right_cost[i];
            if (cost < best_cost) {
                best_cost = cost;
                best = {true, k, static_cast<int32_t>(i), false, 0.0f};
            }
        }
    }
    if (!best.valid) return best;
    best.cost = ct + ci * best_cost / node_area;
    lbox = rbox = Box4::empty();
    const Box4* bx = b.box + best.axis * bins;
    for (uint32_t i = 0; i < bins; ++i) (static_cast<int32_t>(i) < best.bin ? lbox : rbox).grow(bx[i]);
    lbox.lo = xyz(lbox.lo);
    rbox.lo = xyz(rbox.lo);
    return best;
}

/// Centroid bounds of both sides of a partition.
struct CentroidSides {
    Box4 l = Box4::empty(), r = Box4::empty();
    void merge(const CentroidSides& o) {
        l.grow(o.l);
        r.grow(o.r);
    }
};

/// The side test of a binned split as one compare: a centroid's bin along `axis` is below `bin`
/// exactly when (c * 0.5 - cmin / 2) * scale < bin (the bin index is that value truncated and
/// clamped to [0, bins), and 1 <= bin < bins), computed with BinMap's operations.
struct SideTest {
    float cmin_half, scale, bin;
    int axis;
    SideTest(const BinMap& map, const Split& split)
        : cmin_half(map.cmin_half[split.axis]), scale(map.scale[split.axis]),
          bin(static_cast<float>(split.bin)), axis(split.axis) {}
    bool left(V4 centroid) const { return (centroid[axis] * 0.5f - cmin_half) * scale < bin; }
};

/// Two-pointer in-place partition of refs[begin, end), gathering both sides' centroid bounds.
inline uint32_t partition_centroids(PrimRef* refs, uint32_t begin, uint32_t end, const SideTest& t,
                                    CentroidSides& cs) {
    uint32_t i = begin, j = end;
    Box4 l = cs.l, r = cs.r;
    for (;;) {
        V4 ci = V4{}, cj = V4{};
        while (i < j && t.left(ci = refs[i].centroid())) {
            l.grow(ci, ci);
            ++i;
        }
        while (i < j && !t.left(cj = refs[j - 1].centroid())) {
            r.grow(cj, cj);
            --j;
        }
        if (i >= j) break;
        // refs[i] goes right, refs[j - 1] goes left.
        std::swap(refs[i], refs[j - 1]);
        l.grow(cj, cj);
        r.grow(ci, ci);
        ++i;
        --j;
    }
    cs.l = l;
    cs.r = r;
    return i;
}

class BinnedSahBuilder {
  public:
    /// Extra effort where the SAH weight is. A node's weight is its surface area over the root's
    /// (the chance that a ray entering the root enters it too). A node of at least kFineShare
    /// gets one bin per kPrimsPerBin refs (from the configured count up to kMaxBinScale times it)
    /// and, up to kSmallMaxPrims refs, the exact sweep; every other node gets the configured bins
    /// and the exact sweep up to kSmallExactPrims. On the 12 bench/bvh inputs this keeps the SAH
    /// cost at or below Embree's binned builder (a single heavy 54-triangle node of the drone
    /// model is worth 3 %) at the build speed of plain 16 bins (docs/bvh.md).
    static constexpr float kFineShare = 0.01f;
    static constexpr uint32_t kPrimsPerBin = 8;
    static constexpr uint32_t kMaxBinScale = 4;

    /// Builds over refs[0, n); the arena must hold arena_nodes(n, threads) nodes.
    /// `full_sweep`: evaluate every split position of the sorted centroids on each axis instead
    /// of bins (the quality reference; O(n log n) per node).
    BinnedSahBuilder(PrimRef* refs, uint32_t n, NodeArena& arena, uint32_t bins, uint32_t leaf_size, float ct,
                     float ci, bool full_sweep = false)
        : refs_(refs), n_(n), nodes_(arena), sizes_(big_array<uint32_t>(arena.capacity())),
          bins_(bins), leaf_size_(leaf_size), ct_(ct), ci_(ci), full_sweep_(full_sweep) {}

    /// Arena nodes a build over n refs on `threads` threads needs: 2 n + 2 for the tree, and one
    /// PairCursor block per thread that may be left partly unused.
    static size_t arena_nodes(uint32_t n, uint32_t threads) {
        return 2 * size_t{n} + 2 + size_t{std::max(threads, 1u)} * PairCursor::kBlockNodes;
    }

    /// Builds the whole tree; the arena's node 0 is the root.
    void build(uint32_t threads) {
        threads_ = std::max(threads, 1u);
        cursors_.assign(threads_, PairCursor(nodes_));
        Box4 box = Box4::empty(), centroids = Box4::empty();
        parallel_bounds(0, n_, box, centroids);
        root_scale_ = 1.0f / box.max_half_extent();
        root_area_ = box.scaled_area(root_scale_);
        if (!std::isfinite(root_scale_) || !(root_area_ > 0.0f)) root_area_ = __builtin_huge_valf();
        if (threads > 1 && n_ > kParallelMinPrims) {
            queue_ = &tasks_;
            tasks_.push([this, box, centroids](uint32_t w) { build_node(0, 0, n_, 0, box, centroids, cursors_[w]); });
            tasks_.run(threads_);
        } else {
            build_node(0, 0, n_, 0, box, centroids, cursors_[0]);
        }
        complete_size(0);
    }

    /// Nodes in the subtree of build node `index` (itself included); valid for the root, for every
    /// node made by build_node and for the nodes below those that are not leaves of a small
    /// subtree (read only from the top down, stopping at small subtrees).
    const uint32_t* subtree_sizes() const { return sizes_.get(); }

  private:
    /// Whether a node with `box` carries enough SAH weight for the finer split search (kFineShare).
    /// Areas are taken in the root's scale (Box4::scaled_area), so that the same mesh at 2^100 or
    /// 2^-100 gets the same tree; false for every node when the root has no finite area.
    bool fine(const Box4& box) const { return box.scaled_area(root_scale_) >= kFineShare * root_area_; }

    /// Bins per axis for a node of n refs: the configured count, or for a fine() node one per
    /// kPrimsPerBin refs within [configured, kMaxBinScale x configured] (binning is linear in n,
    /// clearing and sweeping linear in the bins: more bins cost little on large nodes).
    uint32_t node_bins(uint32_t n, bool fine_node) const {
        if (!fine_node) return bins_;
        return std::clamp(n / kPrimsPerBin, bins_, std::min(bins_ * kMaxBinScale, kMaxBins));
    }

    bool data_parallel(uint32_t n, uint32_t depth) const {
        // Only the top levels, where there are fewer subtrees than threads.
        return threads_ > 1 && n >= kDataParallelMinPrims && (1u << std::min(depth, 31u)) < threads_;
    }

    void parallel_bounds(uint32_t begin, uint32_t end, Box4& box, Box4& centroids) const {
        const uint32_t n = end - begin;
        const uint32_t chunks = std::max(1u, n / kChunkPrims);
        if (threads_ <= 1 || chunks == 1) {
            ref_bounds(refs_, begin, end, box, centroids);
            return;
        }
        std::vector<SideBounds> part(chunks);
        parallel_chunks(threads_, chunks, [&](uint32_t c) {
            const uint32_t b = begin + static_cast<uint32_t>(uint64_t{n} * c / chunks);
            const uint32_t e = begin + static_cast<uint32_t>(uint64_t{n} * (c + 1) / chunks);
            ref_bounds(refs_, b, e, part[c].lbox, part[c].lcen);
        });
        for (const SideBounds& p : part) {
            box.grow(p.lbox);
            centroids.grow(p.lcen);
        }
    }

    /// Subtree sizes of the nodes whose right child was built as a task (recorded as 0).
    uint32_t complete_size(uint32_t index) {
        if (sizes_[index] != 0) return sizes_[index];
        const uint32_t pair = nodes_[index].first;
        const uint32_t left = complete_size(pair);
        return sizes_[index] = 1 + left + complete_size(pair + 1);
    }

    /// Builds node `index` over refs[begin, end); returns its subtree's node count, or 0 when a
    /// task builds part of it (complete_size fills those in afterwards). `pairs`: the running
    /// worker's allocator.
    uint32_t build_node(uint32_t index, uint32_t begin, uint32_t end, uint32_t depth, const Box4& box,
                        const Box4& centroids, PairCursor& pairs) {
        nodes_[index].set_box(box);
        const uint32_t n = end - begin;
        const bool fine_node = fine(box);
        if (n <= kSmallExactPrims || (n <= kSmallMaxPrims && fine_node)) {
            return sizes_[index] = SmallSubtree::build(refs_, begin, end, depth, index, nodes_, pairs, leaf_size_, ct_, ci_);
        }
        const bool dp = data_parallel(n, depth);
        const uint32_t bins = node_bins(n, fine_node);
        const BinMap map(centroids, bins);
        Split split;
        SideBounds sb;
        if (sah_allowed(depth, n, leaf_size_)) {
            split = full_sweep_ ? sweep_split_full(begin, end, box, centroids)
                                : find_split(begin, end, box, map, bins, dp, sb.lbox, sb.rbox);
        }
        if (n <= leaf_size_ && (!split.valid || split.cost >= ci_ * static_cast<float>(n))) {
            nodes_.make_leaf(index, refs_, begin, end, pairs);
            return sizes_[index] = nodes_.leaf_subtree_nodes(index);
        }
        uint32_t mid = begin;
        if (split.valid && split.sweep) {
            mid = begin + static_cast<uint32_t>(split.bin);
            ref_bounds(refs_, begin, mid, sb.lbox, sb.lcen);
            ref_bounds(refs_, mid, end, sb.rbox, sb.rcen);
        } else if (split.valid) {
            const SideTest test(map, split);
            CentroidSides cs;
            // The chunked partition's order depends on the chunking alone: used for every node this
            // large, whatever the thread count, and run on several threads only at the top.
            mid = n >= kDataParallelMinPrims ? parallel_partition(begin, end, test, cs, dp ? threads_ : 1)
                                             : partition_centroids(refs_, begin, end, test, cs);
            sb.lcen = cs.l;
            sb.rcen = cs.r;
        }
        if (mid == begin || mid == end) {
            mid = median_split(refs_, begin, end, centroids);
            sb = SideBounds{};
            ref_bounds(refs_, begin, mid, sb.lbox, sb.lcen);
            ref_bounds(refs_, mid, end, sb.rbox, sb.rcen);
        }
        const uint32_t pair = pairs.allocate_pair();
        nodes_.set_interior(index, pair);
        if (queue_ != nullptr && end - mid > kParallelMinPrims) {
            queue_->push([this, pair, mid, end, depth, sb](uint32_t w) {
                build_node(pair + 1, mid, end, depth + 1, sb.rbox, sb.rcen, cursors_[w]);
            });
            build_node(pair, begin, mid, depth + 1, sb.lbox, sb.lcen, pairs);
            return sizes_[index] = 0;
        }
        const uint32_t left = build_node(pair, begin, mid, depth + 1, sb.lbox, sb.lcen, pairs);
        const uint32_t right = build_node(pair + 1, mid, end, depth + 1, sb.rbox, sb.rcen, pairs);
        return sizes_[index] = left != 0 && right != 0 ? 1 + left + right : 0;
    }

    /// Exact SAH over every split position of the centroid order on each axis (ties by id, so
    /// the order is unique). Leaves refs[begin, end) sorted along the chosen axis.
    Split sweep_split_full(uint32_t begin, uint32_t end, const Box4& box, const Box4& centroids) {
        Split best;
        if (!(centroids.max_half_extent() > 0.0f)) return best;
        const float s = 1.0f / box.max_half_extent();
        if (!std::isfinite(s)) return best;
        const float node_area = box.scaled_area(s);
        if (!(node_area > 0.0f)) return best;
        const uint32_t n = end - begin;
        PrimRef* r = refs_ + begin;
        std::vector<float> right(n);
        float best_cost = __builtin_huge_valf();
        auto by_axis = [](int k) {
            return [k](const PrimRef& a, const PrimRef& b) {
                const float ca = a.centroid()[k], cb = b.centroid()[k];
                return ca < cb || (ca == cb && a.id() < b.id()) ||
                       (ca == cb && a.id() == b.id() && a.analytic() < b.analytic());
            };
        };
        for (int k = 0; k < 3; ++k) {
            std::sort(r, r + n, by_axis(k));
            Box4 acc = Box4::empty();
            for (uint32_t i = n - 1; i > 0; --i) {
                acc.grow(r[i].lo_xyz(), r[i].hi_xyz());
                right[i] = acc.scaled_area(s) * static_cast<float>(n - i);
            }
            Box4 left = Box4::empty();
            for (uint32_t i = 1; i < n; ++i) {
                left.grow(r[i - 1].lo_xyz(), r[i - 1].hi_xyz());
                const float cost = left.scaled_area(s) * static_cast<float>(i) + right[i];
                if (cost < best_cost) {
                    best_cost = cost;
                    best = {true, k, static_cast<int32_t>(i), true, 0.0f};
                }
            }
        }
        if (!best.valid) return best;
        if (best.axis != 2) std::sort(r, r + n, by_axis(best.axis));
        best.cost = ct_ + ci_ * best_cost / node_area;
        return best;
    }

    Split find_split(uint32_t begin, uint32_t end, const Box4& box, const BinMap& map, uint32_t bins, bool dp,
                     Box4& lbox, Box4& rbox) const {
        if (!map.usable[0] && !map.usable[1] && !map.usable[2]) return Split{};
        const uint32_t n = end - begin;
        if (!dp) {
            DenseBins dense, scratch;
            dense.fill(map, refs_, begin, end, bins, scratch);
            return best_dense_split(dense, map, bins, n, box, ct_, ci_, lbox, rbox);
        }
        // One pair of bin sets per thread: counts and min/max merge exactly in any order, so which
        // thread bins which chunk does not change the bins.
        const uint32_t chunks = std::max(1u, n / kChunkPrims);
        const uint32_t workers = std::min(chunks, threads_);
        std::vector<DenseBins> part(2 * size_t{workers});
        std::atomic<uint32_t> next{0};
        auto work = [&](uint32_t w) {
            DenseBins& mine = part[2 * w];
            DenseBins& scratch = part[2 * w + 1];
            mine.clear(bins);
            scratch.clear(bins);
            for (uint32_t c = next.fetch_add(1); c < chunks; c = next.fetch_add(1)) {
                const uint32_t b = begin + static_cast<uint32_t>(uint64_t{n} * c / chunks);
                const uint32_t e = begin + static_cast<uint32_t>(uint64_t{n} * (c + 1) / chunks);
                mine.accumulate(map, refs_, b, e, bins, scratch);
            }
            mine.merge(scratch, bins);
        };
        format::run_on_threads(workers, work);
        for (uint32_t w = 1; w < workers; ++w) part[0].merge(part[2 * w], bins);
        return best_dense_split(part[0], map, bins, n, box, ct_, ci_, lbox, rbox);
    }

    /// Data-parallel partition with a result that depends only on the chunking: each chunk is
    /// partitioned in place, then the right-side refs left of the split point trade places, in
    /// index order, with the left-side refs right of it.
    uint32_t parallel_partition(uint32_t begin, uint32_t end, const SideTest& test, CentroidSides& cs,
                                uint32_t threads) {
        const uint32_t n = end - begin;
        const uint32_t chunks = std::max(1u, n / kChunkPrims);
        std::vector<uint32_t> cb(chunks + 1), cm(chunks);
        for (uint32_t c = 0; c <= chunks; ++c) cb[c] = begin + static_cast<uint32_t>(uint64_t{n} * c / chunks);
        std::vector<CentroidSides> part(chunks);
        parallel_chunks(threads, chunks, [&](uint32_t c) {
            cm[c] = partition_centroids(refs_, cb[c], cb[c + 1], test, part[c]);
        });
        uint32_t mid = begin;
        for (uint32_t c = 0; c < chunks; ++c) {
            mid += cm[c] - cb[c];
            cs.merge(part[c]);
        }
        // Misplaced: right refs [cm[c], cb[c+1]) below mid, left refs [cb[c], cm[c]) at or above mid.
        uint32_t rc = 0, ri = cm[0]; // cursor over right refs below mid
        uint32_t lc = 0, li = cb[0]; // cursor over left refs at or above mid
        auto next_right = [&]() -> bool {
            for (;;) {
                if (rc >= chunks) return false;
                const uint32_t hi = std::min(cb[rc + 1], mid);
                if (ri < hi) return true;
                if (++rc < chunks) ri = cm[rc];
            }
        };
        auto next_left = [&]() -> bool {
            for (;;) {
                if (lc >= chunks) return false;
                const uint32_t lo = std::max(cb[lc], mid);
                if (li < lo) li = lo;
                if (li < cm[lc]) return true;
                if (++lc < chunks) li = cb[lc];
            }
        };
        while (next_right() && next_left()) std::swap(refs_[ri++], refs_[li++]);
        return mid;
    }

    PrimRef* refs_;
    uint32_t n_;
    NodeArena& nodes_;
    std::unique_ptr<uint32_t[], BigArrayFree> sizes_;
    uint32_t bins_, leaf_size_;
    float root_scale_ = 1.0f, root_area_ = 0.0f; ///< the root's scale and scaled area (fine())
    float ct_, ci_;
    bool full_sweep_;
    uint32_t threads_ = 1;
    std::vector<PairCursor> cursors_; ///< one per worker
    TaskQueue tasks_;
    TaskQueue* queue_ = nullptr;
};

} // namespace kiln::compiler::bvh
