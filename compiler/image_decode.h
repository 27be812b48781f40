#pragma once
/// \file
/// The compiler's image decoders, the only code that touches OpenImageIO (image_decode_oiio.cpp),
/// in three builds: kiln-compile loads them from its plugin libkiln_image_oiio.so on first use
/// (image_decode_plugin.cpp, image_plugin_abi.h), the kiln_compiler library used by tests and
/// tools links them directly, and kiln-compile-lite (image_decode_none.cpp) refuses textures and
/// environment maps with a message.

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

/// The decoder's identity, part of the compile cache's keys for decoded images (a system library
/// upgrade changes the decoder without changing kiln-compile's executable). Linked: the version of
/// the OpenImageIO library loaded (OIIO::openimageio_version(), e.g. 20407). Plugin: a hash of the
/// plugin file and of the OpenImageIO library file it was built against, read without loading
/// either (a warm compile must not pay for OpenImageIO); 0 when the plugin is missing. Lite: 0.
uint64_t image_decoder_id();

/// Reads the image file at `path` as floats (any format OpenImageIO reads; HDR and EXR keep their
/// range): `channels` values per texel, row-major from the top-left. `what` names the use in
/// messages ("environment map"); at most 4 channels are read (`channels` <= 4). Sizes outside
/// [1, 65536] per side or above kMaxFloatImageTexels are refused.
Status decode_float_image(const std::string& path, const std::string& what, uint32_t& width, uint32_t& height,
                          int& channels, std::vector<float>& texels);

} // namespace kiln::compiler
