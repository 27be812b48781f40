#include "compiler/texture_import.h"

#include "compiler/texture_mips.h"
#include "format/checksum.h"

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <cstring>

namespace kiln::compiler {

Status decode_image(std::span<const uint8_t> encoded, const std::string& name_hint, const std::string& where,
                    DecodedImage& out) {
    if (encoded.empty()) return Status::error(where + ": image data is empty");
    OIIO::Filesystem::IOMemReader reader(encoded.data(), encoded.size());
    // glTF colours are straight (unassociated) alpha: read the stored values, never premultiplied.
    OIIO::ImageSpec config;
    config.attribute("oiio:UnassociatedAlpha", 1);
    // With a config, OIIO 2.4 only sees the memory reader through this attribute.
    void* proxy = &reader;
    config.attribute("oiio:ioproxy", OIIO::TypeDesc::PTR, &proxy);
    auto in = OIIO::ImageInput::open(name_hint, &config, &reader);
    if (!in) {
        const std::string msg = OIIO::geterror();
        return Status::error(where + ": cannot decode image '" + name_hint + "'" + (msg.empty() ? "" : ": " + msg));
    }
    const OIIO::ImageSpec& spec = in->spec();
    if (spec.width <= 0 || spec.height <= 0 || spec.width > 65536 || spec.height > 65536 || spec.depth != 1 ||
        spec.nchannels <= 0)
        return Status::error(where + ": image size " + std::to_string(spec.width) + "x" + std::to_string(spec.height) +
                             " unsupported (expected 2D, [1, 65536] per side)");
    const int channels = spec.nchannels;
    const size_t texels = static_cast<size_t>(spec.width) * static_cast<size_t>(spec.height);
    std::vector<uint8_t> raw(texels * static_cast<size_t>(channels));
    if (!in->read_image(0, 0, 0, channels, OIIO::TypeDesc::UINT8, raw.data())) {
        const std::string msg = in->geterror();
        return Status::error(where + ": cannot decode image '" + name_hint + "': " + msg);
    }
    in->close();
    out.width = static_cast<uint32_t>(spec.width);
    out.height = static_cast<uint32_t>(spec.height);
    out.rgba.resize(texels * 4u);
    for (size_t i = 0; i < texels; ++i) {
        const uint8_t* s = raw.data() + i * static_cast<size_t>(channels);
        uint8_t* d = out.rgba.data() + i * 4u;
        if (channels <= 2) {
            d[0] = d[1] = d[2] = s[0];
            d[3] = channels == 2 ? s[1] : 255;
        } else {
            d[0] = s[0];
            d[1] = s[1];
            d[2] = s[2];
            d[3] = channels >= 4 ? s[3] : 255;
        }
    }
    return Status::success();
}

Status add_texture(const DecodedImage& image, const TextureRequest& request, SceneIR& scene, uint32_t& index) {
    const uint32_t key[5] = {image.width, image.height, static_cast<uint32_t>(request.format),
                             static_cast<uint32_t>(request.wrap_s), static_cast<uint32_t>(request.wrap_t)};
    const uint64_t hash = format::xxhash64(image.rgba.data(), image.rgba.size(), format::xxhash64(key, sizeof(key)));
    const uint32_t flags = request.transformed ? format::kTextureTransformed : 0u;
    for (size_t i = 0; i < scene.textures.size(); ++i) {
        const TextureIR& t = scene.textures[i];
        if (t.hash != hash || t.info.width != image.width || t.info.height != image.height ||
            t.info.format != key[2] || t.info.wrap_s != key[3] || t.info.wrap_t != key[4] || t.info.flags != flags ||
            std::memcmp(t.info.uv_transform, request.uv_transform, sizeof(request.uv_transform)) != 0)
            continue;
        if (std::memcmp(t.pixels.data(), image.rgba.data(), image.rgba.size()) != 0) continue;
        index = static_cast<uint32_t>(i);
        return Status::success();
    }
    TextureIR t;
    t.name = request.name;
    t.source_file = request.source_file;
    t.hash = hash;
    if (const Status s = build_mip_chain(image.rgba, image.width, image.height, request.format, t); !s.ok())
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
