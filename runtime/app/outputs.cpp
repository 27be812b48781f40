#include "runtime/app/outputs.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>

namespace kiln::app {
namespace {

using host::Aov;

/// Piecewise-linear heat ramp: dark blue, blue, green, yellow, red.
void heat_color(float t, float rgb[3]) {
    constexpr float kStops[5][3] = {{0.02f, 0.02f, 0.20f},
                                    {0.10f, 0.35f, 0.95f},
                                    {0.10f, 0.80f, 0.35f},
                                    {0.98f, 0.85f, 0.10f},
                                    {0.90f, 0.08f, 0.05f}};
    const float x = std::clamp(t, 0.0f, 1.0f) * 4.0f;
    const int i = std::min(3, static_cast<int>(x));
    const float f = x - static_cast<float>(i);
    for (int c = 0; c < 3; ++c) rgb[c] = kStops[i][c] + (kStops[i + 1][c] - kStops[i][c]) * f;
}

/// A stable, well-spread colour per material id (a hash; black for a miss).
void id_color(float id, float rgb[3]) {
    if (!(id >= 0.0f)) {
        rgb[0] = rgb[1] = rgb[2] = 0.0f;
        return;
    }
    uint32_t h = static_cast<uint32_t>(id) * 0x9e3779b1u + 0x7f4a7c15u;
    h ^= h >> 16;
    h *= 0x85ebca6bu;
    h ^= h >> 13;
    for (int c = 0; c < 3; ++c) {
        rgb[c] = 0.25f + 0.75f * static_cast<float>((h >> (8 * c)) & 0xffu) / 255.0f;
    }
}

uint8_t level(float v) { return image::encode_level(v, image::PngEncoding::Linear); }

} // namespace

std::vector<image::Attribute> exr_attributes(const RenderMetadata& m) {
    using image::Attribute;
    auto count = [](uint32_t v) { return static_cast<int32_t>(std::min<uint32_t>(v, INT32_MAX)); };
    return {Attribute::integer("kiln:spp", count(m.spp)),
            Attribute::integer("kiln:spp_requested", count(m.spp_requested)),
            Attribute::integer("kiln:seed", count(m.seed)),
            Attribute::integer("kiln:depth", count(m.depth)),
            Attribute::integer("kiln:russian_roulette", m.rr_start_depth != 0 ? 1 : 0),
            Attribute::integer("kiln:rr_start_depth", count(m.rr_start_depth)),
            Attribute::real("kiln:render_seconds", static_cast<float>(m.render_seconds)),
            Attribute::string("kiln:integrator", m.integrator),
            Attribute::string("kiln:environment", m.environment),
            Attribute::string("kiln:backend", m.backend),
            Attribute::string("kiln:scene", m.scene),
            Attribute::string("kiln:version", m.version),
            Attribute::string("kiln:commit", m.commit)};
}

bool is_exr_path(const std::string& path) {
    std::string ext = std::filesystem::path(path).extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    return ext == ".exr";
}

std::string aov_png_path(const std::string& path, Aov aov) {
    std::filesystem::path p(path);
    const std::string ext = p.extension().string();
    p.replace_extension();
    return p.string() + "." + host::aov_desc(aov).name + (ext.empty() ? ".png" : ext);
}

std::vector<uint8_t> visualize_aov(const RenderedImage& img, Aov aov,
                                   image::PngEncoding color_encoding) {
    const size_t pixels = size_t{img.width} * img.height;
    const std::vector<float>& src = img.aovs[static_cast<uint32_t>(aov)];
    std::vector<uint8_t> out(pixels * 3, 0);
    if (src.size() != pixels * host::aov_desc(aov).channels) return out;
    float max_value = 0.0f;
    if (aov == Aov::Depth || aov == Aov::BvhHeat || aov == Aov::Spp) {
        for (float v : src) {
            if (std::isfinite(v)) max_value = std::max(max_value, v);
        }
    }
    for (size_t p = 0; p < pixels; ++p) {
        float rgb[3] = {0.0f, 0.0f, 0.0f};
        switch (aov) {
        case Aov::Albedo:
            for (int c = 0; c < 3; ++c) out[3 * p + c] = image::encode_level(src[3 * p + c], color_encoding);
            continue;
        case Aov::Normal:
            for (int c = 0; c < 3; ++c) rgb[c] = src[3 * p + c] * 0.5f + 0.5f;
            if (src[3 * p] == 0.0f && src[3 * p + 1] == 0.0f && src[3 * p + 2] == 0.0f) {
                rgb[0] = rgb[1] = rgb[2] = 0.0f; // a miss stays black
            }
            break;
        case Aov::Depth: {
            // Near is bright, far is dark, a miss is black.
            const float d = src[p];
            const float g = (d > 0.0f && max_value > 0.0f) ? 1.0f - 0.9f * d / max_value : 0.0f;
            rgb[0] = rgb[1] = rgb[2] = g;
            break;
        }
        case Aov::MaterialId:
            id_color(src[p], rgb);
            break;
        case Aov::MetalRough:
            rgb[0] = src[2 * p];
            rgb[1] = src[2 * p + 1];
            break;
        case Aov::BvhHeat:
        case Aov::Spp: // the most-sampled pixels hottest
            heat_color(max_value > 0.0f ? src[p] / max_value : 0.0f, rgb);
            break;
        }
        for (int c = 0; c < 3; ++c) out[3 * p + c] = level(rgb[c] + 0.5f / 255.0f);
    }
    return out;
}

Status write_outputs(const RenderedImage& img, const OutputOptions& options,
                     std::vector<std::string>& written) {
    if (img.rgb.size() != size_t{img.width} * img.height * 3) {
        return Status::error(options.path + ": internal error: image buffer size mismatch");
    }
    if (is_exr_path(options.path)) {
        std::vector<image::ImageLayer> layers;
        layers.push_back({"", {"R", "G", "B"}, img.rgb.data(), false});
        for (uint32_t i = 0; i < host::kAovCount; ++i) {
            if (img.aovs[i].empty()) continue;
            const host::AovDesc& d = host::kAovDescs[i];
            image::ImageLayer layer;
            layer.name = d.name;
            for (uint32_t c = 0; c < d.channels; ++c) layer.channels.emplace_back(d.channel_names[c]);
            layer.pixels = img.aovs[i].data();
            // Ids must stay exact integers; half holds integers exactly only up to 2048.
            layer.force_float = static_cast<Aov>(i) == Aov::MaterialId;
            layers.push_back(std::move(layer));
        }
        KILN_TRY(image::write_exr(options.path, img.width, img.height, layers, options.metadata,
                                  options.exr_type));
        written.push_back(options.path);
        return Status::success();
    }
    KILN_TRY(image::write_png_rgb(options.path, img.width, img.height, img.rgb,
                                  options.png_encoding));
    written.push_back(options.path);
    for (uint32_t i = 0; i < host::kAovCount; ++i) {
        if (img.aovs[i].empty()) continue;
        const Aov aov = static_cast<Aov>(i);
        const std::string path = aov_png_path(options.path, aov);
        const std::vector<uint8_t> rgb = visualize_aov(img, aov, options.png_encoding);
        KILN_TRY(image::write_png8(path, img.width, img.height, 3, rgb));
        written.push_back(path);
    }
    return Status::success();
}

} // namespace kiln::app
