#include "compiler/bvh_sbvh.h"

#include "compiler/bvh_binned_sah.h"

#include <algorithm>
#include <cmath>
#include <utility>

namespace kiln::compiler::bvh {
namespace {

/// Box of the part of triangle `t` with a <= x_k <= b (empty when none). Crossing points get
/// their split coordinate exactly; their other coordinates are padded by a few ulps of their
/// magnitude, so the box never misses the clipped piece (the caller intersects it with the
/// reference's box, which is exact).
Box4 clip_triangle(const format::TrianglePositions& t, int k, float a, float b) {
    const V4 v[3] = {V4{t.p0[0], t.p0[1], t.p0[2], 0.0f}, V4{t.p1[0], t.p1[1], t.p1[2], 0.0f},
                     V4{t.p2[0], t.p2[1], t.p2[2], 0.0f}};
    Box4 box = Box4::empty();
    for (int e = 0; e < 3; ++e) {
        const V4 p = v[e], q = v[(e + 1) % 3];
        if (p[k] >= a && p[k] <= b) box.grow(p, p);
        for (const float plane : {a, b}) {
            if ((p[k] < plane && q[k] > plane) || (p[k] > plane && q[k] < plane)) {
                const float s = (plane - p[k]) / (q[k] - p[k]);
                V4 x = p + (q - p) * splat(s);
                const V4 mag = vmax(vmax(p, -p), vmax(q, -q));
                const V4 pad = mag * splat(0x1p-20f);
                V4 lo = x - pad, hi = x + pad;
                lo[k] = hi[k] = plane;
                box.grow(lo, hi);
            }
        }
    }
    return box;
}

bool box_empty(const Box4& b) { return !(b.lo[0] <= b.hi[0] && b.lo[1] <= b.hi[1] && b.lo[2] <= b.hi[2]); }

Box4 intersect(const Box4& a, const Box4& b) { return {vmax(a.lo, b.lo), vmin(a.hi, b.hi)}; }

/// One spatial split candidate.
struct SpatialSplit {
    bool valid = false;
    int axis = 0;
    float plane = 0.0f;
    float cost = 0.0f;
    uint32_t left_count = 0, right_count = 0;
    Box4 lbox = Box4::empty(), rbox = Box4::empty();
};

/// One object split candidate with its children's boxes.
struct ObjectSplit {
    Split split;
    Box4 lbox = Box4::empty(), rbox = Box4::empty();
};

class SbvhBuilder {
  public:
    SbvhBuilder(std::span<const format::TrianglePositions> triangles, const SbvhParams& p, NodeArena& arena,
                std::vector<PrimRef>& out)
        : triangles_(triangles), p_(p), nodes_(arena), out_(out) {}

    void build(std::vector<PrimRef> refs, int64_t budget) {
        budget_ = budget;
        Box4 box = Box4::empty(), cen = Box4::empty();
        ref_bounds(refs.data(), 0, static_cast<uint32_t>(refs.size()), box, cen);
        root_scale_ = 1.0f / box.max_half_extent();
        if (!std::isfinite(root_scale_)) root_scale_ = 1.0f;
        root_area_ = box.scaled_area(root_scale_);
        node(0, std::move(refs), box, cen, 0);
    }

  private:
    /// Triangle reference r clipped to a <= x_k <= b.
    PrimRef clip(const PrimRef& r, int k, float a, float b) const {
        Box4 c{r.lo, r.hi};
        if (!r.analytic()) c = clip_triangle(triangles_[r.id()], k, a, b);
        c.lo[k] = std::max(c.lo[k], a);
        c.hi[k] = std::min(c.hi[k], b);
        const Box4 res = intersect(c, Box4{r.lo_xyz(), r.hi_xyz()});
        PrimRef out = r;
        for (int i = 0; i < 3; ++i) {
            out.lo[i] = res.lo[i];
            out.hi[i] = res.hi[i];
        }
        return out;
    }

