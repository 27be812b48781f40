#include "compiler/gltf_textures.h"

#include "compiler/compile_cache_products.h"
#include "compiler/mesh_builder.h"

#include <algorithm>
#include <cmath>
#include <filesystem>

namespace kiln::compiler::gltf {

namespace {

format::TextureWrap wrap_mode(int gl) {
    switch (gl) {
    case TINYGLTF_TEXTURE_WRAP_MIRRORED_REPEAT: return format::TextureWrap::MirroredRepeat;
    case TINYGLTF_TEXTURE_WRAP_CLAMP_TO_EDGE: return format::TextureWrap::ClampToEdge;
    default: return format::TextureWrap::Repeat;
    }
}

bool is_data_uri(const std::string& uri) { return uri.rfind("data:", 0) == 0; }

/// A file name whose extension tells OpenImageIO which decoder to use.
std::string name_hint(const tinygltf::Image& image, int index) {
    if (!image.uri.empty() && !is_data_uri(image.uri)) return image.uri;
    const std::string& mime = image.mimeType;
    const std::string base = "image" + std::to_string(index);
    if (mime == "image/jpeg" || mime == "image/jpg") return base + ".jpg";
    if (mime == "image/webp") return base + ".webp";
    if (mime == "image/ktx2") return base + ".ktx2";
    return base + ".png";
}

/// A finite number from extension object `v`, or `fallback` when absent.
Status ext_numbers(const tinygltf::Value& v, const char* key, size_t count, const double* fallback, double* out,
                   const std::string& where) {
    for (size_t i = 0; i < count; ++i) out[i] = fallback[i];
    if (!v.Has(key)) return Status::success();
    const tinygltf::Value& x = v.Get(key);
    if (count == 1 && x.IsNumber()) {
        out[0] = x.GetNumberAsDouble();
    } else if (x.IsArray() && x.ArrayLen() == count) {
        for (size_t i = 0; i < count; ++i) {
            if (!x.Get(static_cast<int>(i)).IsNumber()) return Status::error(where + "/" + key + ": expected numbers");
            out[i] = x.Get(static_cast<int>(i)).GetNumberAsDouble();
        }
    } else {
        return Status::error(where + "/" + key + ": expected " + (count == 1 ? "a number" : std::to_string(count) + " numbers"));
    }
    for (size_t i = 0; i < count; ++i)
        if (!std::isfinite(out[i])) return Status::error(where + "/" + key + ": not finite");
    return Status::success();
}

} // namespace

Status texture_transform(const tinygltf::ExtensionMap& extensions, const std::string& where, TextureRequest& request,
                         int& tex_coord) {
    const auto it = extensions.find("KHR_texture_transform");
    if (it == extensions.end()) return Status::success();
    const std::string at = where + "/extensions/KHR_texture_transform";
    const double zero2[2] = {0.0, 0.0}, one2[2] = {1.0, 1.0}, zero1[1] = {0.0};
    double offset[2], scale[2], rotation[1];
    KILN_TRY(ext_numbers(it->second, "offset", 2, zero2, offset, at));
    KILN_TRY(ext_numbers(it->second, "scale", 2, one2, scale, at));
    KILN_TRY(ext_numbers(it->second, "rotation", 1, zero1, rotation, at));
    if (it->second.Has("texCoord")) {
        const tinygltf::Value& tc = it->second.Get("texCoord");
        if (!tc.IsInt()) return Status::error(at + "/texCoord: expected an integer");
        tex_coord = tc.GetNumberAsInt();
    }
    // uv' = T(offset) R(rotation) S(scale) uv, the extension's matrix order.
    const double c = std::cos(rotation[0]), s = std::sin(rotation[0]);
    const double m[6] = {scale[0] * c, scale[1] * s, offset[0], -scale[0] * s, scale[1] * c, offset[1]};
    for (int i = 0; i < 6; ++i) request.uv_transform[i] = static_cast<float>(m[i]);
    request.transformed = true;
    return Status::success();
}

bool capture_image(tinygltf::Image*, const int image_index, std::string*, std::string*, int, int,
                   const unsigned char* bytes, int size, void* user_data) {
    auto* images = static_cast<ImageBytes*>(user_data);
    if (image_index < 0 || size < 0) return true;
    const size_t i = static_cast<size_t>(image_index);
    if (images->bytes.size() <= i) {
        images->bytes.resize(i + 1);
        images->loaded.resize(i + 1, 0);
    }
    images->bytes[i].assign(bytes, bytes + size);
    images->loaded[i] = 1;
    return true;
}

TextureImporter::TextureImporter(const std::string& path, const tinygltf::Model& model, const ImageBytes& images,
                                 CompileCache* cache)
    : path_(path), model_(model), images_(images), cache_(cache), decoded_(model.images.size()),
      decoded_done_(model.images.size(), 0) {}

Status TextureImporter::decoded(int image, const std::string& where, const DecodedImage*& out) {
    const size_t i = static_cast<size_t>(image);
    if (decoded_done_[i] == 0) {
        const tinygltf::Image& img = model_.images[i];
        const std::string at = path_ + ": /images/" + std::to_string(image);
        if (i >= images_.loaded.size() || images_.loaded[i] == 0) {
            const std::string file = img.uri.empty() || is_data_uri(img.uri)
                                         ? std::string("(embedded)")
                                         : (std::filesystem::path(path_).parent_path() / img.uri).string();
            return Status::error(at + ": cannot read image file '" + file + "' (used by " + where + ")");
        }
        KILN_TRY(cached_decode_image(cache_, images_.bytes[i], name_hint(img, image), at, decoded_[i]));
        decoded_done_[i] = 1;
    }
    out = &decoded_[i];
    return Status::success();
}

Status TextureImporter::resolve(int texture, int tex_coord, const tinygltf::ExtensionMap& extensions,
                                format::TextureFormat texture_format, const std::string& where, SceneIR& out,
                                uint32_t& id, uint32_t& uv_set) {
    id = format::kNone;
    uv_set = 0;
    if (texture < 0) return Status::success();
    TextureRequest request;
    KILN_TRY(texture_transform(extensions, where, request, tex_coord));
    if (static_cast<size_t>(texture) >= model_.textures.size())
        return Status::error(where + ": texture " + std::to_string(texture) + " does not exist");
    if (tex_coord == 1) {
        uv_set = 1;
    } else if (tex_coord != 0) {
        out.warnings.push_back(where + ": uses TEXCOORD_" + std::to_string(tex_coord) +
                               "; only TEXCOORD_0 and TEXCOORD_1 are imported, reading TEXCOORD_0 instead");
    }
    const tinygltf::Texture& t = model_.textures[static_cast<size_t>(texture)];
    const std::string at = path_ + ": /textures/" + std::to_string(texture);
    if (t.source < 0) {
        out.warnings.push_back(at + ": no source image Kiln can read (extension-only source?); texture ignored");
        return Status::success();
    }
    if (static_cast<size_t>(t.source) >= model_.images.size())
        return Status::error(at + ": image " + std::to_string(t.source) + " does not exist");
    request.format = texture_format;
    if (t.sampler >= 0) {
        if (static_cast<size_t>(t.sampler) >= model_.samplers.size())
            return Status::error(at + ": sampler " + std::to_string(t.sampler) + " does not exist");
        const tinygltf::Sampler& s = model_.samplers[static_cast<size_t>(t.sampler)];
        request.wrap_s = wrap_mode(s.wrapS);
        request.wrap_t = wrap_mode(s.wrapT);
    }
    const tinygltf::Image& img = model_.images[static_cast<size_t>(t.source)];
    request.name = file_name_of(path_) + "#" + (t.name.empty() ? "textures/" + std::to_string(texture) : t.name);
    request.source_file = img.uri.empty() || is_data_uri(img.uri)
                              ? path_ + "#images/" + std::to_string(t.source)
                              : (std::filesystem::path(path_).parent_path() / img.uri).string();
    const DecodedImage* image = nullptr;
    KILN_TRY(decoded(t.source, where, image));
    return add_texture(*image, request, out, id);
}

Status TextureImporter::max_texel(int texture, int channel, const std::string& where, float& out) {
    out = 1.0f;
    if (texture < 0 || static_cast<size_t>(texture) >= model_.textures.size()) return Status::success();
    const int source = model_.textures[static_cast<size_t>(texture)].source;
    if (source < 0 || static_cast<size_t>(source) >= model_.images.size()) return Status::success();
    const DecodedImage* image = nullptr;
    KILN_TRY(decoded(source, where, image));
    uint8_t largest = 0;
    const std::span<const uint8_t> px = image->pixels();
    for (size_t i = static_cast<size_t>(channel); i < px.size(); i += 4) largest = std::max(largest, px[i]);
    out = static_cast<float>(largest) / 255.0f;
    return Status::success();
}

Status TextureImporter::import_material(int index, format::Material& material, SceneIR& out) {
    const tinygltf::Material& m = model_.materials[static_cast<size_t>(index)];
    const std::string where = path_ + ": /materials/" + std::to_string(index);
    using format::TextureFormat;
    const auto& pbr = m.pbrMetallicRoughness;
    uint32_t sets[4] = {0, 0, 0, 0};
    KILN_TRY(resolve(pbr.baseColorTexture.index, pbr.baseColorTexture.texCoord, pbr.baseColorTexture.extensions,
                     TextureFormat::Rgba8Srgb,
                     where + "/pbrMetallicRoughness/baseColorTexture", out, material.base_color_texture, sets[0]));
    KILN_TRY(resolve(pbr.metallicRoughnessTexture.index, pbr.metallicRoughnessTexture.texCoord,
                     pbr.metallicRoughnessTexture.extensions, TextureFormat::Rgba8Linear, where + "/pbrMetallicRoughness/metallicRoughnessTexture", out,
                     material.metal_rough_texture, sets[1]));
    KILN_TRY(resolve(m.normalTexture.index, m.normalTexture.texCoord, m.normalTexture.extensions,
                     TextureFormat::Rgba8Linear,
                     where + "/normalTexture", out, material.normal_texture, sets[2]));
    KILN_TRY(resolve(m.emissiveTexture.index, m.emissiveTexture.texCoord, m.emissiveTexture.extensions,
                     TextureFormat::Rgba8Srgb,
                     where + "/emissiveTexture", out, material.emission_texture, sets[3]));
    // A slot whose texture was dropped (no readable source) keeps bit 0: nothing to look up.
    const uint32_t ids[4] = {material.base_color_texture, material.metal_rough_texture, material.normal_texture,
                             material.emission_texture};
    const uint32_t bits[4] = {format::kUvSet1BaseColor, format::kUvSet1MetalRough, format::kUvSet1Normal,
                              format::kUvSet1Emission};
    material.uv_sets = 0;
    for (int k = 0; k < 4; ++k)
        if (sets[k] == 1 && ids[k] != format::kNone) material.uv_sets |= bits[k];
    if (material.normal_texture != format::kNone) material.normal_scale = static_cast<float>(m.normalTexture.scale);
    return Status::success();
}

} // namespace kiln::compiler::gltf
