#pragma once
/// \file
/// Test helpers for environment maps: synthetic maps baked in memory into a SceneView, and
/// Radiance .hdr files written by hand (flat RGBE scanlines) for scenes compiled from JSON.

#include "compiler/environment_import.h"
#include "runtime/core/scene_view.h"

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

namespace kiln::test {

/// A baked map and the SceneView over it (no geometry).
struct BakedMapScene {
    compiler::BakedEnvironment baked;
    SceneView view;
};

inline void bake_into_view(const compiler::EnvironmentIR& env, BakedMapScene& out) {
    compiler::BakedEnvironment b;
    if (!compiler::bake_environment(env, b).ok()) return;
    out.baked = std::move(b);
    out.view = SceneView{};
    out.view.environments = &out.baked.map;
    out.view.environment_count = 1;
    out.view.default_environment = 0;
    out.view.environment_data = out.baked.bytes.data();
    out.view.environment_data_size = out.baked.bytes.size();
}

/// Writes `texels` (w * h RGB, row 0 = top) as an uncompressed Radiance RGBE file. `w` must be
/// below 8 or the first pixel of a row must not start with (2, 2) (then readers take it for RLE).
inline bool write_hdr(const std::filesystem::path& path, uint32_t w, uint32_t h, const std::vector<float>& texels) {
    std::ofstream out(path, std::ios::binary);
    out << "#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y " << h << " +X " << w << "\n";
    for (size_t i = 0; i < size_t{w} * h; ++i) {
        const float* c = &texels[i * 3];
        const float m = std::max(c[0], std::max(c[1], c[2]));
        unsigned char rgbe[4] = {0, 0, 0, 0};
        if (m > 1e-32f) {
            int e;
            const float scale = std::frexp(m, &e) * 256.0f / m;
            for (int k = 0; k < 3; ++k) rgbe[k] = static_cast<unsigned char>(c[k] * scale);
            rgbe[3] = static_cast<unsigned char>(e + 128);
        }
        out.write(reinterpret_cast<const char*>(rgbe), 4);
    }
    return static_cast<bool>(out);
}

/// The value an RGBE round trip gives for v in (0.5, 1]: exact for multiples of 1/256.
inline float rgbe_exact(float v) { return std::floor(v * 256.0f) / 256.0f; }

} // namespace kiln::test
