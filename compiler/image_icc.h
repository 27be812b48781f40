#pragma once
/// \file
/// Removes embedded ICC colour profiles from PNG and JPEG bytes before OpenImageIO sees them.
/// OpenImageIO 2.4 (Debian 12) reads past the end of its buffer while decoding a malformed profile
/// (`decode_icc_profile`, found by the image fuzz target: docs/fuzzing.md finding 8), and Kiln
/// has no use for profiles: glTF defines colour textures as sRGB and data textures as linear.

#include <cstdint>
#include <span>
#include <vector>

namespace kiln::compiler {

/// `encoded` without its PNG iCCP chunks or JPEG APP2 "ICC_PROFILE" segments. Every other byte is
/// kept in order, so chunk CRCs stay valid; where the chunk or segment structure stops making sense
/// the rest is copied unchanged (the decoder reports it). Returns false, leaving `out` untouched,
/// when there was nothing to remove (not PNG/JPEG, or no profile).
bool strip_icc_profiles(std::span<const uint8_t> encoded, std::vector<uint8_t>& out);

} // namespace kiln::compiler
