#pragma once
/// \file
/// Helpers shared by the fuzz targets (tests/fuzz/fuzz_*.cpp): a scratch directory per process for
/// front ends that read files by path, and the tiny CPU render every validated .kiln gets.
/// docs/fuzzing.md describes the targets and the campaign.

#include "format/reader.h"
#include "format/status.h"
#include "runtime/core/camera.h"
#include "runtime/core/trace_bvh.h"
#include "runtime/core/traverse_wide.h"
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
/// The GPU traversals' host builds over the same validated file: camera rays through the trace
/// layout and the wide tree when the file has them (the CPU render above uses the reference
/// traversal only). Validated trees may be hostile; traversal must stay inside them.
inline void trace_tiny(const SceneView& scene) {
    const Camera camera = make_camera(*scene.settings, 4, 4);
    for (uint32_t i = 0; i < 16; ++i) {
        Ray ray = camera_ray(camera, i % 4, i / 4, 0.5f, 0.5f, 0.5f, 0.5f);
        ray.alpha_seed = i;
        Hit hit;
        TraversalStats stats;
        if (scene.trace_node_count != 0) {
            (void)scene_trace_closest(scene, ray, hit, i % 2 ? &stats : nullptr);
            (void)scene_trace_any(scene, ray, nullptr);
        }
        if (scene.wide_node_count != 0) {
            (void)intersect_closest_wide(scene, ray, hit, &stats);
            (void)intersect_any_wide(scene, ray, nullptr);
        }
    }
}

inline void render_tiny(const format::KilnFile& file) {
    SceneView scene;
    if (!host::make_scene_view(file, scene).ok()) return; // a consistent refusal, not a finding
    trace_tiny(scene);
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
