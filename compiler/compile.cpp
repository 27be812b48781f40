#include "compiler/compile.h"

#include "compiler/blas_sections.h"
#include "compiler/bvh_builder.h"
#include "compiler/compile_cache_blas.h"
#include "compiler/compile_cache_products.h"
#include "compiler/emit.h"
#include "compiler/emit_instances.h"
#include "compiler/environment_import.h"
#include "compiler/instancing.h"
#include "compiler/mesh_import.h"
#include "compiler/scene_json.h"
#include "compiler/scene_txt.h"
#include "format/writer.h"

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <limits>

namespace kiln::compiler {

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point start) {
    return std::chrono::duration<double>(Clock::now() - start).count();
}

/// The compile cache of `options`, or null (none asked for, or the folder is not usable: then a
/// warning says so and the compile goes on without it).
std::unique_ptr<CompileCache> open_cache(const CompileOptions& options, std::vector<std::string>& warnings) {
    if (options.cache_dir.empty()) return nullptr;
    std::string why;
    std::unique_ptr<CompileCache> cache = CompileCache::open(options.cache_dir, options.cache_size_limit, why);
    if (cache == nullptr) warnings.push_back(why);
    return cache;
}

} // namespace

void compute_scene_bounds(SceneIR& scene) {
    float lo[3], hi[3];
    for (int k = 0; k < 3; ++k) {
        lo[k] = std::numeric_limits<float>::max();
        hi[k] = -std::numeric_limits<float>::max();
    }
    auto grow = [&](const float* p) {
        for (int k = 0; k < 3; ++k) {
            lo[k] = std::min(lo[k], p[k]);
            hi[k] = std::max(hi[k], p[k]);
        }
    };
    for (const format::TrianglePositions& t : scene.triangle_positions) {
        grow(t.p0);
        grow(t.p1);
        grow(t.p2);
    }
    for (const format::AnalyticPrimitive& a : scene.analytics) {
        grow(a.bounds_min);
        grow(a.bounds_max);
    }
    for (const format::Instance& i : scene.instances) {
        grow(i.bounds_min);
        grow(i.bounds_max);
    }
    for (int k = 0; k < 3; ++k) {
        scene.settings.bounds_min[k] = lo[k];
        scene.settings.bounds_max[k] = hi[k];
    }
}

namespace {

/// One run of compile_scene from the scene's loading to the write, through `cache` (null: none),
/// with the warnings the cache's opening gave.
Status compile_once(const CompileOptions& options, const BlasBuildSettings& blas_settings, CompileCache* cache,
                    const std::vector<std::string>& cache_warnings, CompileReport& report) {
    const BvhBuildConfig& config = blas_settings.tree;
    const TxtSceneOptions txt_options{options.frame, options.lenient, options.search_paths};
    const bool txt_scene = is_txt_scene_file(options.input);
    Clock::time_point t = Clock::now();
    SceneIR scene;
    scene.warnings = cache_warnings;
    scene.cache = cache;
    // Every return hands over the warnings gathered so far (on failure they often explain the
    // error) and the cache's counts, after evicting what no longer fits; not a run that is to be
    // run again (its cache warnings stay for the next).
    struct WarningsOut {
        SceneIR& scene;
        CompileReport& report;
        ~WarningsOut() {
            if (scene.cache != nullptr && scene.cache->retry_requested()) return;
            if (scene.cache != nullptr) {
                if (scene.cache->stats().total().stored > 0) scene.cache->evict();
                report.cache_dir = scene.cache->dir();
                report.cache = scene.cache->stats();
                for (std::string& w : scene.cache->take_warnings()) scene.warnings.push_back(std::move(w));
            }
            if (report.warnings.empty()) report.warnings = std::move(scene.warnings);
        }
    } warnings_out{scene, report};
    const SceneLoadOptions json_options{options.lenient, options.search_paths};
    scene.instancing = options.instancing;
    KILN_TRY(txt_scene ? load_scene_txt(options.input, txt_options, scene)
                       : load_scene_json(options.input, scene, json_options));
    KILN_TRY(resolve_instancing(scene, &blas_settings));
    for (const std::string& path : options.environments) {
        EnvironmentIR env;
        KILN_TRY(cached_environment_image(scene.cache, path, env, &scene.warnings));
        scene.environments.push_back(std::move(env));
    }
    report.stage_seconds.emplace_back("parse + import", seconds_since(t));
    if (scene.triangle_positions.empty() && scene.analytics.empty() && scene.instances.empty()) {
        return Status::error(options.input + ": the scene has no primitives (no objects, no mesh triangles)");
    }
    compute_scene_bounds(scene);

    t = Clock::now();
    BvhBuildResult bvh;
    KILN_TRY(cached_build_bvh(scene.cache, scene.triangle_positions, scene.analytics, scene.instances, config, bvh));
    // The build time is the one field two compiles of the same scene differ in: reproducible
    // builds (https://reproducible-builds.org/specs/source-date-epoch/) get 0 (format/SPEC.md).
    if (std::getenv("SOURCE_DATE_EPOCH") != nullptr) bvh.info.build_seconds = 0.0f;
    report.stage_seconds.emplace_back("bvh build", seconds_since(t));
    std::vector<BvhBuildResult> blas_trees;
    if (!scene.meshes.empty()) {
        t = Clock::now();
        KILN_TRY(cached_build_blas_trees(scene.cache, scene, config, blas_trees));
        report.stage_seconds.emplace_back("blas build", seconds_since(t));
    }
    if (options.bvh_epo) {
        t = Clock::now();
        KILN_TRY(add_bvh_epo(scene.triangle_positions, config.threads, bvh));
        report.stage_seconds.emplace_back("bvh epo", seconds_since(t));
    }

    t = Clock::now();
    format::KilnWriter writer;
    EmitSummary summary;
    EmitOptions emit_options{options.compress};
    emit_options.wide_bvh = options.wide_bvh;
    emit_options.blas_trees = &blas_trees;
    std::vector<TreeLayouts> layouts; // through the cache; without one, emit_sections computes them
    if (scene.cache != nullptr) {
        KILN_TRY(cached_tree_layouts(scene.cache, bvh, blas_trees, blas_settings.wide, options.wide_bvh, layouts));
        emit_options.layouts = &layouts;
    }
    KILN_TRY(emit_sections(scene, bvh, emit_options, writer, summary));
    if (!summary.wide_bvh_skipped.empty()) scene.warnings.push_back("no wide BVH: " + summary.wide_bvh_skipped);
    report.stage_seconds.emplace_back("emit", seconds_since(t));

    t = Clock::now();
    uint64_t file_bytes = 0;
    // Kept only once every blas-sections entry it was written from passed its check.
    KILN_TRY(writer.write(report.output, options.zstd_level, &file_bytes,
                          [&] { return check_cached_sections(scene.cache, scene.meshes); }));
    report.stage_seconds.emplace_back("write", seconds_since(t));

    report.instances = summary.instances;
    report.unique_meshes = summary.blas;
    report.stored_triangles = scene.triangle_positions.size() + summary.blas_triangles;
    report.effective_triangles = bvh.info.unique_triangles + summary.instanced_triangles;
    report.triangles = scene.triangle_positions.size(); // the world's rows
    report.analytics = scene.analytics.size();
    report.materials = scene.materials.size();
    report.lights = summary.lights;
    report.environments = summary.environments;
    for (const ObjectIR& o : scene.objects) report.dropped_triangles += o.dropped_triangles;
    report.bvh_nodes = bvh.nodes.size();
    report.wide_bvh_nodes = summary.wide_bvh_nodes;
    report.sah_cost = bvh.info.sah_cost;
    report.epo_cost = bvh.info.epo_cost;
    report.epo_computed = (bvh.info.flags & format::kBvhInfoHasEpo) != 0;
    report.bvh_depth = summary.depth;
    report.textures = scene.textures.size();
    report.bvh_triangle_refs = bvh.info.triangle_refs;
    report.bvh_build_seconds = bvh.info.build_seconds;
    report.file_bytes = file_bytes;
    return Status::success(); // warnings_out hands over the warnings and the cache's counts
}

} // namespace

