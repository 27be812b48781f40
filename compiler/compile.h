#pragma once
/// \file
/// The whole compile: read a scene, build the BVH, write the `.kiln`.

#include "compiler/compile_cache.h"
#include "format/status.h"

#include <cstdint>
#include <string>
#include <vector>

namespace kiln::compiler {

struct CompileOptions {
    std::string input;            ///< scene JSON (mesh files are named from it)
    std::string output;           ///< .kiln path; empty = next to the input with extension .kiln
    uint32_t bvh_bins = 0;        ///< 0 = builder default
    uint32_t bvh_max_leaf_size = 0; ///< 0 = builder default
    std::string bvh_builder = "binned"; ///< `--bvh`: binned, sweep or sbvh (BvhBuilder)
    bool bvh_epo = false;         ///< compute End-Point Overlap into BvhInfo (`--epo`; slow on big scenes)
    uint32_t threads = 0;         ///< 0 = all cores
    bool compress = false;        ///< zstd-compress the cold sections
    bool wide_bvh = true;         ///< write the wide BVH section (`--no-wide-bvh` clears)
    int zstd_level = 3;
    /// Extra environment maps (`--env`), stored after the scene's own, chosen at render time.
    std::vector<std::string> environments;
    bool lenient = false;         ///< `--lenient`: unknown scene keys and lines are warnings, not errors
    /// `--search-path DIR` (repeatable): folders where a scene's asset paths are looked for after
    /// the scene's own folder (docs/scene-format.md, "Asset paths").
    std::vector<std::string> search_paths;
    uint32_t frame = 0;           ///< `--frame K`: the animation frame of a legacy .txt scene
    bool to_json = false;         ///< `--to-json`: write a legacy .txt scene as course JSON, compile nothing
    /// `--instancing auto|off`: auto stores a mesh placed twice or more once (Blas + Instances);
    /// off flattens every placement into world-space triangles (compiler/instancing.h).
    bool instancing = true;
    /// The compile cache folder (compiler/compile_cache.h); empty = no cache. kiln-compile fills
    /// it from `--cache DIR`, else default_cache_dir(), and clears it for `--no-cache`.
    std::string cache_dir;
    uint64_t cache_size_limit = kDefaultCacheSizeLimit; ///< `--cache-size`, bytes
};

/// What a compile did, for `-v`.
struct CompileReport {
    std::string output;
    uint64_t triangles = 0;
    uint64_t analytics = 0;
    uint64_t materials = 0;
    uint64_t lights = 0;
    uint64_t environments = 0;
    uint64_t dropped_triangles = 0;
    uint64_t bvh_nodes = 0;
    uint64_t wide_bvh_nodes = 0;  ///< WideBvhNodes written (0 = none)
    float sah_cost = 0.0f;
    float epo_cost = 0.0f;        ///< 0 when not computed
    bool epo_computed = false;    ///< `--epo`: epo_cost holds the metric
    uint32_t bvh_depth = 0;       ///< levels below the root of the deepest leaf (BvhInfo::depth)
    uint64_t textures = 0;        ///< textures stored (Textures section)
    uint64_t bvh_triangle_refs = 0; ///< > triangles when SBVH duplicated references
    double bvh_build_seconds = 0.0; ///< the builder alone (BvhInfo::build_seconds)
    uint64_t file_bytes = 0;
    uint64_t instances = 0;         ///< Instances written (0: single level)
    uint64_t unique_meshes = 0;     ///< Blas entries: meshes stored once for their instances
    uint64_t stored_triangles = 0;  ///< triangle rows in the file (world + every Blas)
    uint64_t effective_triangles = 0; ///< triangles the scene shows: world + each instance's mesh
    std::string cache_dir;           ///< the cache used, empty when none (off or not usable)
    CacheStats cache;                ///< what the compile found in and stored to it
    std::vector<std::string> warnings;
    /// (stage name, seconds) in order.
    std::vector<std::pair<std::string, double>> stage_seconds;
};

struct SceneIR;

/// World bounds of every primitive, stored in SceneSettings for the runtime and kiln-dump.
void compute_scene_bounds(SceneIR& scene);

Status compile_scene(const CompileOptions& options, CompileReport& report);

} // namespace kiln::compiler
