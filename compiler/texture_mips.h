#pragma once
/// \file
/// Mip chains for compile-time textures: every level reduced from the (float) level above by an
/// exact area-weighted box filter, so odd and non-power-of-two sizes keep the mean colour (OIIO's
/// ImageBufAlgo::resize point-samples its box filter, which biases a 5 -> 2 reduction); sRGB colour
/// is filtered in linear light, alpha and data textures as stored.

#include "compiler/scene_ir.h"
#include "format/status.h"

#include <cstdint>
#include <span>

namespace kiln::compiler {

/// Number of levels of the full chain of a `width x height` image down to 1x1, capped at
/// format::kMaxMipLevels.
uint32_t full_mip_count(uint32_t width, uint32_t height);

/// Fills `out.info` (size, format, mip_count, offsets relative to `out.pixels`) and `out.pixels`
/// with the full mip chain of `rgba8` (width * height * 4 bytes, row-major from the top-left).
/// Level 0 is `rgba8` unchanged. Leaves names, wrap modes and the hash alone.
Status build_mip_chain(std::span<const uint8_t> rgba8, uint32_t width, uint32_t height,
                       format::TextureFormat texture_format, TextureIR& out);

/// The sRGB transfer functions (IEC 61966-2-1), per channel in [0, 1].
float srgb_to_linear(float v);
float linear_to_srgb(float v);

} // namespace kiln::compiler
