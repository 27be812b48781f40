#include "format/bvh_stats.h"

#include <algorithm>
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
    out = BvhStats{};
    out.node_array_size = nodes.size();
    out.traversal_cost = traversal_cost;
    out.intersection_cost = intersection_cost;
    if (nodes.empty()) return Status::error("BvhNodes: empty node array");

    out.root_surface_area = box_surface_area(nodes[0].bounds_min, nodes[0].bounds_max);
    const double root_area = out.root_surface_area;
    std::vector<uint8_t> seen(nodes.size(), 0);
    struct Item {
        uint32_t node;
        uint32_t depth;
    };
    std::vector<Item> stack{{0, 0}};
    seen[0] = 1;
    double depth_sum = 0.0, weighted_depth_sum = 0.0, cost = 0.0;
    while (!stack.empty()) {
        const Item it = stack.back();
        stack.pop_back();
        const format::BvhNode& n = nodes[it.node];
        ++out.reachable_nodes;
        const double area = box_surface_area(n.bounds_min, n.bounds_max);
        const double weight = root_area > 0.0 ? area / root_area : 1.0;
        if (n.count == 0) {
            ++out.interior_nodes;
            cost += double{traversal_cost} * weight;
            const uint64_t first = n.first;
            if (first < 2 || first + 1 >= nodes.size()) {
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
        ++out.leaf_nodes;
        (analytic ? out.analytic_leaves : out.triangle_leaves) += 1;
        (analytic ? out.analytic_refs : out.triangle_refs) += size;
        out.max_depth = std::max(out.max_depth, it.depth);
        out.max_leaf_size = std::max(out.max_leaf_size, size);
        ++out.leaf_size_histogram[std::min(size, kLeafHistogramBins - 1)];
        depth_sum += it.depth;
        weighted_depth_sum += static_cast<double>(it.depth) * static_cast<double>(size);
        cost += double{intersection_cost} * static_cast<double>(size) * weight;
    }
    const uint64_t refs = out.triangle_refs + out.analytic_refs;
    if (out.leaf_nodes > 0) {
        out.mean_leaf_depth = depth_sum / static_cast<double>(out.leaf_nodes);
        out.mean_leaf_size = static_cast<double>(refs) / static_cast<double>(out.leaf_nodes);
    }
    if (refs > 0) out.mean_primitive_depth = weighted_depth_sum / static_cast<double>(refs);
    out.sah_cost = cost;
    return Status::success();
}

double bvh_sah_cost(std::span<const format::BvhNode> nodes, float traversal_cost,
                    float intersection_cost) {
    BvhStats stats;
    if (!compute_bvh_stats(nodes, traversal_cost, intersection_cost, stats).ok()) return 0.0;
    return stats.sah_cost;
}

} // namespace kiln
