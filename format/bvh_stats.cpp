#include "format/bvh_stats.h"
#include "format/parallel.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <numeric>
#include <string>

namespace kiln {

double box_surface_area(const float bounds_min[3], const float bounds_max[3]) {
    const double dx = std::max(0.0, double{bounds_max[0]} - double{bounds_min[0]});
    const double dy = std::max(0.0, double{bounds_max[1]} - double{bounds_min[1]});
    const double dz = std::max(0.0, double{bounds_max[2]} - double{bounds_min[2]});
    return 2.0 * (dx * dy + dy * dz + dz * dx);
}

Status compute_bvh_stats(std::span<const format::BvhNode> nodes, float traversal_cost,
                         float intersection_cost, BvhStats& out) {
    return compute_bvh_stats(nodes, 0, traversal_cost, intersection_cost, out);
}

Status compute_bvh_stats(std::span<const format::BvhNode> nodes, uint32_t root, float traversal_cost,
                         float intersection_cost, BvhStats& out) {
    out = BvhStats{};
    out.node_array_size = nodes.size();
    out.traversal_cost = traversal_cost;
    out.intersection_cost = intersection_cost;
    if (root >= nodes.size()) return Status::error("BvhNodes: root " + std::to_string(root) + " outside the node array");

    out.root_surface_area = box_surface_area(nodes[root].bounds_min, nodes[root].bounds_max);
    const double root_area = out.root_surface_area;
    std::vector<uint8_t> seen(nodes.size(), 0);
    struct Item {
        uint32_t node;
        uint32_t depth;
    };
    std::vector<Item> stack{{root, 0}};
    seen[root] = 1;
    double depth_sum = 0.0, weighted_depth_sum = 0.0, cost = 0.0;
    while (!stack.empty()) {
        const Item it = stack.back();
        stack.pop_back();
        const format::BvhNode& n = nodes[it.node];
        ++out.reachable_nodes;
        const double area = box_surface_area(n.bounds_min, n.bounds_max);
        const double weight = root_area > 0.0 ? area / root_area : 1.0;
        ++out.level_nodes[it.depth];
        out.level_area[it.depth] += weight;
        if (n.count == 0) {
            ++out.interior_nodes;
            out.sah_interior_term += weight;
            cost += double{traversal_cost} * weight;
            const uint64_t first = n.first;
            if (first < uint64_t{root} + 2 || first + 1 >= nodes.size()) {
                return Status::error("BvhNodes[" + std::to_string(it.node) + "]: child index " +
                                     std::to_string(first) + " out of range");
            }
            if (it.depth + 1 > format::kMaxBvhDepth) {
                return Status::error("BvhNodes[" + std::to_string(it.node) + "]: tree deeper than " +
                                     std::to_string(format::kMaxBvhDepth));
            }
            for (uint64_t child = first; child <= first + 1; ++child) {
                if (seen[child]) {
                    return Status::error("BvhNodes: node " + std::to_string(child) +
                                         " reached twice");
                }
                seen[child] = 1;
                stack.push_back({static_cast<uint32_t>(child), it.depth + 1});
            }
            continue;
        }
        const uint32_t size = n.count & format::kLeafCountMask;
        const bool analytic = (n.count & format::kLeafAnalyticBit) != 0;
        const bool instance = (n.count & format::kLeafInstanceBit) != 0;
        ++out.leaf_nodes;
        (analytic ? out.analytic_leaves : instance ? out.instance_leaves : out.triangle_leaves) += 1;
        (analytic ? out.analytic_refs : instance ? out.instance_refs : out.triangle_refs) += size;
        out.max_depth = std::max(out.max_depth, it.depth);
        out.max_leaf_size = std::max(out.max_leaf_size, size);
        ++out.leaf_size_histogram[std::min(size, kLeafHistogramBins - 1)];
        ++out.depth_histogram[it.depth];
        out.sah_leaf_term += static_cast<double>(size) * weight;
        depth_sum += it.depth;
        weighted_depth_sum += static_cast<double>(it.depth) * static_cast<double>(size);
        cost += double{intersection_cost} * static_cast<double>(size) * weight;
    }
    const uint64_t refs = out.triangle_refs + out.analytic_refs + out.instance_refs;
    if (out.leaf_nodes > 0) {
        out.mean_leaf_depth = depth_sum / static_cast<double>(out.leaf_nodes);
        out.mean_leaf_size = static_cast<double>(refs) / static_cast<double>(out.leaf_nodes);
    }
    if (refs > 0) out.mean_primitive_depth = weighted_depth_sum / static_cast<double>(refs);
    out.sah_cost = cost;
    for (double a : out.level_area) out.total_area += a;
    return Status::success();
}

double bvh_sah_cost(std::span<const format::BvhNode> nodes, float traversal_cost,
                    float intersection_cost) {
    BvhStats stats;
    if (!compute_bvh_stats(nodes, traversal_cost, intersection_cost, stats).ok()) return 0.0;
    return stats.sah_cost;
}

namespace {

struct P3 {
    double v[3];
};

/// Area of triangle t clipped to the box [lo, hi] (Sutherland-Hodgman against the six planes).
double clipped_area(const format::TrianglePositions& t, const float lo[3], const float hi[3]) {
    P3 poly[12], tmp[12];
    int n = 3;
    const float* src[3] = {t.p0, t.p1, t.p2};
    for (int i = 0; i < 3; ++i) {
        for (int k = 0; k < 3; ++k) poly[i].v[k] = src[i][k];
    }
    for (int k = 0; k < 3 && n > 0; ++k) {
        for (int side = 0; side < 2 && n > 0; ++side) {
            const double plane = side == 0 ? double{lo[k]} : double{hi[k]};
            auto inside = [&](const P3& p) { return side == 0 ? p.v[k] >= plane : p.v[k] <= plane; };
            int m = 0;
            for (int i = 0; i < n; ++i) {
                const P3& a = poly[i];
                const P3& b = poly[(i + 1) % n];
                const bool ia = inside(a), ib = inside(b);
                if (ia) tmp[m++] = a;
                if (ia != ib) {
                    const double s = (plane - a.v[k]) / (b.v[k] - a.v[k]);
                    P3 x;
                    for (int j = 0; j < 3; ++j) x.v[j] = a.v[j] + (b.v[j] - a.v[j]) * s;
                    x.v[k] = plane;
                    tmp[m++] = x;
                }
            }
            n = m;
            std::copy(tmp, tmp + n, poly);
        }
    }
    if (n < 3) return 0.0;
    double c[3] = {0.0, 0.0, 0.0};
    for (int i = 1; i + 1 < n; ++i) {
        const double e1[3] = {poly[i].v[0] - poly[0].v[0], poly[i].v[1] - poly[0].v[1], poly[i].v[2] - poly[0].v[2]};
        const double e2[3] = {poly[i + 1].v[0] - poly[0].v[0], poly[i + 1].v[1] - poly[0].v[1],
                              poly[i + 1].v[2] - poly[0].v[2]};
        c[0] += e1[1] * e2[2] - e1[2] * e2[1];
        c[1] += e1[2] * e2[0] - e1[0] * e2[2];
        c[2] += e1[0] * e2[1] - e1[1] * e2[0];
    }
    return 0.5 * std::sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]);
}

