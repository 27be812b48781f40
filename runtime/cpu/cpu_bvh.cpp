#include "runtime/cpu/cpu_bvh.h"

#include <string>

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

/// The binary descendants of interior node `parent` that become one wide node's children: start
/// with its two children and open the interior one of largest surface area until there are 8 or
/// only leaves (the usual collapse; Wald, Benthin and Boulos, "Getting Rid of Packets", 2008).
/// Returns the count, 0 when a child index is out of range.
uint32_t gather_children(const SceneView& scene, uint32_t parent, uint32_t (&out)[kCpuWideWidth]) {
    const format::BvhNode& p = scene.nodes[parent];
    if (p.first + 1 >= scene.node_count || p.first <= parent) return 0;
    uint32_t size = 2;
    out[0] = p.first;
    out[1] = p.first + 1;
    while (size < kCpuWideWidth) {
        int widest = -1;
        float widest_area = -1.0f;
        for (uint32_t i = 0; i < size; ++i) {
            const format::BvhNode& c = scene.nodes[out[i]];
            if (c.count == 0 && surface_area(c) > widest_area) {
                widest = static_cast<int>(i);
                widest_area = surface_area(c);
            }
        }
        if (widest < 0) break;
        const uint32_t opened = out[widest];
        const format::BvhNode& c = scene.nodes[opened];
        if (c.first + 1 >= scene.node_count || c.first <= opened) return 0;
        out[widest] = c.first;
        out[size++] = c.first + 1;
    }
    return size;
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
    const format::BvhNode& root = scene.nodes[binary_root];
    if (root.count != 0) { // the whole tree is one leaf: one slot holds it
        for (uint32_t s = 0; s < kCpuWideWidth; ++s) clear_slot(nodes_[wide_root], s);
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
        if (w.depth > format::kMaxBvhDepth) return Status::error("CPU wide BVH: the tree is deeper than 64 levels");
        uint32_t children[kCpuWideWidth];
        const uint32_t n = gather_children(scene, w.binary, children);
        if (n == 0) {
            return Status::error("CPU wide BVH: BvhNodes[" + std::to_string(w.binary) +
                                 "] has children out of range or before it");
        }
        for (uint32_t s = 0; s < kCpuWideWidth; ++s) {
            clear_slot(nodes_[w.wide], s);
            if (s >= n) continue;
            const format::BvhNode& c = scene.nodes[children[s]];
            set_slot_box(nodes_[w.wide], s, c);
            if (c.count != 0) {
                nodes_[w.wide].child[s] = c.first;
                nodes_[w.wide].count[s] = c.count;
                continue;
            }
            const uint32_t child = static_cast<uint32_t>(nodes_.size());
            nodes_.emplace_back();
            nodes_[w.wide].child[s] = child;
            work.push_back({children[s], child, w.depth + 1});
        }
    }
    return Status::success();
}

Status CpuWideBvh::build(const SceneView& scene) {
    nodes_.clear();
    blas_roots_.clear();
    if (scene.node_count == 0) return Status::success();
    // Interior binary nodes are at least (leaves - 1) and each wide node takes at least one.
    nodes_.reserve(scene.node_count / 4 + 1);
    uint32_t root = 0;
    KILN_TRY(collapse(scene, 0, root));
    for (uint32_t b = 0; b < scene.blas_count; ++b) {
        if (scene.blases[b].node_root >= scene.node_count) {
            return Status::error("CPU wide BVH: Blas " + std::to_string(b) + " has a root outside BvhNodes");
        }
        KILN_TRY(collapse(scene, scene.blases[b].node_root, root));
        blas_roots_.push_back(root);
    }
    return Status::success();
}

Status CpuWideBvh::attach(SceneView& view, CpuIsa isa) {
    if (isa == CpuIsa::Avx2 && !cpu_has_avx2()) {
        return Status::error("CPU wide BVH: AVX2 + FMA traversal requested but this CPU or build lacks it");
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
