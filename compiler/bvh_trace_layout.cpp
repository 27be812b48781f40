#include "compiler/bvh_trace_layout.h"

#include <cstdint>
#include <limits>

namespace kiln::compiler {

namespace {

using format::BvhNode;
using format::TraceNode;

/// Writes binary node `n` (the child) into slot `slot` of `out`; `trace_index` maps interior
/// binary nodes to trace nodes.
void set_child(TraceNode& out, int slot, const BvhNode& n, uint32_t child_trace_index) {
    for (int k = 0; k < 3; ++k) {
        out.child_min[slot][k] = n.bounds_min[k];
        out.child_max[slot][k] = n.bounds_max[k];
    }
    if (n.count == 0) {
        out.child[slot] = child_trace_index;
        out.count[slot] = 0;
    } else {
        out.child[slot] = format::kTraceLeafBit | n.first;
        out.count[slot] = n.count;
    }
}

} // namespace

std::vector<TraceNode> build_trace_nodes(std::span<const BvhNode> binary) {
    std::vector<TraceNode> out;
    if (binary.empty()) return out;
    if (binary[0].count != 0) { // the whole tree is one leaf: it and an empty child
        TraceNode node{};
        set_child(node, 0, binary[0], 0);
        for (int k = 0; k < 3; ++k) {
            node.child_min[1][k] = std::numeric_limits<float>::infinity();
            node.child_max[1][k] = -std::numeric_limits<float>::infinity();
        }
        node.child[1] = format::kTraceLeafBit;
        node.count[1] = 0;
        out.push_back(node);
        return out;
    }
    // Trace node of each interior binary node: its rank among interior nodes in binary order. The
    // binary order is depth-first with children after their parent, so the ranks keep that order.
    std::vector<uint32_t> trace_index(binary.size(), format::kNone);
    uint32_t interior = 0;
    for (size_t i = 0; i < binary.size(); ++i) {
        if (i != 1 && binary[i].count == 0) trace_index[i] = interior++;
    }
    out.resize(interior);
    for (size_t i = 0; i < binary.size(); ++i) {
        if (trace_index[i] == format::kNone) continue;
        const uint32_t first = binary[i].first;
        TraceNode& node = out[trace_index[i]];
        for (int s = 0; s < 2; ++s) set_child(node, s, binary[first + s], trace_index[first + s]);
    }
    return out;
}

} // namespace kiln::compiler
