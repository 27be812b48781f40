#include "runtime/cpu/cpu_bvh.h"

#include <algorithm>
#include <string>
#include <utility>

namespace kiln::cpu {

/// Marks CollapseNode::run_count when the subtree is not one run of triangles.
constexpr uint32_t kNoRun = UINT32_MAX;

/// What the SAH-driven collapse knows of one binary node's subtree, computed children first.
/// cost[i] is the least cost of the subtree spread over at most i + 1 slots of the wide node
/// above it, each slot a leaf or a wide node (Ylitie, Karras and Laine, "Efficient Incoherent Ray
/// Traversal on GPUs Using Compressed Wide BVHs", HPG 2017, with the costs of cpu_bvh.h).
struct CollapseNode {
    float cost[kCpuWideWidth];
    /// The subtree's primitives when they are one run of at most kMergedLeafMax triangles (the
    /// builder's depth-first order makes sibling leaves adjacent), else run_count is kNoRun.
    uint32_t run_first, run_count;
    bool valid;   ///< children in range and after the node, all the way down
    bool as_leaf; ///< in one slot, the subtree is cheaper as one leaf than as a wide node
    /// An analytic leaf that costs less split into leaves of one primitive: its primitive count
    /// (from that many slots on it is split, cost[] counts it so), else 0.
    uint8_t split_slots;
};
static_assert(sizeof(CollapseNode) == 44, "docs/bvh.md gives the collapse's memory per node");

namespace {

/// Largest surface area the costs use: a valid file's boxes may span most of the float range, and
/// their float area would be +inf (or NaN for a flat box, inf * 0), which would make every cost
/// compare equal. Capped, a sum over any tree of fewer than 2^32 nodes stays finite.
constexpr double kMaxCostArea = 1e25;

float surface_area(const format::BvhNode& n) {
    const double dx = double{n.bounds_max[0]} - double{n.bounds_min[0]};
    const double dy = double{n.bounds_max[1]} - double{n.bounds_min[1]};
    const double dz = double{n.bounds_max[2]} - double{n.bounds_min[2]};
    return static_cast<float>(std::min(dx * dy + dy * dz + dz * dx, kMaxCostArea));
}

/// A slot no ray enters: every slab distance pair is (+inf, -inf) or (-inf, +inf) reversed.
void clear_slot(CpuWideNode& node, uint32_t slot) {
    for (uint32_t a = 0; a < 3; ++a) {
        node.box[kBoxLoX + a][slot] = kInfinity;
        node.box[kBoxHiX + a][slot] = -kInfinity;
    }
    node.child[slot] = 0;
    node.count[slot] = 0;
}

void set_slot_box(CpuWideNode& node, uint32_t slot, const format::BvhNode& n) {
    for (uint32_t a = 0; a < 3; ++a) {
        node.box[kBoxLoX + a][slot] = n.bounds_min[a];
        node.box[kBoxHiX + a][slot] = n.bounds_max[a];
    }
}

/// Most primitives of a leaf made from a small binary subtree (one 8-lane triangle test).
constexpr uint32_t kMergedLeafMax = 8;

/// The least cost of an interior node's two subtrees `a` and `b` spread over at most `slots`
/// slots, and how many of them go to `a` (`split`).
float distribute_cost(const CollapseNode& a, const CollapseNode& b, uint32_t slots,
                      uint32_t& split) {
    float best = kInfinity;
    split = 1;
    for (uint32_t k = 1; k < slots; ++k) {
        const float c = a.cost[k - 1] + b.cost[slots - k - 1];
        if (c < best) {
            best = c;
            split = k;
        }
    }
    return best;
}

/// The run of triangles `n`'s subtree is when its children's runs `a` and `b` are adjacent and
/// together fit one leaf (analytic and instance leaves are never merged: their tests cost more
/// than the boxes that cull them).
void merge_runs(const CollapseNode& a, const CollapseNode& b, CollapseNode& n) {
    n.run_count = kNoRun;
    if (a.run_count == kNoRun || b.run_count == kNoRun ||
        b.run_first != a.run_first + a.run_count || a.run_count + b.run_count > kMergedLeafMax)
        return;
    n.run_first = a.run_first;
    n.run_count = a.run_count + b.run_count;
}

/// The surface area of analytic primitive `i`'s world bounds.
float analytic_area(const SceneView& scene, uint32_t i) {
    format::BvhNode n{};
    for (uint32_t a = 0; a < 3; ++a) {
        n.bounds_min[a] = scene.analytics[i].bounds_min[a];
        n.bounds_max[a] = scene.analytics[i].bounds_max[a];
    }
    return surface_area(n);
}

/// An analytic leaf of one primitive: the slot's count.
constexpr uint32_t kSingleAnalytic = format::kLeafAnalyticBit | 1u;

/// The cost of analytic leaf `leaf` split into leaves of one primitive, each in a slot whose box
/// is its world bounds; kInfinity when it cannot be split (more primitives than a node's slots,
/// or out of range: such a file fails validation).
float split_leaf_cost(const SceneView& scene, const format::BvhNode& leaf) {
    const uint32_t count = leaf.count & format::kLeafCountMask;
    if ((leaf.count & format::kLeafAnalyticBit) == 0u || count < 2 || count > kCpuWideWidth ||
        leaf.first > scene.analytic_count || count > scene.analytic_count - leaf.first)
        return kInfinity;
    float cost = 0.0f;
    for (uint32_t i = leaf.first; i < leaf.first + count; ++i)
        cost += analytic_area(scene, i) * wide_leaf_cost(kSingleAnalytic);
    return cost;
}

/// A leaf's costs: the same in any number of slots, except that an analytic leaf given as many
/// slots as it has primitives is split where that costs less (each primitive then costs its own
/// bounds' area instead of the leaf's).
CollapseNode collapse_leaf(const SceneView& scene, const format::BvhNode& leaf) {
    CollapseNode c{};
    c.valid = true;
    c.as_leaf = true;
    const bool triangles = (leaf.count & ~format::kLeafCountMask) == 0u;
    c.run_first = leaf.first;
    c.run_count = triangles && leaf.count <= kMergedLeafMax ? leaf.count : kNoRun;
    const float cost = surface_area(leaf) * wide_leaf_cost(leaf.count);
    const float split = split_leaf_cost(scene, leaf);
    if (split < cost)
        c.split_slots = static_cast<uint8_t>(leaf.count & format::kLeafCountMask);
    for (uint32_t k = 0; k < kCpuWideWidth; ++k)
        c.cost[k] = c.split_slots != 0 && k + 1 >= c.split_slots ? split : cost;
    return c;
}

CollapseNode collapse_interior(const format::BvhNode& n, const CollapseNode& a,
                               const CollapseNode& b) {
    CollapseNode c{};
    c.valid = a.valid && b.valid;
    if (!c.valid)
        return c;
    merge_runs(a, b, c);
    uint32_t split;
    const float area = surface_area(n);
    const float node = area * kWideNodeCost + distribute_cost(a, b, kCpuWideWidth, split);
    const float leaf = c.run_count == kNoRun ? kInfinity : area * wide_leaf_cost(c.run_count);
    c.as_leaf = c.run_count != kNoRun && leaf <= node; // never a leaf without its run of primitives
    c.cost[0] = c.as_leaf ? leaf : node;
    for (uint32_t i = 1; i < kCpuWideWidth; ++i)
        c.cost[i] = std::min(c.cost[i - 1], distribute_cost(a, b, i + 1, split));
    return c;
}

/// CollapseNodes of every binary node, last index first: children come after their parent in
/// BvhNodes, which build() checks through `valid` before following a link.
std::vector<CollapseNode> collapse_costs(const SceneView& scene) {
    std::vector<CollapseNode> out(scene.node_count);
    for (uint32_t i = scene.node_count; i-- > 0;) {
        const format::BvhNode& n = scene.nodes[i];
        if (n.count != 0)
            out[i] = collapse_leaf(scene, n);
        else if (n.first > i && n.first < scene.node_count - 1) // no n.first + 1: it may wrap
            out[i] = collapse_interior(n, out[n.first], out[n.first + 1]);
        else
            out[i] = CollapseNode{};
    }
    return out;
}

/// One child of a wide node being gathered: a binary node, and its run of primitives when it is
/// a leaf slot (`split`: an analytic leaf given a slot for each of its primitives).
struct Gathered {
    uint32_t binary;
    bool is_leaf;
    bool split;
    format::BvhNode leaf;
};

/// Binary node `i` gathered into `slots` slots.
Gathered gathered(const SceneView& scene, const std::vector<CollapseNode>& costs, uint32_t i,
                  uint32_t slots) {
    const CollapseNode& c = costs[i];
    Gathered g{i, c.as_leaf, c.split_slots != 0 && slots >= c.split_slots, scene.nodes[i]};
    if (g.is_leaf && scene.nodes[i].count == 0) {
        g.leaf.first = c.run_first;
        g.leaf.count = c.run_count;
    }
    return g;
}

/// Appends the slots of binary node `i`'s subtree spread over at most `slots` slots, as the
/// costs chose: fewer slots when they cost no more, else the split of the slots between its two
/// children that gave cost[slots - 1].
void gather_slots(const SceneView& scene, const std::vector<CollapseNode>& costs, uint32_t i,
                  uint32_t slots, Gathered* out, uint32_t& size) {
    const CollapseNode& c = costs[i];
    for (; slots > 1 && scene.nodes[i].count == 0; --slots) {
        const uint32_t a = scene.nodes[i].first;
        uint32_t split;
        if (distribute_cost(costs[a], costs[a + 1], slots, split) != c.cost[slots - 1])
            continue;
        gather_slots(scene, costs, a, split, out, size);
        gather_slots(scene, costs, a + 1, slots - split, out, size);
        return;
    }
    out[size++] = gathered(scene, costs, i, slots);
}

/// The binary descendants of interior node `parent` that become one wide node's children.
uint32_t gather_children(const SceneView& scene, const std::vector<CollapseNode>& costs,
                         uint32_t parent, Gathered (&out)[kCpuWideWidth]) {
    const uint32_t a = scene.nodes[parent].first;
    uint32_t split, size = 0;
    distribute_cost(costs[a], costs[a + 1], kCpuWideWidth, split);
    gather_slots(scene, costs, a, split, out, size);
    gather_slots(scene, costs, a + 1, kCpuWideWidth - split, out, size);
    return size;
}

/// Writes leaf `g` into `node` from slot `slot` on (advanced past it): one slot with the binary
/// leaf's box, or a split analytic leaf's primitives in order (or a lone one), a slot each with
/// its world bounds.
void set_leaf_slots(const SceneView& scene, const Gathered& g, CpuWideNode& node, uint32_t& slot) {
    // A leaf of one analytic primitive gets its bounds too (the builder's leaf box is them):
    // the traversal counts on that box for every such slot (cpu_traverse_avx2.cpp).
    const bool single = g.leaf.count == kSingleAnalytic && g.leaf.first < scene.analytic_count;
    if (!g.split && !single) {
        set_slot_box(node, slot, scene.nodes[g.binary]);
        node.child[slot] = g.leaf.first;
        node.count[slot++] = g.leaf.count;
        return;
    }
    const uint32_t count = g.leaf.count & format::kLeafCountMask;
    for (uint32_t i = g.leaf.first; i < g.leaf.first + count; ++i, ++slot) {
        for (uint32_t a = 0; a < 3; ++a) {
            node.box[kBoxLoX + a][slot] = scene.analytics[i].bounds_min[a];
            node.box[kBoxHiX + a][slot] = scene.analytics[i].bounds_max[a];
        }
        node.child[slot] = i;
        node.count[slot] = kSingleAnalytic;
    }
}

uint32_t used_slots(const CpuWideNode& node) {
    uint32_t n = 0;
    while (n < kCpuWideWidth && !(node.box[kBoxLoX][n] > node.box[kBoxHiX][n]))
        ++n;
    return n;
}

/// The nodes reachable from `roots`, renumbered depth first (each root's index is updated).
std::vector<CpuWideNode> compact(const std::vector<CpuWideNode>& nodes,
                                 std::vector<uint32_t*> roots) {
    std::vector<CpuWideNode> out;
    out.reserve(nodes.size());
    for (uint32_t* root : roots) {
        std::vector<std::pair<uint32_t, uint32_t>> work{
            {*root, 0}}; // (old node, slot of the parent to fix)
        std::vector<uint32_t> parents{UINT32_MAX};
        *root = static_cast<uint32_t>(out.size());
        while (!work.empty()) {
            const auto [old, slot] = work.back();
            const uint32_t parent = parents.back();
            work.pop_back();
            parents.pop_back();
            const uint32_t index = static_cast<uint32_t>(out.size());
            out.push_back(nodes[old]);
            if (parent != UINT32_MAX)
                out[parent].child[slot] = index;
            const uint32_t n = used_slots(nodes[old]);
            for (uint32_t s = n; s-- > 0;) {
                if (nodes[old].count[s] != 0)
                    continue;
                work.emplace_back(nodes[old].child[s], s);
                parents.push_back(index);
            }
        }
    }
    return out;
}

} // namespace

bool cpu_has_avx2() {
#if defined(KILN_CPU_HAVE_AVX2)
    return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
#else
    return false;
#endif
}

bool wide_bvh_pays(const SceneView& scene) {
    const bool one_leaf = scene.node_count != 0 && scene.nodes[0].count != 0;
    return !one_leaf || scene.blas_count != 0;
}

float wide_leaf_cost(uint32_t count) {
    const uint32_t n = count & format::kLeafCountMask;
    if ((count & ~format::kLeafCountMask) != 0u)
        return static_cast<float>(n); // analytic and instance leaves: a scalar test each
    const uint32_t tests = (n + kMergedLeafMax - 1) / kMergedLeafMax;
    const uint32_t blocks = (n + kTriangleBlockLanes - 1) / kTriangleBlockLanes;
    return static_cast<float>(tests) * kWideLeafTestCost +
           static_cast<float>(blocks) * kWideLeafBlockCost;
}

namespace {

/// The index of the node under `i` (or `i`) whose children are out of range or before it.
uint32_t first_malformed(const SceneView& scene, const std::vector<CollapseNode>& costs,
                         uint32_t i) {
    for (;;) {
        const uint32_t a = scene.nodes[i].first;
        if (scene.nodes[i].count != 0 || a <= i || a >= scene.node_count - 1)
            return i;
        i = costs[a].valid ? a + 1 : a;
    }
}

} // namespace

Status CpuWideBvh::collapse(const SceneView& scene, const std::vector<CollapseNode>& costs,
                            uint32_t binary_root, uint32_t& wide_root) {
    if (!costs[binary_root].valid) {
        return Status::error("CPU wide BVH: BvhNodes[" +
                             std::to_string(first_malformed(scene, costs, binary_root)) +
                             "] has children out of range or before it");
    }
    wide_root = static_cast<uint32_t>(nodes_.size());
    nodes_.emplace_back();
    if (costs[binary_root].as_leaf) { // the whole tree is one leaf: one slot holds it
        const Gathered root = gathered(scene, costs, binary_root, kCpuWideWidth);
        for (uint32_t s = 0; s < kCpuWideWidth; ++s)
            clear_slot(nodes_[wide_root], s);
        uint32_t slot = 0;
        set_leaf_slots(scene, root, nodes_[wide_root], slot);
        return Status::success();
    }
    struct Work {
        uint32_t binary, wide, depth;
    };
    std::vector<Work> work{{binary_root, wide_root, 1}};
    while (!work.empty()) {
        const Work w = work.back();
        work.pop_back();
        if (w.depth > format::kMaxBvhDepth)
            return Status::error("CPU wide BVH: the tree is deeper than 64 levels");
        Gathered children[kCpuWideWidth];
        const uint32_t n = gather_children(scene, costs, w.binary, children);
        for (uint32_t s = 0; s < kCpuWideWidth; ++s)
            clear_slot(nodes_[w.wide], s);
        // Split leaves take a slot per primitive: the costs gave them that many, so all fit.
        uint32_t slot = 0;
        for (uint32_t k = 0; k < n; ++k) {
            if (children[k].is_leaf) {
                set_leaf_slots(scene, children[k], nodes_[w.wide], slot);
                continue;
            }
            set_slot_box(nodes_[w.wide], slot, scene.nodes[children[k].binary]);
            const uint32_t child = static_cast<uint32_t>(nodes_.size());
            nodes_.emplace_back();
            nodes_[w.wide].child[slot++] = child;
            work.push_back({children[k].binary, child, w.depth + 1});
        }
    }
    return Status::success();
}

namespace {

/// Blocks of a leaf of `count` triangles.
uint32_t blocks_of(uint32_t count) {
    return (count + kTriangleBlockLanes - 1) / kTriangleBlockLanes;
}

/// Leaf triangles [first, first + count) as TriangleBlock4s from `out` on.
void fill_triangle_blocks(const SceneView& scene, uint32_t first, uint32_t count,
                          TriangleBlock4* out) {
    for (uint32_t base = 0; base < count; base += kTriangleBlockLanes, ++out) {
        out->first = first + base;
        for (uint32_t l = 0; l < kTriangleBlockLanes; ++l) {
            const uint32_t i = first + (base + l < count ? base + l : count - 1);
            const format::TrianglePositions& t = scene.triangle_positions[i];
            const float* corners[3] = {t.p0, t.p1, t.p2};
            for (uint32_t c = 0; c < 3; ++c)
                for (uint32_t a = 0; a < 3; ++a)
                    out->corner[c][a][l] = corners[c][a];
        }
    }
}

} // namespace

/// Copies every triangle leaf's triangles into blocks, in leaf order (a ray that visits nodes in
/// depth-first order then reads blocks forward), and points the leaf slots at them. Counted first
/// so the array is allocated once (it is the size of TrianglePositions or more).
void CpuWideBvh::build_triangle_blocks(const SceneView& scene) {
    size_t total = 0;
    for (const CpuWideNode& node : nodes_)
        for (uint32_t s = 0; s < kCpuWideWidth; ++s)
            if (is_triangle_leaf(node.count[s]))
                total += blocks_of(node.count[s] & format::kLeafCountMask);
    blocks_.assign(total, TriangleBlock4{});
    uint32_t next = 0;
    for (CpuWideNode& node : nodes_) {
        for (uint32_t s = 0; s < kCpuWideWidth; ++s) {
            if (!is_triangle_leaf(node.count[s]))
                continue;
            const uint32_t count = node.count[s] & format::kLeafCountMask;
            fill_triangle_blocks(scene, node.child[s], count, &blocks_[next]);
            node.child[s] = next;
            next += blocks_of(count);
        }
    }
}

void CpuWideBvh::build_analytic_bounds(const SceneView& scene) {
    for (std::vector<float>& row : analytic_bounds_)
        row.assign(scene.analytic_count + kCpuWideWidth, 0.0f);
    analytic_box_count_ = 0;
    for (uint32_t i = 0; i < scene.analytic_count; ++i) {
        const format::AnalyticPrimitive& prim = scene.analytics[i];
        const bool box = prim.type == static_cast<uint32_t>(format::AnalyticType::Box);
        analytic_box_count_ += box ? 1u : 0u;
        for (uint32_t a = 0; a < 3; ++a) {
            analytic_bounds_[kBoxLoX + a][i] = box ? prim.bounds_min[a] : -kInfinity;
            analytic_bounds_[kBoxHiX + a][i] = box ? prim.bounds_max[a] : kInfinity;
        }
    }
}

Status CpuWideBvh::build(const SceneView& scene) {
    nodes_.clear();
    blocks_.clear();
    blas_roots_.clear();
    collapse_cost_ = 0.0f;
    build_analytic_bounds(scene);
    if (scene.node_count == 0)
        return Status::success();
    // Interior binary nodes are at least (leaves - 1) and each wide node takes at least one.
    nodes_.reserve(scene.node_count / 4 + 1);
    { // the costs (44 bytes per binary node) are freed before the blocks are allocated
        const std::vector<CollapseNode> costs = collapse_costs(scene);
        collapse_cost_ = costs[0].cost[0];
        uint32_t root = 0;
        KILN_TRY(collapse(scene, costs, 0, root));
        for (uint32_t b = 0; b < scene.blas_count; ++b) {
            if (scene.blases[b].node_root >= scene.node_count) {
                return Status::error("CPU wide BVH: Blas " + std::to_string(b) +
                                     " has a root outside BvhNodes");
            }
            KILN_TRY(collapse(scene, costs, scene.blases[b].node_root, root));
            blas_roots_.push_back(root);
        }
    }
    uint32_t world = 0;
    std::vector<uint32_t*> roots{&world};
    for (uint32_t& r : blas_roots_)
        roots.push_back(&r);
    nodes_ = compact(nodes_, roots);
    build_triangle_blocks(scene);
    return Status::success();
}

Status CpuWideBvh::attach(SceneView& view, CpuIsa isa) {
    if (isa == CpuIsa::Avx2 && !cpu_has_avx2()) {
        return Status::error(
            "CPU wide BVH: AVX2 + FMA traversal requested but this CPU or build lacks it");
    }
    isa_ = isa == CpuIsa::Auto ? (cpu_has_avx2() ? CpuIsa::Avx2 : CpuIsa::Scalar) : isa;
#if defined(KILN_CPU_HAVE_AVX2)
    const bool avx2 = isa_ == CpuIsa::Avx2;
    const bool boxes = has_analytic_boxes();
    hook_.closest = !avx2 ? cpu_wide_closest_scalar
                          : (boxes ? cpu_wide_closest_avx2 : cpu_wide_closest_avx2_no_boxes);
    hook_.any = !avx2 ? cpu_wide_any_scalar : (boxes ? cpu_wide_any_avx2 : cpu_wide_any_avx2_no_boxes);
#else
    hook_.closest = cpu_wide_closest_scalar;
    hook_.any = cpu_wide_any_scalar;
#endif
    hook_.context = this;
    view.host_traversal = &hook_;
    return Status::success();
}

} // namespace kiln::cpu
