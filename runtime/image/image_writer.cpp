#include "runtime/image/image_writer.h"

#include "format/writer.h"
#include "runtime/image/image_codecs.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <tinyexr.h>

namespace kiln::image {

float srgb_oetf(float linear) {
    const float v = std::clamp(linear, 0.0f, 1.0f);
    return v <= 0.0031308f ? 12.92f * v : 1.055f * std::pow(v, 1.0f / 2.4f) - 0.055f;
}

uint8_t encode_level(float value, PngEncoding encoding) {
    if (!(value > 0.0f)) return 0; // also NaN
    if (encoding == PngEncoding::Linear) {
        // The base code: (int)(v * 255) clamped to [0, 255], a truncation.
        const float scaled = std::min(value, 1.0f) * 255.0f;
        return static_cast<uint8_t>(std::min(255.0f, std::floor(scaled)));
    }
    return static_cast<uint8_t>(std::lround(srgb_oetf(value) * 255.0f));
}

Status write_png8(const std::string& path, uint32_t width, uint32_t height, uint32_t channels,
                  std::span<const uint8_t> pixels) {
    if (width == 0 || height == 0 || channels == 0 || channels > 4) {
        return Status::error(path + ": cannot write a " + std::to_string(width) + "x" +
                             std::to_string(height) + "x" + std::to_string(channels) + " PNG");
    }
    if (pixels.size() != size_t{width} * height * channels) {
        return Status::error(path + ": pixel buffer does not match the image size");
    }
    std::vector<uint8_t> bytes;
    if (!detail::encode_png(width, height, channels, pixels.data(), bytes)) {
        return Status::error(path + ": PNG encoding failed");
    }
    return format::write_file_atomically(path, bytes);
}

Status write_png_rgb(const std::string& path, uint32_t width, uint32_t height,
                     std::span<const float> rgb, PngEncoding encoding) {
    if (rgb.size() != size_t{width} * height * 3) {
        return Status::error(path + ": pixel buffer does not match the image size");
    }
    std::vector<uint8_t> levels(rgb.size());
    for (size_t i = 0; i < rgb.size(); ++i) levels[i] = encode_level(rgb[i], encoding);
    return write_png8(path, width, height, 3, levels);
}

namespace {

struct ExrChannel {
    std::string name;
    std::vector<float> plane;
    bool force_float = false;
};

/// Points `out` at `a`'s value: its text for a string (an OpenEXR string attribute is its bytes
/// without a NUL), else the 4 little-endian bytes in `number`. tinyexr only reads the value.
void fill_attribute(const Attribute& a, std::array<unsigned char, 4>& number, EXRAttribute& out) {
    std::memset(&out, 0, sizeof(EXRAttribute));
    std::memcpy(out.name, a.name.c_str(), a.name.size() + 1);
    if (a.type == AttributeType::String) {
        std::memcpy(out.type, "string", 7);
        out.value = reinterpret_cast<unsigned char*>(const_cast<char*>(a.text.data()));
        out.size = static_cast<int>(a.text.size());
        return;
    }
    uint32_t bits = 0;
    if (a.type == AttributeType::Int) {
        std::memcpy(out.type, "int", 4);
        std::memcpy(&bits, &a.int_value, 4);
    } else {
        std::memcpy(out.type, "float", 6);
        std::memcpy(&bits, &a.float_value, 4);
    }
    for (int b = 0; b < 4; ++b) number[b] = static_cast<unsigned char>(bits >> (8 * b));
    out.value = number.data();
    out.size = 4;
}

} // namespace

Status write_exr(const std::string& path, uint32_t width, uint32_t height,
                 std::span<const ImageLayer> layers, std::span<const Attribute> attributes,
                 ExrPixelType type) {
    if (width == 0 || height == 0) return Status::error(path + ": cannot write an empty EXR");
    if (attributes.size() > TINYEXR_MAX_CUSTOM_ATTRIBUTES) {
        return Status::error(path + ": too many EXR attributes");
    }
    const size_t pixels = size_t{width} * height;
    std::vector<ExrChannel> channels;
    for (const ImageLayer& layer : layers) {
        const size_t n = layer.channels.size();
        if (layer.pixels == nullptr || n == 0) {
            return Status::error(path + ": EXR layer '" + layer.name + "' has no data");
        }
        for (size_t c = 0; c < n; ++c) {
            ExrChannel ch;
            ch.name = layer.name.empty() ? layer.channels[c] : layer.name + "." + layer.channels[c];
            if (ch.name.size() > 255) return Status::error(path + ": channel name too long");
            ch.plane.resize(pixels);
            for (size_t p = 0; p < pixels; ++p) ch.plane[p] = layer.pixels[p * n + c];
            ch.force_float = layer.force_float;
            channels.push_back(std::move(ch));
        }
    }
    if (channels.empty()) return Status::error(path + ": EXR without channels");
    std::sort(channels.begin(), channels.end(),
              [](const ExrChannel& a, const ExrChannel& b) { return a.name < b.name; });
    for (size_t i = 1; i < channels.size(); ++i) {
        if (channels[i].name == channels[i - 1].name) {
            return Status::error(path + ": duplicate EXR channel " + channels[i].name);
        }
    }

    const size_t count = channels.size();
    std::vector<EXRChannelInfo> infos(count);
    std::vector<int> input_types(count, TINYEXR_PIXELTYPE_FLOAT);
    std::vector<int> stored_types(count);
    std::vector<unsigned char*> planes(count);
    for (size_t i = 0; i < count; ++i) {
        std::memset(&infos[i], 0, sizeof(EXRChannelInfo));
        std::memcpy(infos[i].name, channels[i].name.c_str(), channels[i].name.size() + 1);
        infos[i].x_sampling = 1;
        infos[i].y_sampling = 1;
        stored_types[i] = (type == ExrPixelType::Half && !channels[i].force_float)
                              ? TINYEXR_PIXELTYPE_HALF
                              : TINYEXR_PIXELTYPE_FLOAT;
        planes[i] = reinterpret_cast<unsigned char*>(channels[i].plane.data());
    }
    std::vector<EXRAttribute> attrs(attributes.size());
    std::vector<std::array<unsigned char, 4>> numbers(attributes.size()); // int and float values
    for (size_t i = 0; i < attributes.size(); ++i) {
        if (attributes[i].name.size() > 255) return Status::error(path + ": attribute name too long");
        fill_attribute(attributes[i], numbers[i], attrs[i]);
    }

    EXRHeader header;
    InitEXRHeader(&header);
    header.num_channels = static_cast<int>(count);
    header.channels = infos.data();
    header.pixel_types = input_types.data();
    header.requested_pixel_types = stored_types.data();
    header.compression_type = TINYEXR_COMPRESSIONTYPE_ZIP;
    header.num_custom_attributes = static_cast<int>(attrs.size());
    header.custom_attributes = attrs.empty() ? nullptr : attrs.data();

    EXRImage image;
    InitEXRImage(&image);
    image.num_channels = static_cast<int>(count);
    image.images = planes.data();
    image.width = static_cast<int>(width);
    image.height = static_cast<int>(height);

    unsigned char* memory = nullptr;
    const char* err = nullptr;
    const size_t size = SaveEXRImageToMemory(&image, &header, &memory, &err);
    if (size == 0 || memory == nullptr) {
        Status s = Status::error(path + ": EXR encoding failed: " + (err ? err : "unknown error"));
        if (err) FreeEXRErrorMessage(err);
        std::free(memory);
        return s;
    }
    Status s = format::write_file_atomically(path, std::span<const uint8_t>(memory, size));
    std::free(memory);
    return s;
}

} // namespace kiln::image
