#pragma once
/// \file
/// The binned-SAH build over PrimRefs (internal to the compiler; used by bvh_builder.cpp):
/// Wald, "On fast Construction of SAH-based Bounding Volume Hierarchies", 2007. Centroid bins on
/// all three axes, an exact sweep for small nodes, task-parallel subtrees, data-parallel binning
/// and partitioning of the top nodes, a depth guard that falls back to median splits.

#include "compiler/bvh_build_types.h"
#include "compiler/bvh_task_queue.h"
#include "format/kiln_format.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <utility>
#include <vector>

namespace kiln::compiler::bvh {

/// Subtrees with more primitives than this become their own task.
inline constexpr uint32_t kParallelMinPrims = 16 * 1024;
/// Nodes with at least this many primitives bin and partition data-parallel (top levels only).
inline constexpr uint32_t kDataParallelMinPrims = 128 * 1024;
/// Chunk of a data-parallel pass. Fixed (never derived from the thread count): the partition's
/// result depends on the chunking, and must not depend on the threads.
inline constexpr uint32_t kChunkPrims = 32 * 1024;
inline constexpr uint32_t kMaxBins = 256;
/// Nodes this small are split by a full SAH sweep over sorted centroids instead of bins: cheaper
/// than clearing and sweeping the bins, and exact.
inline constexpr uint32_t kSweepMaxPrims = 16;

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
    int32_t bin = 0;    ///< PrimRefs whose bin is < bin go left (sweep: how many go left)
    bool sweep = false; ///< found by sweep_split: sorted by centroid along `axis`, split at `bin`
    float cost = 0.0f;  ///< C_t + C_i * (A_L N_L + A_R N_R) / A
};

/// Per-axis bin boxes and counts.
struct Bins {
    Box4 box[3][kMaxBins];
    uint32_t count[3][kMaxBins];

    void clear(uint32_t bins) {
        for (int k = 0; k < 3; ++k) {
            for (uint32_t i = 0; i < bins; ++i) {
                box[k][i] = Box4::empty();
                count[k][i] = 0;
            }
        }
    }
    void add(const BinMap& map, const PrimRef& r) {
        const V4 lo = r.lo_xyz(), hi = r.hi_xyz();
        const V4i b = map.bins_of(r.centroid());
        for (int k = 0; k < 3; ++k) {
            box[k][b[k]].grow(lo, hi);
            ++count[k][b[k]];
        }
    }
    void merge(const Bins& o, uint32_t bins) {
        for (int k = 0; k < 3; ++k) {
            for (uint32_t i = 0; i < bins; ++i) {
                box[k][i].grow(o.box[k][i]);
                count[k][i] += o.count[k][i];
            }
        }
    }
    /// Bins refs[begin, end) into *this (cleared first). Odd and even primitives go to two bin
    /// sets, so that runs of primitives in the same bin do not wait on each other's stores.
    void fill(const BinMap& map, const PrimRef* refs, uint32_t begin, uint32_t end, uint32_t bins, Bins& scratch) {
        clear(bins);
        scratch.clear(bins);
        uint32_t i = begin;
        for (; i + 1 < end; i += 2) {
            add(map, refs[i]);
            scratch.add(map, refs[i + 1]);
        }
        if (i < end) add(map, refs[i]);
        merge(scratch, bins);
    }
};

/// Sides of one partitioned range: bounds and centroid bounds of each side.
struct SideBounds {
    Box4 lbox = Box4::empty(), lcen = Box4::empty(), rbox = Box4::empty(), rcen = Box4::empty();
    void merge(const SideBounds& o) {
        lbox.grow(o.lbox);
        lcen.grow(o.lcen);
        rbox.grow(o.rbox);
        rcen.grow(o.rcen);
    }
};

/// The binned-SAH split of `bins` over one node (box `box`); invalid when no axis can be binned
/// or the node has no area to weigh the children by.
inline Split best_binned_split(const Bins& b, const BinMap& map, uint32_t bins, uint32_t total, const Box4& box,
                               float ct, float ci) {
    Split best;
    const float s = 1.0f / box.max_half_extent();
    if (!std::isfinite(s)) return best;
    const float node_area = box.scaled_area(s);
    if (!(node_area > 0.0f)) return best;
    float best_cost = __builtin_huge_valf();
    for (int k = 0; k < 3; ++k) {
        if (!map.usable[k]) continue;
        float right_cost[kMaxBins]; // area * count of bins [i, bins)
        Box4 acc = Box4::empty();
        uint32_t count = 0;
        for (uint32_t i = bins - 1; i > 0; --i) {
            acc.grow(b.box[k][i]);
            count += b.count[k][i];
            right_cost[i] = acc.scaled_area(s) * static_cast<float>(count);
        }
        Box4 left = Box4::empty();
        uint32_t left_count = 0;
        for (uint32_t i = 1; i < bins; ++i) {
            left.grow(b.box[k][i - 1]);
            left_count += b.count[k][i - 1];
            if (left_count == 0 || left_count == total) continue;
            const float cost = left.scaled_area(s) * static_cast<float>(left_count) + right_cost[i];
            if (cost < best_cost) {
                best_cost = cost;
                best = {true, k, static_cast<int32_t>(i), false, 0.0f};
            }
        }
    }
    if (best.valid) best.cost = ct + ci * best_cost / node_area;
    return best;
}

