#include "format/checksum.h"

#define XXH_INLINE_ALL
#include <xxhash.h>

namespace kiln::format {

uint64_t xxhash64(const void* data, size_t size, uint64_t seed) { return XXH64(data, size, seed); }

} // namespace kiln::format
