// Adaptive sampling (runtime/app/adaptive.h, kiln-render --target-noise): the decision points, the
// windowed error, the stopping rule, and renders through the CPU backend: a flat half stops early,
// the adaptive mean agrees with a uniform render within its variance, the rule never stops a pixel
// before --min-spp, renders are deterministic across threads and pass splits, and a checkpoint
// resumes to the uninterrupted result.

#include "runtime/app/adaptive.h"
#include "runtime/app/backend.h"
#include "runtime/app/checkpoint.h"
#include "runtime/core/adaptive.h"
#include "runtime/core/adaptive_rule.h"
#include "format/reader.h"
#include "runtime/host/scene_loader.h"
#include "tests/backend_test_support.h"
#include "tests/scene_file_support.h"
#include "tests/test_support.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>

namespace {

using namespace kiln;

// --- The rule on hand-made buffers -----------------------------------------------------------

TEST(AdaptiveSchedule, NoDecisionBeforeMinSppAndFixedSteps) {
    for (uint32_t s = 0; s < 32; ++s) EXPECT_FALSE(app::is_decision_point(32, s)) << s;
    EXPECT_TRUE(app::is_decision_point(32, 32));
    EXPECT_EQ(app::next_decision_point(32, 0), 32u);
    EXPECT_EQ(app::next_decision_point(32, 32), 40u);   // + max(8, 32 / 8)
    EXPECT_EQ(app::next_decision_point(16, 64), 72u);   // 16, 24, ..., 64, 72
    EXPECT_EQ(app::next_decision_point(256, 256), 288u); // + 256 / 8
    EXPECT_FALSE(app::is_decision_point(16, 65));
}

TEST(AdaptiveSchedule, AStrideKeepsEveryNthPointOfTheLattice) {
    // The lattice for min-spp 16: 16, 24, 32, 40, 48, 56, 64, 72, 81, 91, 102, ...
    EXPECT_EQ(app::next_decision_point(16, 0, 2), 16u);  // index 0 decides for any stride
    EXPECT_EQ(app::next_decision_point(16, 16, 2), 32u); // index 2
    EXPECT_EQ(app::next_decision_point(16, 24, 2), 32u);
    EXPECT_EQ(app::next_decision_point(16, 32, 4), 48u); // index 4
    EXPECT_EQ(app::next_decision_point(16, 48, 8), 81u); // index 8
    EXPECT_FALSE(app::is_decision_point(16, 24, 2));
    EXPECT_TRUE(app::is_decision_point(16, 64, 2));
    EXPECT_FALSE(app::is_decision_point(16, 64, 4));
    EXPECT_EQ(app::next_decision_point(16, 90, 1), 91u);
    EXPECT_EQ(app::next_decision_point(16, UINT32_MAX - 1, 8), UINT32_MAX); // no overflow
}

TEST(AdaptiveSchedule, StrideGrowsAsThePixelsStillSamplingFall) {
    const uint64_t pixels = 1u << 20;
    EXPECT_EQ(app::decision_stride(pixels, pixels), 1u);
    EXPECT_EQ(app::decision_stride(pixels / 16, pixels), 1u);
    EXPECT_EQ(app::decision_stride(pixels / 16 - 1, pixels), 2u);
    EXPECT_EQ(app::decision_stride(pixels / 64, pixels), 2u);
    EXPECT_EQ(app::decision_stride(pixels / 64 - 1, pixels), 4u);
    EXPECT_EQ(app::decision_stride(pixels / 256 - 1, pixels), 8u);
    EXPECT_EQ(app::decision_stride(1, pixels), 8u); // at most 8
    EXPECT_EQ(app::decision_stride(1, 8), 1u);      // an image too small to thin
}

TEST(AdaptiveSchedule, DefaultMinSpp) {
    EXPECT_EQ(app::default_min_spp(4096), 256u);
    EXPECT_EQ(app::default_min_spp(64), 16u);
    EXPECT_EQ(app::default_min_spp(8), 8u); // never above the upper bound
}

/// Sums of a 3x3 image whose pixels hold `count` samples with half means `even` and `odd` (grey).
struct Buffers {
    std::vector<float> sum, odd;
    void set(size_t p, float even, float odd_mean, uint32_t count) {
        const float e = even * static_cast<float>(count - count / 2);
        const float o = odd_mean * static_cast<float>(count / 2);
        for (int c = 0; c < 3; ++c) {
            sum[3 * p + c] = e + o;
            odd[3 * p + c] = o;
        }
    }
};

Buffers flat_image(size_t pixels, float value, uint32_t count) {
    Buffers b{std::vector<float>(pixels * 3), std::vector<float>(pixels * 3)};
    for (size_t p = 0; p < pixels; ++p) b.set(p, value, value, count);
    return b;
}

TEST(AdaptiveError, EqualHalvesConvergeAndTheErrorIsTheRelativeHalfDifference) {
    Buffers b = flat_image(9, 0.5f, 16);
    std::vector<float> error;
    app::relative_error_map(3, 3, b.sum, b.odd, {}, 16, error);
    for (float e : error) EXPECT_EQ(e, 0.0f);
    // Every pixel with halves 0.6 / 0.4: |A - B| / (A + B) = 0.2.
    for (size_t p = 0; p < 9; ++p) b.set(p, 0.6f, 0.4f, 16);
    app::relative_error_map(3, 3, b.sum, b.odd, {}, 16, error);
    for (float e : error) EXPECT_NEAR(e, 0.2f, 1e-5f);
}

TEST(AdaptiveError, BlackPixelNextToANoisyOneIsNotConverged) {
    // The centre saw no light in either half; its neighbour did, in one half only.
    Buffers b = flat_image(9, 0.0f, 32);
    b.set(5, 0.2f, 0.0f, 32);
    std::vector<float> error;
    app::relative_error_map(3, 3, b.sum, b.odd, {}, 32, error);
    std::vector<uint32_t> stops(9, 0u);
    app::stop_converged_pixels(error, 0.5f, 32, stops);
    EXPECT_EQ(stops[4], 0u) << "error " << error[4];
    EXPECT_EQ(stops[3], 32u) << "the far column does not see the lit pixel";
}

TEST(AdaptiveError, FewerThanTwoSamplesNeverConverge) {
    Buffers b = flat_image(9, 0.0f, 1);
    std::vector<float> error;
    app::relative_error_map(3, 3, b.sum, b.odd, {}, 1, error);
    for (float e : error) EXPECT_TRUE(std::isinf(e));
}

TEST(AdaptiveError, StoppedPixelsKeepTheirCountAndNaNKeepsSampling) {
    std::vector<float> error = {0.0f, std::nanf(""), 0.0f};
    std::vector<uint32_t> stops = {0u, 0u, 24u};
    EXPECT_EQ(app::stop_converged_pixels(error, 0.1f, 40, stops), 1u);
    EXPECT_EQ(stops, (std::vector<uint32_t>{40u, 0u, 24u}));
}

TEST(AdaptiveStats, SppDistribution) {
    const std::vector<uint32_t> stops = {16, 0, 0, 32, 16, 0, 0, 0, 0, 0};
    const app::SppDistribution d = app::spp_distribution(stops, 10, 64, 64);
    EXPECT_EQ(d.min, 16u);
    EXPECT_EQ(d.max, 64u);
    EXPECT_DOUBLE_EQ(d.mean, (16 + 32 + 16 + 7 * 64) / 10.0);
    EXPECT_DOUBLE_EQ(d.median, 64.0);
    EXPECT_DOUBLE_EQ(d.p90, 64.0);
    EXPECT_DOUBLE_EQ(d.stopped_early, 0.3);
}

// --- The mean-error goal ----------------------------------------------------------------------

TEST(AdaptiveGoal, NamesAndSettingsText) {
    app::AdaptiveGoal g = app::AdaptiveGoal::Pixel;
    EXPECT_TRUE(app::adaptive_goal_from_name("mean", g));
    EXPECT_EQ(g, app::AdaptiveGoal::Mean);
    EXPECT_TRUE(app::adaptive_goal_from_name("pixel", g));
    EXPECT_EQ(g, app::AdaptiveGoal::Pixel);
    EXPECT_FALSE(app::adaptive_goal_from_name("Mean", g));
    EXPECT_STREQ(app::adaptive_goal_name(app::AdaptiveGoal::Mean), "mean");
    // The pixel goal keeps the text of checkpoints made before there were goals (that rule's).
    EXPECT_EQ(app::adaptive_settings_text(0.05, 16, app::AdaptiveGoal::Pixel), "target 0.050000000000000003 min-spp 16");
    EXPECT_TRUE(app::adaptive_goal_from_name("mean-samples", g));
    EXPECT_EQ(g, app::AdaptiveGoal::MeanSamples);
    EXPECT_STREQ(app::adaptive_goal_name(app::AdaptiveGoal::MeanSamples), "mean-samples");
    // mean-samples is the mean goal's rule before cost weighting: that rule's text.
    EXPECT_EQ(app::adaptive_settings_text(0.05, 16, app::AdaptiveGoal::MeanSamples),
              "target 0.050000000000000003 min-spp 16 goal mean");
    EXPECT_EQ(app::adaptive_settings_text(0.05, 16, app::AdaptiveGoal::Mean),
              "target 0.050000000000000003 min-spp 16 goal mean-cost");
}

TEST(AdaptiveCost, RaysPerSampleOverEachPixelsOwnCountAtLeastOne) {
    // Pixel 0 sampling (40 samples, 120 rays: 3), pixel 1 stopped at 16 with 80 rays (5), pixel 2
    // without rays (a path that traced none still costs its camera sample: 1).
    std::vector<float> cost;
    app::cost_map({120u, 80u, 0u}, {0u, 16u, 0u}, 40, cost);
    EXPECT_EQ(cost, (std::vector<float>{3.0f, 5.0f, 1.0f}));
}

TEST(AdaptiveCost, MeanRuleWeighsEachPixelsErrorBoundByItsCostToTheOneThird) {
    // Spreads 1 and 1, costs 1 and 8: M' = (1 + 2) / 2 = 1.5. Stop test (r / c)^(1/3) M' <= E sqrt(n):
    // at n = 100, E = 0.1 the bound is 1; 1 * 1.5 keeps the cheap pixel sampling, 0.5 * 1.5 stops
    // the costly one (its error bound is 2x the cheap one's: 8^(1/3)).
    const std::vector<float> spread = {1.0f, 1.0f}, cost = {1.0f, 8.0f};
    EXPECT_NEAR(app::mean_spread_power(spread, cost), 1.5, 1e-12);
    std::vector<uint32_t> stops(2, 0u);
    EXPECT_EQ(app::stop_for_mean_error(spread, 0.1f, 100, stops, cost), 1u);
    EXPECT_EQ(stops, (std::vector<uint32_t>{0u, 100u}));
    // Equal costs of any size are the unweighted rule: only relative cost counts.
    std::vector<uint32_t> equal(2, 0u), unweighted(2, 0u);
    app::stop_for_mean_error(spread, 0.1f, 100, equal, {5.0f, 5.0f});
    app::stop_for_mean_error(spread, 0.1f, 100, unweighted);
    EXPECT_EQ(equal, unweighted);
}

TEST(AdaptiveGoal, SpreadIsTheErrorTimesTheRootOfEachPixelsOwnCount) {
    // Halves 1.1 / 0.9 at 16 samples: error 0.1, spread 0.1 * 4. A pixel stopped at 64 with
    // halves 1.05 / 0.95 has the same spread (0.05 * 8), so its window reads 0.4 too.
    Buffers b = flat_image(9, 1.0f, 16);
    for (size_t p = 0; p < 9; ++p) b.set(p, 1.1f, 0.9f, 16);
    std::vector<uint32_t> stops(9, 0u);
    stops[4] = 64;
    b.set(4, 1.05f, 0.95f, 64);
    std::vector<float> spread;
    app::relative_spread_map(3, 3, b.sum, b.odd, stops, 16, spread);
    for (float r : spread) EXPECT_NEAR(r, 0.4f, 1e-4f);
}

// Above 8K pixels the decision loops run on several threads over blocks of 4096 pixels: the
// image mean is the blocks' sums added in block order (so the same on any machine), and every
// call gives the same maps and stop words.
TEST(AdaptiveGoal, LargeImageDecisionsAreBlockOrderedAndRepeatable) {
    constexpr uint32_t kW = 320, kH = 240;
    const size_t pixels = size_t{kW} * kH;
    std::vector<float> sum(3 * pixels), odd(3 * pixels);
    uint32_t state = 12345u;
    auto next = [&] { // a small LCG: any values with spread across the image
        state = state * 1664525u + 1013904223u;
        return static_cast<float>(state >> 8) / 16777216.0f;
    };
    for (size_t i = 0; i < 3 * pixels; ++i) {
        odd[i] = 8.0f * (0.5f + next());
        sum[i] = odd[i] + 8.0f * (0.5f + next());
    }
    std::vector<float> spread;
    const std::vector<uint32_t> none(pixels, 0u);
    app::relative_spread_map(kW, kH, sum, odd, none, 16, spread);
    // The documented order (runtime/core/adaptive_rule.h), written out: 256 lanes per block of
    // 4096 pixels, lane l over pixels l, l + 256, ...; the lanes pairwise in a tree; blocks in order.
    double reference = 0.0, naive = 0.0;
    uint64_t finite = 0;
    for (size_t first = 0; first < pixels; first += 4096) {
        std::vector<double> lanes(256, 0.0);
        for (size_t l = 0; l < 256; ++l) {
            for (size_t p = first + l; p < std::min(pixels, first + 4096); p += 256) {
                if (!std::isfinite(spread[p])) continue;
                lanes[l] += kiln::cube_root(double(spread[p]) * double(spread[p]));
                naive += std::cbrt(double(spread[p]) * double(spread[p]));
                ++finite;
            }
        }
        for (size_t half = 128; half > 0; half /= 2) {
            for (size_t l = 0; l < half; ++l) lanes[l] += lanes[l + half];
        }
        reference += lanes[0];
    }
    const double m = app::mean_spread_power(spread);
    EXPECT_EQ(m, reference / double(finite));
    EXPECT_NEAR(m, naive / double(finite), 1e-12 * m);
    std::vector<uint32_t> first_stops = none;
    const uint64_t stopped = app::stop_for_mean_error(spread, 0.1f, 16, first_stops);
    EXPECT_GT(stopped, 0u);
    EXPECT_LT(stopped, pixels);
    for (int i = 0; i < 20; ++i) {
        std::vector<float> again;
        app::relative_spread_map(kW, kH, sum, odd, none, 16, again);
        ASSERT_EQ(again, spread);
        ASSERT_EQ(app::mean_spread_power(again), m);
        std::vector<uint32_t> stops = none;
        ASSERT_EQ(app::stop_for_mean_error(again, 0.1f, 16, stops), stopped);
        ASSERT_EQ(stops, first_stops);
    }
}

// The rule's cube root (runtime/core/adaptive_rule.h) is Newton's iteration on IEEE operations, so
// the host and the GPU get the same bits; it must still be the cube root.
TEST(AdaptiveRule, CubeRootIsWithinFourUlpOfCbrt) {
    EXPECT_EQ(kiln::cube_root(0.0), 0.0);
    EXPECT_EQ(kiln::cube_root(HUGE_VAL), HUGE_VAL);
    uint64_t state = 777u;
    double worst = 0.0;
    for (int i = 0; i < 200000; ++i) {
        state = state * 6364136223846793005ull + 1442695040888963407ull;
        const double x = std::ldexp(1.0 + static_cast<double>(state >> 11) * 0x1p-53, static_cast<int>(state % 2000) - 1000);
        const double want = std::cbrt(x), got = kiln::cube_root(x);
        worst = std::max(worst, std::fabs(got - want) / (std::nextafter(want, HUGE_VAL) - want));
    }
    for (double x : {1e-310, 5e-324, 1e308, 8.0, 27.0, 1.0}) {
        const double want = std::cbrt(x), got = kiln::cube_root(x);
        worst = std::max(worst, std::fabs(got - want) / (std::nextafter(want, HUGE_VAL) - want));
    }
    std::cout << "[ cbrt     ] worst " << worst << " ulp\n";
    EXPECT_LE(worst, 4.0);
}

// The mean rule compares (r / c) M'^3 with (E sqrt(n))^3 instead of taking a cube root per pixel:
// the same decisions as r / sqrt(n) <= E r^(2/3) c^(1/3) / M' wherever rounding cannot tip them.
TEST(AdaptiveRule, CubedMeanTestDecidesAsTheRootForm) {
    uint32_t state = 99u;
    auto next = [&] {
        state = state * 1664525u + 1013904223u;
        return static_cast<double>(state >> 8) / 16777216.0;
    };
    int compared = 0;
    for (int i = 0; i < 100000; ++i) {
        const auto r = static_cast<float>(std::pow(10.0, 4.0 * next() - 2.0));
        const auto c = static_cast<float>(1.0 + 20.0 * next());
        const double m = 0.2 + 3.0 * next();
        const auto target = static_cast<float>(0.005 + 0.2 * next());
        const uint32_t n = 16 + static_cast<uint32_t>(1000.0 * next());
        const double lhs = std::cbrt(double(r) / double(c)) * m, rhs = double(target) * std::sqrt(double(n));
        if (std::fabs(lhs - rhs) <= 1e-9 * rhs) continue; // on the boundary either answer is right
        ++compared;
        ASSERT_EQ(kiln::mean_rule_stops(r, c, kiln::mean_rule_bounds(m, target, n)), lhs <= rhs) << r << " " << c;
    }
    EXPECT_GT(compared, 99000);
    EXPECT_FALSE(kiln::mean_rule_stops(NAN, 1.0f, kiln::mean_rule_bounds(1.0, 0.1f, 16)));
    EXPECT_FALSE(kiln::mean_rule_stops(HUGE_VALF, 1.0f, kiln::mean_rule_bounds(1.0, 0.1f, 16)));
    EXPECT_TRUE(kiln::mean_rule_stops(0.0f, 1.0f, kiln::mean_rule_bounds(1.0, 0.1f, 16)));
}

TEST(AdaptiveGoal, MeanRuleStopsWhereTheErrorReachesTargetTimesSpreadPowerOverM) {
    // Spreads 0, 1, 8 and NaN: M = (0 + 1 + 4) / 3 (NaN left out). At n = 100, E = 0.5: the bound
    // E sqrt(n) = 5 against r^(1/3) M = 0, 5/3, 10/3 -> all three stop; NaN keeps sampling.
    std::vector<float> spread = {0.0f, 1.0f, 8.0f, std::nanf("")};
    EXPECT_NEAR(app::mean_spread_power(spread), 5.0 / 3.0, 1e-9);
    std::vector<uint32_t> stops(4, 0u);
    EXPECT_EQ(app::stop_for_mean_error(spread, 0.5f, 100, stops), 3u);
    EXPECT_EQ(stops, (std::vector<uint32_t>{100u, 100u, 100u, 0u}));
    // E = 0.25: bound 2.5; r = 8 (10/3) keeps sampling, r = 1 (5/3) stops; a stopped pixel stays.
    stops = {0u, 0u, 0u, 24u};
    EXPECT_EQ(app::stop_for_mean_error(spread, 0.25f, 100, stops), 2u);
    EXPECT_EQ(stops, (std::vector<uint32_t>{100u, 100u, 0u, 24u}));
}

/// Decision points run on synthetic pixels whose halves at n samples are 1 +- r / sqrt(n) (error
/// r / sqrt(n), spread r, exactly): returns the stop words (0: reached `spp`).
std::vector<uint32_t> simulate(uint32_t width, uint32_t height, const std::vector<float>& r, app::AdaptiveGoal goal,
                               float target, uint32_t min_spp, uint32_t spp, const std::vector<float>& cost = {}) {
    const size_t pixels = size_t{width} * height;
    Buffers b = flat_image(pixels, 1.0f, 2);
    std::vector<uint32_t> stops(pixels, 0u);
    std::vector<float> map;
    for (uint32_t n = min_spp; n <= spp; n = app::next_decision_point(min_spp, n)) {
        const float step = 1.0f / std::sqrt(static_cast<float>(n));
        for (size_t p = 0; p < pixels; ++p)
            if (stops[p] == 0) b.set(p, 1.0f + r[p] * step, 1.0f - r[p] * step, n);
        if (goal != app::AdaptiveGoal::Pixel) {
            app::relative_spread_map(width, height, b.sum, b.odd, stops, n, map);
            app::stop_for_mean_error(map, target, n, stops, goal == app::AdaptiveGoal::Mean ? cost : std::vector<float>{});
        } else {
            app::relative_error_map(width, height, b.sum, b.odd, stops, n, map);
            app::stop_converged_pixels(map, target, n, stops);
        }
    }
    return stops;
}

TEST(AdaptiveGoal, SamplesGrowAsSpreadToTheTwoThirdsAndTheMeanErrorIsTheTarget) {
    // Left half spread 0.5, right half 4 (8x): the mean goal's counts differ by 8^(2/3) = 4, the
    // pixel goal's by 8^2 = 64. Counts are read on columns clear of the seam's mixed windows.
    const uint32_t w = 16, h = 8;
    std::vector<float> r(size_t{w} * h);
    for (size_t p = 0; p < r.size(); ++p) r[p] = (p % w) < w / 2 ? 0.5f : 4.0f;
    const float target = 0.05f;
    const double e = target;
    auto half_counts = [&](const std::vector<uint32_t>& stops) {
        double lo = 0.0, hi = 0.0;
        for (uint32_t y = 0; y < h; ++y) {
            lo += stops[size_t{y} * w + 2];
            hi += stops[size_t{y} * w + w - 3];
        }
        return std::pair<double, double>{lo / h, hi / h};
    };
    const std::vector<uint32_t> mean = simulate(w, h, r, app::AdaptiveGoal::Mean, target, 16, 1u << 16);
    const std::vector<uint32_t> pixel = simulate(w, h, r, app::AdaptiveGoal::Pixel, target, 16, 1u << 16);
    for (uint32_t s : mean) ASSERT_NE(s, 0u) << "every pixel stops before the cap";
    for (uint32_t s : pixel) ASSERT_NE(s, 0u);
    const auto [mean_lo, mean_hi] = half_counts(mean);
    const auto [pixel_lo, pixel_hi] = half_counts(pixel);
    std::cout << "[ spp      ] mean goal " << mean_lo << " / " << mean_hi << ", pixel goal " << pixel_lo << " / "
              << pixel_hi << "\n";
    // Decision points are 1/8 apart: each count is up to 12.5 % past its ideal.
    EXPECT_NEAR(mean_hi / mean_lo, 4.0, 4.0 * 0.15);
    EXPECT_NEAR(pixel_hi / pixel_lo, 64.0, 64.0 * 0.15);
    // Both halves' ideal counts: (M / E)^2 r^(2/3), M = mean of r^(2/3) over the image.
    const double m = (std::cbrt(0.25) + std::cbrt(16.0)) / 2.0;
    EXPECT_NEAR(mean_lo, std::pow(m / 0.05, 2.0) * std::cbrt(0.25), 0.15 * mean_lo);
    // The image's mean error, sum r / sqrt(n) over the pixels: at most the target, above it by at
    // most the decision grid's step (and the seam's mixed windows).
    double err = 0.0, spent_mean = 0.0, spent_pixel = 0.0;
    for (size_t p = 0; p < r.size(); ++p) {
        err += static_cast<double>(r[p]) / std::sqrt(static_cast<double>(mean[p]));
        spent_mean += mean[p];
        spent_pixel += pixel[p];
    }
    err /= static_cast<double>(r.size());
    EXPECT_LE(err, e * 1.03);
    EXPECT_GE(err, e * 0.85);
    // A uniform render reaching mean error E needs mean(r)^2 / E^2 samples per pixel: the mean
    // goal spends less, the pixel goal more (ideally mean(r^2) / mean(r)^2 = 1.6x).
    const double uniform = std::pow((0.5 + 4.0) / 2.0 / 0.05, 2.0) * static_cast<double>(r.size());
    EXPECT_LT(spent_mean, 0.9 * uniform); // ideally M^3 / mean(r)^2 = 0.77x
    EXPECT_GT(spent_pixel, uniform);
}

TEST(AdaptiveCost, CostlyHalfGetsCostToTheMinusTwoThirdsTheSamplesAndTheMeanErrorStaysTheTarget) {
    // Equal spread 2 everywhere, the right half's samples cost 8x the left's: the cost-weighted
    // counts differ by 8^(2/3) = 4 (n ~ (r / c)^(2/3)), each pixel's error by 8^(1/3) = 2; the
    // equal-cost rule gives both halves the same count. Both reach mean error E; the weighted one
    // for less cost, ideally M'^3 / (mean(c) M^2) = 0.75x of the unweighted one's.
    const uint32_t w = 16, h = 8;
    const std::vector<float> r(size_t{w} * h, 2.0f);
    std::vector<float> cost(r.size());
    for (size_t p = 0; p < cost.size(); ++p) cost[p] = (p % w) < w / 2 ? 1.0f : 8.0f;
    const float target = 0.05f;
    const std::vector<uint32_t> weighted = simulate(w, h, r, app::AdaptiveGoal::Mean, target, 16, 1u << 16, cost);
    const std::vector<uint32_t> equal = simulate(w, h, r, app::AdaptiveGoal::MeanSamples, target, 16, 1u << 16, cost);
    double n_cheap = 0.0, n_costly = 0.0, err = 0.0, spent_weighted = 0.0, spent_equal = 0.0, err_equal = 0.0;
    for (size_t p = 0; p < r.size(); ++p) {
        ASSERT_NE(weighted[p], 0u) << "every pixel stops before the cap";
        ASSERT_NE(equal[p], 0u);
        ((p % w) < w / 2 ? n_cheap : n_costly) += weighted[p];
        err += static_cast<double>(r[p]) / std::sqrt(static_cast<double>(weighted[p]));
        err_equal += static_cast<double>(r[p]) / std::sqrt(static_cast<double>(equal[p]));
        spent_weighted += static_cast<double>(cost[p]) * weighted[p];
        spent_equal += static_cast<double>(cost[p]) * equal[p];
    }
    err /= static_cast<double>(r.size());
    err_equal /= static_cast<double>(r.size());
    std::cout << "[ spp      ] cost-weighted: cheap half " << n_cheap / (r.size() / 2) << ", costly half "
              << n_costly / (r.size() / 2) << "; mean error " << err << " (equal-cost " << err_equal
              << "); cost " << spent_weighted / spent_equal << "x the equal-cost rule's\n";
    // Decision points are 1/8 apart: each count is up to 12.5 % past its ideal.
    EXPECT_NEAR(n_cheap / n_costly, 4.0, 4.0 * 0.15);
    EXPECT_LE(err, 0.05 * 1.03);
    EXPECT_GE(err, 0.05 * 0.85);
    EXPECT_NEAR(err_equal, err, 0.1 * err);
    EXPECT_LT(spent_weighted, 0.85 * spent_equal);
}

// --- Renders through the CPU backend ----------------------------------------------------------
// The scenes are tests/data/scenes/adaptive/NAME.json, compiled to tests/data/adaptive/NAME.kiln
// (kiln-compile NAME.json -o NAME.kiln; kept compiled so this test does not link the compiler):
//  flat_noisy: left half an emitting wall (every sample the same value), right half a diffuse wall
//              lit by a small lamp (noisy);
//  boxes:      a lamp over two boxes and a metal sphere (noise everywhere, of different amounts);
//  rare_light: a dark floor lit only by a tiny lamp, traced with BSDF sampling alone: a pixel's
//              paths reach the lamp rarely, so at 16 spp most pixels have seen no light (a rare
//              caustic's situation).

class AdaptiveRenderFixture : public ::testing::Test {
  protected:
    void load(const char* name) {
        dir_ = test::temp_dir(std::string("adaptive-") +
                              ::testing::UnitTest::GetInstance()->current_test_info()->name());
        test::open_scene_file(test::source_dir() / "tests/data/adaptive" / (std::string(name) + ".kiln"), file_, view_,
                              settings_);
    }
    std::unique_ptr<app::RenderBackend> backend(uint32_t threads, uint32_t seed) {
        RenderSettings rs = settings_;
        rs.seed = seed;
        app::BackendOptions o;
        o.kind = "cpu";
        o.threads = threads;
        o.verbose = false;
        o.adaptive = true;
        o.aov_mask = host::aov_bit(host::Aov::Albedo) | host::aov_bit(host::Aov::Depth);
        std::unique_ptr<app::RenderBackend> b;
        const Status s = app::make_backend(view_, rs, o, b);
        EXPECT_TRUE(s.ok()) << s.message();
        return b;
    }
    /// kiln-render's loop: passes of at most `pass` samples, cut at the decision points.
    static void run(app::RenderBackend& b, app::AdaptiveSampler& sampler, uint32_t spp, uint32_t pass = 1024) {
        while (b.samples_done() < spp && !sampler.all_stopped()) {
            const uint32_t end = sampler.clip_pass(b.samples_done(), std::min(spp, b.samples_done() + pass));
            ASSERT_TRUE(b.render_samples(end).ok());
            ASSERT_TRUE(sampler.after_pass(b, end).ok());
        }
    }
    static std::vector<float> counts(const app::RenderBackend& b) {
        std::vector<float> c;
        EXPECT_TRUE(b.mean_aov(host::Aov::Spp, c).ok());
        return c;
    }
    std::filesystem::path dir_;
    format::KilnFile file_;
    SceneView view_;
    RenderSettings settings_;
};

/// The tests every goal must pass (unbiased, the min-spp guard, deterministic, resumable).
class AdaptiveRender : public AdaptiveRenderFixture, public ::testing::WithParamInterface<app::AdaptiveGoal> {};

/// The two goals compared on one scene.
class AdaptiveGoalRender : public AdaptiveRenderFixture {};

TEST_P(AdaptiveRender, FlatHalfGetsFewerSamples) {
    load("flat_noisy");
    auto b = backend(2, 1);
    app::AdaptiveSampler sampler(0.02, 16, settings_.width, settings_.height, GetParam());
    run(*b, sampler, 256);
    const std::vector<float> c = counts(*b);
    double flat = 0.0, noisy = 0.0;
    uint32_t flat_n = 0, noisy_n = 0;
    for (uint32_t y = 0; y < settings_.height; ++y) {
        for (uint32_t x = 0; x < settings_.width; ++x) {
            const double v = c[size_t{y} * settings_.width + x];
            if (x < settings_.width / 2 - 2) { // clear of the seam, whose pixels straddle both walls
                flat += v;
                ++flat_n;
            } else if (x >= settings_.width / 2 + 2) {
                noisy += v;
                ++noisy_n;
            }
        }
    }
    flat /= flat_n;
    noisy /= noisy_n;
    std::cout << "[ spp      ] flat half " << flat << ", noisy half " << noisy << "\n";
    EXPECT_EQ(flat, 16.0) << "an emitter seen directly has no noise: it stops at --min-spp";
    EXPECT_GT(noisy, 4.0 * flat);
}

// --stats counts the decision points run (16, 24, ..., 64 for --min-spp 16 and 64 spp, whatever
// the passes) and times their host work.
TEST_P(AdaptiveRender, DecisionsAreCountedOncePerPoint) {
    load("flat_noisy");
    auto b = backend(1, 1);
    app::AdaptiveSampler sampler(1e-6, 16, settings_.width, settings_.height, GetParam());
    run(*b, sampler, 64, 5);
    const app::DecisionTimes& t = sampler.decision_times();
    EXPECT_EQ(t.decisions, 7u);
    EXPECT_EQ(t.on_device, 0u) << "the CPU backend leaves the rule to the host";
    for (double v : {t.read_s, t.rule_s, t.write_s}) EXPECT_TRUE(v >= 0.0 && v < 60.0) << v;
    EXPECT_EQ(t.device_s, 0.0);
}

TEST_P(AdaptiveRender, MeanAgreesWithAUniformRenderWithinItsVariance) {
    load("boxes");
    // Reference: a uniform render of another seed (independent noise), its halves kept.
    auto ref = backend(2, 99);
    ASSERT_TRUE(ref->render_samples(1024).ok());
    auto b = backend(2, 1);
    app::AdaptiveSampler sampler(0.08, 16, settings_.width, settings_.height, GetParam());
    run(*b, sampler, 512);
    const app::SppDistribution d = app::spp_distribution(sampler.stopped_at(), uint64_t{settings_.width} * settings_.height,
                                                         b->samples_done(), 512);
    ASSERT_GT(d.stopped_early, 0.2) << "the test needs pixels stopped at many counts";
    ASSERT_LT(d.min, d.max);

    // z = sum_p (I_p - R_p) / sqrt(sum_p Var I_p + Var R_p), each variance from the pixel's own
    // halves ((A - B)^2 / 4 estimates Var of (A + B) / 2). Bound: |z| < 4 (four standard deviations
    // of the image-wide mean difference). Dividing a stopped pixel by the render's count instead of
    // its own, or stopping on one half's luck, moves z far past it.
    std::vector<float> mean_a, mean_r, sum, odd, rsum, rodd;
    ASSERT_TRUE(b->mean_radiance(mean_a).ok());
    ASSERT_TRUE(ref->mean_radiance(mean_r).ok());
    ASSERT_TRUE(b->radiance_halves(sum, odd).ok());
    ASSERT_TRUE(ref->radiance_halves(rsum, rodd).ok());
    const std::vector<float> c = counts(*b);
    // Over every pixel, and over the pixels stopped early alone (where a wrong count would show).
    double diff[2] = {0.0, 0.0}, var[2] = {0.0, 0.0};
    for (size_t p = 0; p < c.size(); ++p) {
        const HalfMeans h = half_means(&sum[3 * p], &odd[3 * p], static_cast<uint32_t>(c[p]));
        const HalfMeans r = half_means(&rsum[3 * p], &rodd[3 * p], 1024);
        const float da = h.even - h.odd, dr = r.even - r.odd;
        const double d_p = static_cast<double>((mean_a[3 * p] + mean_a[3 * p + 1] + mean_a[3 * p + 2]) / 3.0f -
                                               (mean_r[3 * p] + mean_r[3 * p + 1] + mean_r[3 * p + 2]) / 3.0f);
        const double v_p = static_cast<double>(da * da + dr * dr) / 4.0;
        for (int k = 0; k < (c[p] < 512.0f ? 2 : 1); ++k) {
            diff[k] += d_p;
            var[k] += v_p;
        }
    }
    const double z = diff[0] / std::sqrt(var[0]), z_stopped = diff[1] / std::sqrt(var[1]);
    std::cout << "[ bias     ] z = " << z << ", stopped pixels alone " << z_stopped << " (spp mean " << d.mean
              << ", " << 100.0 * d.stopped_early << " % stopped early)\n";
    EXPECT_LT(std::abs(z), 4.0);
    EXPECT_LT(std::abs(z_stopped), 4.0);
}

TEST_P(AdaptiveRender, RareLightPixelsAreNotStoppedBeforeMinSpp) {
    load("rare_light");
    RenderSettings rs = settings_;
    rs.integrator = static_cast<uint32_t>(IntegratorMode::Bsdf);
    settings_ = rs;
    // At 16 samples most pixels are still black: a rule that ran then would stop them.
    auto probe = backend(2, 1);
    ASSERT_TRUE(probe->render_samples(16).ok());
    std::vector<float> m;
    ASSERT_TRUE(probe->mean_radiance(m).ok());
    uint32_t black = 0;
    for (size_t p = 0; p < m.size() / 3; ++p) black += (m[3 * p] == 0.0f) ? 1u : 0u;
    ASSERT_GT(black, m.size() / 3 / 2) << "the scene must leave most pixels unlit at 16 spp";

    auto b = backend(2, 1);
    app::AdaptiveSampler sampler(0.5, 64, settings_.width, settings_.height, GetParam());
    run(*b, sampler, 128, 16);
    for (float v : counts(*b)) EXPECT_GE(v, 64.0f);
}

TEST_P(AdaptiveRender, SameSeedSameCountsForAnyThreadsAndPasses) {
    load("boxes");
    auto a = backend(1, 5);
    auto b = backend(2, 5);
    app::AdaptiveSampler sa(0.1, 16, settings_.width, settings_.height, GetParam());
    app::AdaptiveSampler sb(0.1, 16, settings_.width, settings_.height, GetParam());
    run(*a, sa, 200);
    run(*b, sb, 200, 3); // passes of 3 samples, cut at the decision points
    EXPECT_EQ(sa.stopped_at(), sb.stopped_at());
    test::expect_same_outputs(*a, *b);
    EXPECT_GT(app::spp_distribution(sa.stopped_at(), sa.stopped_at().size(), a->samples_done(), 200).stopped_early, 0.1);
}

TEST_P(AdaptiveRender, CheckpointResumeEqualsAnUninterruptedRender) {
    load("boxes");
    auto whole = backend(2, 2);
    app::AdaptiveSampler sw(0.1, 16, settings_.width, settings_.height, GetParam());
    run(*whole, sw, 300);

    auto first = backend(1, 2);
    app::AdaptiveSampler sf(0.1, 16, settings_.width, settings_.height, GetParam());
    run(*first, sf, 45); // stops between decision points (40 and 48)
    app::Checkpoint c;
    c.tool_version = KILN_VERSION;
    c.width = settings_.width;
    c.height = settings_.height;
    ASSERT_TRUE(first->save_state(c.state).ok());
    ASSERT_FALSE(c.state.stopped_at.empty());
    const std::string path = (dir_ / "a.ckpt").string();
    ASSERT_TRUE(app::write_checkpoint(path, c).ok());
    app::Checkpoint read;
    const Status rs = app::read_checkpoint(path, read);
    ASSERT_TRUE(rs.ok()) << rs.message();
    EXPECT_EQ(read.state.stopped_at, c.state.stopped_at);
    ASSERT_EQ(read.state.cost_sum.size(), c.state.stopped_at.size());
    EXPECT_EQ(read.state.cost_sum, c.state.cost_sum);

    auto second = backend(2, 2);
    ASSERT_TRUE(second->load_state(read.state).ok());
    app::AdaptiveSampler ss(0.1, 16, settings_.width, settings_.height, GetParam());
    ss.restore(read.state.stopped_at);
    run(*second, ss, 300);
    EXPECT_EQ(sw.stopped_at(), ss.stopped_at());
    test::expect_same_outputs(*whole, *second);
    std::vector<uint32_t> rays_whole, rays_second;
    ASSERT_TRUE(whole->cost_sums(rays_whole).ok());
    ASSERT_TRUE(second->cost_sums(rays_second).ok());
    EXPECT_EQ(rays_whole, rays_second);
}

/// A backend that runs the stopping rule itself, as the CUDA backend does on the device: here the
/// host's rule functions over the wrapped CPU backend's sums. The sampler's bookkeeping of backend
/// decisions (counts, all_stopped, stop words read back only when asked) must give the render the
/// host path gives.
class DecidingBackend final : public app::RenderBackend {
  public:
    explicit DecidingBackend(std::unique_ptr<app::RenderBackend> inner) : inner_(std::move(inner)) {}
    const char* name() const override { return "deciding"; }
    Status render_samples(uint32_t end) override { return inner_->render_samples(end); }
    Status render_range(uint32_t first, uint32_t end) override { return inner_->render_range(first, end); }
    uint32_t samples_done() const override { return inner_->samples_done(); }
    uint64_t samples_traced() const override { return inner_->samples_traced(); }
    uint64_t rays_traced() const override { return inner_->rays_traced(); }
    uint64_t nonfinite_samples() const override { return inner_->nonfinite_samples(); }
    uint32_t thread_count() const override { return inner_->thread_count(); }
    Status mean_radiance(std::vector<float>& out) const override { return inner_->mean_radiance(out); }
    Status mean_aov(host::Aov aov, std::vector<float>& out) const override { return inner_->mean_aov(aov, out); }
    Status save_state(app::AccumulationState& out) const override { return inner_->save_state(out); }
    Status load_state(const app::AccumulationState& in) override { return inner_->load_state(in); }
    Status stop_words(std::vector<uint32_t>& out) const override {
        ++reads_;
        return inner_->stop_words(out);
    }
    Status decide_stops(const StopRule& rule, uint32_t n, uint64_t& stopped_now, bool& decided) override {
        decided = true;
        ++decisions_;
        std::vector<float> sum, odd, map, cost;
        std::vector<uint32_t> stops, cost_sums;
        KILN_TRY(inner_->radiance_halves(sum, odd));
        KILN_TRY(inner_->stop_words(stops));
        const uint32_t w = width_, h = static_cast<uint32_t>(stops.size() / width_);
        if (rule.kind == StopRuleKind::MeanError) {
            if (rule.cost) {
                KILN_TRY(inner_->cost_sums(cost_sums));
                app::cost_map(cost_sums, stops, n, cost);
            }
            app::relative_spread_map(w, h, sum, odd, stops, n, map);
            stopped_now = app::stop_for_mean_error(map, rule.target, n, stops, cost);
        } else {
            app::relative_error_map(w, h, sum, odd, stops, n, map);
            stopped_now = app::stop_converged_pixels(map, rule.target, n, stops);
        }
        return stopped_now != 0 ? inner_->set_stopped(stops) : Status::success();
    }
    void set_width(uint32_t w) { width_ = w; }
    uint32_t decisions() const { return decisions_; }
    uint32_t reads() const { return reads_; }

