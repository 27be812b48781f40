#pragma once
/// \file
/// The CPU backend's wide BVH: an 8-wide tree with SoA float child boxes (one 8-float row per box
/// plane, so one AVX2 register tests a plane of all eight children), derived at load time by an
/// SAH-driven collapse of the file's binary BvhNodes. A leaf is a binary leaf or a small binary
/// subtree whose leaves are adjacent runs of triangles (at most 8), so the primitives, their order
/// and the triangle test are those of the reference traversal (runtime/core/traverse.h). An
/// analytic leaf that the collapse gives as many slots as it has primitives is split into leaves
/// of one primitive, each slot's box that primitive's world bounds.
/// docs/bvh.md ("The CPU wide BVH") gives the layout and the measured load cost.

#include "format/kiln_format.h"
#include "format/status.h"
#include "runtime/core/ray.h"
#include "runtime/core/scene_view.h"

#include <cstddef>
#include <cstdint>
#include <vector>

namespace kiln::cpu {

inline constexpr uint32_t kCpuWideWidth = 8;

/// CpuWideNode::box rows: the lower planes x, y, z, then the upper planes x, y, z.
inline constexpr uint32_t kBoxLoX = 0, kBoxHiX = 3;

/// One node: up to 8 children. A child is interior (count 0: `child` is a CpuWideNode index) or a
/// leaf (`count` is a BvhNode::count, the kind bits included: a binary leaf's, or the run of a
/// small subtree's leaves). A triangle leaf's `child` is the index of its first TriangleBlock4 (the
/// ceil(count / 4) blocks of the leaf follow it); an analytic or instance leaf's is its
/// BvhNode::first. Empty slots have the inverted box [+inf, -inf], which no ray enters.
struct alignas(32) CpuWideNode {
    float box[6][kCpuWideWidth];
    uint32_t child[kCpuWideWidth];
    uint32_t count[kCpuWideWidth];
};
static_assert(sizeof(CpuWideNode) == 256);

/// Lanes of a TriangleBlock4.
inline constexpr uint32_t kTriangleBlockLanes = 4;

/// Four consecutive triangles of a leaf in SoA (Embree's layout): `corner[c][axis][lane]` holds
/// TrianglePositions[first + lane].p<c>[axis] unchanged, so the AVX2 test loads a coordinate of
/// four triangles with one instruction instead of transposing at every leaf visit and computes
/// the same bits. Lanes past the leaf's end repeat its last triangle.
struct alignas(16) TriangleBlock4 {
    float corner[3][3][kTriangleBlockLanes];
    uint32_t first; ///< primitive of lane 0: a leaf's triangles are contiguous
    uint32_t pad[3];
};
static_assert(sizeof(TriangleBlock4) == 160);

/// Costs of the SAH-driven collapse (cpu_bvh.cpp), in units of one wide node's box test: a
/// triangle leaf of n triangles costs kWideLeafTestCost per 8-lane test (ceil(n / 8)) and
/// kWideLeafBlockCost per TriangleBlock4 it reads (160 bytes, 2.5 cache lines; a node is 4):
/// diffuse rays wait on memory, so a leaf's size costs its reads. 0.6 was picked by callgrind on
/// igea, fewer L1 and L2-sized misses than 0, 0.3 or 1 (bench/results/2026-12-21-cpu-wide-bvh.md).
inline constexpr float kWideNodeCost = 1.0f;
inline constexpr float kWideLeafTestCost = 1.0f;
inline constexpr float kWideLeafBlockCost = 0.6f;

/// The collapse's cost of a leaf slot of `count` primitives (a BvhNode::count, kind bits
/// included), per unit of its box's surface area.
float wide_leaf_cost(uint32_t count);

/// Which child-box test the traversal runs.
enum class CpuIsa : uint32_t {
    Auto,   ///< AVX2 + FMA when the CPU has them, else Scalar
    Scalar, ///< one child at a time, any x86-64 or other CPU
    Avx2,   ///< eight children per instruction
};

/// Whether this CPU runs the AVX2 + FMA traversal (and this build has it).
bool cpu_has_avx2();

/// Whether CpuBvh::Wide traces `scene` with the wide tree: not when the world tree is one leaf
/// and there are no bottom-level trees (one sphere, one box). The wide root would hold that leaf
/// in one of its eight slots, so every ray would pay the traversal's set-up and an eight-lane
/// test for the one box test the reference traversal makes, and nothing could be culled: about 95
/// more instructions per ray on the seed scene sphere.json (docs/bvh.md, "Tiny trees"). From two
/// leaves on, the wide tree can cull and which one wins depends on the rays, not on the size.
/// Either way the hits, and so the images, are the same.
bool wide_bvh_pays(const SceneView& scene);

/// What the collapse knows of one binary subtree (cpu_bvh.cpp).
struct CollapseNode;

/// The tree and the hook that routes a SceneView's host queries to it.
class CpuWideBvh {
  public:
    /// Collapses `scene.nodes` (the world tree from node 0 and every Blas's tree) into wide nodes.
    /// An empty scene gives an empty tree (every query misses). Fails when the binary tree is
    /// malformed (a child index out of range, deeper than format::kMaxBvhDepth).
    Status build(const SceneView& scene);

