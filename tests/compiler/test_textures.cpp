// Compile-time textures (compiler/texture_mips.h, compiler/texture_import.h, compiler/gltf_textures.h):
// decoding, mip chains, deduplication, and the Textures / TexturePixels sections of compiled files.

#include "compiler/compile.h"
#include "compiler/image_decode.h"
#include "compiler/mesh_import.h"
#include "compiler/texture_mips.h"
#include "format/reader.h"
#include "tests/compiler/gltf_scene_support.h"
#include "tests/test_support.h"

#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <array>
#include <fstream>
#include <iterator>
#include <random>
#include <string>

namespace {

namespace fs = std::filesystem;
using kiln::compiler::SceneIR;
using kiln::compiler::TextureIR;
using kiln::format::kNone;
using kiln::format::TextureFormat;
using kiln::format::TextureInfo;

/// Compiles a course-dialect scene holding the glTF `input` to `dir/out.kiln` and opens it.
void compile_and_open(const fs::path& input, const fs::path& dir, kiln::format::KilnFile& file, bool compress = false) {
    kiln::compiler::CompileOptions options = kiln::test::gltf_scene_options(input, dir, {0, 0, 5}, {0, 0, 0});
    options.compress = compress;
    kiln::compiler::CompileReport report;
    const kiln::Status s = kiln::compiler::compile_scene(options, report);
    ASSERT_TRUE(s.ok()) << s.message();
    const kiln::Status o = kiln::format::KilnFile::open(options.output, file);
    ASSERT_TRUE(o.ok()) << o.message();
}

/// Checks that `t` holds the full chain down to 1x1 with halving sizes.
void expect_full_chain(const TextureInfo& t) {
    uint32_t w = t.width, h = t.height, levels = 1;
    while (w > 1 || h > 1) {
        w = std::max(1u, w / 2);
        h = std::max(1u, h / 2);
        ++levels;
    }
    EXPECT_EQ(t.mip_count, std::min(levels, kiln::format::kMaxMipLevels));
    EXPECT_EQ(kiln::format::mip_extent(t.width, t.mip_count - 1), 1u);
    EXPECT_EQ(kiln::format::mip_extent(t.height, t.mip_count - 1), 1u);
    for (uint32_t l = 1; l < t.mip_count; ++l) EXPECT_GT(t.mip_offsets[l], t.mip_offsets[l - 1]);
}

/// Mean of each channel of a level (linear values for linear textures, decoded sRGB for colour).
std::array<double, 4> level_mean(const uint8_t* texels, uint32_t w, uint32_t h, bool srgb) {
    std::array<double, 4> sum{};
    for (size_t i = 0; i < size_t{w} * h; ++i)
        for (int c = 0; c < 4; ++c) {
            const float v = static_cast<float>(texels[i * 4 + static_cast<size_t>(c)]) / 255.0f;
            sum[static_cast<size_t>(c)] += static_cast<double>((srgb && c < 3) ? kiln::compiler::srgb_to_linear(v) : v);
        }
    for (double& s : sum) s /= static_cast<double>(w) * h;
    return sum;
}

std::vector<uint8_t> noise_rgba(uint32_t w, uint32_t h, uint32_t seed) {
    std::mt19937 rng(seed);
    std::vector<uint8_t> v(size_t{w} * h * 4);
    for (uint8_t& b : v) b = static_cast<uint8_t>(rng() & 0xff);
    return v;
}

void write_png(const fs::path& p, uint32_t w, uint32_t h, const std::vector<uint8_t>& rgba) {
    auto out = OIIO::ImageOutput::create(p.string());
    ASSERT_TRUE(out);
    OIIO::ImageSpec spec(static_cast<int>(w), static_cast<int>(h), 4, OIIO::TypeDesc::UINT8);
    spec.attribute("oiio:UnassociatedAlpha", 1); // the bytes are straight alpha: store them as they are
    ASSERT_TRUE(out->open(p.string(), spec));
    ASSERT_TRUE(out->write_image(OIIO::TypeDesc::UINT8, rgba.data()));
    ASSERT_TRUE(out->close());
}

std::string base64(const std::vector<uint8_t>& in) {
    static const char* k = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    std::string out;
    for (size_t i = 0; i < in.size(); i += 3) {
        const uint32_t n = (uint32_t{in[i]} << 16) | (i + 1 < in.size() ? uint32_t{in[i + 1]} << 8 : 0u) |
                           (i + 2 < in.size() ? uint32_t{in[i + 2]} : 0u);
        out += k[(n >> 18) & 63];
        out += k[(n >> 12) & 63];
        out += i + 1 < in.size() ? k[(n >> 6) & 63] : '=';
        out += i + 2 < in.size() ? k[n & 63] : '=';
    }
    return out;
}

/// One triangle with uvs and one material; `material` and the image/texture/sampler arrays are the caller's.
fs::path write_textured_gltf(const fs::path& dir, const nlohmann::json& material, const nlohmann::json& images,
                             const nlohmann::json& textures, const nlohmann::json& samplers) {
    const float data[15] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 1};
    std::ofstream(dir / "tri.bin", std::ios::binary).write(reinterpret_cast<const char*>(data), sizeof(data));
    nlohmann::json j = {
        {"asset", {{"version", "2.0"}}},
        {"scene", 0},
        {"scenes", {{{"nodes", {0}}}}},
        {"nodes", {{{"mesh", 0}}}},
        {"meshes", {{{"primitives", {{{"attributes", {{"POSITION", 0}, {"TEXCOORD_0", 1}}}, {"material", 0}}}}}}},
        {"materials", {material}},
        {"buffers", {{{"uri", "tri.bin"}, {"byteLength", sizeof(data)}}}},
        {"bufferViews", {{{"buffer", 0}, {"byteOffset", 0}, {"byteLength", sizeof(data)}}}},
        {"accessors",
         {{{"bufferView", 0}, {"byteOffset", 0}, {"componentType", 5126}, {"count", 3}, {"type", "VEC3"},
           {"min", {0, 0, 0}}, {"max", {1, 1, 0}}},
          {{"bufferView", 0}, {"byteOffset", 36}, {"componentType", 5126}, {"count", 3}, {"type", "VEC2"}}}},
        {"images", images},
        {"textures", textures}};
    if (!samplers.empty()) j["samplers"] = samplers;
    const fs::path p = dir / "tri.gltf";
    std::ofstream(p) << j.dump(2);
    return p;
}

