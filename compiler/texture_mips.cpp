#include "compiler/texture_mips.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace kiln::compiler {

namespace {

uint64_t align_up(uint64_t v, uint64_t a) { return (v + a - 1) / a * a; }

uint8_t to_byte(float v) {
    const float c = std::clamp(v, 0.0f, 1.0f);
    return static_cast<uint8_t>(std::lround(c * 255.0f));
}

/// Weights of the source texels under each destination texel of an `n -> m` box reduction: the
/// destination texel i covers source [i * n / m, (i + 1) * n / m); each source texel counts by the
/// length it overlaps, so odd and non-power-of-two sizes keep the exact area average.
struct Tap {
    uint32_t src;
    float weight;
};

std::vector<std::vector<Tap>> box_taps(uint32_t n, uint32_t m) {
    std::vector<std::vector<Tap>> taps(m);
    const float scale = static_cast<float>(n) / static_cast<float>(m);
    for (uint32_t i = 0; i < m; ++i) {
        const float lo = static_cast<float>(i) * scale, hi = static_cast<float>(i + 1) * scale;
        const uint32_t first = static_cast<uint32_t>(lo);
        for (uint32_t j = first; j < n && static_cast<float>(j) < hi; ++j) {
            const float overlap = std::min(hi, static_cast<float>(j + 1)) - std::max(lo, static_cast<float>(j));
            if (overlap > 0.0f) taps[i].push_back({j, overlap / scale});
        }
    }
    return taps;
}

/// Separable area-weighted box reduction of an RGBA float image from w0 x h0 to w1 x h1.
void box_downsample(const std::vector<float>& src, uint32_t w0, uint32_t h0, uint32_t w1, uint32_t h1,
                    std::vector<float>& dst) {
    const auto tx = box_taps(w0, w1), ty = box_taps(h0, h1);
    std::vector<float> rows(size_t{w1} * h0 * 4u, 0.0f);
    for (uint32_t y = 0; y < h0; ++y)
        for (uint32_t x = 0; x < w1; ++x)
            for (const Tap& t : tx[x])
                for (uint32_t c = 0; c < 4; ++c)
                    rows[(size_t{y} * w1 + x) * 4u + c] += t.weight * src[(size_t{y} * w0 + t.src) * 4u + c];
    dst.assign(size_t{w1} * h1 * 4u, 0.0f);
    for (uint32_t y = 0; y < h1; ++y)
        for (const Tap& t : ty[y])
            for (uint32_t x = 0; x < w1; ++x)
                for (uint32_t c = 0; c < 4; ++c)
                    dst[(size_t{y} * w1 + x) * 4u + c] += t.weight * rows[(size_t{t.src} * w1 + x) * 4u + c];
}

} // namespace

float srgb_to_linear(float v) {
    return v <= 0.04045f ? v / 12.92f : std::pow((v + 0.055f) / 1.055f, 2.4f);
}

float linear_to_srgb(float v) {
    return v <= 0.0031308f ? v * 12.92f : 1.055f * std::pow(v, 1.0f / 2.4f) - 0.055f;
}

uint32_t full_mip_count(uint32_t width, uint32_t height) {
    uint32_t n = 1;
    while ((format::mip_extent(width, n - 1) > 1 || format::mip_extent(height, n - 1) > 1) &&
           n < format::kMaxMipLevels)
        ++n;
    return n;
}

Status build_mip_chain(std::span<const uint8_t> rgba8, uint32_t width, uint32_t height,
                       format::TextureFormat texture_format, TextureIR& out) {
    if (width == 0 || height == 0 || width > 65536 || height > 65536)
        return Status::error("texture size " + std::to_string(width) + "x" + std::to_string(height) +
                             " out of range [1, 65536]");
    if (rgba8.size() != uint64_t{width} * height * 4u)
        return Status::error("texture pixel buffer has the wrong size");
    const bool srgb = texture_format == format::TextureFormat::Rgba8Srgb;
    const uint32_t levels = full_mip_count(width, height);

    format::TextureInfo& info = out.info;
    info = {};
    info.width = width;
    info.height = height;
    info.mip_count = levels;
    info.format = static_cast<uint32_t>(texture_format);
    uint64_t total = 0;
    for (uint32_t l = 0; l < levels; ++l) {
        info.mip_offsets[l] = total;
        total = align_up(total + uint64_t{format::mip_extent(width, l)} * format::mip_extent(height, l) * 4u,
                         format::kMipAlignment);
    }
    out.pixels.assign(total, 0);
    std::copy(rgba8.begin(), rgba8.end(), out.pixels.begin());

    // Filter in float, each level from the float level above (no requantisation drift).
    float lut[256];
    for (int i = 0; i < 256; ++i) lut[i] = static_cast<float>(i) / 255.0f;
    float srgb_lut[256];
    for (int i = 0; i < 256; ++i) srgb_lut[i] = srgb ? srgb_to_linear(lut[i]) : lut[i];
    std::vector<float> level(rgba8.size());
    for (size_t i = 0; i < rgba8.size(); ++i) level[i] = (i % 4 == 3) ? lut[rgba8[i]] : srgb_lut[rgba8[i]];

    for (uint32_t l = 1; l < levels; ++l) {
        const uint32_t w = format::mip_extent(width, l), h = format::mip_extent(height, l);
        std::vector<float> below;
        box_downsample(level, format::mip_extent(width, l - 1), format::mip_extent(height, l - 1), w, h, below);
        uint8_t* dst = out.pixels.data() + info.mip_offsets[l];
        for (size_t i = 0; i < below.size(); ++i)
            dst[i] = to_byte(srgb && i % 4 != 3 ? linear_to_srgb(below[i]) : below[i]);
        level = std::move(below);
    }
    return Status::success();
}

} // namespace kiln::compiler