    /// Points `view.host_traversal` at this tree with the given child-box test; `view` must be
    /// the scene build() saw and this object must outlive its use. Fails for CpuIsa::Avx2 on a
    /// CPU without AVX2 + FMA.
    Status attach(SceneView& view, CpuIsa isa);

    const std::vector<CpuWideNode>& nodes() const { return nodes_; }
    const std::vector<TriangleBlock4>& triangle_blocks() const { return blocks_; }
    /// Row `row` (as CpuWideNode::box: lower x, y, z, upper x, y, z) of the analytic primitives'
    /// world bounds, one float per primitive, for the AVX2 leaf test: a box's are its bounds,
    /// which intersect_analytic tests first, any other shape's are infinite, so its lane always
    /// goes on to its own test. kCpuWideWidth floats of padding follow the last primitive, so an
    /// 8-lane load from any primitive stays in the array.
    const float* analytic_bounds(uint32_t row) const { return analytic_bounds_[row].data(); }
    /// Whether any analytic primitive is a box: without boxes there are no bounds to cull by, and
    /// attach() picks the AVX2 traversal whose analytic leaves take the scalar loop.
    bool has_analytic_boxes() const { return analytic_box_count_ != 0; }
    /// The primitive index of a leaf slot's first primitive (BvhNode::first).
    uint32_t leaf_first(uint32_t child, uint32_t count) const {
        return is_triangle_leaf(count) ? blocks_[child].first : child;
    }
    static bool is_triangle_leaf(uint32_t count) {
        return count != 0 && (count & (format::kLeafAnalyticBit | format::kLeafInstanceBit)) == 0;
    }
    /// Bytes of the nodes and triangle blocks (what the tree adds to the mapped file).
    size_t memory_bytes() const {
        return nodes_.size() * sizeof(CpuWideNode) + blocks_.size() * sizeof(TriangleBlock4) +
               6 * analytic_bounds_[0].size() * sizeof(float);
    }
    /// The wide node of the world tree's root (0) or of Blas `b`'s root.
    uint32_t world_root() const { return 0; }
    uint32_t blas_root(uint32_t b) const { return blas_roots_[b]; }
    bool empty() const { return nodes_.empty(); }
    /// The collapse's cost (kWideNodeCost and wide_leaf_cost times surface area, summed over the
    /// world tree's wide nodes and leaf slots): the least of every collapse of the binary tree
    /// into 8-wide nodes whose leaves are its leaves or runs of them (0 for an empty tree).
    float collapse_cost() const { return collapse_cost_; }
    /// The ISA attach() picked.
    CpuIsa isa() const { return isa_; }

  private:
    Status collapse(const SceneView& scene, const std::vector<CollapseNode>& costs,
                    uint32_t binary_root, uint32_t& wide_root);
    void build_triangle_blocks(const SceneView& scene);
    void build_analytic_bounds(const SceneView& scene);

    std::vector<CpuWideNode> nodes_;
    std::vector<TriangleBlock4> blocks_;
    std::vector<float> analytic_bounds_[6];
    uint32_t analytic_box_count_ = 0;
    std::vector<uint32_t> blas_roots_;
    HostTraversal hook_;
    CpuIsa isa_ = CpuIsa::Scalar;
    float collapse_cost_ = 0.0f;
};

/// The traversals behind the hook (cpu_traverse_scalar.cpp, cpu_traverse_avx2.cpp): closest hit
/// with t in (0, ray.t_max) and any hit, over the CpuWideBvh that scene.host_traversal->context
/// points to.
bool cpu_wide_closest_scalar(const SceneView& scene, const Ray& ray, Hit& hit,
                             TraversalStats* stats);
bool cpu_wide_any_scalar(const SceneView& scene, const Ray& ray, TraversalStats* stats);
bool cpu_wide_closest_avx2(const SceneView& scene, const Ray& ray, Hit& hit, TraversalStats* stats);
bool cpu_wide_any_avx2(const SceneView& scene, const Ray& ray, TraversalStats* stats);
/// The AVX2 traversals for a scene without analytic boxes: analytic leaves (spheres) take the
/// scalar loop, as testing their infinite bounds eight at a time only costs (mats: +5.8 %
/// instructions).
bool cpu_wide_closest_avx2_no_boxes(const SceneView& scene, const Ray& ray, Hit& hit,
                                    TraversalStats* stats);
bool cpu_wide_any_avx2_no_boxes(const SceneView& scene, const Ray& ray, TraversalStats* stats);

} // namespace kiln::cpu
