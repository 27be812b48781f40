#pragma once
/// \file
/// Compile-time textures: decoding encoded images (PNG, JPEG and whatever else OpenImageIO reads)
/// to RGBA8, and adding them to a SceneIR once each.

#include "compiler/scene_ir.h"
#include "format/status.h"

#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

namespace kiln::compiler {

/// An image decoded to 8-bit RGBA, row-major from the top-left pixel.
struct DecodedImage {
    uint32_t width = 0;
    uint32_t height = 0;
    std::vector<uint8_t> rgba; ///< width * height * 4 bytes, when decoded by this compile
    /// The pixels read back from the compile cache instead (rgba empty): a view into the mapped
    /// entry that `backing` keeps (and the entry file the writer copies them from), so a warm
    /// compile copies no texture through memory (DamagedHelmet: 84 MB).
    format::SectionPiece view;
    std::shared_ptr<const void> backing;
    std::span<const uint8_t> pixels() const { return view.bytes.data() != nullptr ? view.bytes : std::span<const uint8_t>(rgba); }
    format::SectionPiece pixels_piece() const { return view.bytes.data() != nullptr ? view : format::SectionPiece(rgba); }
    /// content_hash of pixels(), when known (an image from the compile cache, or one just stored
    /// there): add_texture hashes the pixels otherwise.
    bool has_pixels_hash = false;
    uint64_t pixels_hash = 0;
};

/// Largest 8-bit texture decode_image accepts (16384 x 16384 texels, 1 GiB as RGBA8).
inline constexpr size_t kMaxTextureTexels = size_t{1} << 28;

/// Decodes `encoded` (the bytes of an image file) with OpenImageIO, from memory. The decoder is
/// chosen from the bytes' signature (PNG, JPEG, BMP, Radiance HDR, WebP: image_bytes.h), never
/// from a name; `name_hint` (the file name or MIME-derived name) and `where` go into error
/// messages. Grey images are replicated to RGB, missing alpha is 255, extra channels are dropped,
/// other bit depths are converted to 8 bits. Images of more than min(max_texels,
/// kMaxTextureTexels) texels are refused on their header (the image fuzz target passes less, to
/// stay within its memory budget).
Status decode_image(std::span<const uint8_t> encoded, const std::string& name_hint, const std::string& where,
                    DecodedImage& out, size_t max_texels = kMaxTextureTexels);

/// How a texture is sampled and stored.
struct TextureRequest {
    std::string name;        ///< e.g. "BoxTextured.gltf#textures/0"
    std::string source_file; ///< the image file, or "<gltf>#images/N" when embedded
    format::TextureFormat format = format::TextureFormat::Rgba8Srgb;
    format::TextureWrap wrap_s = format::TextureWrap::Repeat;
    format::TextureWrap wrap_t = format::TextureWrap::Repeat;
    bool transformed = false;  ///< KHR_texture_transform present
    float uv_transform[6] = {1.0f, 0.0f, 0.0f, 0.0f, 1.0f, 0.0f}; ///< 2x3 row-major
};

/// Builds the mip chain of `image` and appends it to `scene.textures`, unless a texture with the
/// same level-0 pixels, size, format, wrap modes and uv transform is already there (then that one
/// is reused, so an image referenced twice is stored once). `index` receives the texture id.
Status add_texture(const DecodedImage& image, const TextureRequest& request, SceneIR& scene, uint32_t& index);

} // namespace kiln::compiler
