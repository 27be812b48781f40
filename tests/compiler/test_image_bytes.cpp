#include "compiler/image_bytes.h"
#include "compiler/texture_import.h"
#include "tests/test_support.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

namespace kiln::compiler {
namespace {

using Bytes = std::vector<uint8_t>;

void append(Bytes& b, const std::string& s) { b.insert(b.end(), s.begin(), s.end()); }

/// A PNG chunk: length, type, data, CRC (left zero: the stripper never reads it).
Bytes png_chunk(const char* type, const std::string& data) {
    Bytes b = {0, 0, static_cast<uint8_t>(data.size() >> 8), static_cast<uint8_t>(data.size())};
    append(b, type);
    append(b, data);
    b.insert(b.end(), 4, 0);
    return b;
}

Bytes png_of(const std::vector<Bytes>& chunks) {
    Bytes b = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    for (const Bytes& c : chunks) b.insert(b.end(), c.begin(), c.end());
    return b;
}

Bytes read_file(const std::filesystem::path& p) {
    std::ifstream f(p, std::ios::binary);
    return Bytes(std::istreambuf_iterator<char>(f), {});
}

bool contains(const Bytes& b, const char* needle) {
    return std::search(b.begin(), b.end(), needle, needle + std::strlen(needle)) != b.end();
}

TEST(IccStrip, PngLosesOnlyItsIccpChunks) {
    const Bytes ihdr = png_chunk("IHDR", std::string(13, 'h')), idat = png_chunk("IDAT", "pixels"),
                iend = png_chunk("IEND", "");
    Bytes out;
    ASSERT_TRUE(strip_icc_profiles(png_of({ihdr, png_chunk("iCCP", "profile\0junk"), idat, iend}), out));
    EXPECT_EQ(out, png_of({ihdr, idat, iend}));
    EXPECT_FALSE(strip_icc_profiles(png_of({ihdr, idat, iend}), out)) << "nothing to remove";
}

TEST(IccStrip, TruncatedPngChunkKeepsTheRestUnchanged) {
    const Bytes ihdr = png_chunk("IHDR", std::string(13, 'h'));
    Bytes broken = png_of({ihdr, png_chunk("iCCP", "p"), png_chunk("IDAT", "pixels")});
    broken.resize(broken.size() - 3); // the IDAT chunk's CRC is cut short
    Bytes out;
    ASSERT_TRUE(strip_icc_profiles(broken, out));
    Bytes expected = png_of({ihdr, png_chunk("IDAT", "pixels")});
    expected.resize(expected.size() - 3);
    EXPECT_EQ(out, expected);
}

TEST(IccStrip, JpegLosesOnlyIccApp2Segments) {
    auto segment = [](uint8_t marker, const std::string& payload) {
        Bytes b = {0xff, marker, static_cast<uint8_t>((payload.size() + 2) >> 8),
                   static_cast<uint8_t>(payload.size() + 2)};
        append(b, payload);
        return b;
    };
    const Bytes soi = {0xff, 0xd8}, app0 = segment(0xe0, std::string("JFIF\0", 5) + "xxxxxxxx"),
                xmp = segment(0xe2, "not a profile"), dqt = segment(0xdb, std::string(65, 'q')),
                scan = {0xff, 0xda, 0, 2, 'e', 'n', 't', 'r', 'o', 'p', 'y', 0xff, 0xd9};
    const Bytes icc = segment(0xe2, std::string("ICC_PROFILE\0", 12) + "\x01\x01garbage");
    auto cat = [](std::initializer_list<Bytes> parts) {
        Bytes b;
        for (const Bytes& p : parts) b.insert(b.end(), p.begin(), p.end());
        return b;
    };
    Bytes out;
    ASSERT_TRUE(strip_icc_profiles(cat({soi, app0, icc, xmp, dqt, scan}), out));
    EXPECT_EQ(out, cat({soi, app0, xmp, dqt, scan}));
    EXPECT_FALSE(strip_icc_profiles(cat({soi, app0, xmp, dqt, scan}), out));
}

TEST(PngChunks, ChunkLongerThanTheFileIsFoundBeforeTheDecoder) {
    // Fuzz finding 12: a tEXt chunk declaring ~1.7 GB in a 310-byte file made libpng allocate and
    // zero it inside OpenImageIO.
    const Bytes ihdr = png_chunk("IHDR", std::string(13, 'h')), iend = png_chunk("IEND", "");
    Bytes text = png_chunk("tEXt", "Software\0x");
    text[0] = 0x67; // length 0x67000008
    std::string problem;
    EXPECT_TRUE(png_chunk_past_end(png_of({ihdr, text, iend}), problem));
    EXPECT_NE(problem.find("PNG chunk 'tEXt' at byte 33 declares 1728053256 bytes"), std::string::npos) << problem;
    EXPECT_FALSE(png_chunk_past_end(png_of({ihdr, png_chunk("tEXt", "Software\0x"), iend}), problem));
    EXPECT_FALSE(png_chunk_past_end(Bytes{'B', 'M', 0, 0}, problem)); // not a PNG
    // Through decode_image: refused with the chunk named, before OpenImageIO.
    DecodedImage image;
    const Status s = decode_image(png_of({ihdr, text, iend}), "t.png", "t.png", image);
    ASSERT_FALSE(s.ok());
    EXPECT_NE(s.message().find("t.png: PNG chunk 'tEXt'"), std::string::npos) << s.message();
}

/// A BMP file header and BITMAPINFOHEADER (3 x 2, 24 bits) with `compression`, and its two
/// 12-byte rows of black pixels right after the headers.
Bytes bmp_start(uint32_t compression) {
    Bytes b(54 + 24, 0);
    b[0] = 'B';
    b[1] = 'M';
    b[10] = 54; // pixel data offset
    b[14] = 40; // BITMAPINFOHEADER
    b[18] = 3;  // 3 x 2 texels
    b[22] = 2;
    b[26] = 1;
    b[28] = 24;
    b[30] = static_cast<uint8_t>(compression);
    return b;
}

TEST(EncodedImage, FormatComesFromTheSignature) {
    ImageFormat format{};
    std::string problem;
    const Bytes png = png_of({png_chunk("IHDR", std::string(13, 'h')), png_chunk("IEND", "")});
    ASSERT_TRUE(check_encoded_image(png, format, problem)) << problem;
    EXPECT_EQ(format, ImageFormat::png);
    ASSERT_TRUE(check_encoded_image(Bytes{0xff, 0xd8, 0xff, 0xe0, 0, 16}, format, problem)) << problem;
    EXPECT_EQ(format, ImageFormat::jpeg);
    ASSERT_TRUE(check_encoded_image(bmp_start(0), format, problem)) << problem;
    EXPECT_EQ(format, ImageFormat::bmp);
    Bytes hdr;
    append(hdr, "#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n");
    ASSERT_TRUE(check_encoded_image(hdr, format, problem)) << problem;
    EXPECT_EQ(format, ImageFormat::hdr);
    Bytes webp;
    append(webp, std::string("RIFF\x10\0\0\0WEBPVP8 ", 16));
    ASSERT_TRUE(check_encoded_image(webp, format, problem)) << problem;
    EXPECT_EQ(format, ImageFormat::webp);
    EXPECT_STREQ(reader_file_name(ImageFormat::jpeg), "image.jpg");
    // OpenImageIO reads GIF, RLA, DICOM, ... too; Kiln does not hand them to it.
    Bytes gif;
    append(gif, "GIF89a");
    EXPECT_FALSE(check_encoded_image(gif, format, problem));
    EXPECT_NE(problem.find("not an image format Kiln decodes"), std::string::npos) << problem;
    EXPECT_NE(problem.find("starts with bytes 47 49 46 38"), std::string::npos) << problem;
    EXPECT_FALSE(check_encoded_image(Bytes{}, format, problem));
    EXPECT_NE(problem.find("(none)"), std::string::npos) << problem;
}

TEST(EncodedImage, RleCompressedOrTruncatedBmpIsRefused) {
    // Fuzz finding 13: OpenImageIO 2.4 decodes an RLE BMP whole inside open(), allocating what
    // the header declares (1.9 GB from 55 bytes), and writes past its buffers on bad runs.
    ImageFormat format{};
    std::string problem;
    EXPECT_FALSE(check_encoded_image(bmp_start(1), format, problem));
    EXPECT_NE(problem.find("BMP compression RLE8 is not supported"), std::string::npos) << problem;
    EXPECT_FALSE(check_encoded_image(bmp_start(2), format, problem));
    EXPECT_NE(problem.find("RLE4"), std::string::npos) << problem;
    EXPECT_FALSE(check_encoded_image(bmp_start(4), format, problem)); // BI_JPEG
    EXPECT_NE(problem.find("BMP compression 4"), std::string::npos) << problem;
    EXPECT_TRUE(check_encoded_image(bmp_start(3), format, problem)) << problem; // BI_BITFIELDS
    Bytes cut = bmp_start(0);
    cut.resize(20);
    EXPECT_FALSE(check_encoded_image(cut, format, problem));
    EXPECT_NE(problem.find("BMP of 20 bytes is shorter than its headers"), std::string::npos) << problem;
    // The kept fuzz input, through decode_image: refused by the check, not by an allocation.
    Bytes finding = read_file(test::source_dir() / "tests/fuzz/regressions/image/bmp_rle8_declares_1_9_gb");
    ASSERT_GT(finding.size(), 30u);
    finding.erase(finding.begin()); // the fuzz target's name-hint byte
    DecodedImage image;
    const Status s = decode_image(finding, "t.bmp", "t.bmp", image);
    ASSERT_FALSE(s.ok());
    EXPECT_NE(s.message().find("t.bmp: BMP compression RLE8"), std::string::npos) << s.message();
}

TEST(EncodedImage, BmpPixelDataMustLieInTheFile) {
    // Fuzz finding 14: OpenImageIO 2.4 reads the rows at the header's pixel offset unchecked; an
    // offset of 0xffffff99 (-103) read before the buffer. The offset must lie past the headers and
    // the rows (padded to 4 bytes) before the end.
    ImageFormat format{};
    std::string problem;
    ASSERT_TRUE(check_encoded_image(bmp_start(0), format, problem)) << problem;
    DecodedImage image;
    ASSERT_TRUE(decode_image(bmp_start(0), "t.bmp", "t.bmp", image).ok());
    EXPECT_EQ(image.width, 3u);
    EXPECT_EQ(image.height, 2u);
    for (const uint32_t offset : {0u, 53u, 0xffffff99u, 55u, 79u}) {
        Bytes b = bmp_start(0);
        b[10] = static_cast<uint8_t>(offset);
        b[11] = static_cast<uint8_t>(offset >> 8);
        b[12] = static_cast<uint8_t>(offset >> 16);
        b[13] = static_cast<uint8_t>(offset >> 24);
        EXPECT_FALSE(check_encoded_image(b, format, problem)) << offset;
        EXPECT_NE(problem.find("BMP pixel data (24 bytes at offset " + std::to_string(offset) + ")"), std::string::npos)
            << problem;
    }
    Bytes short_rows = bmp_start(0);
    short_rows.pop_back();
    EXPECT_FALSE(check_encoded_image(short_rows, format, problem));
    Bytes no_width = bmp_start(0);
    no_width[18] = 0;
    EXPECT_FALSE(check_encoded_image(no_width, format, problem));
    EXPECT_NE(problem.find("BMP header gives a 0 x 2 image"), std::string::npos) << problem;
    // The kept fuzz input, through decode_image.
    Bytes finding = read_file(test::source_dir() / "tests/fuzz/regressions/image/bmp_pixel_offset_before_the_file");
    ASSERT_GT(finding.size(), 30u);
    finding.erase(finding.begin()); // the fuzz target's name-hint byte
    const Status s = decode_image(finding, "t.bmp", "t.bmp", image);
    ASSERT_FALSE(s.ok());
    EXPECT_NE(s.message().find("t.bmp: BMP pixel data (120 bytes at offset 4294967193) does not lie between its "
                               "headers (54 bytes) and the end of the file (175 bytes)"),
              std::string::npos)
        << s.message();
}

TEST(EncodedImage, TheBytesPickTheDecoderNotTheName) {
    // A PNG named as a JPEG (a glTF with a wrong mimeType) decodes as the PNG it is.
    Bytes png = read_file(test::source_dir() / "tests/fuzz/corpus/image/png_0_136_255.png");
    ASSERT_GT(png.size(), 20u);
    png.erase(png.begin());
    DecodedImage as_png, as_jpg;
    ASSERT_TRUE(decode_image(png, "a.png", "a.png", as_png).ok());
    const Status s = decode_image(png, "a.jpg", "a.jpg", as_jpg);
    ASSERT_TRUE(s.ok()) << s.message();
    EXPECT_EQ(as_png.rgba, as_jpg.rgba);
}

TEST(IccStrip, PngWithAGarbledProfileDecodesLikeTheOriginal) {
    // A real PNG with an ICC profile (from the image fuzz corpus), then the same file with the
    // profile's bytes garbled (OpenImageIO 2.4 overreads such a profile: fuzz finding 8).
    Bytes original = read_file(test::source_dir() / "tests/fuzz/corpus/image/png_0_136_0_icc.png");
    ASSERT_GT(original.size(), 100u);
    original.erase(original.begin()); // the fuzz target's format-hint byte
    ASSERT_TRUE(contains(original, "iCCP"));
    Bytes garbled = original;
    const auto at = std::search(garbled.begin(), garbled.end(), "iCCP", "iCCP" + 4) - garbled.begin();
    for (size_t i = static_cast<size_t>(at) + 20; i < std::min<size_t>(at + 60, garbled.size() - 20); ++i)
        garbled[i] ^= 0x5a;
    DecodedImage a, b;
    ASSERT_TRUE(decode_image(original, "a.png", "original", a).ok());
    const Status s = decode_image(garbled, "b.png", "garbled", b);
    ASSERT_TRUE(s.ok()) << s.message();
    EXPECT_EQ(a.width, b.width);
    EXPECT_EQ(a.height, b.height);
    EXPECT_EQ(a.rgba, b.rgba);
}

} // namespace
} // namespace kiln::compiler