/// Full SAH sweep for small nodes (n <= kSweepMaxPrims): every split position of the centroid
/// order on each axis. On success refs[begin, end) is left sorted along the chosen axis (stable),
/// so the split is at begin + bin. Degenerate centroids (all equal) give no split.
inline Split sweep_split_small(PrimRef* all, uint32_t begin, uint32_t end, const Box4& box, const Box4& centroids,
                               float ct, float ci) {
    Split best;
    if (!(centroids.max_half_extent() > 0.0f)) return best;
    const float s = 1.0f / box.max_half_extent();
    if (!std::isfinite(s)) return best;
    const float node_area = box.scaled_area(s);
    if (!(node_area > 0.0f)) return best;
    const uint32_t n = end - begin;
    const PrimRef* refs = all + begin;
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
    best.cost = ct + ci * best_cost / node_area;
    PrimRef sorted[kSweepMaxPrims];
    for (uint32_t i = 0; i < n; ++i) sorted[i] = refs[order[best.axis][i]];
    std::copy(sorted, sorted + n, all + begin);
    return best;
}

/// Two-pointer partition of refs[begin, end) by split bin, accumulating both sides' bounds.
inline uint32_t partition_range(PrimRef* refs, uint32_t begin, uint32_t end, const BinMap& map, const Split& split,
                                SideBounds& sb) {
    const int axis = split.axis;
    const int32_t bin = split.bin;
    auto left_of = [&](const PrimRef& r) { return map.bins_of(r.centroid())[axis] < bin; };
    auto add = [](const PrimRef& r, Box4& b, Box4& c) {
        b.grow(r.lo_xyz(), r.hi_xyz());
        const V4 ce = r.centroid();
        c.grow(ce, ce);
    };
    uint32_t i = begin, j = end;
    for (;;) {
        while (i < j && left_of(refs[i])) add(refs[i++], sb.lbox, sb.lcen);
        while (i < j && !left_of(refs[j - 1])) add(refs[--j], sb.rbox, sb.rcen);
        if (i >= j) break;
        std::swap(refs[i], refs[j - 1]);
        add(refs[i++], sb.lbox, sb.lcen);
        add(refs[--j], sb.rbox, sb.rcen);
    }
    return i;
}

class BinnedSahBuilder {
  public:
    /// Builds over refs[0, n); the arena must hold 2 n + 2 nodes.
    /// `full_sweep`: evaluate every split position of the sorted centroids on each axis instead
    /// of bins (the quality reference; O(n log n) per node).
    BinnedSahBuilder(PrimRef* refs, uint32_t n, NodeArena& arena, uint32_t bins, uint32_t leaf_size, float ct,
                     float ci, bool full_sweep = false)
        : refs_(refs), n_(n), nodes_(arena), bins_(bins), leaf_size_(leaf_size), ct_(ct), ci_(ci),
          full_sweep_(full_sweep) {}

    /// Builds the whole tree; the arena's node 0 is the root.
    void build(uint32_t threads) {
        threads_ = threads;
        Box4 box = Box4::empty(), centroids = Box4::empty();
        parallel_bounds(0, n_, box, centroids);
        if (threads > 1 && n_ > kParallelMinPrims) {
            queue_ = &tasks_;
            tasks_.push([this, box, centroids] { build_node(0, 0, n_, 0, box, centroids); });
            tasks_.run(threads);
        } else {
            build_node(0, 0, n_, 0, box, centroids);
        }
    }

  private:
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

