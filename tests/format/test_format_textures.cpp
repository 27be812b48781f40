/// The Textures and TexturePixels sections (format 1.1): round trip and the validator's texture
/// rules (levels inside TexturePixels, halving sizes, mip_count, material texture ids).

#include "tests/format/tiny_scene.h"

#include <gtest/gtest.h>

namespace kiln::test {
namespace {

using format::SectionKind;
using format::TextureInfo;

/// Appends a w x h texture with its full chain (levels 16-byte aligned) to `s`.
uint32_t add_texture(TinyScene& s, uint32_t w, uint32_t h, format::TextureFormat fmt) {
    TextureInfo t{};
    t.width = w;
    t.height = h;
    t.format = static_cast<uint32_t>(fmt);
    t.wrap_s = static_cast<uint32_t>(format::TextureWrap::Repeat);
    t.wrap_t = static_cast<uint32_t>(format::TextureWrap::ClampToEdge);
    t.name = 0;
    t.source_file = format::kNone;
    uint32_t l = 0;
    for (;; ++l) {
        const uint32_t lw = format::mip_extent(w, l), lh = format::mip_extent(h, l);
        t.mip_offsets[l] = s.texture_pixels.size();
        for (uint64_t i = 0; i < uint64_t{lw} * lh * 4u; ++i)
            s.texture_pixels.push_back(static_cast<uint8_t>((i * 7 + l) & 0xff));
        while (s.texture_pixels.size() % format::kMipAlignment != 0) s.texture_pixels.push_back(0);
        if (lw == 1 && lh == 1) break;
    }
    t.mip_count = l + 1;
    s.textures.push_back(t);
    return static_cast<uint32_t>(s.textures.size() - 1);
}

TinyScene textured_scene() {
    TinyScene s = make_tiny_scene();
    s.materials[0].base_color_texture = add_texture(s, 5, 3, format::TextureFormat::Rgba8Srgb);
    s.materials[0].metal_rough_texture = add_texture(s, 4, 4, format::TextureFormat::Rgba8Linear);
    return s;
}

TEST(FormatTextures, TexturedSceneRoundTrips) {
    const TinyScene s = textured_scene();
    format::KilnFile f;
    for (const auto c : {format::Compression::None, format::Compression::Zstd}) {
        const Status st = format::KilnFile::from_bytes(to_bytes(s, c), "t.kiln", f);
        ASSERT_TRUE(st.ok()) << st.message();
        const auto t = f.section<TextureInfo>(SectionKind::Textures);
        ASSERT_EQ(t.size(), 2u);
        EXPECT_TRUE(t[0] == s.textures[0]);
        EXPECT_TRUE(t[1] == s.textures[1]);
        EXPECT_EQ(t[0].mip_count, 3u); // 5x3, 2x1, 1x1
        EXPECT_EQ(t[1].mip_count, 3u); // 4x4, 2x2, 1x1
        const auto px = f.section_bytes(SectionKind::TexturePixels);
        ASSERT_EQ(px.size(), s.texture_pixels.size());
        EXPECT_TRUE(std::equal(px.begin(), px.end(), s.texture_pixels.begin()));
        EXPECT_EQ(f.section<format::Material>(SectionKind::Materials)[0].metal_rough_texture, 1u);
    }
}

TEST(FormatTextures, RejectsALevelOutsideTexturePixels) {
    TinyScene s = textured_scene();
    s.textures[1].mip_offsets[2] = s.texture_pixels.size(); // 4 bytes past the end
    KILN_EXPECT_REJECTED(to_bytes(s), "Textures[1]: mip level 2");
    TinyScene t = textured_scene();
    t.texture_pixels.resize(t.texture_pixels.size() - 16); // last level cut off
    KILN_EXPECT_REJECTED(to_bytes(t), "outside TexturePixels");
}

TEST(FormatTextures, RejectsAWrongMipChain) {
    TinyScene s = textured_scene();
    s.textures[0].mip_count = 4; // 5x3 has only 3 levels down to 1x1
    KILN_EXPECT_REJECTED(to_bytes(s), "mip_count 4");
    TinyScene big = textured_scene();
    big.textures[1].width = 8; // level 0 would need 128 bytes: it runs into level 1 and past the end
    big.textures[1].height = 8;
    big.textures[1].mip_count = 3;
    big.textures[1].mip_offsets[2] = big.texture_pixels.size() - 16;
    KILN_EXPECT_REJECTED(to_bytes(big), "outside TexturePixels");
    TinyScene z = textured_scene();
    z.textures[0].mip_count = 0;
    KILN_EXPECT_REJECTED(to_bytes(z), "mip_count 0");
    TinyScene odd = textured_scene();
    odd.textures[0].mip_offsets[1] += 4;
    KILN_EXPECT_REJECTED(to_bytes(odd), "not 16-byte aligned");
    TinyScene unused = textured_scene();
    unused.textures[0].mip_offsets[5] = 16;
    KILN_EXPECT_REJECTED(to_bytes(unused), "unused mip level 5");
}

TEST(FormatTextures, RejectsAMaterialTextureIdOutOfRange) {
    TinyScene s = textured_scene();
    s.materials[1].normal_texture = 2;
    KILN_EXPECT_REJECTED(to_bytes(s), "Materials[1]: texture id 2 out of range (2 textures)");
    TinyScene none = make_tiny_scene();
    none.materials[0].emission_texture = 0;
    KILN_EXPECT_REJECTED(to_bytes(none), "texture id 0 out of range (0 textures)");
}

TEST(FormatTextures, RejectsUnknownFormatAndWrap) {
    TinyScene s = textured_scene();
    s.textures[0].format = 2;
    KILN_EXPECT_REJECTED(to_bytes(s), "unknown format 2");
    TinyScene w = textured_scene();
    w.textures[1].wrap_t = 3;
    KILN_EXPECT_REJECTED(to_bytes(w), "unknown wrap mode");
}

} // namespace
} // namespace kiln::test
