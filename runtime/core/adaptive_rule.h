#pragma once
/// \file
/// The arithmetic of adaptive sampling's stopping rule (runtime/app/adaptive.h says what the rule
/// is and why), per pixel and per block, shared by the host's rule (runtime/app/adaptive.cpp) and
/// the CUDA backend's decision kernels (runtime/cuda/adaptive_decisions.cu), so that both make the
/// same decisions from the same sums, bit for bit.
///
/// What makes the two agree:
/// - Only IEEE basic operations (+ - * / and sqrt, correctly rounded on both; nvcc's defaults
///   keep float division and square roots exact and denormals unflushed). Where a product could
///   be fused into a following add (nvcc contracts a * b + c by default), it is rounded on its own
///   (mul_rounded), or exact (a power of two); the host's rule is built with -ffp-contract=off.
/// - No library transcendental: cube_root is Newton's iteration on those operations (std::cbrt
///   and CUDA's cbrt are both within an ulp but not the same function).
/// - Sums in a fixed order: a block of kDecisionBlock pixels is summed as kDecisionLanes lanes
///   (lane l takes pixels l, l + kDecisionLanes, ... in order), then the lanes pairwise in a tree
///   (decision_tree_sum), then the blocks in order. The CUDA kernel runs a lane per thread and the
///   tree in shared memory; the host runs the same order in a loop.

#include "format/platform.h"
#include "runtime/core/adaptive.h"
#include "runtime/core/math.h"

#include <math.h> // sqrt, isfinite: the unqualified names nvcc also provides

#include <cstddef>
#include <cstdint>

