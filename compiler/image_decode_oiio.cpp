#include "compiler/image_decode.h"
#include "compiler/image_bytes.h"

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <exception>
#include <filesystem>
#include <new>

namespace kiln::compiler {

uint64_t image_decoder_id() { return static_cast<uint64_t>(OIIO::openimageio_version()); }

namespace {

/// Whether `spec` is a 2D image Kiln decodes: [1, 65536] per side, at most `max_texels` texels,
/// and at most kMaxTexelsPerEncodedByte texels per byte of the `encoded_bytes` it came from
/// (0: unknown, not checked), so that a few bytes of hostile header cannot make the compiler
/// allocate gigabytes (it allocates the whole image before OpenImageIO reads the data, and some
/// decoders make up the missing rows of a truncated file: fuzz finding 11).
Status check_size(const OIIO::ImageSpec& spec, size_t max_texels, size_t encoded_bytes, const std::string& what) {
    const bool sides = spec.width > 0 && spec.height > 0 && spec.width <= 65536 && spec.height <= 65536;
    const std::string size = std::to_string(spec.width) + "x" + std::to_string(spec.height);
    if (!sides || spec.depth != 1 || spec.nchannels <= 0)
        return Status::error(what + " size " + size + " unsupported (expected 2D, [1, 65536] per side)");
    const size_t texels = static_cast<size_t>(spec.width) * static_cast<size_t>(spec.height);
    if (texels > max_texels)
        return Status::error(what + " size " + size + " has more than " + std::to_string(max_texels) +
                             " texels, Kiln's limit");
    if (encoded_bytes != 0 && texels / kMaxTexelsPerEncodedByte > encoded_bytes)
        return Status::error(what + " declares " + size + " texels in a file of " + std::to_string(encoded_bytes) +
                             " bytes, more than any encoding Kiln reads can hold (a corrupt or truncated file)");
    return Status::success();
}

/// Runs `decode`, turning an exception from OpenImageIO into an error naming `where`: OIIO 2.4's
/// readers throw on some malformed files (std::length_error from the BMP RLE reader: fuzz finding
/// 9), and an allocation that fails for a declared size is an error of that image too.
template <class Decode> Status guarded(const std::string& where, const Decode& decode) {
    try {
        return decode();
    } catch (const std::bad_alloc&) {
        return Status::error(where + ": out of memory while decoding the image (its declared size is too large?)");
    } catch (const std::exception& e) {
        return Status::error(where + ": OpenImageIO failed on the image: " + e.what());
    }
}

Status decode_image_unguarded(std::span<const uint8_t> encoded, const std::string& name_hint,
                              const std::string& where, DecodedImage& out, size_t max_texels) {
    if (encoded.empty()) return Status::error(where + ": image data is empty");
    std::string problem;
    ImageFormat format{};
    if (!check_encoded_image(encoded, format, problem)) return Status::error(where + ": " + problem);
    std::vector<uint8_t> without_profile; // OIIO 2.4 overreads malformed ICC profiles (image_bytes.h)
    if (strip_icc_profiles(encoded, without_profile)) encoded = without_profile;
    OIIO::Filesystem::IOMemReader reader(encoded.data(), encoded.size());
    // glTF colours are straight (unassociated) alpha: read the stored values, never premultiplied.
    OIIO::ImageSpec config;
    config.attribute("oiio:UnassociatedAlpha", 1);
    // With a config, OIIO 2.4 only sees the memory reader through this attribute.
    void* proxy = &reader;
    config.attribute("oiio:ioproxy", OIIO::TypeDesc::PTR, &proxy);
    // The reader check_encoded_image chose, created without opening: ImageInput::open would hand
    // bytes that reader refuses to every other reader OpenImageIO has (image_bytes.h).
    const char* file_name = reader_file_name(format);
    auto in = OIIO::ImageInput::create(file_name, false, &config, &reader);
    OIIO::ImageSpec opened;
    if (!in || !in->open(file_name, opened, config)) {
        const std::string msg = in ? in->geterror() : OIIO::geterror();
        return Status::error(where + ": cannot decode image '" + name_hint + "'" + (msg.empty() ? "" : ": " + msg));
    }
    const OIIO::ImageSpec& spec = in->spec();
    KILN_TRY(check_size(spec, std::min(max_texels, kMaxTextureTexels), encoded.size(), where + ": image"));
    const int channels = std::min(spec.nchannels, 4); // RGBA at most: further channels are not read
    const size_t texels = static_cast<size_t>(spec.width) * static_cast<size_t>(spec.height);
    // Straight into the RGBA buffer, `channels` bytes at a 4-byte stride (one buffer, not two),
    // then widened in place.
    std::vector<uint8_t> rgba(texels * 4u);
    if (!in->read_image(0, 0, 0, channels, OIIO::TypeDesc::UINT8, rgba.data(), 4)) {
        const std::string msg = in->geterror();
        return Status::error(where + ": cannot decode image '" + name_hint + "': " + msg);
    }
    in->close();
    if (channels < 4) {
        for (size_t i = 0; i < texels; ++i) {
            uint8_t* d = rgba.data() + i * 4u;
            d[3] = channels == 2 ? d[1] : 255;
            if (channels <= 2) d[1] = d[2] = d[0];
        }
    }
    out.width = static_cast<uint32_t>(spec.width);
    out.height = static_cast<uint32_t>(spec.height);
    out.rgba = std::move(rgba);
    return Status::success();
}

Status decode_float_image_unguarded(const std::string& path, const std::string& what, uint32_t& width,
                                    uint32_t& height, int& channels, std::vector<float>& texels) {
    auto in = OIIO::ImageInput::open(path);
    if (!in) {
        const std::string msg = OIIO::geterror();
        return Status::error(path + ": cannot read " + what + (msg.empty() ? "" : ": " + msg));
    }
    const OIIO::ImageSpec& spec = in->spec();
    std::error_code ec;
    const uintmax_t file_bytes = std::filesystem::file_size(path, ec);
    KILN_TRY(check_size(spec, kMaxFloatImageTexels, ec ? 0 : static_cast<size_t>(file_bytes), path + ": " + what));
    channels = std::min(spec.nchannels, 4);
    texels.assign(size_t(spec.width) * size_t(spec.height) * size_t(channels), 0.0f);
    if (!in->read_image(0, 0, 0, channels, OIIO::TypeDesc::FLOAT, texels.data())) {
        return Status::error(path + ": cannot decode " + what + ": " + in->geterror());
    }
    in->close();
    width = uint32_t(spec.width);
    height = uint32_t(spec.height);
    return Status::success();
}

} // namespace

Status decode_image(std::span<const uint8_t> encoded, const std::string& name_hint, const std::string& where,
                    DecodedImage& out, size_t max_texels) {
    return guarded(where, [&] { return decode_image_unguarded(encoded, name_hint, where, out, max_texels); });
}

Status decode_float_image(const std::string& path, const std::string& what, uint32_t& width, uint32_t& height,
                          int& channels, std::vector<float>& texels) {
    return guarded(path + ": " + what, [&] {
        return decode_float_image_unguarded(path, what, width, height, channels, texels);
    });
}

} // namespace kiln::compiler