  private:
    std::unique_ptr<app::RenderBackend> inner_;
    uint32_t width_ = 1;
    uint32_t decisions_ = 0;
    mutable uint32_t reads_ = 0;
};

TEST_P(AdaptiveRender, BackendDecisionsGiveTheHostRulesRender) {
    load("boxes");
    for (const double target : {0.1, 1e3}) { // 1e3: every pixel stops at the first point
        auto host = backend(2, 3);
        DecidingBackend deciding(backend(2, 3));
        deciding.set_width(settings_.width);
        app::AdaptiveSampler sh(target, 16, settings_.width, settings_.height, GetParam());
        app::AdaptiveSampler sd(target, 16, settings_.width, settings_.height, GetParam());
        run(*host, sh, 300, 7);
        run(deciding, sd, 300, 7);
        EXPECT_EQ(sd.decision_times().on_device, sd.decision_times().decisions);
        EXPECT_EQ(sd.decision_times().decisions, sh.decision_times().decisions);
        EXPECT_EQ(deciding.decisions(), sd.decision_times().decisions);
        EXPECT_EQ(deciding.reads(), 0u) << "no stop words read back while rendering";
        EXPECT_EQ(sd.all_stopped(), sh.all_stopped());
        EXPECT_EQ(sd.all_stopped(), target > 1.0);
        EXPECT_EQ(deciding.samples_done(), host->samples_done());
        ASSERT_TRUE(sd.sync_stop_words(deciding).ok());
        EXPECT_EQ(sd.stopped_at(), sh.stopped_at());
        test::expect_same_outputs(*host, deciding);
    }
}

TEST_F(AdaptiveGoalRender, CostSumsAreEachPixelsCostUnitsOnTheCpu) {
    // The CPU film's cost sums against the integrator's own paths, sample by sample (every hit
    // kHitCostUnits, the escape 1), and the wavefront pipeline's path_ray_count against the
    // megakernel's ray count on every sample.
    load("boxes");
    auto b = backend(2, 7);
    const uint32_t spp = 6;
    ASSERT_TRUE(b->render_samples(spp).ok());
    std::vector<uint32_t> sums;
    ASSERT_TRUE(b->cost_sums(sums).ok());
    ASSERT_EQ(sums.size(), size_t{settings_.width} * settings_.height);
    RenderSettings rs = settings_;
    rs.seed = 7;
    const Camera camera = make_camera(*view_.settings, rs.width, rs.height);
    uint64_t total = 0, longest = 0;
    for (uint32_t y = 0; y < rs.height; ++y) {
        for (uint32_t x = 0; x < rs.width; ++x) {
            uint32_t rays = 0, units = 0;
            for (uint32_t s = 0; s < spp; ++s) {
                const PixelSample r = render_pixel_sample(view_, camera, rs, x, y, s);
                ASSERT_EQ(path_ray_count(r.path_depth, r.path_flags), r.ray_count) << x << "," << y << " sample " << s;
                const uint32_t escaped = (r.path_flags & kPathEscaped) != 0u ? 1u : 0u;
                ASSERT_LE(escaped, r.ray_count);
                rays += r.ray_count;
                units += (r.ray_count - escaped) * kHitCostUnits + escaped;
            }
            EXPECT_EQ(sums[size_t{y} * rs.width + x], units) << x << "," << y;
            total += rays;
            longest = std::max<uint64_t>(longest, rays);
        }
    }
    EXPECT_EQ(total, b->rays_traced());
    EXPECT_GT(longest, 2u * spp) << "the scene must have paths of several rays";
}

TEST_F(AdaptiveGoalRender, CostWeightedMeanGoalGivesCostlyPixelsFewerSamplesThanTheEqualCostRule) {
    // boxes: sky pixels cost one ray per sample, floor and box pixels several. Against the
    // equal-cost rule (mean-samples), the mean goal's count ratio must fall with the pixel's cost
    // (ideally as cost^(-2/3), times one image-wide factor): compared on the pixels both renders
    // stopped between --min-spp and --spp, the costliest third's mean ratio is below the cheapest
    // third's.
    load("boxes");
    const uint32_t w = settings_.width, h = settings_.height, spp = 1024;
    auto render = [&](app::AdaptiveGoal goal, std::unique_ptr<app::RenderBackend>& b) {
        b = backend(2, 3);
        app::AdaptiveSampler sampler(0.05, 16, w, h, goal);
        run(*b, sampler, spp);
        return counts(*b);
    };
    std::unique_ptr<app::RenderBackend> weighted_b, equal_b;
    const std::vector<float> weighted = render(app::AdaptiveGoal::Mean, weighted_b);
    const std::vector<float> equal = render(app::AdaptiveGoal::MeanSamples, equal_b);
    std::vector<uint32_t> rays;
    ASSERT_TRUE(equal_b->cost_sums(rays).ok());
    std::vector<float> cost;
    std::vector<uint32_t> stops(equal.size());
    for (size_t p = 0; p < equal.size(); ++p) stops[p] = static_cast<uint32_t>(equal[p]);
    app::cost_map(rays, stops, spp, cost);
    std::vector<std::pair<double, double>> by_cost; // (cost, weighted / equal count)
    for (size_t p = 0; p < equal.size(); ++p) {
        const bool inside = weighted[p] > 16.0f && weighted[p] < spp && equal[p] > 16.0f && equal[p] < spp;
        if (inside) by_cost.emplace_back(static_cast<double>(cost[p]), static_cast<double>(weighted[p] / equal[p]));
    }
    ASSERT_GT(by_cost.size(), equal.size() / 3) << "the test needs pixels stopped at many counts";
    std::sort(by_cost.begin(), by_cost.end());
    const size_t third = by_cost.size() / 3;
    double cheap = 0.0, costly = 0.0, cost_cheap = 0.0, cost_costly = 0.0;
    for (size_t i = 0; i < third; ++i) {
        cheap += by_cost[i].second;
        cost_cheap += by_cost[i].first;
        costly += by_cost[by_cost.size() - 1 - i].second;
        cost_costly += by_cost[by_cost.size() - 1 - i].first;
    }
    std::cout << "[ spp      ] weighted / equal-cost counts: cheapest third (cost " << cost_cheap / third << ") "
              << cheap / third << ", costliest third (cost " << cost_costly / third << ") " << costly / third << "\n";
    EXPECT_LT(costly / third, 0.9 * cheap / third);
}

/// Mean of `values` over the pixels in columns [x0, x1) of a `width`-wide image.
double column_mean(const std::vector<float>& values, uint32_t width, uint32_t x0, uint32_t x1) {
    double sum = 0.0;
    size_t n = 0;
    for (size_t p = 0; p < values.size(); ++p) {
        const uint32_t x = static_cast<uint32_t>(p % width);
        if (x >= x0 && x < x1) {
            sum += static_cast<double>(values[p]);
            ++n;
        }
    }
    return sum / static_cast<double>(n);
}

TEST_F(AdaptiveGoalRender, MeanGoalSpendsOnTheNoisyHalfLessThanThePixelGoalAndReachesTheTarget) {
    // Per-sample spread about 3.6 on the noisy half, 0 on the flat one: at E = 0.15 the pixel goal
    // wants (3.6 / E)^2 = 576 samples there; the mean goal lets the noisy half's error be 2E (the
    // flat half's is 0), (M / E)^2 r^(2/3) = 144. Both under the --spp cap of 1024.
    load("flat_noisy");
    const float target = 0.15f;
    const uint32_t w = settings_.width, spp = 1024;
    auto counts_for = [&](app::AdaptiveGoal goal, std::unique_ptr<app::RenderBackend>& b) {
        b = backend(2, 1);
        app::AdaptiveSampler sampler(target, 16, w, settings_.height, goal);
        run(*b, sampler, spp);
        return counts(*b);
    };
    std::unique_ptr<app::RenderBackend> mean_b, pixel_b;
    const std::vector<float> mean = counts_for(app::AdaptiveGoal::Mean, mean_b);
    const std::vector<float> pixel = counts_for(app::AdaptiveGoal::Pixel, pixel_b);
    // Columns clear of the seam, whose windows straddle both walls.
    const double mean_flat = column_mean(mean, w, 0, w / 2 - 2), mean_noisy = column_mean(mean, w, w / 2 + 2, w);
    const double pixel_flat = column_mean(pixel, w, 0, w / 2 - 2), pixel_noisy = column_mean(pixel, w, w / 2 + 2, w);
    std::cout << "[ spp      ] mean goal: flat " << mean_flat << ", noisy " << mean_noisy << "; pixel goal: flat "
              << pixel_flat << ", noisy " << pixel_noisy << "\n";
    EXPECT_EQ(mean_flat, 16.0);
    EXPECT_EQ(pixel_flat, 16.0);
    EXPECT_GT(mean_noisy, 2.0 * mean_flat);
    EXPECT_LT(mean_noisy, 0.5 * pixel_noisy);

    // The image's mean error from each pixel's spread r (a uniform render's estimate, another seed)
    // and count: mean r / sqrt(n) is the target within the estimate's noise.
    auto ref = backend(2, 99);
    ASSERT_TRUE(ref->render_samples(4096).ok());
    std::vector<float> sum, odd, spread;
    ASSERT_TRUE(ref->radiance_halves(sum, odd).ok());
    app::relative_spread_map(w, settings_.height, sum, odd, {}, 4096, spread);
    std::vector<float> err(spread.size());
    for (size_t p = 0; p < spread.size(); ++p) err[p] = spread[p] / std::sqrt(mean[p]);
    const double mean_err = column_mean(err, w, 0, w);
    std::cout << "[ error    ] mean goal: image mean error " << mean_err << " (target " << target << ")\n";
    EXPECT_GT(mean_err, 0.6 * static_cast<double>(target));
    EXPECT_LT(mean_err, 1.4 * static_cast<double>(target));
}

INSTANTIATE_TEST_SUITE_P(Goals, AdaptiveRender,
                         ::testing::Values(app::AdaptiveGoal::Mean, app::AdaptiveGoal::MeanSamples, app::AdaptiveGoal::Pixel),
                         [](const ::testing::TestParamInfo<app::AdaptiveGoal>& goal) {
                             std::string name = app::adaptive_goal_name(goal.param);
                             std::replace(name.begin(), name.end(), '-', '_'); // test names: no '-'
                             return name;
                         });

} // namespace
TEST_P(AdaptiveRender, DecisionsThinOutAsPixelsStopAndAResumeFromASkippedPointAgrees) {
    load("boxes");
    // Targets at which this scene ends with fewer than 1/16 of its pixels sampling (the pixel
    // goal bounds every pixel's error, so it needs a looser one).
    const double target = GetParam() == app::AdaptiveGoal::Pixel ? 1.0 : 0.1;
    const uint32_t spp = 512, min_spp = 16;
    const uint64_t pixels = uint64_t{settings_.width} * settings_.height;
    auto whole = backend(2, 2);
    app::AdaptiveSampler sw(target, min_spp, settings_.width, settings_.height, GetParam());
    std::vector<uint32_t> decided; // the samples_done of every decision
    uint64_t sampling = pixels;    // pixels still sampling before the pass
    while (whole->samples_done() < spp && !sw.all_stopped()) {
        const uint32_t end = sw.clip_pass(whole->samples_done(), spp);
        EXPECT_EQ(end, std::min(spp, app::next_decision_point(min_spp, whole->samples_done(),
                                                              app::decision_stride(sampling, pixels))));
        ASSERT_TRUE(whole->render_samples(end).ok());
        const uint32_t before = sw.decision_times().decisions;
        ASSERT_TRUE(sw.after_pass(*whole, end).ok());
        if (sw.decision_times().decisions != before) decided.push_back(end);
        sampling = pixels - static_cast<uint64_t>(std::count_if(sw.stopped_at().begin(), sw.stopped_at().end(),
                                                                [](uint32_t s) { return s != 0; }));
    }
    // The first lattice point after a decision that the thinned schedule skipped.
    uint32_t skipped = 0;
    for (size_t i = 0; i + 1 < decided.size() && skipped == 0; ++i) {
        const uint32_t next = app::next_decision_point(min_spp, decided[i]);
        if (next != decided[i + 1]) skipped = next;
    }
    ASSERT_NE(skipped, 0u) << "the render never thinned its decisions (" << decided.size() << " decisions)";

    // Interrupted exactly at the skipped point and resumed from the saved state.
    auto first = backend(1, 2);
    app::AdaptiveSampler sf(target, min_spp, settings_.width, settings_.height, GetParam());
    run(*first, sf, skipped);
    app::AccumulationState state;
    ASSERT_TRUE(first->save_state(state).ok());
    auto second = backend(2, 2);
    ASSERT_TRUE(second->load_state(state).ok());
    app::AdaptiveSampler ss(target, min_spp, settings_.width, settings_.height, GetParam());
    ss.restore(state.stopped_at);
    run(*second, ss, spp);
    EXPECT_EQ(sw.stopped_at(), ss.stopped_at());
    test::expect_same_outputs(*whole, *second);
    EXPECT_EQ(sf.decision_times().decisions + ss.decision_times().decisions, decided.size());
}