double triangle_area(const format::TrianglePositions& t) {
    const float inf = __builtin_huge_valf();
    const float lo[3] = {-inf, -inf, -inf}, hi[3] = {inf, inf, inf};
    return clipped_area(t, lo, hi);
}

bool overlaps(const format::BvhNode& n, const float lo[3], const float hi[3]) {
    for (int k = 0; k < 3; ++k) {
        if (lo[k] > n.bounds_max[k] || hi[k] < n.bounds_min[k]) return false;
    }
    return true;
}

} // namespace

std::vector<uint32_t> triangle_ids_by_position(std::span<const format::TrianglePositions> triangles) {
    std::vector<uint32_t> order(triangles.size());
    std::iota(order.begin(), order.end(), 0u);
    auto key_less = [&](uint32_t a, uint32_t b) {
        const int c = std::memcmp(&triangles[a], &triangles[b], sizeof(format::TrianglePositions));
        return c < 0 || (c == 0 && a < b);
    };
    std::sort(order.begin(), order.end(), key_less);
    std::vector<uint32_t> ids(triangles.size());
    for (size_t i = 0; i < order.size(); ++i) {
        const bool same = i > 0 && std::memcmp(&triangles[order[i]], &triangles[order[i - 1]],
                                               sizeof(format::TrianglePositions)) == 0;
        ids[order[i]] = same ? ids[order[i - 1]] : order[i];
    }
    return ids;
}

