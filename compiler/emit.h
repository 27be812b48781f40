#pragma once
/// \file
/// Turns the compiler's in-memory scene and its BVH into the sections of a `.kiln` file: geometry
/// reordered into BVH-leaf order, string ids resolved, the light list collected.

#include "compiler/bvh_builder.h"
#include "compiler/emit_instances.h"
#include "compiler/scene_ir.h"
#include "format/status.h"
#include "format/writer.h"

#include <string>
#include <vector>

namespace kiln::compiler {

struct EmitOptions {
    bool compress = false; ///< zstd-compress the cold sections (attributes, objects, strings)
    bool wide_bvh = true;  ///< also write WideBvhNodes (compiler/bvh_wide.h; `kiln-compile --no-wide-bvh` skips)
    /// Instanced scenes: one tree per scene.meshes entry (build_blas_trees), alive until the write.
    const std::vector<BvhBuildResult>* blas_trees = nullptr;
    /// The traversal layouts of the world tree and then each Blas tree, when the compile has them
    /// already (the compile cache); null: computed here.
    const std::vector<TreeLayouts>* layouts = nullptr;
};

/// The wide collapse's settings for trees built with `info`'s SAH constants.
WideBvhConfig wide_bvh_config(const format::BvhInfo& info);
/// The same for trees built with `config` (whose BvhInfo holds its SAH constants).
WideBvhConfig wide_bvh_config(const BvhBuildConfig& config);

struct EmitSummary {
    uint64_t lights = 0;
    uint64_t environments = 0;
    uint64_t wide_bvh_nodes = 0;  ///< WideBvhNodes written (0 = none)
    float wide_bvh_sah = 0.0f;    ///< its collapse's SAH cost
    std::string wide_bvh_skipped; ///< why no wide tree was written although asked for, else empty
    uint64_t instances = 0;       ///< Instances written (0: a single-level file)
    uint64_t blas = 0;            ///< Blas entries (unique meshes stored once)
    uint64_t blas_triangles = 0;  ///< triangle rows of all Blas (SBVH copies included)
    uint64_t instanced_triangles = 0; ///< triangles the instances place (each Blas's unique ones x its instances)
    uint32_t depth = 0;           ///< BvhInfo::depth written (world tree and every Blas)
};

/// Fills `writer` with every section. `bvh` must have been built over `scene`'s primitives.
/// Reorders `scene`'s geometry into BVH-leaf order in place, and the writer refers to it and to
/// `bvh.nodes` without copying: keep both alive and unchanged until the file is written.
Status emit_sections(SceneIR& scene, const BvhBuildResult& bvh, const EmitOptions& options,
                     format::KilnWriter& writer, EmitSummary& summary);

/// Surface area of an analytic primitive in world space (exact for boxes and uniformly scaled
/// spheres; Thomsen's ellipsoid approximation, within about 1%, otherwise).
float analytic_area(const format::AnalyticPrimitive& prim);

} // namespace kiln::compiler
