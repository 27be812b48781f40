#include "compiler/image_decode.h"

namespace kiln::compiler {

namespace {

const char* const kNoImages = "this kiln-compile-lite was built without OpenImageIO; compile scenes with textures or "
                              "environment maps with the full kiln-compile";

} // namespace

uint64_t image_decoder_id() { return 0; }

Status decode_image(std::span<const uint8_t>, const std::string& name_hint, const std::string& where, DecodedImage&,
                    size_t) {
    return Status::error(where + ": cannot decode image '" + name_hint + "': " + kNoImages);
}

Status decode_float_image(const std::string& path, const std::string& what, uint32_t&, uint32_t&, int&,
                          std::vector<float>&) {
    return Status::error(path + ": cannot read " + what + ": " + kNoImages);
}

} // namespace kiln::compiler