TEST(TextureMips, ThreeByFiveChainIsThreeByFiveOneByTwoOneByOne) {
    TextureIR t;
    const std::vector<uint8_t> px = noise_rgba(3, 5, 1);
    ASSERT_TRUE(kiln::compiler::build_mip_chain(px, 3, 5, TextureFormat::Rgba8Linear, t).ok());
    ASSERT_EQ(t.info.mip_count, 3u);
    EXPECT_EQ(kiln::format::mip_extent(3, 1), 1u);
    EXPECT_EQ(kiln::format::mip_extent(5, 1), 2u);
    EXPECT_EQ(kiln::format::mip_extent(5, 2), 1u);
    EXPECT_EQ(t.info.mip_offsets[0], 0u);
    EXPECT_EQ(t.info.mip_offsets[1], 64u);       // 60 bytes, rounded up to 16
    EXPECT_EQ(t.info.mip_offsets[2], 64u + 16u); // 8 bytes, rounded up to 16
    EXPECT_EQ(t.pixels.size(), 64u + 16u + 16u);
    for (uint32_t l = 3; l < kiln::format::kMaxMipLevels; ++l) EXPECT_EQ(t.info.mip_offsets[l], 0u);
    EXPECT_TRUE(std::equal(px.begin(), px.end(), t.pixels.begin())); // level 0 unchanged
}

