#pragma once
/// \file
/// The bottom level of an instanced scene (issue 16, format 1.5): one tree per unique mesh (Blas),
/// built in parallel, its triangles appended after the world's in leaf order, and every node
/// array (BvhNodes, TraceBvhNodes, WideBvhNodes) as the world tree followed by each Blas's tree
/// with indices made absolute. format/kiln_format.h (Instance, Blas) describes the layout.

#include "compiler/bvh_builder.h"
#include "compiler/bvh_wide.h"
#include "compiler/scene_ir.h"
#include "format/kiln_format.h"
#include "format/status.h"

#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace kiln::compiler {

/// One tree per scene.meshes entry, with `config` (SBVH may duplicate triangles inside a Blas).
/// Several meshes build at once, one thread each; a single mesh gets every thread. With `have`,
/// the trees of meshes where (*have)[i] != 0 are already in `trees` (from the compile cache) and
/// only the others are built.
Status build_blas_trees(const SceneIR& scene, const BvhBuildConfig& config, std::vector<BvhBuildResult>& trees,
                        const std::vector<uint8_t>* have = nullptr);

/// Appends every mesh's triangles (in its tree's leaf order) after the world's in scene's arrays,
/// and fills `blas` with each one's range, bounds and depth (tree roots and names are set by
/// combine_*). Tangents and colours become parallel to all triangles when any part has them;
/// second uvs when `uses_uv1`. `first_copy[t - world]`: whether Blas triangle t is the first copy
/// of its mesh triangle (SBVH), for lights. Frees the meshes' arrays.
void append_blas_triangles(SceneIR& scene, const std::vector<BvhBuildResult>& trees, bool uses_uv1,
                           std::vector<format::Blas>& blas, std::vector<uint8_t>& first_copy);

/// BvhNodes: the world tree, then each Blas's tree (roots even, leaf ranges and children absolute).
std::vector<format::BvhNode> combine_bvh_nodes(const BvhBuildResult& world, const std::vector<BvhBuildResult>& trees,
                                               std::vector<format::Blas>& blas);

/// One tree's traversal layouts over its own nodes (indices local to the tree): what
/// combine_trace_nodes and combine_wide_nodes put together, computed once per tree by
/// tree_layouts or read from the compile cache (compiler/compile_cache_products.h).
struct TreeLayouts {
    std::vector<format::TraceNode> trace;
    WideBvhResult wide;
    std::string wide_error; ///< why the wide collapse failed; empty when it worked or was not asked for
};

/// The TraceBvhNodes of `tree`, and its WideBvhNodes when `wide`.
TreeLayouts tree_layouts(const BvhBuildResult& tree, const WideBvhConfig& config, bool wide);

/// TraceBvhNodes of every tree, world first, indices absolute (Blas::trace_root set). `layouts`:
/// the world's, then each Blas's.
std::vector<format::TraceNode> combine_trace_nodes(std::span<const TreeLayouts> layouts, std::vector<format::Blas>& blas);

/// WideBvhNodes of every tree, world first (Blas::wide_root set); fails when any tree could not be
/// collapsed (then no wide tree is written: Blas::wide_root stays kNone).
Status combine_wide_nodes(std::span<const TreeLayouts> layouts, std::vector<format::Blas>& blas, WideBvhResult& out);

/// World-space area of Blas triangle `t` placed by `instance`.
float instance_triangle_area(const format::Instance& instance, const format::TrianglePositions& t);

} // namespace kiln::compiler