Status compile_scene(const CompileOptions& options, CompileReport& report) {
    namespace fs = std::filesystem;
    report = CompileReport{};
    const TxtSceneOptions txt_options{options.frame, options.lenient, options.search_paths};
    const bool txt_scene = is_txt_scene_file(options.input);
    if (options.to_json) {
        if (!txt_scene) return Status::error(options.input + ": --to-json takes a legacy .txt scene (MATERIAL/CAMERA/OBJECT blocks)");
        report.output = options.output.empty() ? fs::path(options.input).replace_extension(".json").string()
                                               : options.output;
        return write_txt_scene_as_json(options.input, report.output, txt_options, report.file_bytes, report.warnings);
    }
    report.output = options.output.empty() ? fs::path(options.input).replace_extension(".kiln").string()
                                           : options.output;

    if (mesh_format_from_path(options.input) != MeshFormat::Unknown) {
        return Status::error(options.input + ": this is a mesh file; kiln-compile takes a scene JSON that "
                             "names it (an Objects entry with TYPE mesh, or a GLTF entry; docs/scene-format.md)");
    }
    BvhBuildConfig config;
    if (options.bvh_bins != 0) config.bin_count = options.bvh_bins;
    if (options.bvh_max_leaf_size != 0) config.max_leaf_size = options.bvh_max_leaf_size;
    config.threads = options.threads;
    if (options.bvh_builder == "binned") {
        config.builder = BvhBuilder::Binned;
    } else if (options.bvh_builder == "sweep") {
        config.builder = BvhBuilder::Sweep;
    } else if (options.bvh_builder == "sbvh") {
        config.builder = BvhBuilder::Sbvh;
    } else {
        return Status::error("--bvh " + options.bvh_builder + ": expected binned, sweep or sbvh");
    }
    // What the Blas trees and their layouts are built with, for their blas-sections entries.
    BlasBuildSettings blas_settings;
    blas_settings.tree = config;
    blas_settings.wide = wide_bvh_config(config);
    blas_settings.wide_bvh = options.wide_bvh;

    std::vector<std::string> cache_warnings;
    const std::unique_ptr<CompileCache> cache = open_cache(options, cache_warnings);
    Status s = compile_once(options, blas_settings, cache.get(), cache_warnings, report);
    if (!s.ok() && cache != nullptr && cache->retry_requested()) {
        // A blas-sections entry, read with its check left for later (Read::Deferred), turned out
        // bad once used: it is removed and warned about, and the compile runs once more without
        // it (every such entry of the first run was checked: one more run is enough).
        cache->begin_retry();
        const std::string output = report.output;
        report = CompileReport{};
        report.output = output;
        s = compile_once(options, blas_settings, cache.get(), cache_warnings, report);
    }
    return s;
}

} // namespace kiln::compiler
