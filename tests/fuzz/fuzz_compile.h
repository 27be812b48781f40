#pragma once
/// \file
/// The rest of the compiler, in memory, for the scene front-end fuzz targets: a scene that loaded
/// gets its bounds, BVH, emitted sections and serialised bytes, which must pass the .kiln
/// validator and render (the compiler never writes a file the runtime refuses).

#include "compiler/bvh_builder.h"
#include "compiler/compile.h"
#include "compiler/emit.h"
#include "compiler/scene_ir.h"
#include "format/writer.h"
#include "tests/fuzz/fuzz_support.h"

#include <algorithm>
#include <limits>
#include <vector>

namespace kiln::fuzz {

/// Bounds, BVH, emit, serialise, validate, render: any refusal after the BVH is a finding.
inline void compile_validate_render(compiler::SceneIR& scene) {
    if (scene.triangle_positions.empty() && scene.analytics.empty()) return;
    compiler::compute_scene_bounds(scene);
    compiler::BvhBuildConfig config;
    config.threads = 1;
    compiler::BvhBuildResult bvh;
    if (!compiler::build_bvh(scene.triangle_positions, scene.analytics, config, bvh).ok()) return;
    format::KilnWriter writer;
    compiler::EmitSummary summary;
    if (!compiler::emit_sections(scene, bvh, compiler::EmitOptions{}, writer, summary).ok()) return;
    std::vector<uint8_t> bytes;
    if (Status s = writer.to_bytes(bytes); !s.ok()) finding("to_bytes: " + s.message());
    format::KilnFile file;
    if (Status s = format::KilnFile::from_bytes(std::move(bytes), "compiled.kiln", file); !s.ok()) {
        finding("the compiler wrote a file the validator refuses: " + s.message());
    }
    render_tiny(file);
}

} // namespace kiln::fuzz
