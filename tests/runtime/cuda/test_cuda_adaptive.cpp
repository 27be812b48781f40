// Adaptive sampling (kiln-render --target-noise) on the CUDA backend against the CPU backend, as a
// GPU test beside the agreement test: the same decisions from the same sums, so the same per-pixel
// counts where the sums agree (docs/kiln-render.md, "Determinism"), the same image up to the CPU/CUDA
// rounding bound, and the same counts for any split of the render into passes. Needs a CUDA device;
// skips cleanly without one. The scene is tests/data/adaptive/boxes.kiln, found from the current
// directory (a device machine runs this binary in a copy of the repository) or the source tree.

#include "runtime/app/adaptive.h"
#include "runtime/app/backend.h"
#include "runtime/cuda/cuda_renderer.h"
#include "tests/backend_test_support.h"
#include "tests/scene_file_support.h"
#include "tests/test_support.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>

namespace kiln {
namespace {

constexpr const char* kScene = "tests/data/adaptive/boxes.kiln";

std::filesystem::path scene_path() {
    if (std::filesystem::is_regular_file(kScene)) return kScene;
    return test::source_dir() / kScene;
}

class CudaAdaptive : public ::testing::Test {
  protected:
    void SetUp() override {
        std::string why;
        if (cuda::device_count(&why) == 0) GTEST_SKIP() << "no CUDA device: " << why;
        test::open_scene_file(scene_path(), file_, view_, settings_);
        if (HasFatalFailure()) return;
        settings_.seed = 3;
    }
    std::unique_ptr<app::RenderBackend> backend(const char* kind, const char* pipeline = "megakernel",
                                                bool path_regen = true, const char* spread = "auto",
                                                uint32_t spread_buffer = 0, bool adaptive = true,
                                                bool device_decisions = true) {
        app::BackendOptions o;
        o.device_decisions = device_decisions;
        o.path_regen = path_regen;
        o.spread_samples = spread;
        o.spread_buffer_samples = spread_buffer;
        o.kind = kind;
        o.pipeline = pipeline;
        o.verbose = false;
        o.adaptive = adaptive;
        o.hardware_textures = false; // the CPU's sampler on the device: the agreement bound of software texturing
        o.aov_mask = host::aov_bit(host::Aov::Albedo);
        std::unique_ptr<app::RenderBackend> b;
        const Status s = app::make_backend(view_, settings_, o, b);
        EXPECT_TRUE(s.ok()) << s.message();
        return b;
    }
    /// kiln-render's loop: passes of at most `pass` samples, cut at the decision points; then the
    /// sampler's stop words read back from the backend.
    static void run(app::RenderBackend& b, app::AdaptiveSampler& sampler, uint32_t spp, uint32_t pass) {
        while (b.samples_done() < spp && !sampler.all_stopped()) {
            const uint32_t end = sampler.clip_pass(b.samples_done(), std::min(spp, b.samples_done() + pass));
            ASSERT_TRUE(b.render_samples(end).ok());
            const Status s = sampler.after_pass(b, end);
            ASSERT_TRUE(s.ok()) << s.message();
        }
        const Status s = sampler.sync_stop_words(b);
        ASSERT_TRUE(s.ok()) << s.message();
    }
    app::AdaptiveSampler sampler(app::AdaptiveGoal goal) const {
        return app::AdaptiveSampler(0.05, 16, settings_.width, settings_.height, goal);
    }
    format::KilnFile file_;
    SceneView view_;
    RenderSettings settings_;
};

// Every goal, both CUDA pipelines: per-pixel counts equal the CPU's on all but the pixels whose
// error sits on the threshold (at most 1 %), and the image differs from the CPU's by no more than
// the agreement bound (1e-3 of its mean) on the pixels with equal counts.
TEST_F(CudaAdaptive, CountsAndImageMatchTheCpuUnderEveryGoal) {
    constexpr uint32_t kSpp = 256;
    for (const app::AdaptiveGoal goal : {app::AdaptiveGoal::Mean, app::AdaptiveGoal::MeanSamples, app::AdaptiveGoal::Pixel}) {
        SCOPED_TRACE(app::adaptive_goal_name(goal));
        auto cpu_b = backend("cpu");
        app::AdaptiveSampler cpu_s = sampler(goal);
        run(*cpu_b, cpu_s, kSpp, 1024);
        std::vector<float> cpu_img, cpu_spp;
        ASSERT_TRUE(cpu_b->mean_radiance(cpu_img).ok());
        ASSERT_TRUE(cpu_b->mean_aov(host::Aov::Spp, cpu_spp).ok());
        for (const char* pipeline : {"megakernel", "wavefront"}) {
            SCOPED_TRACE(pipeline);
            auto gpu_b = backend("cuda", pipeline);
            app::AdaptiveSampler gpu_s = sampler(goal);
            run(*gpu_b, gpu_s, kSpp, 1024);
            std::vector<float> gpu_img, gpu_spp;
            ASSERT_TRUE(gpu_b->mean_radiance(gpu_img).ok());
            ASSERT_TRUE(gpu_b->mean_aov(host::Aov::Spp, gpu_spp).ok());
            ASSERT_EQ(cpu_spp.size(), gpu_spp.size());
            ASSERT_EQ(cpu_img.size(), gpu_img.size());
            size_t differing = 0;
            double diff = 0.0, sum = 0.0;
            for (size_t p = 0; p < cpu_spp.size(); ++p) {
                for (int c = 0; c < 3; ++c) ASSERT_TRUE(std::isfinite(gpu_img[3 * p + c])) << "pixel " << p;
                if (cpu_spp[p] != gpu_spp[p]) {
                    ++differing;
                    continue;
                }
                for (int c = 0; c < 3; ++c) {
                    diff += std::fabs(double(cpu_img[3 * p + c]) - double(gpu_img[3 * p + c]));
                    sum += std::fabs(double(cpu_img[3 * p + c]));
                }
            }
            const double share = double(differing) / double(cpu_spp.size());
            const double relative = sum > 0.0 ? diff / sum : 0.0;
            std::printf("adaptive %-12s %-10s counts differ on %.2f%% of pixels, relative image difference %.3g\n",
                        app::adaptive_goal_name(goal), pipeline, 100.0 * share, relative);
            EXPECT_LE(share, 0.01) << "the decisions are the CPU's from the same sums";
            EXPECT_LT(relative, 1e-3);
            // Some pixels stopped early: the test would pass for uniform sampling otherwise.
            EXPECT_LT(*std::min_element(gpu_spp.begin(), gpu_spp.end()), float(kSpp));
        }
    }
}

// The same seed gives the same counts and image bit for bit for any split into passes, and with
// path regeneration on or off (kiln-render's --path-regen: each lane's next sample starts early).
TEST_F(CudaAdaptive, SameCountsForAnyPassSplitAndPathRegeneration) {
    for (const char* pipeline : {"megakernel", "wavefront"}) {
        SCOPED_TRACE(pipeline);
        auto whole = backend("cuda", pipeline);
        auto split = backend("cuda", pipeline);
        app::AdaptiveSampler sw = sampler(app::AdaptiveGoal::Mean);
        app::AdaptiveSampler ss = sampler(app::AdaptiveGoal::Mean);
        run(*whole, sw, 200, 1024);
        run(*split, ss, 200, 3); // passes of 3 samples, cut at the decision points
        EXPECT_EQ(sw.stopped_at(), ss.stopped_at());
        test::expect_same_outputs(*whole, *split);
    }
    auto regen = backend("cuda", "megakernel", true);
    auto no_regen = backend("cuda", "megakernel", false);
    app::AdaptiveSampler sr = sampler(app::AdaptiveGoal::Mean);
    app::AdaptiveSampler sn = sampler(app::AdaptiveGoal::Mean);
    run(*regen, sr, 200, 1024);
    run(*no_regen, sn, 200, 1024);
    EXPECT_EQ(sr.stopped_at(), sn.stopped_at());
    test::expect_same_outputs(*regen, *no_regen);
}

// The rule on the device (runtime/cuda/adaptive_decisions.cu) makes the host rule's decisions from
// the same sums: a render deciding on the device and one reading its sums back to the host's rule
// give the same stop words and outputs bit for bit, under every goal, on an image of several
// 4096-pixel blocks (the last one partial) so the mean goals' block and lane sums are exercised.
TEST_F(CudaAdaptive, DeviceDecisionsEqualTheHostRuleOnTheSameSums) {
    settings_.width = 160;
    settings_.height = 120;
    for (const app::AdaptiveGoal goal : {app::AdaptiveGoal::Mean, app::AdaptiveGoal::MeanSamples, app::AdaptiveGoal::Pixel}) {
        for (const char* pipeline : {"megakernel", "wavefront"}) {
            SCOPED_TRACE(std::string(app::adaptive_goal_name(goal)) + " " + pipeline);
            auto device = backend("cuda", pipeline, true, "auto", 0, true, true);
            auto host = backend("cuda", pipeline, true, "auto", 0, true, false);
            app::AdaptiveSampler sd(0.05, 16, settings_.width, settings_.height, goal);
            app::AdaptiveSampler sh(0.05, 16, settings_.width, settings_.height, goal);
            run(*device, sd, 256, 64);
            run(*host, sh, 256, 64);
            EXPECT_EQ(sd.decision_times().on_device, sd.decision_times().decisions);
            EXPECT_EQ(sh.decision_times().on_device, 0u);
            EXPECT_GT(sd.decision_times().decisions, 10u);
            EXPECT_EQ(sd.stopped_at(), sh.stopped_at());
            test::expect_same_outputs(*device, *host);
            EXPECT_EQ(device->samples_traced(), host->samples_traced());
            const app::SppDistribution d = app::spp_distribution(sd.stopped_at(), sd.stopped_at().size(),
                                                                 device->samples_done(), 256);
            EXPECT_GT(d.stopped_early, 0.05) << "the test needs pixels stopped at many counts";
            EXPECT_LT(d.min, d.max);
        }
    }
}

// Spread samples (--spread-samples on: a thread per pixel and sample, then each pixel's samples
// added in index order) give the one-thread-per-pixel kernel's sums bit for bit, uniform and
// adaptive (where the pixels still sampling change after every decision), with results buffers so
// small that a pass takes several launches: 1000 samples (2 samples of the 384 pixels per launch)
// and 100 (a slice of 100 pixels, one sample, per launch).
TEST_F(CudaAdaptive, SpreadSamplesGiveTheSameSums) {
    for (const bool adaptive : {true, false}) {
        SCOPED_TRACE(adaptive ? "adaptive" : "uniform");
        auto per_pixel = backend("cuda", "megakernel", true, "off", 0, adaptive);
        app::AdaptiveSampler sp = sampler(app::AdaptiveGoal::Mean);
        if (adaptive) {
            run(*per_pixel, sp, 200, 7);
        } else {
            for (uint32_t end : {3u, 10u, 50u}) ASSERT_TRUE(per_pixel->render_samples(end).ok());
        }
        for (const uint32_t buffer : {1000u, 100u, 0u}) {
            SCOPED_TRACE(buffer);
            auto spread = backend("cuda", "megakernel", true, "on", buffer, adaptive);
            app::AdaptiveSampler ss = sampler(app::AdaptiveGoal::Mean);
            if (adaptive) {
                run(*spread, ss, 200, 7);
                EXPECT_EQ(sp.stopped_at(), ss.stopped_at());
            } else {
                for (uint32_t end : {3u, 10u, 50u}) ASSERT_TRUE(spread->render_samples(end).ok());
            }
            test::expect_same_outputs(*per_pixel, *spread);
        }
    }
    // The adaptive render stopped some pixels early: the test covers a shrinking pixel list.
    auto b = backend("cuda", "megakernel", true, "on", 1000, true);
    app::AdaptiveSampler s = sampler(app::AdaptiveGoal::Mean);
    run(*b, s, 200, 7);
    std::vector<float> counts;
    ASSERT_TRUE(b->mean_aov(host::Aov::Spp, counts).ok());
    EXPECT_LT(*std::min_element(counts.begin(), counts.end()), 200.0f);
}

} // namespace
} // namespace kiln
