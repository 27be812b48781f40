#pragma once
/// \file
/// glTF material textures: the encoded bytes of every image captured from tinygltf's image-loader
/// callback (external files, data URIs and bufferViews alike; tinygltf itself decodes nothing),
/// decoded with OpenImageIO once per image and turned into Kiln textures. Internal to
/// compiler/mesh_gltf.cpp.

#include "compiler/scene_ir.h"
#include "compiler/texture_import.h"
#include "format/status.h"

#include <tiny_gltf.h>

#include <cstdint>
#include <string>
#include <vector>

namespace kiln::compiler::gltf {

/// The encoded bytes of each glTF image, by image index (empty when tinygltf could not read it).
struct ImageBytes {
    std::vector<std::vector<uint8_t>> bytes;
    std::vector<uint8_t> loaded;
};

/// tinygltf LoadImageDataFunction: stores the encoded bytes in the ImageBytes at `user_data`.
bool capture_image(tinygltf::Image* image, const int image_index, std::string* err, std::string* warn, int req_width,
                   int req_height, const unsigned char* bytes, int size, void* user_data);

/// KHR_texture_transform of a texture reference (`extensions` of a glTF textureInfo) into
/// request.uv_transform; its texCoord, when given, overrides `tex_coord`. No extension: unchanged.
Status texture_transform(const tinygltf::ExtensionMap& extensions, const std::string& where, TextureRequest& request,
                         int& tex_coord);

/// Resolves a glTF file's material textures into SceneIR textures.
class TextureImporter {
  public:
    /// Images are decoded through `cache` when it is not null (compiler/compile_cache_products.h).
    TextureImporter(const std::string& path, const tinygltf::Model& model, const ImageBytes& images,
                    CompileCache* cache = nullptr);

    /// Sets the texture ids, their uv sets (`uv_sets`) and normal_scale of `material` from glTF
    /// material `index`.
    Status import_material(int index, format::Material& material, SceneIR& out);

    /// The largest value of `channel` (0-3) over the texels of glTF texture `texture`, in [0, 1]
    /// (decodes the image once; import_material reuses it). 1 when the texture has no source
    /// Kiln can read. For per-material decisions that depend on a texture (metalness).
    Status max_texel(int texture, int channel, const std::string& where, float& out);

  private:
    /// `texture` (a glTF texture index, -1 for none) as a Kiln texture id, or kNone, and the uv set
    /// it reads: `tex_coord` (or KHR_texture_transform's texCoord) 0 or 1; a higher set warns and
    /// reads set 0.
    Status resolve(int texture, int tex_coord, const tinygltf::ExtensionMap& extensions,
                   format::TextureFormat texture_format, const std::string& where, SceneIR& out, uint32_t& id,
                   uint32_t& uv_set);
    Status decoded(int image, const std::string& where, const DecodedImage*& out);

    const std::string& path_;
    const tinygltf::Model& model_;
    const ImageBytes& images_;
    CompileCache* cache_;
    std::vector<DecodedImage> decoded_;
    std::vector<uint8_t> decoded_done_;
};

} // namespace kiln::compiler::gltf
