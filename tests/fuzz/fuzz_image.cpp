/// \file
/// Fuzz target: Kiln's image decoding wrapper (decode_image over OpenImageIO, from memory) and the
/// texture path after it (add_texture: mip chain, dedupe). The first byte picks the name hint
/// decode_image is given (it only appears in messages: the decoder is chosen from the bytes), the
/// rest is the encoded image.

#include "compiler/texture_import.h"
#include "tests/fuzz/fuzz_support.h"

#include <OpenImageIO/imageio.h>

/// One OIIO worker thread.
extern "C" int LLVMFuzzerInitialize(int*, char***) {
    OIIO::attribute("threads", 1);
    return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    using namespace kiln;
    if (size < 2) return 0;
    static const char* const kHints[] = {"image.png", "image.jpg", "image.hdr", "image.bmp"};
    const char* hint = kHints[data[0] % 4];
    compiler::DecodedImage image;
    // 2048 x 2048 at most: decoding, two mip chains and ASan's shadow of a 2^28-texel image would
    // not fit libFuzzer's 2 GB; the size checks themselves are the same code at any limit.
    constexpr size_t kFuzzMaxTexels = size_t{1} << 22;
    if (!compiler::decode_image({data + 1, size - 1}, hint, "fuzz", image, kFuzzMaxTexels).ok()) return 0;
    if (image.rgba.size() != size_t{image.width} * image.height * 4) fuzz::finding("decoded size mismatch");
    compiler::SceneIR scene;
    compiler::TextureRequest request;
    request.name = "fuzz";
    uint32_t index = 0;
    if (!compiler::add_texture(image, request, scene, index).ok()) return 0;
    uint32_t again = 1;
    if (!compiler::add_texture(image, request, scene, again).ok() || again != index) {
        fuzz::finding("the same image was not deduplicated");
    }
    return 0;
}