    ObjectSplit object_split(std::vector<PrimRef>& refs, const Box4& box, const Box4& cen) const {
        ObjectSplit os;
        const uint32_t n = static_cast<uint32_t>(refs.size());
        if (n <= kSweepMaxPrims) {
            os.split = sweep_split_small(refs.data(), 0, n, box, cen, p_.ct, p_.ci);
            if (os.split.valid) {
                Box4 c = Box4::empty();
                ref_bounds(refs.data(), 0, static_cast<uint32_t>(os.split.bin), os.lbox, c);
                ref_bounds(refs.data(), static_cast<uint32_t>(os.split.bin), n, os.rbox, c);
            }
            return os;
        }
        const BinMap map(cen, p_.bins);
        if (!map.usable[0] && !map.usable[1] && !map.usable[2]) return os;
        auto bins = std::make_unique<Bins[]>(2);
        bins[0].fill(map, refs.data(), 0, n, p_.bins, bins[1]);
        os.split = best_binned_split(bins[0], map, p_.bins, n, box, p_.ct, p_.ci);
        if (os.split.valid) {
            for (int32_t i = 0; i < static_cast<int32_t>(p_.bins); ++i) {
                (i < os.split.bin ? os.lbox : os.rbox).grow(bins[0].box[os.split.axis][i]);
            }
        }
        return os;
    }

    float plane_of(const Box4& box, int k, uint32_t i) const {
        if (i == p_.bins) return box.hi[k];
        const float w = box.hi[k] * 0.5f - box.lo[k] * 0.5f;
        return box.lo[k] + 2.0f * (w * (static_cast<float>(i) / static_cast<float>(p_.bins)));
    }

    SpatialSplit spatial_split(const std::vector<PrimRef>& refs, const Box4& box) const {
        SpatialSplit best;
        const float s = 1.0f / box.max_half_extent();
        if (!std::isfinite(s)) return best;
        const float node_area = box.scaled_area(s);
        if (!(node_area > 0.0f)) return best;
        const uint32_t n = static_cast<uint32_t>(refs.size());
        const uint32_t nb = p_.bins;
        std::vector<Box4> bin_box(nb);
        std::vector<uint32_t> enter(nb), exit(nb);
        std::vector<float> planes(nb + 1);
        float best_cost = __builtin_huge_valf();
        for (int k = 0; k < 3; ++k) {
            if (!(box.hi[k] > box.lo[k])) continue;
            for (uint32_t i = 0; i <= nb; ++i) planes[i] = plane_of(box, k, i);
            std::fill(bin_box.begin(), bin_box.end(), Box4::empty());
            std::fill(enter.begin(), enter.end(), 0u);
            std::fill(exit.begin(), exit.end(), 0u);
            auto bin_of = [&](float x) {
                const uint32_t b = static_cast<uint32_t>(std::upper_bound(planes.begin() + 1, planes.end() - 1, x) -
                                                         (planes.begin() + 1));
                return std::min(b, nb - 1);
            };
            for (const PrimRef& r : refs) {
                if (r.analytic()) { // never split: binned whole, by its centroid
                    const uint32_t b = bin_of(r.centroid()[k]);
                    bin_box[b].grow(r.lo_xyz(), r.hi_xyz());
                    ++enter[b];
                    ++exit[b];
                    continue;
                }
                const uint32_t b0 = bin_of(r.lo[k]), b1 = bin_of(r.hi[k]);
                if (b0 == b1) {
                    bin_box[b0].grow(r.lo_xyz(), r.hi_xyz());
                } else {
                    for (uint32_t b = b0; b <= b1; ++b) {
                        const PrimRef c = clip(r, k, planes[b], planes[b + 1]);
                        if (!box_empty(Box4{c.lo_xyz(), c.hi_xyz()})) bin_box[b].grow(c.lo_xyz(), c.hi_xyz());
                    }
                }
                ++enter[b0];
                ++exit[b1];
            }
            std::vector<float> right_cost(nb);
            std::vector<Box4> right_box(nb);
            std::vector<uint32_t> right_n(nb);
            Box4 acc = Box4::empty();
            uint32_t count = 0;
            for (uint32_t i = nb - 1; i > 0; --i) {
                acc.grow(bin_box[i]);
                count += exit[i];
                right_cost[i] = acc.scaled_area(s) * static_cast<float>(count);
                right_box[i] = acc;
                right_n[i] = count;
            }
            Box4 left = Box4::empty();
            uint32_t left_n = 0;
            for (uint32_t i = 1; i < nb; ++i) {
                left.grow(bin_box[i - 1]);
                left_n += enter[i - 1];
                if (left_n == 0 || right_n[i] == 0 || left_n >= n || right_n[i] >= n) continue;
                const float cost = left.scaled_area(s) * static_cast<float>(left_n) + right_cost[i];
                if (cost < best_cost) {
                    best_cost = cost;
                    best.valid = true;
                    best.axis = k;
                    best.plane = planes[i];
                    best.left_count = left_n;
                    best.right_count = right_n[i];
                    best.lbox = left;
                    best.rbox = right_box[i];
                }
            }
        }
        if (best.valid) best.cost = p_.ct + p_.ci * best_cost / node_area;
        return best;
    }

