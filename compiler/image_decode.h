#pragma once
/// \file
/// The compiler's two image decoders, the only code that touches OpenImageIO
/// (image_decode_oiio.cpp). kiln-compile-lite (a bundle build for machines without OpenImageIO's
/// ~340 MiB runtime closure) links image_decode_none.cpp instead: geometry-only scenes compile the
/// same, textures and environment maps are refused with a message.

#include "compiler/texture_import.h"
#include "format/status.h"

#include <cstdint>
#include <string>
#include <vector>

namespace kiln::compiler {

/// Whether this build decodes images (false in kiln-compile-lite).
bool image_decoding_available();

/// Reads the image file at `path` as floats (any format OpenImageIO reads; HDR and EXR keep their
/// range): `channels` values per texel, row-major from the top-left. `what` names the use in
/// messages ("environment map"). Sizes outside [1, 65536] per side are refused.
Status decode_float_image(const std::string& path, const std::string& what, uint32_t& width, uint32_t& height,
                          int& channels, std::vector<float>& texels);

} // namespace kiln::compiler
