#pragma once
/// \file
/// Writes a whole file atomically: a temporary file in the same directory, fsync, then rename over
/// the destination, so readers see either the old file or the complete new one.

#include "format/status.h"

#include <cstdint>
#include <span>
#include <string>

namespace kiln::image {

/// Writes `bytes` to `path` atomically. Errors name the file and the failing step.
Status write_file_atomic(const std::string& path, std::span<const uint8_t> bytes);

} // namespace kiln::image
