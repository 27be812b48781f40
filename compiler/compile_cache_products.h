#pragma once
/// \file
/// The compile's expensive steps through the compile cache (compiler/compile_cache.h): each
/// function computes the key of its product from the inputs and settings it depends on, returns
/// the cached product on a hit, and otherwise runs the plain step and stores its result. With a
/// null cache each is exactly the plain step. What goes into each key: docs/kiln-compile.md
/// ("Compile cache").

#include "compiler/bvh_builder.h"
#include "compiler/compile_cache.h"
#include "compiler/emit_instances.h"
#include "compiler/environment_import.h"
#include "compiler/scene_ir.h"
#include "compiler/texture_import.h"
#include "format/status.h"

#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace kiln::compiler {

/// Adds every BvhBuildConfig field that shapes a tree to a key (not the thread count, which does
/// not change the tree).
void add_bvh_config(CacheKeyBuilder& k, const BvhBuildConfig& config);

/// Adds what a mesh's object-space rows depend on to a key: the parsed arrays' content hash
/// `source_hash` (mesh_source_hash, which leaves the materials out so that placements with other
/// materials still group), and each part's material and per-triangle materials (MeshData's
/// materials: scene material ids, which another Materials list renumbers).
void add_mesh_rows_key(CacheKeyBuilder& k, const MeshSourceIR& source, uint64_t source_hash);

/// build_bvh (world tree). Keyed on the triangles' positions, the analytic primitives' and
/// instances' world bounds (what the builder reads: not their materials) and the builder
/// settings (not the thread count, which does not change the tree). A hit carries the original
/// BvhInfo, build_seconds included, so the output stays byte-identical.
Status cached_build_bvh(CompileCache* cache, std::span<const format::TrianglePositions> triangles,
                        std::span<const format::AnalyticPrimitive> analytics,
                        std::span<const format::Instance> instances, const BvhBuildConfig& config, BvhBuildResult& out);

/// build_blas_trees: each unique mesh's tree keyed on its object-space positions and the builder
/// settings; only the meshes missing from the cache are built (in parallel, as before). A mesh
/// whose sections came from the cache (MeshIR::sections) gets no tree (an empty one).
Status cached_build_blas_trees(CompileCache* cache, const SceneIR& scene, const BvhBuildConfig& config,
                               std::vector<BvhBuildResult>& trees);

/// tree_layouts of the world tree, then of each Blas tree, keyed on each tree's nodes and the wide
/// collapse's settings; trees of fewer than kCachedLayoutMinNodes nodes are computed (cheaper than
/// an entry). An empty tree (a mesh with cached sections) gets empty layouts.
Status cached_tree_layouts(CompileCache* cache, const BvhBuildResult& world, const std::vector<BvhBuildResult>& blas_trees,
                           const WideBvhConfig& config, bool wide, std::vector<TreeLayouts>& out);
inline constexpr size_t kCachedLayoutMinNodes = 4096;

/// object_space_triangles (compiler/instancing.h) of a mesh placed more than once, keyed on
/// add_mesh_rows_key (its parsed arrays' content hash and its parts' materials); the
/// entry holds the rows and the dropped count. Skips append_mesh's copy (normals computed,
/// degenerate triangles dropped) of every instanced mesh on a warm compile.
Status cached_object_space_triangles(CompileCache* cache, const MeshSourceIR& source, uint64_t source_hash,
                                     TriangleArrays& out, uint32_t& dropped);

/// parse_ply (compiler/mesh_builder.h) keyed on the file's path and stable identity
/// (stable_file_identity: device, inode, size, modification and status-change times) instead of
/// its bytes, so a hit reads neither the file nor parses it. A file changed within the last
/// kStableFileNanoseconds is parsed and not stored. The entry holds the parsed arrays and the
/// skipped-face count (its warning is given again on a hit).
Status cached_parse_ply(CompileCache* cache, const std::string& path, MeshData& out, uint32_t& small_polygons);

/// decode_image keyed on the encoded bytes (and the texel limit). The image's pixels_hash is set
/// (read back on a hit, computed for the entry on a miss).
Status cached_decode_image(CompileCache* cache, std::span<const uint8_t> encoded, const std::string& name_hint,
                           const std::string& where, DecodedImage& out);

/// build_mip_chain of `image` keyed on level 0's bytes, size and format; the entry holds the
/// levels below level 0 (level 0 is the input). `rgba8_hash` is content_hash (seed 0) of the
/// image's pixels, which the caller already has (add_texture's dedupe; an image from the cache
/// brings it): the 4 MB-per-2K-texture level 0 is hashed at most once. On a hit with `image`
/// itself read from the cache, `out` holds the chain as pieces of the two mapped entries
/// (TextureIR::pieces), copying nothing.
Status cached_mip_chain(CompileCache* cache, const DecodedImage& image, uint64_t rgba8_hash,
                        format::TextureFormat texture_format, TextureIR& out);

/// load_environment_image keyed on the file's bytes: texels, size and the count of texels set
/// to 0 (its warning is given again on a hit).
Status cached_environment_image(CompileCache* cache, const std::string& path, EnvironmentIR& out,
                                std::vector<std::string>* warnings);

/// bake_environment keyed on the texels, size, intensity, rotation and default flag.
Status cached_bake_environment(CompileCache* cache, const EnvironmentIR& env, BakedEnvironment& out);

} // namespace kiln::compiler
