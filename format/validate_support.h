#pragma once
/// \file
/// Helpers shared by the validation files (validate.cpp and the per-feature validate_*.cpp): the
/// checking context and typed views of section bytes. Internal to format/.

#include "format/kiln_format.h"
#include "format/status.h"
#include "format/validate.h"

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace kiln::format {

/// True when all `n` floats at `v` are finite.
inline bool finite_all(const float* v, size_t n) {
    for (size_t i = 0; i < n; ++i) {
        if (!std::isfinite(v[i])) return false;
    }
    return true;
}

/// The elements of a section's bytes (empty when the section is absent). Strides were checked by
/// validate_layout, so the byte count is a multiple of sizeof(T).
template <class T> std::span<const T> typed(const std::span<const uint8_t>* bytes) {
    if (bytes == nullptr) return {};
    return {reinterpret_cast<const T*>(bytes->data()), bytes->size() / sizeof(T)};
}

/// Validation context: the file name for messages plus the string table.
struct Checker {
    const std::string& name;
    std::span<const uint8_t> strings;

    Status fail(const std::string& where, const std::string& what) const {
        return Status::error(name + ": " + where + ": " + what);
    }
    bool string_ok(uint32_t id) const {
        if (id == kNone) return true;
        return id < strings.size() && (id == 0 || strings[id - 1] == 0);
    }
};

/// What a leaf indexes (the kLeafAnalyticBit / kLeafInstanceBit bits of BvhNode::count and
/// TraceNode::count, kWideLeafAnalyticBit / kWideLeafInstanceBit of WideBvhNode::primitive_base).
enum class LeafKind : uint8_t { Triangle, Analytic, Instance };

/// One tree of a node array (minor 5: the world tree, then one per Blas): its root, the node
/// range its nodes must lie in, and the primitives its leaves may name.
struct TreeScope {
    std::string label;            ///< "world tree" or "Blas[i]", for messages
    uint32_t root = 0;            ///< node index of its root
    uint64_t node_end = 0;        ///< its nodes are [root, node_end)
    uint64_t triangle_begin = 0;  ///< its leaves' triangles lie in [triangle_begin, triangle_end)
    uint64_t triangle_end = 0;
    uint64_t analytic_count = 0;  ///< analytic primitives its leaves may name (0 in a Blas)
    uint64_t instance_count = 0;  ///< instances its leaves may name (0 in a Blas)
    uint32_t depth = kNone;       ///< the levels its deepest leaf must sit at (Blas::depth), or kNone
    bool bottom_level = false;    ///< a Blas's tree: leaves hold only its own triangles
};

/// The trees of each node array, world tree first, then every Blas in Blas order (validate_trees.cpp).
/// A file without Blas has the world tree alone, over every triangle.
struct TreeLayout {
    std::vector<TreeScope> binary; ///< BvhNodes
    std::vector<TreeScope> trace;  ///< TraceBvhNodes (empty when the section is absent)
    std::vector<TreeScope> wide;   ///< WideBvhNodes (empty when the section is absent)
    uint64_t world_triangles = 0;  ///< triangles before the first Blas's (all of them without Blas)
};

/// Checks the Blas table (bounds, name, depth, and its triangle and node ranges: in bounds,
/// contiguous, in Blas order, after the world tree's) and fills `out`.
Status plan_trees(const Checker& c, const SectionViews& views, TreeLayout& out);

/// The primitives the leaves of one node array name: every leaf inside what its tree may name,
/// and (check_complete) every triangle, analytic primitive and instance in exactly one leaf.
class LeafCoverage {
  public:
    LeafCoverage(const char* section, size_t triangles, size_t analytics, size_t instances);
    /// Marks leaf [first, first + count) of `kind` of tree `tree`; `where()` names the node, and
    /// is only called for a message (no string is built per leaf of a valid file).
    template <class Where>
    Status mark(const Checker& c, const TreeScope& tree, const Where& where, LeafKind kind, uint64_t first,
                uint64_t count) {
        const std::string problem = mark_or_explain(tree, kind, first, count);
        return problem.empty() ? Status::success() : c.fail(where(), problem);
    }
    Status check_complete(const Checker& c) const;

  private:
    /// Marks the leaf and returns "", or returns what is wrong with it.
    std::string mark_or_explain(const TreeScope& tree, LeafKind kind, uint64_t first, uint64_t count);

    const char* section_;
    std::vector<uint8_t> triangles_, analytics_, instances_;
};

/// The kind of a leaf from its two flag bits; false when both are set.
inline bool leaf_kind_of(bool analytic_bit, bool instance_bit, LeafKind& kind) {
    if (analytic_bit && instance_bit) return false;
    kind = analytic_bit ? LeafKind::Analytic : instance_bit ? LeafKind::Instance : LeafKind::Triangle;
    return true;
}

/// The three tree walks over the scopes of `layout` (validate.cpp, validate_trace_bvh.cpp,
/// validate_wide_bvh.cpp). The trace and wide walks return success when their section is absent.
Status check_binary_trees(const Checker& c, std::span<const BvhNode> nodes, const TreeLayout& layout,
                          size_t triangles, size_t analytics, size_t instances);
Status check_trace_trees(const Checker& c, const SectionViews& views, const TreeLayout& layout);
Status check_wide_trees(const Checker& c, const SectionViews& views, const TreeLayout& layout);

/// Instances (validate_instances.cpp): Blas id, finite transforms whose stored inverse matches,
/// not singular, the mirrored flag equal to det < 0, material and object ids, and world bounds
/// holding the transformed Blas box. Needs plan_trees' checks of the Blas table first.
Status check_instances(const Checker& c, const SectionViews& views);

/// Lights (validate_instances.cpp): the kind word (LightKind <= 2, instance bits only for
/// InstanceTriangle), each index inside the primitives its kind names, power and area.
Status check_lights(const Checker& c, const SectionViews& views, const TreeLayout& layout);

/// TriangleTangents, TriangleColors and TriangleUvSet1 (validate_shading.cpp): counts equal to the
/// triangles', finite values, unit or zero tangents with sign +-1; Material::uv_sets only names
/// known slots, and only when TriangleUvSet1 is present.
Status check_triangle_shading(const Checker& c, const SectionViews& views, size_t triangle_count);

} // namespace kiln::format