namespace kiln {

/// Pixel means below this (linear radiance, about 3/255 after the sRGB curve) count as this bright
/// in the pixel goal's relative error: a black pixel converges on absolute noise under E * this.
inline constexpr float kDarkFloor = 1e-3f;

/// The mean goals' floor: their error is issue 18's image metric, mean over the pixels of
/// |I - R| / (R + 0.01), so pixels darker than 0.01 (about 25/255 after the sRGB curve) count by
/// their absolute noise against 0.01 (runtime/app/adaptive.h says what kDarkFloor cost there).
inline constexpr float kMeanGoalFloor = 1e-2f;

/// Pixels per block of the rule's loops and sums, and the lanes a block's sums are split into.
inline constexpr uint32_t kDecisionBlock = 4096;
inline constexpr uint32_t kDecisionLanes = 256;

/// Which stopping rule a decision runs (runtime/app/adaptive.h AdaptiveGoal).
enum class StopRuleKind : uint8_t {
    PixelError, ///< every pixel to its own relative error: stop once error <= target
    MeanError,  ///< the image's mean error: stop once (r / c)^(1/3) M' <= target sqrt(n)
};

struct StopRule {
    StopRuleKind kind = StopRuleKind::PixelError;
    float target = 0.0f; ///< E (--target-noise)
    bool cost = false;   ///< MeanError: weigh by each pixel's cost per sample (else c = 1)
};

/// One pixel's half-buffer statistic: (A - B)^2, times the pixel's count when `scaled`, and
/// A + B (twice its mean). Fewer than 2 samples: +infinity and 0 (never converged).
struct HalfStatistic {
    float diff2 = 0.0f;
    float total = 0.0f;
};

KILN_HD KILN_INLINE HalfStatistic half_statistic(const float* sum, const float* odd_sum, const uint32_t* stopped_at,
                                                 size_t p, uint32_t samples_done, bool scaled) {
    const uint32_t count = pixel_sample_count(stopped_at, p, samples_done);
    HalfStatistic s;
    if (count < 2) {
        s.diff2 = kInfinity;
        return s;
    }
    const HalfMeans h = half_means(sum + 3 * p, odd_sum + 3 * p, count);
    const float d = h.even - h.odd;
    s.diff2 = mul_rounded(d, d);
    // Scaled by each pixel's own count, the squared half differences of pixels stopped at other
    // counts estimate the same 4 sigma^2 and pool fairly (inf * n stays inf).
    if (scaled) s.diff2 = mul_rounded(s.diff2, static_cast<float>(count));
    s.total = h.even + h.odd;
    return s;
}

/// Pixel (x, y)'s pooled ratio: the root mean square of diff2 over its 3x3 window (clipped at the
/// image's edges) against the window's mean of total floored at twice `floor`. `stat(q)` gives
/// pixel q's HalfStatistic.
template <class Stat>
KILN_HD KILN_INLINE float pooled_ratio_at(uint32_t width, uint32_t height, uint32_t x, uint32_t y, float floor,
                                          Stat&& stat) {
    double d2 = 0.0, s = 0.0;
    uint32_t n = 0;
    const uint32_t y0 = y > 0 ? y - 1 : 0, x0 = x > 0 ? x - 1 : 0;
    const uint32_t y1 = y + 1 < height ? y + 1 : height - 1, x1 = x + 1 < width ? x + 1 : width - 1;
    for (uint32_t v = y0; v <= y1; ++v) {
        for (uint32_t u = x0; u <= x1; ++u) {
            const HalfStatistic h = stat(size_t{v} * width + u);
            d2 += static_cast<double>(h.diff2);
            s += static_cast<double>(h.total);
            ++n;
        }
    }
    const double rms = sqrt(d2 / n);
    const double low = 2.0 * static_cast<double>(floor);
    const double mean = s / n < low ? low : s / n; // std::max(s / n, low), NaN kept
    return static_cast<float>(rms / mean);
}

/// Pixel p's cost per sample: its cost units over its own count, at least 1 (a pixel without
/// samples, or a path without rays, still costs its camera sample).
KILN_HD KILN_INLINE float pixel_cost_per_sample(const uint32_t* cost_sum, const uint32_t* stopped_at, size_t p,
                                                uint32_t samples_done) {
    const uint32_t count = pixel_sample_count(stopped_at, p, samples_done);
    const double per_sample = count != 0 ? static_cast<double>(cost_sum[p]) / count : 0.0;
    return static_cast<float>(per_sample > 1.0 ? per_sample : 1.0);
}

/// The cube root of x >= 0 (0 for 0, x for +infinity) from +, -, * and / alone: a bit-level first
/// guess within a few percent, then Newton's y - (y - x / y^2) / 3 until it stops moving (5 steps
/// square the error down to the last bits). Within 3 ulp of std::cbrt on the tests' 200 000
/// values from 2^-1000 to 2^1000, and the same bits on every IEEE machine.
KILN_HD KILN_INLINE double cube_root(double x) {
    if (!(x > 0.0) || x == static_cast<double>(kInfinity)) return x; // 0 (and NaN, -0) or +infinity
    double scale = 1.0;
    if (x < 0x1p-900) { // far below any spread: out of the bit guess's denormal range, exactly
        x *= 0x1p900;
        scale = 0x1p-300;
    }
    uint64_t bits = 0;
    __builtin_memcpy(&bits, &x, sizeof(bits));
    bits = bits / 3u + 0x2A9F7893782DA1CEull; // the exponent divided by 3, roughly the mantissa too
    double y = 0.0;
    __builtin_memcpy(&y, &bits, sizeof(y));
    for (int i = 0; i < 5; ++i) y = y - (y - x / (y * y)) / 3.0;
    return y * scale;
}

/// The mean goals' per-pixel term of M' = mean(r^(2/3) c^(1/3)), (r^2 c)^(1/3); `counted` false
/// for a non-finite spread (not yet estimated), which M' leaves out.
KILN_HD KILN_INLINE double spread_power_term(float spread, float cost, bool& counted) {
    counted = isfinite(spread);
    if (!counted) return 0.0;
    const double r = static_cast<double>(spread);
    return cube_root(r * r * static_cast<double>(cost));
}

/// Lane `lane` of the block [first, end): the terms of pixels first + lane + k kDecisionLanes, in
/// order from 0. `term(p, counted)` is pixel p's term; `count` gets how many were counted.
template <class Term>
KILN_HD KILN_INLINE double decision_lane_sum(size_t first, size_t end, uint32_t lane, Term&& term, uint32_t& count) {
    double sum = 0.0;
    count = 0;
    for (size_t p = first + lane; p < end; p += kDecisionLanes) {
        bool counted = false;
        const double t = term(p, counted);
        if (counted) {
            sum = sum + t;
            ++count;
        }
    }
    return sum;
}

/// The block's sum from its kDecisionLanes lane sums (overwritten): lane l += lane l + s for
/// s = kDecisionLanes / 2, ..., 1, the order of the CUDA kernel's shared-memory tree.
KILN_HD KILN_INLINE double decision_tree_sum(double* lanes) {
    for (uint32_t s = kDecisionLanes / 2; s > 0; s /= 2) {
        for (uint32_t l = 0; l < s; ++l) lanes[l] = lanes[l] + lanes[l + s];
    }
    return lanes[0];
}

/// M' from the blocks' sums and counts, added in block order (0 when no pixel counted).
KILN_HD KILN_INLINE double ordered_block_mean(const double* sums, const uint32_t* counts, size_t blocks) {
    double sum = 0.0;
    uint64_t n = 0;
    for (size_t b = 0; b < blocks; ++b) {
        sum = sum + sums[b];
        n += counts[b];
    }
    return n != 0 ? sum / static_cast<double>(n) : 0.0;
}

/// The mean rule's constants at a decision point: with M' and the target E at n samples, a pixel
/// stops once (r / c) M'^3 <= (E sqrt(n))^3, the cube of r / sqrt(n) <= E r^(2/3) c^(1/3) / M'
/// multiplied out (true for r = 0; no cube root per pixel).
struct MeanRuleBounds {
    double m3 = 0.0;     ///< M'^3
    double bound3 = 0.0; ///< (E sqrt(n))^3
};

KILN_HD KILN_INLINE MeanRuleBounds mean_rule_bounds(double mean_power, float target, uint32_t samples_done) {
    MeanRuleBounds b;
    b.m3 = mean_power * mean_power * mean_power;
    const double bound = static_cast<double>(target) * sqrt(static_cast<double>(samples_done));
    b.bound3 = bound * bound * bound;
    return b;
}

/// The mean rule for one pixel of spread r and cost c (1 for mean-samples): non-finite r keeps
/// sampling.
KILN_HD KILN_INLINE bool mean_rule_stops(float spread, float cost, const MeanRuleBounds& b) {
    return isfinite(spread) && static_cast<double>(spread) / static_cast<double>(cost) * b.m3 <= b.bound3;
}

} // namespace kiln
