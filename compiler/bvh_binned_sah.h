#pragma once
/// \file
/// Binned-SAH building blocks over PrimRefs (internal to the compiler): Wald, "On fast
/// Construction of SAH-based Bounding Volume Hierarchies", 2007. Bin maps, per-axis bins, the
/// binned split, an exact sweep for small nodes and a two-pointer partition, shared by the SBVH
/// builder (bvh_sbvh.cpp); the binned tree builder itself is bvh_binned_builder.h.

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

} // namespace kiln::compiler::bvh
