#pragma once
/// \file
/// Internal: thin wrappers over the codec implementations compiled in image_codecs.cpp. tinyexr's
/// own API (<tinyexr.h>) is used directly; its implementation lives in that file too.

#include <cstdint>
#include <vector>

namespace kiln::image::detail {

/// PNG-encodes 8-bit pixels (rows top to bottom) into `out`; false on failure.
bool encode_png(uint32_t width, uint32_t height, uint32_t channels, const uint8_t* pixels,
                std::vector<uint8_t>& out);

} // namespace kiln::image::detail
