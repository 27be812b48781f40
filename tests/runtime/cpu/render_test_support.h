#pragma once
/// \file
/// Helpers for the CPU backend tests: compile a scene into a temp dir, open it, render it.

#include "compiler/compile.h"
#include "format/reader.h"
#include "runtime/cpu/cpu_renderer.h"
#include "runtime/host/scene_loader.h"
#include "tests/test_support.h"

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

namespace kiln::test {

/// A compiled, opened scene and its view. Not movable: the view points into the file.
struct LoadedScene {
    format::KilnFile file;
    SceneView view;
    std::string kiln_path;
};

/// Compiles `scene_json` into `dir` and opens it. Returns the failure of either step.
inline Status load_scene(const std::filesystem::path& scene_json, const std::filesystem::path& dir,
                         LoadedScene& out) {
    compiler::CompileOptions options;
    options.input = scene_json.string();
    options.output = (dir / (scene_json.stem().string() + ".kiln")).string();
    options.threads = 1;
    compiler::CompileReport report;
    KILN_TRY(compiler::compile_scene(options, report));
    out.kiln_path = options.output;
    KILN_TRY(format::KilnFile::open(out.kiln_path, out.file));
    return host::make_scene_view(out.file, out.view);
}

/// Renders `spp` samples in one pass (or in the passes `splits`, each an end sample index).
inline Status render(const SceneView& view, const RenderSettings& settings,
                     const cpu::CpuRenderOptions& options, uint32_t spp,
                     std::unique_ptr<cpu::CpuRenderer>& out,
                     const std::vector<uint32_t>& splits = {}) {
    out = std::make_unique<cpu::CpuRenderer>();
    KILN_TRY(out->init(view, settings, options));
    for (uint32_t end : splits) KILN_TRY(out->render_samples(end));
    return out->render_samples(spp);
}

} // namespace kiln::test
