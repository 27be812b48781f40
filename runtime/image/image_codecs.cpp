// The implementations of the third-party codecs, compiled once: tinyexr with the system zlib (no
// miniz, no threads, no OpenMP) and stb_image_write with private linkage, so they cannot clash with
// another library's copy (tinygltf carries its own stb).
#define TINYEXR_IMPLEMENTATION
#define TINYEXR_USE_MINIZ 0
#define TINYEXR_USE_THREAD 0
#define TINYEXR_USE_OPENMP 0
#include <zlib.h>
#include <tinyexr.h>

#define STB_IMAGE_WRITE_IMPLEMENTATION
#define STB_IMAGE_WRITE_STATIC
#include <stb/stb_image_write.h>

#include "runtime/image/image_codecs.h"

namespace kiln::image::detail {

namespace {
void append_bytes(void* context, void* data, int size) {
    auto* out = static_cast<std::vector<uint8_t>*>(context);
    const auto* p = static_cast<const uint8_t*>(data);
    out->insert(out->end(), p, p + size);
}
} // namespace

bool encode_png(uint32_t width, uint32_t height, uint32_t channels, const uint8_t* pixels,
                std::vector<uint8_t>& out) {
    out.clear();
    const int ok = stbi_write_png_to_func(append_bytes, &out, static_cast<int>(width),
                                          static_cast<int>(height), static_cast<int>(channels),
                                          pixels, static_cast<int>(width * channels));
    return ok != 0;
}

} // namespace kiln::image::detail
