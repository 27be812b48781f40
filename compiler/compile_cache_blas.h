#pragma once
/// \file
/// The `blas-sections` compile cache entry: a unique mesh's BlasSections (compiler/blas_sections.h)
/// as the .kiln stores them, so that a warm compile of an instanced scene neither rebuilds nor
/// reads back the mesh's rows, tree and layouts into memory: the emit writes the entry's arrays
/// to the output straight from its file. docs/kiln-compile.md ("Compile cache").

#include "compiler/blas_sections.h"
#include "compiler/bvh_builder.h"
#include "compiler/bvh_wide.h"
#include "compiler/compile_cache.h"
#include "compiler/scene_ir.h"

#include <cstdint>
#include <memory>

namespace kiln::compiler {

/// What a Blas's trees are built with: the tree builder's settings (not the thread count), the
/// wide collapse's, and whether the wide tree is written.
struct BlasBuildSettings {
    BvhBuildConfig tree;
    WideBvhConfig wide;
    bool wide_bvh = true;
};

/// The key of `source`'s blas-sections entry: what its rows depend on (as the mesh-triangles key:
/// the parsed arrays' content hash `source_hash`, each part's material and per-triangle
/// materials) and what its trees do (`settings`).
CacheKey blas_sections_key(const MeshSourceIR& source, uint64_t source_hash, const BlasBuildSettings& settings);

/// The sections stored under `key`, as views into the entry (mapped, kept open), or null: a miss,
/// or a bad entry (removed and warned about, as every kind's). Its header, size and layout are
/// checked here, its payload hash on another thread (CompileCache::Read::Deferred,
/// BlasSections::verified): check_cached_sections must pass before anything made from it is kept.
std::shared_ptr<const BlasSections> load_blas_sections(CompileCache& cache, const CacheKey& key);

/// Stores `sections` under `key`, its arrays written into the entry from where they are.
void store_blas_sections(CompileCache& cache, const CacheKey& key, const BlasSections& sections);

} // namespace kiln::compiler
