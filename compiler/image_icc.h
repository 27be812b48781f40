#pragma once
/// \file
/// What Kiln does to PNG and JPEG bytes before OpenImageIO sees them. It removes embedded ICC
/// colour profiles: OpenImageIO 2.4 (Debian 12) reads past the end of its buffer while decoding a
/// malformed profile (`decode_icc_profile`, found by the image fuzz target: docs/fuzzing.md
/// finding 8), and Kiln has no use for profiles: glTF defines colour textures as sRGB and data
/// textures as linear. And it refuses PNG chunks that claim more bytes than the file has (finding
/// 12).

#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace kiln::compiler {

/// `encoded` without its PNG iCCP chunks or JPEG APP2 "ICC_PROFILE" segments. Every other byte is
/// kept in order, so chunk CRCs stay valid; where the chunk or segment structure stops making sense
/// the rest is copied unchanged (the decoder reports it). Returns false, leaving `out` untouched,
/// when there was nothing to remove (not PNG/JPEG, or no profile).
bool strip_icc_profiles(std::span<const uint8_t> encoded, std::vector<uint8_t>& out);

/// True when `encoded` is a PNG with a chunk, before IEND, whose declared length runs past the
/// end of the bytes; `problem` then names the chunk and where it is. libpng allocates and zeroes a
/// text chunk's declared length before reading it, so such a chunk in a 310-byte file cost 1.3 GB
/// and seconds inside OpenImageIO before the read error.
bool png_chunk_past_end(std::span<const uint8_t> encoded, std::string& problem);

} // namespace kiln::compiler
