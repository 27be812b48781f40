#pragma once
/// \file
/// Turns a finished render (mean radiance + AOV means) into files: one multi-layer EXR, or a PNG
/// plus one visualisation PNG per AOV (out.png, out.albedo.png, ...).

#include "format/status.h"
#include "runtime/host/aov.h"
#include "runtime/image/image_writer.h"

#include <cstdint>
#include <string>
#include <vector>

namespace kiln::app {

/// Backend-independent result of a render: means, not sums.
struct RenderedImage {
    uint32_t width = 0;
    uint32_t height = 0;
    std::vector<float> rgb;                   ///< 3 floats per pixel
    std::vector<float> aovs[host::kAovCount]; ///< empty when not rendered
};

/// What to write and how.
struct OutputOptions {
    std::string path; ///< ends in .exr or .png
    image::ExrPixelType exr_type = image::ExrPixelType::Float;
    image::PngEncoding png_encoding = image::PngEncoding::Srgb;
    std::vector<image::Attribute> metadata; ///< EXR header attributes
};

/// What a render was, for the EXR header (docs/kiln-render.md, "Outputs", lists the keys).
struct RenderMetadata {
    uint32_t spp = 0;            ///< samples rendered
    uint32_t spp_requested = 0;
    uint32_t seed = 0;
    uint32_t depth = 0;
    uint32_t rr_start_depth = 0; ///< 0 = Russian roulette off
    double render_seconds = 0.0;
    std::string integrator;      ///< path or bsdf
    std::string environment;     ///< the map's name, or none
    std::string backend;
    std::string scene;
    std::string version;
    std::string commit;
};

/// The typed EXR attributes of `m` (counts as ints, saturated at INT32_MAX; seconds as a float).
std::vector<image::Attribute> exr_attributes(const RenderMetadata& m);

/// True for a path ending in ".exr" (case-insensitive); false for ".png".
bool is_exr_path(const std::string& path);

/// The PNG path of an AOV beside `path`: "dir/out.png" -> "dir/out.albedo.png".
std::string aov_png_path(const std::string& path, host::Aov aov);

/// The 8-bit RGB visualisation of an AOV used for PNG output (normals * 0.5 + 0.5, depth
/// normalised to the farthest hit, false colours for material ids and BVH heat).
std::vector<uint8_t> visualize_aov(const RenderedImage& image, host::Aov aov,
                                   image::PngEncoding color_encoding);

/// Writes every output file; appends the paths written to `written`.
Status write_outputs(const RenderedImage& image, const OutputOptions& options,
                     std::vector<std::string>& written);

} // namespace kiln::app