    void build_node(uint32_t index, uint32_t begin, uint32_t end, uint32_t depth, const Box4& box,
                    const Box4& centroids) {
        nodes_[index].set_box(box);
        const uint32_t n = end - begin;
        const bool dp = data_parallel(n, depth);
        Split split;
        if (sah_allowed(depth, n, leaf_size_) && n > 1) {
            if (n <= kSweepMaxPrims) {
                split = sweep_split_small(refs_, begin, end, box, centroids, ct_, ci_);
            } else if (full_sweep_) {
                split = sweep_split_full(begin, end, box, centroids);
            } else {
                split = find_split(begin, end, box, centroids, dp);
            }
        }
        if (n <= leaf_size_ && (!split.valid || split.cost >= ci_ * static_cast<float>(n))) {
            nodes_.make_leaf(index, refs_, begin, end);
            return;
        }
        SideBounds sb;
        uint32_t mid = begin;
        if (split.valid && split.sweep) {
            mid = begin + static_cast<uint32_t>(split.bin);
            ref_bounds(refs_, begin, mid, sb.lbox, sb.lcen);
            ref_bounds(refs_, mid, end, sb.rbox, sb.rcen);
        } else if (split.valid) {
            const BinMap map(centroids, bins_);
            // The chunked partition's order depends on the chunking alone: used for every node this
            // large, whatever the thread count, and run on several threads only at the top.
            mid = n >= kDataParallelMinPrims ? parallel_partition(begin, end, map, split, sb, dp ? threads_ : 1)
                                             : partition_range(refs_, begin, end, map, split, sb);
        }
        if (mid == begin || mid == end) {
            mid = median_split(refs_, begin, end, centroids);
            sb = SideBounds{};
            ref_bounds(refs_, begin, mid, sb.lbox, sb.lcen);
            ref_bounds(refs_, mid, end, sb.rbox, sb.rcen);
        }
        const uint32_t pair = nodes_.allocate_pair();
        nodes_.set_interior(index, pair);
        if (queue_ != nullptr && end - mid > kParallelMinPrims) {
            queue_->push([this, pair, mid, end, depth, sb] {
                build_node(pair + 1, mid, end, depth + 1, sb.rbox, sb.rcen);
            });
            build_node(pair, begin, mid, depth + 1, sb.lbox, sb.lcen);
        } else {
            build_node(pair, begin, mid, depth + 1, sb.lbox, sb.lcen);
            build_node(pair + 1, mid, end, depth + 1, sb.rbox, sb.rcen);
        }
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
                return ca < cb || (ca == cb && a.id() < b.id()) || (ca == cb && a.id() == b.id() && a.analytic() < b.analytic());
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

    Split find_split(uint32_t begin, uint32_t end, const Box4& box, const Box4& centroids, bool dp) const {
        const BinMap map(centroids, bins_);
        if (!map.usable[0] && !map.usable[1] && !map.usable[2]) return Split{};
        const uint32_t n = end - begin;
        if (!dp) {
            Bins bins, scratch;
            bins.fill(map, refs_, begin, end, bins_, scratch);
            return best_binned_split(bins, map, bins_, n, box, ct_, ci_);
        }
        const uint32_t chunks = std::max(1u, n / kChunkPrims);
        std::vector<Bins> part(2 * size_t{chunks});
        parallel_chunks(threads_, chunks, [&](uint32_t c) {
            const uint32_t b = begin + static_cast<uint32_t>(uint64_t{n} * c / chunks);
            const uint32_t e = begin + static_cast<uint32_t>(uint64_t{n} * (c + 1) / chunks);
            part[2 * c].fill(map, refs_, b, e, bins_, part[2 * c + 1]);
        });
        for (uint32_t c = 1; c < chunks; ++c) part[0].merge(part[2 * c], bins_);
        return best_binned_split(part[0], map, bins_, n, box, ct_, ci_);
    }

    /// Data-parallel partition with a result that depends only on the chunking: each chunk is
    /// partitioned in place, then the right-side refs left of the split point trade places, in
    /// index order, with the left-side refs right of it.
    uint32_t parallel_partition(uint32_t begin, uint32_t end, const BinMap& map, const Split& split, SideBounds& sb,
                                uint32_t threads) {
        const uint32_t n = end - begin;
        const uint32_t chunks = std::max(1u, n / kChunkPrims);
        std::vector<uint32_t> cb(chunks + 1), cm(chunks);
        for (uint32_t c = 0; c <= chunks; ++c) cb[c] = begin + static_cast<uint32_t>(uint64_t{n} * c / chunks);
        std::vector<SideBounds> part(chunks);
        parallel_chunks(threads, chunks, [&](uint32_t c) {
            cm[c] = partition_range(refs_, cb[c], cb[c + 1], map, split, part[c]);
        });
        uint32_t mid = begin;
        for (uint32_t c = 0; c < chunks; ++c) {
            mid += cm[c] - cb[c];
            sb.merge(part[c]);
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
    uint32_t bins_, leaf_size_;
    float ct_, ci_;
    bool full_sweep_;
    uint32_t threads_ = 1;
    TaskQueue tasks_;
    TaskQueue* queue_ = nullptr;
};

} // namespace kiln::compiler::bvh