Status compute_bvh_epo(std::span<const format::BvhNode> nodes,
                       std::span<const format::TrianglePositions> triangles,
                       std::span<const uint32_t> leaf_triangle, float traversal_cost, float intersection_cost,
                       uint32_t threads, BvhEpo& out) {
    out = BvhEpo{};
    BvhStats stats;
    KILN_TRY(compute_bvh_stats(nodes, traversal_cost, intersection_cost, stats));
    const size_t nt = leaf_triangle.empty() ? triangles.size() : leaf_triangle.size();
    for (uint32_t t : leaf_triangle) {
        if (t >= triangles.size()) return Status::error("EPO: triangle index out of range");
    }
    // Leaf-order range [lo, hi) of triangles under every node (depth-first layout: contiguous).
    std::vector<uint32_t> range_lo(nodes.size(), 0), range_hi(nodes.size(), 0);
    {
        struct Item {
            uint32_t node;
            bool done;
        };
        std::vector<Item> stack{{0, false}};
        while (!stack.empty()) {
            const Item it = stack.back();
            stack.pop_back();
            const format::BvhNode& n = nodes[it.node];
            if (n.count != 0) {
                // Analytic and instance leaves hold no triangle of S: an empty range.
                const bool analytic = (n.count & (format::kLeafAnalyticBit | format::kLeafInstanceBit)) != 0;
                const uint32_t c = n.count & format::kLeafCountMask;
                if (!analytic && uint64_t{n.first} + c > nt) return Status::error("EPO: leaf outside the triangles");
                range_lo[it.node] = analytic ? 0xffffffffu : n.first;
                range_hi[it.node] = analytic ? 0u : n.first + c;
                continue;
            }
            if (it.done) {
                range_lo[it.node] = std::min(range_lo[n.first], range_lo[n.first + 1]);
                range_hi[it.node] = std::max(range_hi[n.first], range_hi[n.first + 1]);
                continue;
            }
            stack.push_back({it.node, true});
            stack.push_back({n.first, false});
            stack.push_back({n.first + 1, false});
        }
    }
    // Copies of each real triangle, grouped: copies[first[g] .. first[g + 1]) for group g.
    std::vector<uint32_t> copies(nt), group_first;
    if (leaf_triangle.empty()) {
        std::iota(copies.begin(), copies.end(), 0u);
        group_first.resize(nt + 1);
        std::iota(group_first.begin(), group_first.end(), 0u);
    } else {
        std::iota(copies.begin(), copies.end(), 0u);
        std::stable_sort(copies.begin(), copies.end(),
                         [&](uint32_t a, uint32_t b) { return leaf_triangle[a] < leaf_triangle[b]; });
        for (size_t i = 0; i < nt; ++i) {
            if (i == 0 || leaf_triangle[copies[i]] != leaf_triangle[copies[i - 1]]) {
                group_first.push_back(static_cast<uint32_t>(i));
            }
        }
        group_first.push_back(static_cast<uint32_t>(nt));
    }
    const uint32_t groups = static_cast<uint32_t>(group_first.size() - 1);
    out.unique_triangles = groups;
    constexpr uint32_t kChunk = 4096;
    const uint32_t chunks = std::max(1u, (groups + kChunk - 1) / kChunk);
    std::vector<double> part_area(chunks, 0.0), part_int(chunks, 0.0), part_leaf(chunks, 0.0);
    std::atomic<uint32_t> next{0};
    auto work = [&] {
        std::vector<uint32_t> stack;
        for (uint32_t c = next.fetch_add(1); c < chunks; c = next.fetch_add(1)) {
            double area_sum = 0.0, int_sum = 0.0, leaf_sum = 0.0;
            const uint32_t g_end = std::min(groups, (c + 1) * kChunk);
            for (uint32_t g = c * kChunk; g < g_end; ++g) {
                const uint32_t* cp = copies.data() + group_first[g];
                const uint32_t ncp = group_first[g + 1] - group_first[g];
                const format::TrianglePositions& t = triangles[leaf_triangle.empty() ? cp[0] : leaf_triangle[cp[0]]];
                area_sum += triangle_area(t);
                float lo[3], hi[3];
                for (int k = 0; k < 3; ++k) {
                    lo[k] = std::min({t.p0[k], t.p1[k], t.p2[k]});
                    hi[k] = std::max({t.p0[k], t.p1[k], t.p2[k]});
                }
                stack.assign(1, 0u);
                while (!stack.empty()) {
                    const uint32_t ni = stack.back();
                    stack.pop_back();
                    const format::BvhNode& n = nodes[ni];
                    if (!overlaps(n, lo, hi)) continue;
                    bool contains = false;
                    for (uint32_t i = 0; i < ncp && !contains; ++i) {
                        contains = cp[i] >= range_lo[ni] && cp[i] < range_hi[ni];
                    }
                    if (!contains) {
                        const double a = clipped_area(t, n.bounds_min, n.bounds_max);
                        if (n.count == 0) {
                            int_sum += a;
                        } else {
                            leaf_sum += a * static_cast<double>(n.count & format::kLeafCountMask);
                        }
                    }
                    if (n.count == 0) {
                        stack.push_back(n.first);
                        stack.push_back(n.first + 1);
                    }
                }
            }
            part_area[c] = area_sum;
            part_int[c] = int_sum;
            part_leaf[c] = leaf_sum;
        }
    };
    const uint32_t nthreads = std::max(1u, std::min(threads, chunks));
    format::run_on_threads(nthreads, [&](uint32_t) { work(); });
    for (uint32_t c = 0; c < chunks; ++c) {
        out.scene_area += part_area[c];
        out.interior_term += part_int[c];
        out.leaf_term += part_leaf[c];
    }
    if (out.scene_area > 0.0) {
        out.interior_term /= out.scene_area;
        out.leaf_term /= out.scene_area;
    }
    out.epo_cost = double{traversal_cost} * out.interior_term + double{intersection_cost} * out.leaf_term;
    return Status::success();
}

} // namespace kiln