TEST(TextureMips, BoxFilterKeepsTheMeanColour) {
    for (const TextureFormat fmt : {TextureFormat::Rgba8Linear, TextureFormat::Rgba8Srgb}) {
        for (const auto& [w, h] : std::vector<std::pair<uint32_t, uint32_t>>{{64, 32}, {37, 23}, {3, 5}}) {
            TextureIR t;
            const std::vector<uint8_t> px = noise_rgba(w, h, w * 131 + h);
            ASSERT_TRUE(kiln::compiler::build_mip_chain(px, w, h, fmt, t).ok());
            const bool srgb = fmt == TextureFormat::Rgba8Srgb;
            const auto m0 = level_mean(t.pixels.data(), w, h, srgb);
            const auto m1 = level_mean(t.pixels.data() + t.info.mip_offsets[t.info.mip_count - 1], 1, 1, srgb);
            for (int c = 0; c < 4; ++c)
                EXPECT_NEAR(m0[static_cast<size_t>(c)], m1[static_cast<size_t>(c)], 2.0 / 255.0)
                    << w << "x" << h << " channel " << c << (srgb ? " sRGB" : " linear");
        }
    }
}

TEST(Textures, BoxTexturedGltfAndGlbHaveOneFullChain) {
    KILN_REQUIRE_ASSETS(assets);
    for (const char* rel : {"gltf/BoxTextured/BoxTextured.gltf", "gltf/BoxTextured/glTF-Binary/BoxTextured.glb"}) {
        SCOPED_TRACE(rel);
        for (const bool compress : {false, true}) {
            const fs::path dir = kiln::test::temp_dir(std::string("tex-box") + (compress ? "-z" : ""));
            kiln::format::KilnFile file;
            compile_and_open(assets / rel, dir, file, compress);
            const auto textures = file.section<TextureInfo>(kiln::format::SectionKind::Textures);
            ASSERT_EQ(textures.size(), 1u);
            EXPECT_EQ(textures[0].width, 256u);
            EXPECT_EQ(textures[0].height, 256u);
            EXPECT_EQ(textures[0].format, static_cast<uint32_t>(TextureFormat::Rgba8Srgb));
            expect_full_chain(textures[0]);
            EXPECT_EQ(textures[0].mip_count, 9u);
            const auto materials = file.section<kiln::format::Material>(kiln::format::SectionKind::Materials);
            ASSERT_EQ(materials.size(), 1u);
            EXPECT_EQ(materials[0].base_color_texture, 0u);
            EXPECT_EQ(materials[0].metal_rough_texture, kNone);
            const auto* e = file.find(kiln::format::SectionKind::TexturePixels);
            ASSERT_NE(e, nullptr);
            EXPECT_NE(e->flags & kiln::format::kSectionRequired, 0u);
        }
    }
}

TEST(Textures, DamagedHelmetHasItsFourMaterialTextures) {
    KILN_REQUIRE_ASSETS(assets);
    const fs::path dir = kiln::test::temp_dir("tex-helmet");
    kiln::format::KilnFile file;
    compile_and_open(assets / "gltf/DamagedHelmet/DamagedHelmet.gltf", dir, file);
    const auto textures = file.section<TextureInfo>(kiln::format::SectionKind::Textures);
    // Five images; the occlusion map has no Material field, so base colour, metal-roughness,
    // normal and emission are imported.
    ASSERT_EQ(textures.size(), 4u);
    for (const TextureInfo& t : textures) {
        EXPECT_EQ(t.width, 2048u);
        EXPECT_EQ(t.height, 2048u);
        expect_full_chain(t);
        EXPECT_EQ(t.mip_count, 12u);
    }
    const auto m = file.section<kiln::format::Material>(kiln::format::SectionKind::Materials)[0];
    const uint32_t ids[] = {m.base_color_texture, m.metal_rough_texture, m.normal_texture, m.emission_texture};
    for (uint32_t id : ids) EXPECT_LT(id, 4u);
    EXPECT_EQ(textures[m.base_color_texture].format, static_cast<uint32_t>(TextureFormat::Rgba8Srgb));
    EXPECT_EQ(textures[m.emission_texture].format, static_cast<uint32_t>(TextureFormat::Rgba8Srgb));
    EXPECT_EQ(textures[m.normal_texture].format, static_cast<uint32_t>(TextureFormat::Rgba8Linear));
    EXPECT_EQ(textures[m.metal_rough_texture].format, static_cast<uint32_t>(TextureFormat::Rgba8Linear));
    const std::string source = file.string(textures[m.base_color_texture].source_file);
    EXPECT_NE(source.find("DamagedHelmet/Default_albedo.jpg"), std::string::npos) << source;
}

