#pragma once
/// \file
/// Helpers shared by the fuzz targets (tests/fuzz/fuzz_*.cpp): a scratch directory per process for
/// front ends that read files by path, and the tiny CPU render every validated .kiln gets.
/// docs/fuzzing.md describes the targets and the campaign.

#include "format/reader.h"
#include "format/status.h"
#include "runtime/cpu/cpu_renderer.h"
#include "runtime/host/scene_loader.h"

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <unistd.h>

namespace kiln::fuzz {

/// A directory private to this process (under $TMPDIR, preferably a tmpfs), created once.
inline const std::filesystem::path& scratch_dir() {
    static const std::filesystem::path dir = [] {
        std::filesystem::path d = std::filesystem::temp_directory_path() /
                                  ("kiln-fuzz-" + std::to_string(::getpid()));
        std::filesystem::create_directories(d);
        return d;
    }();
    return dir;
}

/// Writes `data` to `scratch_dir()/name` (replacing it) and returns the path; empty on failure.
inline std::string write_scratch(const std::string& name, const uint8_t* data, size_t size) {
    const std::string path = (scratch_dir() / name).string();
    std::FILE* f = std::fopen(path.c_str(), "wb");
    if (f == nullptr) return {};
    const bool ok = size == 0 || std::fwrite(data, 1, size, f) == size;
    if (std::fclose(f) != 0 || !ok) return {};
    return path;
}

/// Aborts with a message: a broken invariant is a finding, like a sanitizer report.
[[noreturn]] inline void finding(const std::string& what) {
    std::fprintf(stderr, "kiln fuzz finding: %s\n", what.c_str());
    std::abort();
}

/// Builds the SceneView of a validated file and renders 8x8 pixels, 1 sample, depth 4, on one CPU
/// thread with every AOV on. A file that validated must never fail to render.
inline void render_tiny(const format::KilnFile& file) {
    SceneView scene;
    if (!host::make_scene_view(file, scene).ok()) return; // a consistent refusal, not a finding
    RenderSettings settings;
    settings.width = 8;
    settings.height = 8;
    settings.max_depth = 4;
    cpu::CpuRenderOptions options;
    options.threads = 1;
    options.tile_size = 8;
    options.aov_mask = host::kAllAovs;
    cpu::CpuRenderer renderer;
    if (Status s = renderer.init(scene, settings, options); !s.ok()) finding("init: " + s.message());
    if (Status s = renderer.render_samples(1); !s.ok()) finding("render: " + s.message());
}

} // namespace kiln::fuzz