    /// Partitions by the spatial split with reference unsplitting (Stich et al., section 4.2):
    /// a straddling reference goes to one side only when that is cheaper than splitting it.
    void spatial_partition(const std::vector<PrimRef>& refs, const SpatialSplit& ss, std::vector<PrimRef>& L,
                           std::vector<PrimRef>& R) const {
        const int k = ss.axis;
        const float plane = ss.plane;
        Box4 lb = ss.lbox, rb = ss.rbox;
        float nl = static_cast<float>(ss.left_count), nr = static_cast<float>(ss.right_count);
        const float s = root_scale_;
        for (const PrimRef& r : refs) {
            if (r.hi[k] <= plane) {
                L.push_back(r);
            } else if (r.lo[k] >= plane) {
                R.push_back(r);
            } else {
                const PrimRef cl = clip(r, k, -__builtin_huge_valf(), plane);
                const PrimRef cr = clip(r, k, plane, __builtin_huge_valf());
                const bool l_ok = !box_empty(Box4{cl.lo_xyz(), cl.hi_xyz()});
                const bool r_ok = !box_empty(Box4{cr.lo_xyz(), cr.hi_xyz()});
                Box4 lr = lb, rr = rb;
                lr.grow(r.lo_xyz(), r.hi_xyz());
                rr.grow(r.lo_xyz(), r.hi_xyz());
                const float c_split = lb.scaled_area(s) * nl + rb.scaled_area(s) * nr;
                const float c_left = lr.scaled_area(s) * nl + rb.scaled_area(s) * (nr - 1.0f);
                const float c_right = lb.scaled_area(s) * (nl - 1.0f) + rr.scaled_area(s) * nr;
                if (r.analytic()) { // never duplicated: the side of its centroid, as binned
                    if (r.centroid()[k] < plane) {
                        L.push_back(r);
                        lb = lr;
                    } else {
                        R.push_back(r);
                        rb = rr;
                    }
                } else if (!r_ok || (l_ok && c_left < c_split && c_left <= c_right)) {
                    L.push_back(r);
                    lb = lr;
                    nr -= 1.0f;
                } else if (!l_ok || (c_right < c_split)) {
                    R.push_back(r);
                    rb = rr;
                    nl -= 1.0f;
                } else {
                    L.push_back(cl);
                    R.push_back(cr);
                }
            }
        }
    }

    void leaf(uint32_t index, std::vector<PrimRef>& refs) {
        const uint32_t start = static_cast<uint32_t>(out_.size());
        out_.insert(out_.end(), refs.begin(), refs.end());
        nodes_.make_leaf(index, out_.data(), start, static_cast<uint32_t>(out_.size()));
    }

