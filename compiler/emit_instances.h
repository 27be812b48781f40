#pragma once
/// \file
/// The bottom level of an instanced scene (issue 16, format 1.5): one tree per unique mesh (Blas),
/// built in parallel, and each tree's traversal layouts. The emit writes each Blas's triangles
/// after the world's in leaf order, and every node array (BvhNodes, TraceBvhNodes, WideBvhNodes)
/// as the world tree followed by each Blas's tree with indices made absolute
/// (compiler/blas_sections.h). format/kiln_format.h (Instance, Blas) describes the layout.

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

/// One tree's traversal layouts over its own nodes (indices local to the tree): what the emit
/// writes for each tree (a Blas's rebased as written, compiler/blas_sections.h), computed once
/// per tree by tree_layouts or read from the compile cache (compiler/compile_cache_products.h).
struct TreeLayouts {
    std::vector<format::TraceNode> trace;
    WideBvhResult wide;
    std::string wide_error; ///< why the wide collapse failed; empty when it worked or was not asked for
};

/// The TraceBvhNodes of `tree`, and its WideBvhNodes when `wide`.
TreeLayouts tree_layouts(const BvhBuildResult& tree, const WideBvhConfig& config, bool wide);

/// World-space area of Blas triangle `t` placed by `instance`.
float instance_triangle_area(const format::Instance& instance, const format::TrianglePositions& t);

} // namespace kiln::compiler
