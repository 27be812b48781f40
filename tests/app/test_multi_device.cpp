// MultiDeviceBackend (runtime/app/multi_device.h) over CPU backends standing in for devices: one
// device gives the plain render's bits; several give it within the summation-order bound of
// runtime/app/accumulation.h; its state continues in a plain backend.

#include "format/reader.h"
#include "runtime/app/accumulation.h"
#include "runtime/app/backend.h"
#include "runtime/app/multi_device.h"
#include "runtime/host/scene_loader.h"
#include "tests/backend_test_support.h"
#include "tests/test_support.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <memory>

namespace {

using namespace kiln;

constexpr float kUnitRoundoff = 0x1p-24f;

/// The bound of accumulation.h for n samples, relative to sum|x_i| / n, with the final division.
double summation_bound(uint32_t n) {
    const double u = static_cast<double>(kUnitRoundoff);
    return 2.0 * n * u / (1.0 - n * u) + 4.0 * u;
}

class MultiDeviceTest : public ::testing::Test {
  protected:
    void SetUp() override {
        const Status s = format::KilnFile::open((test::source_dir() / "tests/data/golden_tiny.kiln").string(), file_);
        ASSERT_TRUE(s.ok()) << s.message();
        ASSERT_TRUE(host::make_scene_view(file_, view_).ok());
        settings_.width = 24;
        settings_.height = 16;
        settings_.max_depth = 5;
        settings_.seed = 11;
        options_.kind = "cpu";
        options_.threads = 1;
        options_.aov_mask = host::kAllAovs;
        options_.verbose = false;
    }
    std::unique_ptr<app::RenderBackend> plain() {
        std::unique_ptr<app::RenderBackend> b;
        const Status s = app::make_backend(view_, settings_, options_, b);
        EXPECT_TRUE(s.ok()) << s.message();
        return b;
    }
    std::unique_ptr<app::MultiDeviceBackend> multi(uint32_t devices, uint32_t batches_per_device = 8) {
        std::vector<std::unique_ptr<app::RenderBackend>> d;
        for (uint32_t i = 0; i < devices; ++i) d.push_back(plain());
        return std::make_unique<app::MultiDeviceBackend>(std::move(d), batches_per_device);
    }
    static void render_passes(app::RenderBackend& b, std::initializer_list<uint32_t> ends) {
        for (uint32_t end : ends) ASSERT_TRUE(b.render_samples(end).ok());
    }
    format::KilnFile file_;
    SceneView view_;
    RenderSettings settings_;
    app::BackendOptions options_;
};

using test::bit_identical;

/// Every value of `b` within the bound of `a`; `magnitude`: a bound on |x_i| where the samples are
/// not all of one sign (normals: 1), else 0 (sum|x_i| = |sum x_i|).
void expect_within_bound(const std::vector<float>& a, const std::vector<float>& b, uint32_t n, float magnitude,
                         const char* what) {
    ASSERT_EQ(a.size(), b.size()) << what;
    const double k = summation_bound(n);
    size_t bad = 0;
    for (size_t i = 0; i < a.size(); ++i) {
        const double scale = std::fabs(static_cast<double>(a[i])) + static_cast<double>(magnitude);
        if (std::fabs(static_cast<double>(a[i]) - static_cast<double>(b[i])) > k * scale) ++bad;
    }
    EXPECT_EQ(bad, 0u) << what << ": " << bad << " of " << a.size() << " values outside the bound";
}

TEST_F(MultiDeviceTest, OneDeviceIsBitIdenticalToThePlainRender) {
    auto a = plain();
    auto b = multi(1);
    render_passes(*a, {1, 6, 13});
    render_passes(*b, {1, 6, 13});
    test::expect_same_outputs(*a, *b);
}

TEST_F(MultiDeviceTest, ThreeDevicesGiveThePlainRenderWithinTheSummationBound) {
    constexpr uint32_t kSpp = 24;
    auto a = plain();
    auto b = multi(3);
    render_passes(*a, {kSpp});
    render_passes(*b, {2, 9, kSpp});
    std::vector<float> x, y;
    ASSERT_TRUE(a->mean_radiance(x).ok());
    ASSERT_TRUE(b->mean_radiance(y).ok());
    expect_within_bound(x, y, kSpp, 0.0f, "radiance");
    for (uint32_t i = 0; i < host::kAovCount; ++i) {
        const auto aov = static_cast<host::Aov>(i);
        ASSERT_TRUE(a->mean_aov(aov, x).ok());
        ASSERT_TRUE(b->mean_aov(aov, y).ok());
        if (aov == host::Aov::MaterialId) {
            EXPECT_TRUE(bit_identical(x, y)) << "material ids come from sample 0 alone";
        } else {
            expect_within_bound(x, y, kSpp, aov == host::Aov::Normal ? 1.0f : 0.0f, host::kAovDescs[i].name);
        }
    }
    EXPECT_EQ(a->rays_traced(), b->rays_traced()) << "the same samples were traced";
}

TEST_F(MultiDeviceTest, AnotherSeedIsOutsideTheBound) {
    // The bound check above can fail: a render of other random numbers is far outside it.
    constexpr uint32_t kSpp = 24;
    auto a = plain();
    render_passes(*a, {kSpp});
    settings_.seed = 12;
    auto b = multi(3);
    render_passes(*b, {kSpp});
    std::vector<float> x, y;
    ASSERT_TRUE(a->mean_radiance(x).ok());
    ASSERT_TRUE(b->mean_radiance(y).ok());
    size_t bad = 0;
    for (size_t i = 0; i < x.size(); ++i) {
        if (std::fabs(static_cast<double>(x[i]) - static_cast<double>(y[i])) >
            summation_bound(kSpp) * std::fabs(static_cast<double>(x[i]))) {
            ++bad;
        }
    }
    EXPECT_GT(bad, 0u) << "(pixels of constant radiance, like the background, agree for any seed)";
}

TEST_F(MultiDeviceTest, SavedStateContinuesInAPlainBackend) {
    constexpr uint32_t kSpp = 20;
    auto whole = plain();
    render_passes(*whole, {kSpp});
    auto b = multi(2);
    render_passes(*b, {3, 8});
    app::AccumulationState state;
    ASSERT_TRUE(b->save_state(state).ok());
    EXPECT_EQ(state.samples_done, 8u);
    auto c = plain();
    ASSERT_TRUE(c->load_state(state).ok());
    render_passes(*c, {kSpp});
    std::vector<float> x, y;
    ASSERT_TRUE(whole->mean_radiance(x).ok());
    ASSERT_TRUE(c->mean_radiance(y).ok());
    expect_within_bound(x, y, kSpp, 0.0f, "radiance");
    EXPECT_EQ(whole->rays_traced(), c->rays_traced());

    // And the other way: a plain state continued on two devices.
    auto d = multi(2);
    ASSERT_TRUE(d->load_state(state).ok());
    render_passes(*d, {kSpp});
    ASSERT_TRUE(d->mean_radiance(y).ok());
    expect_within_bound(x, y, kSpp, 0.0f, "radiance");
}

TEST(StateSum, RefusesPartsOfAnotherSize) {
    app::AccumulationState a, b;
    a.radiance.assign(12, 1.0f);
    b.radiance.assign(9, 1.0f);
    app::StateSum sum;
    ASSERT_TRUE(sum.add(a).ok());
    EXPECT_FALSE(sum.add(b).ok());
}

TEST(GpuCount, ParsesAllAndCounts) {
    uint32_t n = 0;
    EXPECT_TRUE(app::parse_gpu_count("all", 4, n).ok());
    EXPECT_EQ(n, 4u);
    EXPECT_TRUE(app::parse_gpu_count("2", 4, n).ok());
    EXPECT_EQ(n, 2u);
    EXPECT_FALSE(app::parse_gpu_count("5", 4, n).ok());
    EXPECT_FALSE(app::parse_gpu_count("0", 4, n).ok());
    EXPECT_FALSE(app::parse_gpu_count("two", 4, n).ok());
    EXPECT_FALSE(app::parse_gpu_count("all", 0, n).ok());
}

} // namespace
