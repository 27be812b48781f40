#pragma once
/// \file
/// One unique mesh's share of an instanced .kiln (its Blas) as the file stores it: its triangle
/// rows in its tree's leaf order and its BvhNodes, TraceBvhNodes and WideBvhNodes, with indices
/// local to the mesh. The emit writes them as pieces of the file's sections, rebased as they are
/// written (format::SectionPiece::rewrite), whether they were gathered by this compile or read
/// from a `blas-sections` compile cache entry (compiler/compile_cache_blas.h), which is written
/// to the output straight from its file.

#include "compiler/bvh_builder.h"
#include "compiler/bvh_wide.h"
#include "compiler/compile_cache.h"
#include "compiler/emit_instances.h"
#include "compiler/scene_ir.h"
#include "format/kiln_format.h"
#include "format/section_piece.h"

#include <cstdint>
#include <future>
#include <memory>
#include <span>
#include <string>
#include <vector>

namespace kiln::compiler {

/// The fixed-size part of BlasSections (the head of its cache entry).
struct BlasSectionsHead {
    uint32_t mesh_triangles = 0;   ///< the mesh's rows before its tree ordered them (Object triangle_count)
    uint32_t dropped = 0;          ///< degenerate triangles object_space_triangles dropped
    uint32_t triangle_count = 0;   ///< rows in leaf order (SBVH copies included)
    uint32_t unique_triangles = 0; ///< of them first copies of their mesh triangle
    uint32_t depth = 0;            ///< its tree's BvhInfo::depth
    uint32_t node_count = 0, trace_count = 0, wide_count = 0;
    uint32_t tangents = 0, colors = 0, uv1 = 0; ///< 1: it has those rows (one per triangle)
    uint32_t first_copies = 0;     ///< 1: first_copy holds a flag per row; 0: every row is a first copy
    float root_min[3] = {}, root_max[3] = {}; ///< its tree root's box (Blas bounds)
    float mesh_min[3] = {}, mesh_max[3] = {}; ///< its rows' bounds (the instances' boxes)
};
static_assert(sizeof(BlasSectionsHead) == 96);

/// A Blas's arrays with local indices: tree leaves index its own rows from 0, interior nodes its
/// own nodes from 0. The spans point into `entry` (a mapped cache entry, whose pieces are copied
/// from its file) or into arrays this compile holds (`storage`, the trees and their layouts).
struct BlasSections {
    BlasSectionsHead head;
    std::vector<uint32_t> materials; ///< the distinct materials its rows name, ascending
    std::string wide_error;          ///< why its wide collapse failed, else empty
    std::span<const format::TrianglePositions> positions;
    std::span<const format::TriangleAttributes> attributes;
    std::span<const format::TriangleTangents> tangents; ///< empty unless head.tangents
    std::span<const format::TriangleColors> colors;     ///< empty unless head.colors
    std::span<const format::TriangleUvSet1> uv1;        ///< empty unless head.uv1
    std::span<const uint8_t> first_copy;                ///< empty unless head.first_copies
    std::span<const format::BvhNode> nodes;
    std::span<const format::TraceNode> trace;
    std::span<const format::WideBvhNode> wide;
    std::shared_ptr<const CachedPayload> entry;
    std::shared_ptr<const void> storage;
    /// From the cache: its entry's key, and whether its payload hash matched, checked on another
    /// thread while the compile goes on (load_blas_sections); not valid() for sections this
    /// compile gathered. Until check() says so, nothing made from `entry`'s arrays may be kept
    /// (the output is not committed: compiler/compile.cpp).
    CacheKey key;
    std::shared_future<bool> verified;

    /// Whether the arrays are sound: true for gathered ones, else waits for `verified`.
    bool check() const { return !verified.valid() || verified.get(); }
    bool is_first_copy(uint32_t t) const { return first_copy.empty() || first_copy[t] != 0; }
    /// `bytes` (one of the spans) as a piece for the writer: from the entry file when there is one.
    format::SectionPiece piece(std::span<const uint8_t> bytes) const;
};

/// The rows of `rows` (a mesh's object-space rows in input order) gathered into `tree`'s leaf
/// order, with the tree's nodes and `layouts` (which must outlive the result, as `tree` must).
/// `head_in` gives the mesh's counts and bounds (mesh_triangles, dropped, mesh_min/max).
std::shared_ptr<const BlasSections> gather_blas_sections(const TriangleArrays& rows, const BvhBuildResult& tree,
                                                         const TreeLayouts& layouts, const BlasSectionsHead& head_in);

/// Where one Blas lies in the file's arrays (format::Blas's roots and first triangle).
struct BlasPlace {
    uint32_t first_triangle = 0, node_root = 0, trace_root = 0, wide_root = 0;
};

/// Each of scene.meshes' sections: from the compile cache (MeshIR::sections), else gathered from
/// its rows, `trees[k]` and `layouts[k + 1]` (`layouts[0]` is the world's), and then stored in the
/// cache when the compile has a key for it (MeshIR::sections_key). Frees the meshes' rows.
std::vector<std::shared_ptr<const BlasSections>> blas_sections(SceneIR& scene, const std::vector<BvhBuildResult>& trees,
                                                               std::span<const TreeLayouts> layouts);

/// Waits for every mesh's sections from the cache to be checked (BlasSections::check): each bad
/// one is reported to `cache` (CompileCache::stale: removed, warned about, a second run asked
/// for), and any makes this fail. What is made from them may be kept only after it succeeds.
Status check_cached_sections(CompileCache* cache, const std::vector<MeshIR>& meshes);

/// The Blas entries of `parts` after the world's arrays (`world`: the world's triangle, BvhNode,
/// TraceNode and WideBvhNode counts), in order, and where each one's arrays start (`places`).
/// Without `wide` (no WideBvhNodes written) wide_root is kNone and wide_node_count 0. Names are
/// left 0.
std::vector<format::Blas> place_blas(std::span<const std::shared_ptr<const BlasSections>> parts, const BlasPlace& world,
                                     bool wide, std::vector<BlasPlace>& places);

/// Its nodes as stored: leaf ranges and children absolute (node 1, the padding, as it is).
format::SectionPiece bvh_nodes_piece(const BlasSections& s, const BlasPlace& at);
format::SectionPiece trace_nodes_piece(const BlasSections& s, const BlasPlace& at);
format::SectionPiece wide_nodes_piece(const BlasSections& s, const BlasPlace& at);

/// The rebases those pieces apply, on `count` nodes whose first is local node `first`.
void rebase_bvh_nodes(uint8_t* nodes, size_t count, size_t first, const BlasPlace& at);
void rebase_trace_nodes(uint8_t* nodes, size_t count, const BlasPlace& at);
void rebase_wide_nodes(uint8_t* nodes, size_t count, const BlasPlace& at);

/// Appends `count` copies of `fill` to `pieces` as pieces of one shared block of copies (no array
/// of `count` elements): for rows a Blas or the world lacks where another has them.
template <class T>
void append_fill(std::vector<format::SectionPiece>& pieces, const std::shared_ptr<const std::vector<T>>& block,
                 size_t count) {
    const auto* bytes = reinterpret_cast<const uint8_t*>(block->data());
    while (count > 0) {
        const size_t n = std::min(count, block->size());
        pieces.emplace_back(std::span<const uint8_t>(bytes, n * sizeof(T)));
        count -= n;
    }
}

} // namespace kiln::compiler
