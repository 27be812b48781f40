#include "compiler/image_bytes.h"

#include <algorithm>
#include <cctype>
#include <cstring>
#include <string>

namespace kiln::compiler {
namespace {

constexpr uint8_t kPngSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};

uint32_t be32(const uint8_t* p) {
    return uint32_t{p[0]} << 24 | uint32_t{p[1]} << 16 | uint32_t{p[2]} << 8 | uint32_t{p[3]};
}

uint32_t le32(const uint8_t* p) {
    return uint32_t{p[3]} << 24 | uint32_t{p[2]} << 16 | uint32_t{p[1]} << 8 | uint32_t{p[0]};
}

bool starts_with(std::span<const uint8_t> b, size_t at, const char* text) {
    const size_t n = std::strlen(text);
    return b.size() >= at + n && std::memcmp(b.data() + at, text, n) == 0;
}

uint16_t le16(const uint8_t* p) { return static_cast<uint16_t>(p[1] << 8 | p[0]); }

/// BMP: a 14-byte file header (pixel data offset at byte 10), then an info header whose first word
/// is its own size: the 12-byte OS/2 header (16-bit width and height at 18 and 20, bits per pixel
/// at 24) or BITMAPINFOHEADER and its successors (32-bit signed width and height at 18 and 22,
/// bits per pixel at 28, compression at 30). The uncompressed pixel rows (padded to 4 bytes) must
/// lie inside the file: OpenImageIO 2.4 reads them at the header's offset without checking it
/// (a negative one read before the buffer, fuzz finding 14).
bool bmp_refused(std::span<const uint8_t> b, std::string& problem) {
    const auto truncated = [&] {
        problem = "BMP of " + std::to_string(b.size()) + " bytes is shorter than its headers (truncated)";
        return true;
    };
    if (b.size() < 18) return truncated();
    const uint32_t info_size = le32(&b[14]);
    const bool os2 = info_size < 40;
    if (b.size() < (os2 ? 26u : 34u)) return truncated();
    if (!os2) {
        const uint32_t compression = le32(&b[30]);
        if (compression != 0 && compression != 3) { // BI_RGB, BI_BITFIELDS
            const char* name = compression == 1 ? "RLE8" : compression == 2 ? "RLE4" : nullptr;
            problem = std::string("BMP compression ") + (name ? name : std::to_string(compression).c_str()) +
                      " is not supported (OpenImageIO's RLE reader is unsafe on malformed files); save the image "
                      "uncompressed or as PNG";
            return true;
        }
    }
    const int64_t width = os2 ? int64_t{le16(&b[18])} : int64_t{static_cast<int32_t>(le32(&b[18]))};
    const int64_t height = os2 ? int64_t{le16(&b[20])} : int64_t{static_cast<int32_t>(le32(&b[22]))};
    const uint64_t bits = os2 ? le16(&b[24]) : le16(&b[28]);
    if (width <= 0 || height == 0 || bits == 0) {
        problem = "BMP header gives a " + std::to_string(width) + " x " + std::to_string(height) + " image of " +
                  std::to_string(bits) + " bits per pixel";
        return true;
    }
    const uint64_t rows = static_cast<uint64_t>(height < 0 ? -height : height);
    const uint64_t stride = (static_cast<uint64_t>(width) * bits + 31) / 32 * 4;
    const uint64_t offset = le32(&b[10]);
    if (offset < 14 + uint64_t{info_size} || offset > b.size() || stride * rows > b.size() - offset) {
        problem = "BMP pixel data (" + std::to_string(stride * rows) + " bytes at offset " + std::to_string(offset) +
                  ") does not lie between its headers (" + std::to_string(14 + uint64_t{info_size}) +
                  " bytes) and the end of the file (" + std::to_string(b.size()) + " bytes)";
        return true;
    }
    return false;
}

/// Byte ranges [begin, end) of `encoded` to drop, in order.
using Cuts = std::vector<std::pair<size_t, size_t>>;

/// PNG: signature, then chunks of length (4, big-endian), type (4), data, CRC (4).
Cuts png_profile_chunks(std::span<const uint8_t> b) {
    Cuts cuts;
    size_t pos = sizeof(kPngSignature);
    while (pos + 12 <= b.size()) {
        const uint64_t length = be32(&b[pos]);
        const uint64_t end = pos + 12 + length;
        if (end > b.size()) break;
        if (std::memcmp(&b[pos + 4], "iCCP", 4) == 0) cuts.emplace_back(pos, static_cast<size_t>(end));
        if (std::memcmp(&b[pos + 4], "IEND", 4) == 0) break;
        pos = static_cast<size_t>(end);
    }
    return cuts;
}

/// JPEG: SOI, then marker segments FF xx with a 2-byte big-endian length (which counts itself) up
/// to start-of-scan; ICC profiles live in APP2 segments whose payload starts "ICC_PROFILE\0".
Cuts jpeg_profile_segments(std::span<const uint8_t> b) {
    static constexpr char kIcc[] = "ICC_PROFILE"; // 12 bytes with the terminating zero
    Cuts cuts;
    size_t pos = 2;
    while (pos + 4 <= b.size() && b[pos] == 0xff) {
        const uint8_t marker = b[pos + 1];
        if (marker == 0xd8 || (marker >= 0xd0 && marker <= 0xd7) || marker == 0x01 || marker == 0xff) {
            pos += marker == 0xff ? 1 : 2; // standalone markers and fill bytes
            continue;
        }
        if (marker == 0xda || marker == 0xd9) break; // start of scan / end of image: no headers follow
        const size_t length = size_t{b[pos + 2]} << 8 | b[pos + 3];
        const size_t end = pos + 2 + length;
        if (length < 2 || end > b.size()) break;
        if (marker == 0xe2 && length >= 2 + sizeof(kIcc) && std::memcmp(&b[pos + 4], kIcc, sizeof(kIcc)) == 0)
            cuts.emplace_back(pos, end);
        pos = end;
    }
    return cuts;
}

} // namespace