    void node(uint32_t index, std::vector<PrimRef> refs, const Box4& box, const Box4& cen, uint32_t depth) {
        nodes_[index].set_box(box);
        const uint32_t n = static_cast<uint32_t>(refs.size());
        ObjectSplit os;
        SpatialSplit ss;
        if (sah_allowed(depth, n, p_.leaf_size) && n > 1) {
            os = object_split(refs, box, cen);
            float overlap = 1.0f;
            if (os.split.valid) {
                const Box4 o = intersect(os.lbox, os.rbox);
                overlap = box_empty(o) ? 0.0f : o.scaled_area(root_scale_) / root_area_;
            }
            if (overlap > p_.alpha && budget_ > 0) ss = spatial_split(refs, box);
            if (ss.valid && static_cast<int64_t>(ss.left_count) + ss.right_count - n > budget_) ss.valid = false;
        }
        const bool use_spatial = ss.valid && (!os.split.valid || ss.cost < os.split.cost);
        const float best = use_spatial ? ss.cost : os.split.valid ? os.split.cost : __builtin_huge_valf();
        if (n <= p_.leaf_size && best >= p_.ci * static_cast<float>(n)) {
            leaf(index, refs);
            return;
        }
        std::vector<PrimRef> L, R;
        if (use_spatial) {
            spatial_partition(refs, ss, L, R);
            if (L.empty() || R.empty()) {
                L.clear();
                R.clear();
            } else {
                budget_ -= static_cast<int64_t>(L.size() + R.size()) - n;
            }
        } else if (os.split.valid && os.split.sweep) {
            L.assign(refs.begin(), refs.begin() + os.split.bin);
            R.assign(refs.begin() + os.split.bin, refs.end());
        } else if (os.split.valid) {
            const BinMap map(cen, p_.bins);
            for (const PrimRef& r : refs) {
                (map.bins_of(r.centroid())[os.split.axis] < os.split.bin ? L : R).push_back(r);
            }
        }
        if (L.empty() || R.empty()) {
            L.clear();
            R.clear();
            const uint32_t mid = median_split(refs.data(), 0, n, cen);
            L.assign(refs.begin(), refs.begin() + mid);
            R.assign(refs.begin() + mid, refs.end());
        }
        std::vector<PrimRef>().swap(refs);
        Box4 lbox = Box4::empty(), lcen = Box4::empty(), rbox = Box4::empty(), rcen = Box4::empty();
        ref_bounds(L.data(), 0, static_cast<uint32_t>(L.size()), lbox, lcen);
        ref_bounds(R.data(), 0, static_cast<uint32_t>(R.size()), rbox, rcen);
        const uint32_t pair = nodes_.allocate_pair();
        nodes_.set_interior(index, pair);
        node(pair, std::move(L), lbox, lcen, depth + 1);
        node(pair + 1, std::move(R), rbox, rcen, depth + 1);
    }

    std::span<const format::TrianglePositions> triangles_;
    const SbvhParams& p_;
    NodeArena& nodes_;
    std::vector<PrimRef>& out_;
    int64_t budget_ = 0;
    float root_scale_ = 1.0f, root_area_ = 1.0f;
};

} // namespace

std::unique_ptr<NodeArena> build_sbvh(std::span<const format::TrianglePositions> triangles,
                                      std::span<const PrimRef> refs, const SbvhParams& params,
                                      std::vector<PrimRef>& leaf_refs) {
    const int64_t budget = static_cast<int64_t>(static_cast<double>(params.max_duplication) * static_cast<double>(refs.size()));
    const size_t max_refs = refs.size() + static_cast<size_t>(budget);
    auto arena = std::make_unique<NodeArena>(2 * max_refs + 2);
    leaf_refs.clear();
    leaf_refs.reserve(max_refs);
    SbvhBuilder builder(triangles, params, *arena, leaf_refs);
    builder.build(std::vector<PrimRef>(refs.begin(), refs.end()), budget);
    return arena;
}

} // namespace kiln::compiler::bvh
