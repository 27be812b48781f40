// Adaptive sampling (runtime/app/adaptive.h, kiln-render --target-noise): the decision points, the
// windowed error, the stopping rule, and renders through the CPU backend: a flat half stops early,
// the adaptive mean agrees with a uniform render within its variance, the rule never stops a pixel
// before --min-spp, renders are deterministic across threads and pass splits, and a checkpoint
// resumes to the uninterrupted result.

#include "runtime/app/adaptive.h"
#include "runtime/app/backend.h"
#include "runtime/app/checkpoint.h"
#include "runtime/core/adaptive.h"
#include "format/reader.h"
#include "runtime/host/scene_loader.h"
#include "tests/backend_test_support.h"
#include "tests/test_support.h"

#include <gtest/gtest.h>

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

// --- Renders through the CPU backend ----------------------------------------------------------
// The scenes are tests/data/scenes/adaptive/NAME.json, compiled to tests/data/adaptive/NAME.kiln
// (kiln-compile NAME.json -o NAME.kiln; kept compiled so this test does not link the compiler):
//  flat_noisy: left half an emitting wall (every sample the same value), right half a diffuse wall
//              lit by a small lamp (noisy);
//  boxes:      a lamp over two boxes and a metal sphere (noise everywhere, of different amounts);
//  rare_light: a dark floor lit only by a tiny lamp, traced with BSDF sampling alone: a pixel's
//              paths reach the lamp rarely, so at 16 spp most pixels have seen no light (a rare
//              caustic's situation).

class AdaptiveRender : public ::testing::Test {
  protected:
    void load(const char* name) {
        dir_ = test::temp_dir(std::string("adaptive-") +
                              ::testing::UnitTest::GetInstance()->current_test_info()->name());
        const std::string path = (test::source_dir() / "tests/data/adaptive" / (std::string(name) + ".kiln")).string();
        Status s = format::KilnFile::open(path, file_);
        ASSERT_TRUE(s.ok()) << s.message();
        s = host::make_scene_view(file_, view_);
        ASSERT_TRUE(s.ok()) << s.message();
        settings_.width = view_.settings->width;
        settings_.height = view_.settings->height;
        settings_.max_depth = view_.settings->max_depth;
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

TEST_F(AdaptiveRender, FlatHalfGetsFewerSamples) {
    load("flat_noisy");
    auto b = backend(2, 1);
    app::AdaptiveSampler sampler(0.02, 16, settings_.width, settings_.height);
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

TEST_F(AdaptiveRender, MeanAgreesWithAUniformRenderWithinItsVariance) {
    load("boxes");
    // Reference: a uniform render of another seed (independent noise), its halves kept.
    auto ref = backend(2, 99);
    ASSERT_TRUE(ref->render_samples(1024).ok());
    auto b = backend(2, 1);
    app::AdaptiveSampler sampler(0.08, 16, settings_.width, settings_.height);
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

TEST_F(AdaptiveRender, RareLightPixelsAreNotStoppedBeforeMinSpp) {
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
    app::AdaptiveSampler sampler(0.5, 64, settings_.width, settings_.height);
    run(*b, sampler, 128, 16);
    for (float v : counts(*b)) EXPECT_GE(v, 64.0f);
}

TEST_F(AdaptiveRender, SameSeedSameCountsForAnyThreadsAndPasses) {
    load("boxes");
    auto a = backend(1, 5);
    auto b = backend(2, 5);
    app::AdaptiveSampler sa(0.1, 16, settings_.width, settings_.height);
    app::AdaptiveSampler sb(0.1, 16, settings_.width, settings_.height);
    run(*a, sa, 200);
    run(*b, sb, 200, 3); // passes of 3 samples, cut at the decision points
    EXPECT_EQ(sa.stopped_at(), sb.stopped_at());
    test::expect_same_outputs(*a, *b);
    EXPECT_GT(app::spp_distribution(sa.stopped_at(), sa.stopped_at().size(), a->samples_done(), 200).stopped_early, 0.1);
}

TEST_F(AdaptiveRender, CheckpointResumeEqualsAnUninterruptedRender) {
    load("boxes");
    auto whole = backend(2, 2);
    app::AdaptiveSampler sw(0.1, 16, settings_.width, settings_.height);
    run(*whole, sw, 300);

    auto first = backend(1, 2);
    app::AdaptiveSampler sf(0.1, 16, settings_.width, settings_.height);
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

    auto second = backend(2, 2);
    ASSERT_TRUE(second->load_state(read.state).ok());
    app::AdaptiveSampler ss(0.1, 16, settings_.width, settings_.height);
    ss.restore(read.state.stopped_at);
    run(*second, ss, 300);
    EXPECT_EQ(sw.stopped_at(), ss.stopped_at());
    test::expect_same_outputs(*whole, *second);
}

} // namespace
