#pragma once
/// \file
/// Writes rendered images: multi-channel OpenEXR (linear, half or float, ZIP-compressed, with
/// string metadata) through tinyexr, and 8-bit PNG through stb_image_write. Every file is written
/// atomically (format::write_file_atomically); errors name the file.

#include "format/status.h"

#include <cstdint>
#include <span>
#include <string>
#include <utility>
#include <vector>

namespace kiln::image {

/// Sample type of EXR channels.
enum class ExrPixelType { Half, Float };

/// How linear values become 8-bit PNG levels.
enum class PngEncoding {
    Srgb,   ///< sRGB OETF (IEC 61966-2-1), clamped to [0, 1], rounded to the nearest level
    Linear, ///< floor(255 * clamp(v, 0, 1)), no gamma: the CIS 565 base code's encoding
};

/// One group of channels, interleaved per pixel, rows top to bottom.
struct ImageLayer {
    std::string name;                  ///< "" for the main layer, else channels are "name.channel"
    std::vector<std::string> channels; ///< channel names within the layer ("R", "G", "B")
    const float* pixels = nullptr;     ///< channels.size() floats per pixel
    bool force_float = false;          ///< keep 32-bit floats even in a half file (ids, counts)
};

/// OpenEXR attribute types Kiln writes (OpenEXR's "string", "int" (signed 32-bit) and "float").
enum class AttributeType { String, Int, Float };

/// One typed attribute of the EXR header ("kiln:spp" = int 64), so readers get numbers, not text.
struct Attribute {
    std::string name;
    AttributeType type = AttributeType::String;
    std::string text;      ///< String
    int32_t int_value = 0; ///< Int
    float float_value = 0.0f; ///< Float

    static Attribute string(std::string name, std::string value) {
        return {std::move(name), AttributeType::String, std::move(value), 0, 0.0f};
    }
    static Attribute integer(std::string name, int32_t value) {
        return {std::move(name), AttributeType::Int, {}, value, 0.0f};
    }
    static Attribute real(std::string name, float value) {
        return {std::move(name), AttributeType::Float, {}, 0, value};
    }
};

/// Writes every layer's channels into one scanline EXR. Channels are stored sorted by full name,
/// as OpenEXR requires; each carries its layer prefix.
Status write_exr(const std::string& path, uint32_t width, uint32_t height,
                 std::span<const ImageLayer> layers, std::span<const Attribute> attributes,
                 ExrPixelType type);

/// Writes 8-bit pixels (1 to 4 channels interleaved, rows top to bottom) as a PNG.
Status write_png8(const std::string& path, uint32_t width, uint32_t height, uint32_t channels,
                  std::span<const uint8_t> pixels);

/// Encodes `rgb` (3 floats per pixel) with `encoding` and writes an RGB PNG.
Status write_png_rgb(const std::string& path, uint32_t width, uint32_t height,
                     std::span<const float> rgb, PngEncoding encoding);

/// The sRGB opto-electronic transfer function (IEC 61966-2-1) of a linear value in [0, 1].
float srgb_oetf(float linear);

/// One 8-bit level of a linear value with the given encoding. NaN encodes as 0.
uint8_t encode_level(float value, PngEncoding encoding);

} // namespace kiln::image
