// Round trips of the image writer: EXR through tinyexr's reader, PNG through stb_image.

#include "runtime/app/outputs.h"
#include "runtime/image/image_writer.h"
#include "tests/test_support.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <map>
#include <string>
#include <tinyexr.h>
#include <vector>

#define STB_IMAGE_STATIC
#define STB_IMAGE_IMPLEMENTATION
#include <stb/stb_image.h>

namespace {

using namespace kiln;

/// A deterministic test pattern with values outside [0, 1], negatives and fractions.
std::vector<float> pattern(uint32_t w, uint32_t h, uint32_t channels, float scale) {
    std::vector<float> v(size_t{w} * h * channels);
    for (size_t i = 0; i < v.size(); ++i) {
        v[i] = scale * (static_cast<float>((i * 2654435761u) % 1000u) / 400.0f - 0.25f);
    }
    return v;
}

struct ExrContents {
    std::map<std::string, std::vector<float>> channels;
    std::map<std::string, int> stored_types;
    std::map<std::string, std::string> attributes;      ///< string attributes
    std::map<std::string, int32_t> int_attributes;      ///< OpenEXR "int"
    std::map<std::string, float> float_attributes;      ///< OpenEXR "float"
    int width = 0;
    int height = 0;
};

bool read_exr(const std::string& path, ExrContents& out) {
    EXRVersion version;
    if (ParseEXRVersionFromFile(&version, path.c_str()) != TINYEXR_SUCCESS) return false;
    EXRHeader header;
    InitEXRHeader(&header);
    const char* err = nullptr;
    if (ParseEXRHeaderFromFile(&header, &version, path.c_str(), &err) != TINYEXR_SUCCESS) {
        FreeEXRErrorMessage(err);
        return false;
    }
    for (int i = 0; i < header.num_channels; ++i) {
        out.stored_types[header.channels[i].name] = header.pixel_types[i];
        header.requested_pixel_types[i] = TINYEXR_PIXELTYPE_FLOAT; // half -> float on load
    }
    for (int i = 0; i < header.num_custom_attributes; ++i) {
        const EXRAttribute& a = header.custom_attributes[i];
        if (std::strcmp(a.type, "string") == 0) {
            out.attributes[a.name] =
                std::string(reinterpret_cast<const char*>(a.value), static_cast<size_t>(a.size));
        } else if (std::strcmp(a.type, "int") == 0 && a.size == 4) {
            int32_t v = 0;
            std::memcpy(&v, a.value, 4); // little-endian, as on every machine Kiln runs on
            out.int_attributes[a.name] = v;
        } else if (std::strcmp(a.type, "float") == 0 && a.size == 4) {
            float v = 0.0f;
            std::memcpy(&v, a.value, 4);
            out.float_attributes[a.name] = v;
        }
    }
    EXRImage image;
    InitEXRImage(&image);
    if (LoadEXRImageFromFile(&image, &header, path.c_str(), &err) != TINYEXR_SUCCESS) {
        FreeEXRErrorMessage(err);
        FreeEXRHeader(&header);
        return false;
    }
    out.width = image.width;
    out.height = image.height;
    const size_t n = size_t(image.width) * size_t(image.height);
    for (int c = 0; c < header.num_channels; ++c) {
        const float* p = reinterpret_cast<const float*>(image.images[c]);
        out.channels[header.channels[c].name] = std::vector<float>(p, p + n);
    }
    FreeEXRImage(&image);
    FreeEXRHeader(&header);
    return true;
}

TEST(ImageWriter, ExrFloatRoundTripIsExact) {
    const auto dir = test::temp_dir("exr-float");
    const uint32_t w = 13, h = 7;
    const std::vector<float> rgb = pattern(w, h, 3, 3.0f);
    const std::vector<float> albedo = pattern(w, h, 3, 1.0f);
    std::vector<float> ids(size_t{w} * h);
    for (size_t i = 0; i < ids.size(); ++i) ids[i] = static_cast<float>(i % 5) - 1.0f;
    std::vector<image::ImageLayer> layers = {{"", {"R", "G", "B"}, rgb.data(), false},
                                             {"albedo", {"R", "G", "B"}, albedo.data(), false},
                                             {"material_id", {"id"}, ids.data(), true}};
    const std::vector<image::Attribute> attrs = {image::Attribute::integer("kiln:spp", 64),
                                                 image::Attribute::integer("kiln:seed", -7),
                                                 image::Attribute::real("kiln:render_seconds", 1.25f),
                                                 image::Attribute::string("kiln:scene", "a b.kiln")};
    const std::string path = (dir / "out.exr").string();
    ASSERT_TRUE(image::write_exr(path, w, h, layers, attrs, image::ExrPixelType::Float).ok());

    ExrContents exr;
    ASSERT_TRUE(read_exr(path, exr));
    EXPECT_EQ(exr.width, int(w));
    EXPECT_EQ(exr.height, int(h));
    ASSERT_EQ(exr.channels.size(), 7u);
    for (size_t p = 0; p < size_t{w} * h; ++p) {
        for (int c = 0; c < 3; ++c) {
            const char* names[] = {"R", "G", "B"};
            ASSERT_EQ(exr.channels[names[c]][p], rgb[3 * p + c]) << "pixel " << p;
            ASSERT_EQ(exr.channels[std::string("albedo.") + names[c]][p], albedo[3 * p + c]);
        }
        ASSERT_EQ(exr.channels["material_id.id"][p], ids[p]);
    }
    // Numbers are stored typed (an OpenEXR int and float), not as their text.
    EXPECT_EQ(exr.int_attributes["kiln:spp"], 64);
    EXPECT_EQ(exr.int_attributes["kiln:seed"], -7);
    EXPECT_EQ(exr.float_attributes["kiln:render_seconds"], 1.25f);
    EXPECT_EQ(exr.attributes.count("kiln:spp"), 0u);
    EXPECT_EQ(exr.attributes["kiln:scene"], "a b.kiln");
}

TEST(ImageWriter, ExrHalfKeepsHalfPrecisionAndFloatIds) {
    const auto dir = test::temp_dir("exr-half");
    const uint32_t w = 9, h = 5;
    const std::vector<float> rgb = pattern(w, h, 3, 10.0f);
    std::vector<float> ids(size_t{w} * h);
    for (size_t i = 0; i < ids.size(); ++i) ids[i] = 4097.0f + static_cast<float>(i); // not half-exact
    std::vector<image::ImageLayer> layers = {{"", {"R", "G", "B"}, rgb.data(), false},
                                             {"material_id", {"id"}, ids.data(), true}};
    const std::string path = (dir / "half.exr").string();
    ASSERT_TRUE(image::write_exr(path, w, h, layers, {}, image::ExrPixelType::Half).ok());
    ExrContents exr;
    ASSERT_TRUE(read_exr(path, exr));
    EXPECT_EQ(exr.stored_types["R"], TINYEXR_PIXELTYPE_HALF);
    EXPECT_EQ(exr.stored_types["material_id.id"], TINYEXR_PIXELTYPE_FLOAT);
    for (size_t p = 0; p < size_t{w} * h; ++p) {
        // Half has an 11-bit significand: relative rounding error <= 2^-11 (normal range).
        const float v = rgb[3 * p];
        EXPECT_NEAR(exr.channels["R"][p], v, std::fabs(v) * 0x1p-11f + 1e-7f) << p;
        EXPECT_EQ(exr.channels["material_id.id"][p], ids[p]);
    }
}

TEST(ImageWriter, ExrChannelsAreSortedByName) {
    const auto dir = test::temp_dir("exr-sorted");
    const std::vector<float> rgb(3 * 4, 0.5f), n(3 * 4, 0.25f);
    std::vector<image::ImageLayer> layers = {{"normal", {"X", "Y", "Z"}, n.data(), false},
                                             {"", {"R", "G", "B"}, rgb.data(), false}};
    const std::string path = (dir / "s.exr").string();
    ASSERT_TRUE(image::write_exr(path, 2, 2, layers, {}, image::ExrPixelType::Float).ok());
    EXRVersion version;
    ASSERT_EQ(ParseEXRVersionFromFile(&version, path.c_str()), TINYEXR_SUCCESS);
    EXRHeader header;
    InitEXRHeader(&header);
    const char* err = nullptr;
    ASSERT_EQ(ParseEXRHeaderFromFile(&header, &version, path.c_str(), &err), TINYEXR_SUCCESS);
    std::vector<std::string> names;
    for (int i = 0; i < header.num_channels; ++i) names.emplace_back(header.channels[i].name);
    FreeEXRHeader(&header);
    EXPECT_EQ(names, (std::vector<std::string>{"B", "G", "R", "normal.X", "normal.Y", "normal.Z"}));
}

std::vector<uint8_t> read_png(const std::string& path, int& w, int& h, int& channels) {
    unsigned char* data = stbi_load(path.c_str(), &w, &h, &channels, 0);
    if (!data) return {};
    std::vector<uint8_t> out(data, data + size_t(w) * size_t(h) * size_t(channels));
    stbi_image_free(data);
    return out;
}

TEST(ImageWriter, PngLinearEncodingIsFloorOfClampedValue) {
    const auto dir = test::temp_dir("png-linear");
    const uint32_t w = 32, h = 8;
    std::vector<float> rgb = pattern(w, h, 3, 1.5f);
    rgb[0] = std::nanf("");
    rgb[1] = 1.0f;
    rgb[2] = 254.5f / 255.0f;
    const std::string path = (dir / "l.png").string();
    ASSERT_TRUE(image::write_png_rgb(path, w, h, rgb, image::PngEncoding::Linear).ok());
    int rw = 0, rh = 0, rc = 0;
    const std::vector<uint8_t> px = read_png(path, rw, rh, rc);
    ASSERT_EQ(rw, int(w));
    ASSERT_EQ(rh, int(h));
    ASSERT_EQ(rc, 3);
    EXPECT_EQ(px[0], 0);
    EXPECT_EQ(px[1], 255);
    EXPECT_EQ(px[2], 254);
    for (size_t i = 3; i < rgb.size(); ++i) {
        const float c = std::fmin(std::fmax(rgb[i], 0.0f), 1.0f);
        ASSERT_EQ(px[i], static_cast<int>(std::floor(255.0f * c))) << "value " << rgb[i];
    }
}

TEST(ImageWriter, PngSrgbEncodingFollowsTheOetf) {
    const auto dir = test::temp_dir("png-srgb");
    const uint32_t w = 64, h = 4;
    std::vector<float> rgb(size_t{w} * h * 3);
    for (size_t i = 0; i < rgb.size(); ++i) rgb[i] = static_cast<float>(i) / float(rgb.size() - 1);
    const std::string path = (dir / "s.png").string();
    ASSERT_TRUE(image::write_png_rgb(path, w, h, rgb, image::PngEncoding::Srgb).ok());
    int rw = 0, rh = 0, rc = 0;
    const std::vector<uint8_t> px = read_png(path, rw, rh, rc);
    ASSERT_EQ(px.size(), rgb.size());
    for (size_t i = 0; i < rgb.size(); ++i) {
        const double v = rgb[i];
        const double e = v <= 0.0031308 ? 12.92 * v : 1.055 * std::pow(v, 1.0 / 2.4) - 0.055;
        ASSERT_NEAR(px[i], 255.0 * e, 0.5 + 1e-3) << "value " << v;
    }
    // Anchors from IEC 61966-2-1: linear 0.5 is 0.7354 encoded (level 188), 0.0031308 the knee.
    EXPECT_EQ(image::encode_level(0.5f, image::PngEncoding::Srgb), 188);
    EXPECT_EQ(image::encode_level(0.0f, image::PngEncoding::Srgb), 0);
    EXPECT_EQ(image::encode_level(2.0f, image::PngEncoding::Srgb), 255);
}

TEST(ImageWriter, WriteErrorNamesTheFile) {
    const std::string path = "/nonexistent-kiln-dir/sub/out.png";
    const std::vector<float> rgb(3, 0.5f);
    const Status s = image::write_png_rgb(path, 1, 1, rgb, image::PngEncoding::Srgb);
    ASSERT_FALSE(s.ok());
    EXPECT_NE(s.message().find(path), std::string::npos) << s.message();
    const std::vector<image::ImageLayer> layers = {{"", {"R", "G", "B"}, rgb.data(), false}};
    const std::string exr_path = "/nonexistent-kiln-dir/out.exr";
    const Status e = image::write_exr(exr_path, 1, 1, layers, {}, image::ExrPixelType::Float);
    ASSERT_FALSE(e.ok());
    EXPECT_NE(e.message().find(exr_path), std::string::npos) << e.message();
}

TEST(ImageWriter, NoTemporaryFileLeftBehind) {
    const auto dir = test::temp_dir("png-atomic");
    const std::vector<float> rgb(3 * 4, 0.5f);
    ASSERT_TRUE(image::write_png_rgb((dir / "a.png").string(), 2, 2, rgb,
                                     image::PngEncoding::Srgb).ok());
    size_t files = 0;
    for (const auto& entry : std::filesystem::directory_iterator(dir)) {
        ++files;
        EXPECT_EQ(entry.path().filename(), "a.png");
    }
    EXPECT_EQ(files, 1u);
}

TEST(AovOutput, PngVisualisationsAndNames) {
    app::RenderedImage img;
    img.width = 2;
    img.height = 1;
    img.rgb = {0.0f, 0.0f, 0.0f, 1.0f, 1.0f, 1.0f};
    img.aovs[static_cast<uint32_t>(host::Aov::Normal)] = {0.0f, 0.0f, 1.0f, 0.0f, 0.0f, 0.0f};
    img.aovs[static_cast<uint32_t>(host::Aov::Depth)] = {2.0f, 0.0f};
    const auto normal = app::visualize_aov(img, host::Aov::Normal, image::PngEncoding::Srgb);
    EXPECT_EQ(normal[0], 128);
    EXPECT_EQ(normal[1], 128);
    EXPECT_EQ(normal[2], 255);
    EXPECT_EQ(normal[3] + normal[4] + normal[5], 0); // a miss stays black
    const auto depth = app::visualize_aov(img, host::Aov::Depth, image::PngEncoding::Srgb);
    EXPECT_GT(depth[0], 0);
    EXPECT_EQ(depth[3], 0);
    EXPECT_EQ(app::aov_png_path("dir/out.png", host::Aov::Albedo), "dir/out.albedo.png");
    EXPECT_EQ(app::aov_png_path("out.png", host::Aov::BvhHeat), "out.bvh_heat.png");
    EXPECT_TRUE(app::is_exr_path("x/y.EXR"));
    EXPECT_FALSE(app::is_exr_path("x/y.png"));

    const auto dir = test::temp_dir("aov-png");
    app::OutputOptions opt;
    opt.path = (dir / "o.png").string();
    std::vector<std::string> written;
    ASSERT_TRUE(app::write_outputs(img, opt, written).ok());
    EXPECT_EQ(written.size(), 3u);
    EXPECT_TRUE(std::filesystem::exists(dir / "o.normal.png"));
    EXPECT_TRUE(std::filesystem::exists(dir / "o.depth.png"));
}

} // namespace
