#pragma once
/// \file
/// The per-pixel pieces of adaptive sampling (kiln-render --target-noise, docs/kiln-render.md) that
/// the CPU tile loop, the CUDA kernels and the host-side stopping rule share: which pixels still
/// take samples, how many a pixel holds, the two half-buffer means its error comes from, and the
/// exact sum of its cost units (film.h: its cost per sample).
///
/// A pixel's state is one 32-bit word, `stopped_at`: 0 while it still takes samples, else the
/// number of samples [0, stopped_at) its sums hold. Samples keep their global index, so a pixel
/// that is still sampling holds exactly what a uniform render of the same seed holds.

#include "format/platform.h"

#include <cstddef>
#include <cstdint>

namespace kiln {

/// True while pixel `p` takes samples (no adaptive state: every pixel does).
KILN_HD KILN_INLINE bool pixel_sampling(const uint32_t* stopped_at, size_t p) {
    return stopped_at == nullptr || stopped_at[p] == 0u;
}

/// Samples in pixel `p`'s sums when the render has done `samples_done` of every sampling pixel.
KILN_HD KILN_INLINE uint32_t pixel_sample_count(const uint32_t* stopped_at, size_t p,
                                                uint32_t samples_done) {
    return pixel_sampling(stopped_at, p) ? samples_done : stopped_at[p];
}

/// a + b, held at UINT32_MAX instead of wrapping (a pixel's cost sum past 2^32 units: its cost
/// then reads too low, never as a tiny number).
KILN_HD KILN_INLINE uint32_t saturating_add(uint32_t a, uint32_t b) {
    const uint32_t s = a + b;
    return s < a ? UINT32_MAX : s;
}

/// a * b rounded once, never fused into a following add (nvcc contracts a * b + c into one
/// rounding by default; the host does not): what the stopping rule computes on the device must
/// round as on the host (runtime/core/adaptive_rule.h).
KILN_HD KILN_INLINE float mul_rounded(float a, float b) {
#ifdef __CUDA_ARCH__
    return __fmul_rn(a, b);
#else
    return a * b;
#endif
}

/// The two independent half estimates of one pixel, as the mean over the colour channels: `even`
/// from the samples of even index, `odd` from the odd ones (the film keeps the odd samples' sum
/// beside the total, so even = total - odd).
struct HalfMeans {
    float even = 0.0f;
    float odd = 0.0f;
};

/// Half means of a pixel holding `count` >= 2 samples, from its RGB `sum` and `odd_sum`.
KILN_HD KILN_INLINE HalfMeans half_means(const float* sum, const float* odd_sum, uint32_t count) {
    const uint32_t odd_count = count / 2u; // odd indices in [0, count)
    const uint32_t even_count = count - odd_count;
    const float odd = mul_rounded(odd_sum[0] + odd_sum[1] + odd_sum[2], 1.0f / 3.0f);
    const float total = mul_rounded(sum[0] + sum[1] + sum[2], 1.0f / 3.0f);
    HalfMeans h;
    h.odd = odd_count != 0u ? odd / static_cast<float>(odd_count) : 0.0f;
    h.even = (total - odd) / static_cast<float>(even_count);
    return h;
}

} // namespace kiln
