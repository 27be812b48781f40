#pragma once
/// \file
/// Counter-based random numbers: every value is a pure function of (seed, pixel, sample index,
/// dimension), so images do not depend on thread counts, tile sizes, scheduling or the backend.
/// There is no sequential generator state anywhere; a path only carries its next dimension index.
///
/// The hash is `pcg4d` from Jarzynski and Olano, "Hash Functions for GPU Rendering" (JCGT 2020),
/// followed by a 32-bit avalanche finaliser (the `lowbias32` constants published by C. Wellons,
/// "Prospecting for Hash Functions", 2018) on the first output.

#include "format/platform.h"

#include <cstdint>

namespace kiln {

/// Hashes four 32-bit words into one well-mixed 32-bit word.
KILN_HD KILN_INLINE uint32_t hash4(uint32_t a, uint32_t b, uint32_t c, uint32_t d) {
    uint32_t x = a * 1664525u + 1013904223u;
    uint32_t y = b * 1664525u + 1013904223u;
    uint32_t z = c * 1664525u + 1013904223u;
    uint32_t w = d * 1664525u + 1013904223u;
    x += y * w;
    y += z * x;
    z += x * y;
    w += y * z;
    x ^= x >> 16u;
    y ^= y >> 16u;
    z ^= z >> 16u;
    w ^= w >> 16u;
    x += y * w;
    y += z * x;
    z += x * y;
    w += y * z;
    uint32_t h = x ^ (z >> 7u) ^ (w << 3u);
    h ^= h >> 16u;
    h *= 0x7feb352du;
    h ^= h >> 15u;
    h *= 0x846ca68bu;
    h ^= h >> 16u;
    return h;
}

/// Maps 32 random bits to a float in [0, 1) using the top 24 bits (exactly representable).
KILN_HD KILN_INLINE float bits_to_unit_float(uint32_t bits) {
    return static_cast<float>(bits >> 8u) * 0x1p-24f;
}

/// The coordinates that identify one random number. `pixel` is `y * width + x`.
struct RngKey {
    uint32_t seed = 0;
    uint32_t pixel = 0;
    uint32_t sample_index = 0;
};

/// The uniform random number in [0, 1) for one (key, dimension).
KILN_HD KILN_INLINE float rng_uniform(const RngKey& key, uint32_t dimension) {
    return bits_to_unit_float(hash4(key.pixel, key.sample_index, dimension, key.seed));
}

/// Two consecutive dimensions as a 2D sample.
struct Sample2 {
    float x = 0.0f, y = 0.0f;
};

KILN_HD KILN_INLINE Sample2 rng_uniform2(const RngKey& key, uint32_t dimension) {
    return {rng_uniform(key, dimension), rng_uniform(key, dimension + 1u)};
}

} // namespace kiln
