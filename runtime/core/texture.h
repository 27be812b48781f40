#pragma once
/// \file
/// Texture lookups over the compiled mip chains (format::TextureInfo + TexturePixels): wrap modes,
/// exact sRGB decoding, bilinear filtering within a level and linear blending between two levels
/// (trilinear). The CPU backend and the CUDA "software" path run this code on the same bytes; the
/// CUDA "hardware" path samples texture objects built from the same levels with the same filter, wrap
/// and sRGB settings (runtime/cuda/cuda_textures.cu), so the backends agree up to the texture unit's
/// 8-bit filter weights (docs/textures.md).

#include "format/kiln_format.h"
#include "format/platform.h"
#include "runtime/core/math.h"
#include "runtime/core/scene_view.h"

#include <cstdint>

namespace kiln {

/// A filtered texel: linear RGB and alpha.
struct Rgba {
    float r = 0.0f, g = 0.0f, b = 0.0f, a = 0.0f;
    KILN_HD KILN_INLINE Vec3 rgb() const { return {r, g, b}; }
};

KILN_HD KILN_INLINE Rgba operator*(Rgba c, float s) { return {c.r * s, c.g * s, c.b * s, c.a * s}; }
KILN_HD KILN_INLINE Rgba operator+(Rgba a, Rgba b) { return {a.r + b.r, a.g + b.g, a.b + b.b, a.a + b.a}; }

/// The sRGB electro-optical transfer function (IEC 61966-2-1) of an encoded value in [0, 1].
KILN_HD KILN_INLINE float srgb_to_linear(float c) {
    return c <= 0.04045f ? c * (1.0f / 12.92f) : powf((c + 0.055f) * (1.0f / 1.055f), 2.4f);
}

/// Texel index `i` of an `n`-texel edge under a glTF wrap mode.
KILN_HD KILN_INLINE int wrap_texel(int i, int n, uint32_t mode) {
    switch (static_cast<format::TextureWrap>(mode)) {
    case format::TextureWrap::ClampToEdge: return i < 0 ? 0 : (i >= n ? n - 1 : i);
    case format::TextureWrap::MirroredRepeat: {
        const int period = 2 * n;
        int m = i % period;
        if (m < 0) m += period;
        return m < n ? m : period - 1 - m;
    }
    case format::TextureWrap::Repeat: break;
    }
    int m = i % n;
    return m < 0 ? m + n : m;
}

/// Texel (x, y) of `level` (already wrapped), decoded to linear values.
KILN_HD KILN_INLINE Rgba fetch_texel(const format::TextureInfo& info, const uint8_t* pixels, uint32_t level,
                                     int x, int y) {
    const uint32_t w = format::mip_extent(info.width, level);
    const uint8_t* p = pixels + info.mip_offsets[level] +
                       (static_cast<uint64_t>(y) * w + static_cast<uint64_t>(x)) * 4u;
#if defined(__CUDA_ARCH__)
    const uint32_t word = __ldg(reinterpret_cast<const unsigned int*>(p));
#else
    const uint32_t word = static_cast<uint32_t>(p[0]) | (static_cast<uint32_t>(p[1]) << 8u) |
                          (static_cast<uint32_t>(p[2]) << 16u) | (static_cast<uint32_t>(p[3]) << 24u);
#endif
    constexpr float kInv255 = 1.0f / 255.0f;
    Rgba c{static_cast<float>(word & 0xffu) * kInv255, static_cast<float>((word >> 8u) & 0xffu) * kInv255,
           static_cast<float>((word >> 16u) & 0xffu) * kInv255, static_cast<float>(word >> 24u) * kInv255};
    if (info.format == static_cast<uint32_t>(format::TextureFormat::Rgba8Srgb)) {
        c.r = srgb_to_linear(c.r);
        c.g = srgb_to_linear(c.g);
        c.b = srgb_to_linear(c.b);
    }
    return c;
}

/// Bilinear lookup at (u, v) in one level; texel centres at ((i + 0.5) / w, (j + 0.5) / h), the
/// OpenGL / CUDA convention.
KILN_HD KILN_INLINE Rgba sample_level(const format::TextureInfo& info, const uint8_t* pixels, uint32_t level,
                                      float u, float v) {
    const int w = static_cast<int>(format::mip_extent(info.width, level));
    const int h = static_cast<int>(format::mip_extent(info.height, level));
    const float x = u * static_cast<float>(w) - 0.5f;
    const float y = v * static_cast<float>(h) - 0.5f;
    const float xf = floorf(x), yf = floorf(y);
    const float fx = x - xf, fy = y - yf;
    // Far-out coordinates stay in int range; the wrap modes make any texel index valid.
    const int x0 = static_cast<int>(clampf(xf, -1.0e8f, 1.0e8f));
    const int y0 = static_cast<int>(clampf(yf, -1.0e8f, 1.0e8f));
    const int xa = wrap_texel(x0, w, info.wrap_s), xb = wrap_texel(x0 + 1, w, info.wrap_s);
    const int ya = wrap_texel(y0, h, info.wrap_t), yb = wrap_texel(y0 + 1, h, info.wrap_t);
    const Rgba c00 = fetch_texel(info, pixels, level, xa, ya), c10 = fetch_texel(info, pixels, level, xb, ya);
    const Rgba c01 = fetch_texel(info, pixels, level, xa, yb), c11 = fetch_texel(info, pixels, level, xb, yb);
    return (c00 * (1.0f - fx) + c10 * fx) * (1.0f - fy) + (c01 * (1.0f - fx) + c11 * fx) * fy;
}

/// The texture's uv after its KHR_texture_transform (identity without the flag).
KILN_HD KILN_INLINE Vec2 texture_uv(const format::TextureInfo& info, Vec2 uv) {
    if ((info.flags & format::kTextureTransformed) == 0u) return uv;
    const float* m = info.uv_transform;
    return {m[0] * uv.x + m[1] * uv.y + m[2], m[3] * uv.x + m[4] * uv.y + m[5]};
}

/// log2 of the texel count of level 0: the part of the ray-cone level of detail that depends on
/// the texture (lod = lod_uv + 0.5 log2(width * height); see docs/textures.md).
KILN_HD KILN_INLINE float texture_lod_bias(const format::TextureInfo& info) {
    return 0.5f * log2f(static_cast<float>(info.width) * static_cast<float>(info.height));
}

/// Trilinear lookup of texture `id` at `uv` and level of detail `lod` (0 = level 0; clamped to
/// the stored chain). The caller guarantees id < textures.count.
KILN_HD KILN_INLINE Rgba sample_texture(const TextureSet& textures, uint32_t id, Vec2 uv, float lod) {
    const format::TextureInfo& info = textures.infos[id];
    const Vec2 st = texture_uv(info, uv);
    const float max_level = static_cast<float>(info.mip_count - 1u);
    const float l = isfinite(lod) ? clampf(lod, 0.0f, max_level) : (lod > 0.0f ? max_level : 0.0f);
#if defined(__CUDA_ARCH__)
    if (textures.objects != nullptr) {
        const float4 t = tex2DLod<float4>(static_cast<cudaTextureObject_t>(textures.objects[id]), st.x, st.y, l);
        return {t.x, t.y, t.z, t.w};
    }
#endif
    const float lf = floorf(l);
    const uint32_t l0 = static_cast<uint32_t>(lf);
    const float t = l - lf;
    const Rgba a = sample_level(info, textures.pixels, l0, st.x, st.y);
    if (t <= 0.0f || l0 + 1u >= info.mip_count) return a;
    const Rgba b = sample_level(info, textures.pixels, l0 + 1u, st.x, st.y);
    return a * (1.0f - t) + b * t;
}

} // namespace kiln
