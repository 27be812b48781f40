/// \file
/// The trees of a file (format minor 5): the Blas table's ranges, which split every node array
/// into the world tree and one tree per Blas and TrianglePositions into the world triangles and one
/// contiguous range per Blas, and the leaf coverage the three tree walks share.

#include "format/validate_support.h"

#include <string>

namespace kiln::format {

namespace {

std::string range_text(uint64_t begin, uint64_t end) {
    std::string s = "["; // from a std::string: GCC 12 warns (-Wrestrict) on "[" + std::string
    return s.append(std::to_string(begin)).append(", ").append(std::to_string(end)).append(")");
}

/// One node array's Blas ranges: each Blas's [root, root + count) starts where the one before
/// ends (Blas[0]'s where the world tree's ends), and the last ends at the array's end.
class RangeChain {
  public:
    RangeChain(const char* section, uint64_t size) : section_(section), size_(size) {}

    /// Adds Blas `i`'s range; the first call fixes where the world tree ends.
    Status add(const Checker& c, size_t i, uint64_t root, uint64_t count, uint64_t min_count) {
        const std::string where = "Blas[" + std::to_string(i) + "]";
        if (i == 0) {
            world_end_ = root;
            next_ = root;
        }
        if (root != next_) {
            return c.fail(where, std::string(section_) + " range " + range_text(root, root + count) + " does not start at " +
                                     std::to_string(next_) + ", where " +
                                     (i == 0 ? std::string("the world tree") : "Blas[" + std::to_string(i - 1) + "]") +
                                     " ends (ranges are contiguous, in Blas order, after the world tree's)");
        }
        if (count < min_count || root + count > size_) {
            return c.fail(where, std::string(section_) + " range " + range_text(root, root + count) + " empty or outside the " +
                                     std::to_string(size_) + " elements");
        }
        next_ = root + count;
        return Status::success();
    }
    /// After the last Blas: the ranges end with the array.
    Status finish(const Checker& c, size_t blas_count) const {
        if (blas_count == 0 || next_ == size_) return Status::success();
        return c.fail("Blas[" + std::to_string(blas_count - 1) + "]",
                      std::string(section_) + " ranges end at " + std::to_string(next_) + ", the section has " +
                          std::to_string(size_) + " elements");
    }
    uint64_t world_end() const { return world_end_; }

