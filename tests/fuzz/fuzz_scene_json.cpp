/// \file
/// Fuzz target: the course-dialect JSON front end on arbitrary text. A scene that loads is taken
/// through the rest of the compiler in memory (bounds, BVH build, emit, serialise), and the bytes
/// must then pass the .kiln validator and render: the compiler never writes a file the runtime
/// refuses.

#include "compiler/bvh_builder.h"
#include "compiler/emit.h"
#include "compiler/scene_json.h"
#include "format/writer.h"
#include "tests/fuzz/fuzz_support.h"

#include <algorithm>
#include <limits>
#include <string>
#include <vector>

namespace {

/// World bounds, as compile_scene computes them (compiler/compile.cpp).
void set_bounds(kiln::compiler::SceneIR& scene) {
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
    for (const auto& t : scene.triangle_positions) {
        grow(t.p0);
        grow(t.p1);
        grow(t.p2);
    }
    for (const auto& a : scene.analytics) {
        grow(a.bounds_min);
        grow(a.bounds_max);
    }
    for (int k = 0; k < 3; ++k) {
        scene.settings.bounds_min[k] = lo[k];
        scene.settings.bounds_max[k] = hi[k];
    }
}

} // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    using namespace kiln;
    const std::string text(reinterpret_cast<const char*>(data), size);
    compiler::SceneIR scene;
    // Relative mesh paths resolve inside the scratch directory, where no mesh files are.
    const std::string path = (fuzz::scratch_dir() / "scene.json").string();
    if (!compiler::load_scene_json_text(text, path, scene).ok()) return 0;
    if (scene.triangle_positions.empty() && scene.analytics.empty()) return 0;
    set_bounds(scene);
    compiler::BvhBuildConfig config;
    config.threads = 1;
    compiler::BvhBuildResult bvh;
    if (!compiler::build_bvh(scene.triangle_positions, scene.analytics, config, bvh).ok()) return 0;
    format::KilnWriter writer;
    compiler::EmitSummary summary;
    if (!compiler::emit_sections(scene, bvh, compiler::EmitOptions{}, writer, summary).ok()) return 0;
    std::vector<uint8_t> bytes;
    if (Status s = writer.to_bytes(bytes); !s.ok()) fuzz::finding("to_bytes: " + s.message());
    format::KilnFile file;
    if (Status s = format::KilnFile::from_bytes(std::move(bytes), "compiled.kiln", file); !s.ok()) {
        fuzz::finding("the compiler wrote a file the validator refuses: " + s.message());
    }
    fuzz::render_tiny(file);
    return 0;
}