TEST(Textures, IdenticalImagesAreStoredOnce) {
    const fs::path dir = kiln::test::temp_dir("tex-dedupe");
    const std::vector<uint8_t> px = noise_rgba(6, 4, 7);
    write_png(dir / "a.png", 6, 4, px);
    write_png(dir / "b.png", 6, 4, px);
    std::ifstream f(dir / "a.png", std::ios::binary);
    const std::vector<uint8_t> png((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
    const nlohmann::json images = {{{"uri", "a.png"}},
                                   {{"uri", "b.png"}},
                                   {{"uri", "data:image/png;base64," + base64(png)}}};
    // Textures 0..2 show the same pixels through three images; texture 3 clamps.
    const nlohmann::json textures = {{{"source", 0}}, {{"source", 1}}, {{"source", 2}},
                                     {{"source", 0}, {"sampler", 0}}};
    const nlohmann::json samplers = {{{"wrapS", 33071}, {"wrapT", 33648}}};
    const nlohmann::json material = {{"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}}},
                                                               {"metallicRoughnessTexture", {{"index", 3}}}}},
                                     {"emissiveTexture", {{"index", 2}}},
                                     {"normalTexture", {{"index", 1}, {"scale", 0.5}}}};
    const fs::path p = write_textured_gltf(dir, material, images, textures, samplers);
    SceneIR ir;
    const kiln::Status s = kiln::compiler::import_mesh(p.string(), glm::mat4(1.0f), kNone, "", ir);
    ASSERT_TRUE(s.ok()) << s.message();
    ASSERT_EQ(ir.materials.size(), 1u);
    const kiln::format::Material& m = ir.materials[0].material;
    // sRGB base colour and emission share one texture; linear normal and metal-roughness differ in
    // wrap modes, so they are two more.
    ASSERT_EQ(ir.textures.size(), 3u);
    EXPECT_EQ(m.base_color_texture, m.emission_texture);
    EXPECT_NE(m.normal_texture, m.metal_rough_texture);
    EXPECT_NE(m.normal_texture, m.base_color_texture);
    EXPECT_FLOAT_EQ(m.normal_scale, 0.5f);
    const TextureInfo& mr = ir.textures[m.metal_rough_texture].info;
    EXPECT_EQ(mr.wrap_s, static_cast<uint32_t>(kiln::format::TextureWrap::ClampToEdge));
    EXPECT_EQ(mr.wrap_t, static_cast<uint32_t>(kiln::format::TextureWrap::MirroredRepeat));
    for (const TextureIR& t : ir.textures)
        EXPECT_TRUE(std::equal(px.begin(), px.end(), t.pixels.begin())) << t.name;
}

TEST(Textures, MissingImageFileIsAnErrorNamingFileIndexAndPath) {
    const fs::path dir = kiln::test::temp_dir("tex-missing");
    const nlohmann::json material = {{"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}}}}}};
    const fs::path p = write_textured_gltf(dir, material, {{{"uri", "nowhere.png"}}}, {{{"source", 0}}}, {});
    SceneIR ir;
    const kiln::Status s = kiln::compiler::import_mesh(p.string(), glm::mat4(1.0f), kNone, "", ir);
    ASSERT_FALSE(s.ok());
    EXPECT_NE(s.message().find("tri.gltf"), std::string::npos) << s.message();
    EXPECT_NE(s.message().find("/images/0"), std::string::npos) << s.message();
    EXPECT_NE(s.message().find("nowhere.png"), std::string::npos) << s.message();
}

TEST(Textures, UndecodableImageIsAnError) {
    const fs::path dir = kiln::test::temp_dir("tex-garbage");
    std::ofstream(dir / "bad.png") << "not a png";
    const nlohmann::json material = {{"emissiveTexture", {{"index", 0}}}};
    const fs::path p = write_textured_gltf(dir, material, {{{"uri", "bad.png"}}}, {{{"source", 0}}}, {});
    SceneIR ir;
    const kiln::Status s = kiln::compiler::import_mesh(p.string(), glm::mat4(1.0f), kNone, "", ir);
    ASSERT_FALSE(s.ok());
    EXPECT_NE(s.message().find("/images/0"), std::string::npos) << s.message();
}

/// A Radiance HDR header (no pixel data) declaring width x height: the format has no checksum,
/// so a hostile header is a few bytes. (BMP headers are checked against the file size before
/// OpenImageIO sees them, image_bytes.cpp, so they no longer reach these limits.)
std::vector<uint8_t> hdr_header(int32_t width, int32_t height) {
    const std::string text = "#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y " + std::to_string(height) + " +X " +
                             std::to_string(width) + "\n";
    return std::vector<uint8_t>(text.begin(), text.end());
}

TEST(Textures, HugeDeclaredImageIsRefusedBeforeItsPixelsAreAllocated) {
    // 20000 x 20000 is within 65536 per side but above kMaxTextureTexels: refused by size, not
    // by a failed read after allocating 1.2 GB.
    kiln::compiler::DecodedImage image;
    const kiln::Status s = kiln::compiler::decode_image(hdr_header(20000, 20000), "big.hdr", "big.hdr", image);
    ASSERT_FALSE(s.ok());
    EXPECT_NE(s.message().find("20000x20000"), std::string::npos) << s.message();
    EXPECT_NE(s.message().find("Kiln's limit"), std::string::npos) << s.message();
    // The same header at a size within the limit gets as far as reading the (missing) pixels.
    const kiln::Status small = kiln::compiler::decode_image(hdr_header(3, 4), "small.hdr", "small.hdr", image);
    if (!small.ok()) {
        EXPECT_EQ(small.message().find("Kiln's limit"), std::string::npos) << small.message();
    }
}

TEST(Textures, HeaderDeclaringFarMoreTexelsThanTheFileHoldsIsRefused) {
    // Fuzz finding 11: a 746-byte JPEG declaring ~16000 x 15000 decoded (libjpeg makes up the
    // missing rows) into gigabytes. 8000 x 8000 is within kMaxTextureTexels, but not from 51 bytes.
    kiln::compiler::DecodedImage image;
    const kiln::Status s = kiln::compiler::decode_image(hdr_header(8000, 8000), "big.hdr", "big.hdr", image);
    ASSERT_FALSE(s.ok());
    EXPECT_NE(s.message().find("8000x8000 texels in a file of 51 bytes"), std::string::npos) << s.message();
    // A real, highly compressed image passes: a constant 2048 x 2048 grey PNG (a few KB).
    const fs::path dir = kiln::test::temp_dir("tex-flat");
    const std::string png = (dir / "flat.png").string();
    {
        auto out = OIIO::ImageOutput::create(png);
        ASSERT_TRUE(out);
        const OIIO::ImageSpec spec(2048, 2048, 1, OIIO::TypeDesc::UINT8);
        ASSERT_TRUE(out->open(png, spec));
        const std::vector<uint8_t> pixels(2048 * 2048, 77);
        ASSERT_TRUE(out->write_image(OIIO::TypeDesc::UINT8, pixels.data()));
        out->close();
    }
    std::ifstream f(png, std::ios::binary);
    const std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
    ASSERT_LT(bytes.size(), 2048u * 2048u / 100u); // compressed over 100:1
    const kiln::Status ok = kiln::compiler::decode_image(bytes, "flat.png", "flat.png", image);
    ASSERT_TRUE(ok.ok()) << ok.message();
    EXPECT_EQ(image.width, 2048u);
    EXPECT_EQ(image.rgba[0], 77);
    EXPECT_EQ(image.rgba[2], 77);
    EXPECT_EQ(image.rgba[3], 255);
}

TEST(Textures, HugeDeclaredEnvironmentMapIsRefusedBySize) {
    const fs::path dir = kiln::test::temp_dir("env-huge");
    std::ofstream(dir / "huge.hdr", std::ios::binary) << "#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 20000 +X 20000\n";
    uint32_t w = 0, h = 0;
    int channels = 0;
    std::vector<float> texels;
    const kiln::Status s =
        kiln::compiler::decode_float_image((dir / "huge.hdr").string(), "environment map", w, h, channels, texels);
    ASSERT_FALSE(s.ok());
    EXPECT_NE(s.message().find("huge.hdr"), std::string::npos) << s.message();
    EXPECT_NE(s.message().find("Kiln's limit"), std::string::npos) << s.message();
    EXPECT_TRUE(texels.empty());
}

} // namespace