  private:
    const char* section_;
    uint64_t size_;
    uint64_t world_end_ = 0;
    uint64_t next_ = 0;
};

Status check_blas_entry(const Checker& c, size_t i, const Blas& b, uint32_t recorded_depth, bool has_wide) {
    const std::string where = "Blas[" + std::to_string(i) + "]";
    if (!finite_all(b.bounds_min, 3) || !finite_all(b.bounds_max, 3)) return c.fail(where, "non-finite bounds");
    for (int k = 0; k < 3; ++k) {
        if (b.bounds_min[k] > b.bounds_max[k]) return c.fail(where, "inverted bounds");
    }
    if (!c.string_ok(b.name)) return c.fail(where, "name string id out of range");
    if (b.node_root % 2 != 0) return c.fail(where, "node_root " + std::to_string(b.node_root) + " is odd");
    if (b.depth > kMaxBvhDepth) return c.fail(where, "depth " + std::to_string(b.depth) + " above " + std::to_string(kMaxBvhDepth));
    if (recorded_depth != 0 && b.depth > recorded_depth) {
        return c.fail(where, "depth " + std::to_string(b.depth) + " above BvhInfo's depth " + std::to_string(recorded_depth));
    }
    if (!has_wide && (b.wide_root != kNone || b.wide_node_count != 0)) {
        return c.fail(where, "wide_root must be kNone and wide_node_count 0 in a file without WideBvhNodes");
    }
    return Status::success();
}

/// The world tree (nodes [0, world_end)) and one scope per Blas, whose root and node count in this
/// node array are the members `root` and `count`.
std::vector<TreeScope> scopes_of(uint64_t world_end, std::span<const Blas> blases, const TreeLayout& layout,
                                 size_t analytics, size_t instances, uint32_t Blas::*root,
                                 uint32_t Blas::*count, bool with_depth) {
    std::vector<TreeScope> out;
    out.push_back({"world tree", 0, world_end, 0, layout.world_triangles, analytics, instances, kNone, false});
    for (size_t i = 0; i < blases.size(); ++i) {
        const Blas& b = blases[i];
        out.push_back({"Blas[" + std::to_string(i) + "]", b.*root, uint64_t{b.*root} + b.*count, b.first_triangle,
                       uint64_t{b.first_triangle} + b.triangle_count, 0, 0, with_depth ? b.depth : kNone, true});
    }
    return out;
}

} // namespace

Status plan_trees(const Checker& c, const SectionViews& views, TreeLayout& out) {
    out = TreeLayout{};
    const auto blases = typed<Blas>(views.find(SectionKind::Blas));
    const size_t triangles = typed<TrianglePositions>(views.find(SectionKind::TrianglePositions)).size();
    const size_t analytics = typed<AnalyticPrimitive>(views.find(SectionKind::AnalyticPrimitives)).size();
    const size_t instances = typed<Instance>(views.find(SectionKind::Instances)).size();
    const size_t nodes = typed<BvhNode>(views.find(SectionKind::BvhNodes)).size();
    const auto* trace_bytes = views.find(SectionKind::TraceBvhNodes);
    const auto* wide_bytes = views.find(SectionKind::WideBvhNodes);
    const size_t trace_nodes = typed<TraceNode>(trace_bytes).size();
    const size_t wide_nodes = typed<WideBvhNode>(wide_bytes).size();
    const auto info = typed<BvhInfo>(views.find(SectionKind::BvhInfo));
    const uint32_t recorded_depth = info.size() == 1 ? info[0].depth : 0;
    if (instances >= kLeafCountMask) return c.fail("Instances", "more than 2^30 - 2 instances");
    if (blases.size() >= kNone) return c.fail("Blas", "too many entries");

    RangeChain tri_chain("TrianglePositions", triangles), node_chain("BvhNodes", nodes);
    RangeChain trace_chain("TraceBvhNodes", trace_nodes), wide_chain("WideBvhNodes", wide_nodes);
    for (size_t i = 0; i < blases.size(); ++i) {
        const Blas& b = blases[i];
        KILN_TRY(check_blas_entry(c, i, b, recorded_depth, wide_bytes != nullptr));
        KILN_TRY(tri_chain.add(c, i, b.first_triangle, b.triangle_count, 1));
        KILN_TRY(node_chain.add(c, i, b.node_root, b.node_count, 2));
        if (trace_bytes != nullptr) KILN_TRY(trace_chain.add(c, i, b.trace_root, b.trace_node_count, 1));
        if (wide_bytes != nullptr) KILN_TRY(wide_chain.add(c, i, b.wide_root, b.wide_node_count, 1));
    }
    KILN_TRY(tri_chain.finish(c, blases.size()));
    KILN_TRY(node_chain.finish(c, blases.size()));
    if (trace_bytes != nullptr) KILN_TRY(trace_chain.finish(c, blases.size()));
    if (wide_bytes != nullptr) KILN_TRY(wide_chain.finish(c, blases.size()));
    const bool two_level = !blases.empty();
    if (two_level && node_chain.world_end() < 2) return c.fail("Blas[0]", "BvhNodes range leaves no room for the world tree");
    if (two_level && trace_bytes != nullptr && trace_chain.world_end() < 1) {
        return c.fail("Blas[0]", "TraceBvhNodes range leaves no room for the world tree");
    }
    if (two_level && wide_bytes != nullptr && wide_chain.world_end() < 1) {
        return c.fail("Blas[0]", "WideBvhNodes range leaves no room for the world tree");
    }

    out.world_triangles = two_level ? tri_chain.world_end() : triangles;
    out.binary = scopes_of(two_level ? node_chain.world_end() : nodes, blases, out, analytics, instances,
                           &Blas::node_root, &Blas::node_count, true);
    if (trace_bytes != nullptr) {
        out.trace = scopes_of(two_level ? trace_chain.world_end() : trace_nodes, blases, out, analytics, instances,
                              &Blas::trace_root, &Blas::trace_node_count, false);
    }
    if (wide_bytes != nullptr) {
        out.wide = scopes_of(two_level ? wide_chain.world_end() : wide_nodes, blases, out, analytics, instances,
                             &Blas::wide_root, &Blas::wide_node_count, false);
    }
    return Status::success();
}

LeafCoverage::LeafCoverage(const char* section, size_t triangles, size_t analytics, size_t instances)
    : section_(section), triangles_(triangles, 0), analytics_(analytics, 0), instances_(instances, 0) {}

std::string LeafCoverage::mark_or_explain(const TreeScope& tree, LeafKind kind, uint64_t first, uint64_t count) {
    if (tree.bottom_level && kind != LeafKind::Triangle) {
        return std::string(kind == LeafKind::Instance ? "instance" : "analytic") + " leaf in " + tree.label +
               "'s tree (a Blas holds only its own triangles)";
    }
    if (kind == LeafKind::Instance && instances_.empty()) return "instance leaf in a file without Instances";
    const bool triangle = kind == LeafKind::Triangle;
    const uint64_t begin = triangle ? tree.triangle_begin : 0;
    const uint64_t end = triangle ? tree.triangle_end
                                  : kind == LeafKind::Analytic ? tree.analytic_count : tree.instance_count;
    std::vector<uint8_t>& seen = triangle ? triangles_ : kind == LeafKind::Analytic ? analytics_ : instances_;
    if (count == 0 || first < begin || first + count > end) {
        // A single-level file keeps its message ("the 2 triangles"); two levels name the range.
        std::string what = "the " + std::to_string(end) +
                           (kind == LeafKind::Analytic ? " analytic primitives" : triangle ? " triangles" : " instances");
        if (triangle && (tree.bottom_level || end != triangles_.size())) {
            what = (tree.bottom_level ? "" : "the ") + tree.label + "'s triangles " + range_text(begin, end);
        }
        return "leaf range " + range_text(first, first + count) + " outside " + what;
    }
    for (uint64_t p = first; p < first + count; ++p) {
        if (seen[p] != 0) {
            return std::string(kind == LeafKind::Instance ? "instance " : "primitive ") + std::to_string(p) +
                   " in more than one leaf";
        }
        seen[p] = 1;
    }
    return {};
}

Status LeafCoverage::check_complete(const Checker& c) const {
    const struct {
        const std::vector<uint8_t>& seen;
        const char* what;
    } kinds[] = {{triangles_, "triangle"}, {analytics_, "analytic primitive"}, {instances_, "instance"}};
    for (const auto& k : kinds) {
        for (size_t p = 0; p < k.seen.size(); ++p) {
            if (k.seen[p] == 0) return c.fail(section_, std::string(k.what) + " " + std::to_string(p) + " in no leaf");
        }
    }
    return Status::success();
}

} // namespace kiln::format