const char* reader_file_name(ImageFormat format) {
    switch (format) {
    case ImageFormat::png: return "image.png";
    case ImageFormat::jpeg: return "image.jpg";
    case ImageFormat::bmp: return "image.bmp";
    case ImageFormat::hdr: return "image.hdr";
    case ImageFormat::webp: return "image.webp";
    }
    return "image.png";
}

bool check_encoded_image(std::span<const uint8_t> b, ImageFormat& format, std::string& problem) {
    if (b.size() >= sizeof(kPngSignature) && std::memcmp(b.data(), kPngSignature, sizeof(kPngSignature)) == 0) {
        format = ImageFormat::png;
        return !png_chunk_past_end(b, problem);
    }
    if (b.size() >= 3 && b[0] == 0xff && b[1] == 0xd8 && b[2] == 0xff) {
        format = ImageFormat::jpeg;
        return true;
    }
    if (starts_with(b, 0, "BM")) {
        format = ImageFormat::bmp;
        return !bmp_refused(b, problem);
    }
    if (starts_with(b, 0, "#?")) {
        format = ImageFormat::hdr;
        return true;
    }
    if (starts_with(b, 0, "RIFF") && starts_with(b, 8, "WEBP")) {
        format = ImageFormat::webp;
        return true;
    }
    std::string head;
    for (size_t i = 0; i < std::min<size_t>(b.size(), 4); ++i) {
        static constexpr char kHex[] = "0123456789abcdef";
        head += std::string(i ? " " : "") + kHex[b[i] >> 4] + kHex[b[i] & 15];
    }
    problem = "not an image format Kiln decodes (PNG, JPEG, BMP, Radiance HDR, WebP): it starts with bytes " +
              (head.empty() ? std::string("(none)") : head);
    return false;
}

bool strip_icc_profiles(std::span<const uint8_t> encoded, std::vector<uint8_t>& out) {
    Cuts cuts;
    if (encoded.size() >= sizeof(kPngSignature) &&
        std::equal(std::begin(kPngSignature), std::end(kPngSignature), encoded.begin())) {
        cuts = png_profile_chunks(encoded);
    } else if (encoded.size() >= 2 && encoded[0] == 0xff && encoded[1] == 0xd8) {
        cuts = jpeg_profile_segments(encoded);
    }
    if (cuts.empty()) return false;
    out.clear();
    out.reserve(encoded.size());
    size_t kept_from = 0;
    for (const auto& [begin, end] : cuts) {
        out.insert(out.end(), encoded.begin() + static_cast<ptrdiff_t>(kept_from),
                   encoded.begin() + static_cast<ptrdiff_t>(begin));
        kept_from = end;
    }
    out.insert(out.end(), encoded.begin() + static_cast<ptrdiff_t>(kept_from), encoded.end());
    return true;
}

bool png_chunk_past_end(std::span<const uint8_t> b, std::string& problem) {
    if (b.size() < sizeof(kPngSignature) || std::memcmp(b.data(), kPngSignature, sizeof(kPngSignature)) != 0)
        return false;
    size_t pos = sizeof(kPngSignature);
    while (pos + 8 <= b.size()) {
        const uint64_t length = be32(&b[pos]);
        const std::string type(reinterpret_cast<const char*>(&b[pos + 4]), 4);
        if (pos + 12 + length > b.size()) {
            std::string printable;
            for (char c : type) printable += std::isalpha(static_cast<unsigned char>(c)) ? c : '?';
            problem = "PNG chunk '" + printable + "' at byte " + std::to_string(pos) + " declares " +
                      std::to_string(length) + " bytes, past the end of the " + std::to_string(b.size()) +
                      "-byte file (truncated or corrupt)";
            return true;
        }
        if (type == "IEND") return false;
        pos += static_cast<size_t>(12 + length);
    }
    return false;
}

} // namespace kiln::compiler
