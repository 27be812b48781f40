#pragma once
/// \file
/// xxHash64 (seed 0), the checksum of headers, section tables and sections.

#include <cstddef>
#include <cstdint>

namespace kiln::format {

uint64_t xxhash64(const void* data, size_t size, uint64_t seed = 0);

} // namespace kiln::format
