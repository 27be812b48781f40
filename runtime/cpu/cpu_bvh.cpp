#include "runtime/cpu/cpu_bvh.h"

#include <string>
#include <utility>

namespace kiln::cpu {

namespace {

float surface_area(const format::BvhNode& n) {
    const float dx = n.bounds_max[0] - n.bounds_min[0];
    const float dy = n.bounds_max[1] - n.bounds_min[1];
    const float dz = n.bounds_max[2] - n.bounds_min[2];
    return dx * dy + dy * dz + dz * dx;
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

/// Most primitives of a leaf made from a small binary subtree (two 4-triangle SIMD tests).
constexpr uint32_t kMergedLeafMax = 8;

/// Whether binary node `i`'s subtree is one run of primitives: a leaf, or an interior node whose
/// leaves are triangles, contiguous (the builder's depth-first order makes sibling leaves
/// adjacent) and at most kMergedLeafMax primitives together. `leaf` is then that run as one leaf
/// with the node's box. Wide nodes of two leaf children were half the tree before; as one leaf
/// slot they cost a few more triangle tests and no node visit.
bool merged_leaf(const SceneView& scene, uint32_t i, format::BvhNode& leaf, uint32_t depth = 0) {
    const format::BvhNode& n = scene.nodes[i];
    if (n.count != 0) {
        leaf = n;
        return true;
    }
    if (depth >= kMergedLeafMax || n.first + 1 >= scene.node_count || n.first <= i)
        return false;
    format::BvhNode a, b;
    if (!merged_leaf(scene, n.first, a, depth + 1))
        return false;
    // Triangles only: an analytic primitive costs more than the box that would have culled it.
    const uint32_t kind = a.count & ~format::kLeafCountMask;
    const uint32_t ca = a.count & format::kLeafCountMask;
    if (kind != 0u || ca >= kMergedLeafMax || !merged_leaf(scene, n.first + 1, b, depth + 1))
        return false;
    const uint32_t cb = b.count & format::kLeafCountMask;
    if ((b.count & ~format::kLeafCountMask) != kind || b.first != a.first + ca ||
        ca + cb > kMergedLeafMax)
        return false;
    leaf = n;
    leaf.first = a.first;
    leaf.count = kind | (ca + cb);
    return true;
}

/// One child of a wide node being gathered: a binary node, and its run of primitives when it is
/// (or becomes, merged_leaf) a leaf.
struct Gathered {
    uint32_t binary;
    bool is_leaf;
    format::BvhNode leaf;
};

Gathered gathered(const SceneView& scene, uint32_t i) {
    Gathered g{i, false, {}};
    g.is_leaf = merged_leaf(scene, i, g.leaf);
    return g;
}

/// The binary descendants of interior node `parent` that become one wide node's children: start
/// with its two children and open the interior one of largest surface area until there are 8 or
/// only leaves (the usual collapse; Wald, Benthin and Boulos, "Getting Rid of Packets", 2008),
/// small subtrees counting as leaves. Returns the count, 0 when a child index is out of range.
uint32_t gather_children(const SceneView& scene, uint32_t parent, Gathered (&out)[kCpuWideWidth]) {
    const format::BvhNode& p = scene.nodes[parent];
    if (p.first + 1 >= scene.node_count || p.first <= parent)
        return 0;
    uint32_t size = 2;
    out[0] = gathered(scene, p.first);
    out[1] = gathered(scene, p.first + 1);
    while (size < kCpuWideWidth) {
        int widest = -1;
        float widest_area = -1.0f;
        for (uint32_t i = 0; i < size; ++i) {
            const format::BvhNode& c = scene.nodes[out[i].binary];
            if (!out[i].is_leaf && surface_area(c) > widest_area) {
                widest = static_cast<int>(i);
                widest_area = surface_area(c);
            }
        }
        if (widest < 0)
            break;
        const uint32_t opened = out[widest].binary;
        const format::BvhNode& c = scene.nodes[opened];
        if (c.first + 1 >= scene.node_count || c.first <= opened)
            return 0;
        out[widest] = gathered(scene, c.first);
        out[size++] = gathered(scene, c.first + 1);
    }
    return size;
}

uint32_t used_slots(const CpuWideNode& node) {
    uint32_t n = 0;
    while (n < kCpuWideWidth && !(node.box[kBoxLoX][n] > node.box[kBoxHiX][n]))
        ++n;
    return n;
}

float slot_area(const CpuWideNode& node, uint32_t s) {
    const float dx = node.box[kBoxHiX][s] - node.box[kBoxLoX][s];
    const float dy = node.box[kBoxHiX + 1][s] - node.box[kBoxLoX + 1][s];
    const float dz = node.box[kBoxHiX + 2][s] - node.box[kBoxLoX + 2][s];
    return dx * dy + dy * dz + dz * dx;
}

void copy_slot(const CpuWideNode& from, uint32_t fs, CpuWideNode& to, uint32_t ts) {
    for (uint32_t r = 0; r < 6; ++r)
        to.box[r][ts] = from.box[r][fs];
    to.child[ts] = from.child[fs];
    to.count[ts] = from.count[fs];
}

/// Fills half-empty nodes: the top-down collapse leaves small subtrees as nodes of 2 to 4
/// children. Children are visited before parents (they have larger indices), and a node takes
/// the children of an interior child in its place (largest box first) while they fit, so each
/// ray visits fewer nodes. The absorbed nodes become unreachable; compact() drops them.
void merge_small_children(std::vector<CpuWideNode>& nodes) {
    for (size_t w = nodes.size(); w-- > 0;) {
        CpuWideNode& node = nodes[w];
        for (;;) {
            uint32_t n = used_slots(node);
            int best = -1;
            float best_area = -1.0f;
            for (uint32_t s = 0; s < n; ++s) {
                if (node.count[s] != 0 || n - 1 + used_slots(nodes[node.child[s]]) > kCpuWideWidth)
                    continue;
                if (slot_area(node, s) > best_area) {
                    best = static_cast<int>(s);
                    best_area = slot_area(node, s);
                }
            }
            if (best < 0)
                break;
            const CpuWideNode absorbed = nodes[node.child[best]];
            const uint32_t m = used_slots(absorbed);
            copy_slot(absorbed, 0, node, static_cast<uint32_t>(best));
            for (uint32_t k = 1; k < m; ++k)
                copy_slot(absorbed, k, node, n++);
        }
    }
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

Status CpuWideBvh::collapse(const SceneView& scene, uint32_t binary_root, uint32_t& wide_root) {
    wide_root = static_cast<uint32_t>(nodes_.size());
    nodes_.emplace_back();
    format::BvhNode root;
    if (merged_leaf(scene, binary_root, root)) { // the whole tree is one leaf: one slot holds it
        for (uint32_t s = 0; s < kCpuWideWidth; ++s)
            clear_slot(nodes_[wide_root], s);
        set_slot_box(nodes_[wide_root], 0, root);
        nodes_[wide_root].child[0] = root.first;
        nodes_[wide_root].count[0] = root.count;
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
        const uint32_t n = gather_children(scene, w.binary, children);
        if (n == 0) {
            return Status::error("CPU wide BVH: BvhNodes[" + std::to_string(w.binary) +
                                 "] has children out of range or before it");
        }
        for (uint32_t s = 0; s < kCpuWideWidth; ++s) {
            clear_slot(nodes_[w.wide], s);
            if (s >= n)
                continue;
            set_slot_box(nodes_[w.wide], s, scene.nodes[children[s].binary]);
            if (children[s].is_leaf) {
                nodes_[w.wide].child[s] = children[s].leaf.first;
                nodes_[w.wide].count[s] = children[s].leaf.count;
                continue;
            }
            const uint32_t child = static_cast<uint32_t>(nodes_.size());
            nodes_.emplace_back();
            nodes_[w.wide].child[s] = child;
            work.push_back({children[s].binary, child, w.depth + 1});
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

Status CpuWideBvh::build(const SceneView& scene) {
    nodes_.clear();
    blocks_.clear();
    blas_roots_.clear();
    if (scene.node_count == 0)
        return Status::success();
    // Interior binary nodes are at least (leaves - 1) and each wide node takes at least one.
    nodes_.reserve(scene.node_count / 4 + 1);
    uint32_t root = 0;
    KILN_TRY(collapse(scene, 0, root));
    for (uint32_t b = 0; b < scene.blas_count; ++b) {
        if (scene.blases[b].node_root >= scene.node_count) {
            return Status::error("CPU wide BVH: Blas " + std::to_string(b) +
                                 " has a root outside BvhNodes");
        }
        KILN_TRY(collapse(scene, scene.blases[b].node_root, root));
        blas_roots_.push_back(root);
    }
    merge_small_children(nodes_);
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
    hook_.closest = avx2 ? cpu_wide_closest_avx2 : cpu_wide_closest_scalar;
    hook_.any = avx2 ? cpu_wide_any_avx2 : cpu_wide_any_scalar;
#else
    hook_.closest = cpu_wide_closest_scalar;
    hook_.any = cpu_wide_any_scalar;
#endif
    hook_.context = this;
    view.host_traversal = &hook_;
    return Status::success();
}

} // namespace kiln::cpu
