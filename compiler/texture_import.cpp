#include "compiler/texture_import.h"

#include "compiler/compile_cache_products.h"

#include <algorithm>
#include <cstring>

namespace kiln::compiler {

Status add_texture(const DecodedImage& image, const TextureRequest& request, SceneIR& scene, uint32_t& index) {
    const uint32_t key[5] = {image.width, image.height, static_cast<uint32_t>(request.format),
                             static_cast<uint32_t>(request.wrap_s), static_cast<uint32_t>(request.wrap_t)};
    // One hash of the pixels serves the dedupe below and the mip chain's cache key; an image read
    // back from the compile cache brings it along.
    const std::span<const uint8_t> pixels = image.pixels();
    const uint64_t pixels_hash = image.has_pixels_hash ? image.pixels_hash : content_hash(pixels.data(), pixels.size());
    const uint64_t hash = content_hash(&pixels_hash, sizeof(pixels_hash), content_hash(key, sizeof(key)));
    const uint32_t flags = request.transformed ? format::kTextureTransformed : 0u;
    for (size_t i = 0; i < scene.textures.size(); ++i) {
        const TextureIR& t = scene.textures[i];
        if (t.hash != hash || t.info.width != image.width || t.info.height != image.height ||
            t.info.format != key[2] || t.info.wrap_s != key[3] || t.info.wrap_t != key[4] || t.info.flags != flags ||
            std::memcmp(t.info.uv_transform, request.uv_transform, sizeof(request.uv_transform)) != 0)
            continue;
        if (std::memcmp(t.chain().front().data(), pixels.data(), pixels.size()) != 0) continue;
        index = static_cast<uint32_t>(i);
        return Status::success();
    }
    TextureIR t;
    t.name = request.name;
    t.source_file = request.source_file;
    t.hash = hash;
    if (const Status s =
            cached_mip_chain(scene.cache, image, pixels_hash, request.format, t);
        !s.ok())
        return Status::error(request.name + ": " + s.message());
    t.info.wrap_s = key[3];
    t.info.wrap_t = key[4];
    t.info.flags = flags;
    std::memcpy(t.info.uv_transform, request.uv_transform, sizeof(request.uv_transform));
    scene.textures.push_back(std::move(t));
    index = static_cast<uint32_t>(scene.textures.size() - 1);
    return Status::success();
}

} // namespace kiln::compiler
