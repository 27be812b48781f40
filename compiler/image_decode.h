#pragma once
/// \file
/// The compiler's two image decoders, the only code that touches OpenImageIO
/// (image_decode_oiio.cpp). kiln-compile-lite (a bundle build for machines without OpenImageIO's
/// ~340 MiB runtime closure) links image_decode_none.cpp instead: geometry-only scenes compile the
/// same, textures and environment maps are refused with a message.

#include "compiler/texture_import.h"
#include "format/status.h"

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace kiln::compiler {

/// Largest float image decode_float_image accepts (16384 x 8192 texels, an environment map of
/// 1.5 GiB as RGB floats).
inline constexpr size_t kMaxFloatImageTexels = size_t{1} << 27;

/// The most texels an image may declare per byte of its file. Lossless codecs top out far below
/// it (deflate about 1032:1 on the raw bytes, so a 1-bit PNG ~8000 texels per byte; RLE and LZW
/// formats less; JPEG a few hundred); a header past it is corrupt or hostile.
inline constexpr size_t kMaxTexelsPerEncodedByte = 16384;

/// Whether this build decodes images (false in kiln-compile-lite).
bool image_decoding_available();

/// The decoder's identity: the version of the OpenImageIO library actually loaded
/// (OIIO::openimageio_version(), e.g. 20409), 0 in kiln-compile-lite. Part of the compile cache's
/// keys for decoded images: a system library upgrade changes the decoder without changing
/// kiln-compile's executable.
uint32_t image_decoder_version();

/// Reads the image file at `path` as floats (any format OpenImageIO reads; HDR and EXR keep their
/// range): `channels` values per texel, row-major from the top-left. `what` names the use in
/// messages ("environment map"); at most 4 channels are read (`channels` <= 4). Sizes outside
/// [1, 65536] per side or above kMaxFloatImageTexels are refused.
Status decode_float_image(const std::string& path, const std::string& what, uint32_t& width, uint32_t& height,
                          int& channels, std::vector<float>& texels);

} // namespace kiln::compiler
