// The CIS 565 reference: renders reference/cornell_reference.json and compares it with
// REFERENCE_cornell.5000samp.png (800x800, 5000 spp) after matching the base code's encoding
// (reference/NOTES.md: values are floor(255 * clamp(v)), linear; add half a level back).
//
// Cheap on 2 cores: we render 200x200 (the same camera) in kBatches independent batches of
// kBatchSpp samples with different seeds; every bound below comes from the measured noise:
//  (a) the global mean ratio ours/reference per channel (reference averaged over 4x4 blocks),
//      over pixels whose reference block has no clipped pixel: level 255 (the light) or level 0
//      (the black frame, where truncation leaves nothing to compare). |ratio - 1| must be
//      within 5 standard errors, the standard error summed from each pixel's batch-to-batch
//      variance. A missing or extra bounce shifts it by ~2%: rendering with DEPTH + 1 must fail.
//      Seeds are fixed, so the outcome is deterministic (no flakiness).
//  (b) the mean relative error over 8x8-pixel blocks of the reference (2x2 of ours), per channel,
//      without blocks holding clipped pixels. Its noise floor is measured, not modelled: half the difference of
//      two independent half-estimates (even vs odd batches) has exactly the variance of our
//      estimate's error and zero mean, so the same metric applied to it is what noise alone gives
//      (path-tracing noise is far too heavy-tailed for a Gaussian formula). Ours must stay within
//      5 standard errors of that floor; a mirrored image and FOVY 40 must be far above it.

#include "tests/runtime/cpu/render_test_support.h"

#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <numbers>

#define STB_IMAGE_STATIC
#define STB_IMAGE_IMPLEMENTATION
#include <stb/stb_image.h>

namespace {

using namespace kiln;

constexpr uint32_t kRefRes = 800;
constexpr uint32_t kRes = 200;
constexpr uint32_t kScale = kRefRes / kRes; // reference pixels per our pixel, per axis
constexpr uint32_t kBatches = 16; // even: split into two halves for the noise floor
constexpr uint32_t kBatchSpp = 8;
constexpr double kSigmas = 5.0;
/// "Far outside": twice the acceptance band above the noise floor.
constexpr double kFarSigmas = 2.0 * kSigmas;

/// The reference averaged down to our resolution, with the variance of each average.
struct Reference {
    std::vector<double> value;     ///< 3 per pixel of ours
    std::vector<double> variance;  ///< of `value`: the truncation's uniform error, 1/12 level^2
    std::vector<uint8_t> clipped; ///< per pixel of ours: a reference pixel at level 0 or 255
};

/// Our estimate: the mean of the batch means and its variance.
struct Estimate {
    std::vector<double> mean;
    std::vector<double> variance;
    std::vector<double> half_difference; ///< (mean of even batches - mean of odd batches) / 2
};

bool load_reference(const std::filesystem::path& png, Reference& ref) {
    int w = 0, h = 0, c = 0;
    unsigned char* data = stbi_load(png.string().c_str(), &w, &h, &c, 3);
    if (!data || w != int(kRefRes) || h != int(kRefRes)) {
        if (data) stbi_image_free(data);
        return false;
    }
    const size_t n = size_t{kRes} * kRes;
    ref.value.assign(n * 3, 0.0);
    ref.variance.assign(n * 3, 0.0);
    ref.clipped.assign(n, 0);
    const double per_block = kScale * kScale;
    const double level_variance = 1.0 / 12.0 / (255.0 * 255.0);
    for (uint32_t y = 0; y < kRefRes; ++y) {
        for (uint32_t x = 0; x < kRefRes; ++x) {
            const size_t p = size_t{y / kScale} * kRes + x / kScale;
            for (int ch = 0; ch < 3; ++ch) {
                const unsigned char level = data[(size_t{y} * kRefRes + x) * 3 + ch];
                ref.value[3 * p + ch] += (level + 0.5) / 255.0 / per_block;
                ref.variance[3 * p + ch] += level_variance / (per_block * per_block);
                if (level == 0 || level == 255) ref.clipped[p] = 1;
            }
        }
    }
    stbi_image_free(data);
    return true;
}

Status render_batches(const SceneView& view, uint32_t max_depth, uint32_t batches, Estimate& out) {
    RenderSettings rs;
    rs.width = kRes;
    rs.height = kRes;
    rs.max_depth = max_depth;
    const size_t n = size_t{kRes} * kRes * 3;
    std::vector<double> sum(n, 0.0), sum_sq(n, 0.0), half(n, 0.0);
    for (uint32_t b = 0; b < batches; ++b) {
        rs.seed = 1000 + b;
        cpu::CpuRenderer r;
        KILN_TRY(r.init(view, rs, {0, 16, 0}));
        KILN_TRY(r.render_samples(kBatchSpp));
        const std::vector<float> m = r.mean_radiance();
        for (size_t i = 0; i < n; ++i) {
            const double v = m[i];
            sum[i] += v;
            sum_sq[i] += v * v;
            half[i] += (b % 2 == 0) ? v : -v;
        }
    }
    out.mean.resize(n);
    out.variance.resize(n);
    out.half_difference.resize(n);
    for (size_t i = 0; i < n; ++i) {
        const double mean = sum[i] / batches;
        const double spread = std::max(0.0, (sum_sq[i] - batches * mean * mean) / (batches - 1));
        out.mean[i] = mean;
        out.variance[i] = spread / batches;
        // (even sum - odd sum) / batches = (mean_even - mean_odd) / 2
        out.half_difference[i] = half[i] / batches;
    }
    return Status::success();
}

Estimate mirrored(const Estimate& e) {
    Estimate m = e;
    for (uint32_t y = 0; y < kRes; ++y) {
        for (uint32_t x = 0; x < kRes; ++x) {
            const size_t from = size_t{y} * kRes + (kRes - 1 - x);
            const size_t to = size_t{y} * kRes + x;
            for (int c = 0; c < 3; ++c) {
                m.mean[3 * to + c] = e.mean[3 * from + c];
                m.variance[3 * to + c] = e.variance[3 * from + c];
                m.half_difference[3 * to + c] = e.half_difference[3 * from + c];
            }
        }
    }
    return m;
}

struct Metrics {
    double ratio[3] = {};       ///< (a) per channel
    double ratio_sigma[3] = {}; ///< standard error of each ratio
    double block_error = 0.0;   ///< (b)
    double block_noise = 0.0;   ///< (b) of noise alone (the half-difference image)
    double block_sigma = 0.0;   ///< standard error of block_error - block_noise
    size_t blocks = 0;          ///< block-channels compared

    double ratio_bound(int c) const { return kSigmas * ratio_sigma[c]; }
    double block_bound() const { return block_noise + kSigmas * block_sigma; }
};

Metrics compare(const Estimate& ours, const Reference& ref) {
    Metrics m;
    const size_t n = size_t{kRes} * kRes;
    for (int c = 0; c < 3; ++c) {
        double o = 0.0, r = 0.0, var = 0.0;
        for (size_t p = 0; p < n; ++p) {
            if (ref.clipped[p]) continue;
            o += ours.mean[3 * p + c];
            r += ref.value[3 * p + c];
            var += ours.variance[3 * p + c] + ref.variance[3 * p + c];
        }
        m.ratio[c] = o / r;
        m.ratio_sigma[c] = std::sqrt(var) / r;
    }
    // Per block-channel: e = |ours - ref| / ref and z = |half difference| / ref. The standard
    // error of mean(e) - mean(z) comes from the spread of e - z over blocks.
    double sum_e = 0.0, sum_z = 0.0, sum_d = 0.0, sum_d2 = 0.0;
    constexpr uint32_t kBlock = 2; // our pixels per block edge: 8x8 reference pixels
    for (uint32_t by = 0; by < kRes / kBlock; ++by) {
        for (uint32_t bx = 0; bx < kRes / kBlock; ++bx) {
            double o[3] = {}, r[3] = {}, z[3] = {};
            bool clipped = false;
            for (uint32_t dy = 0; dy < kBlock; ++dy) {
                for (uint32_t dx = 0; dx < kBlock; ++dx) {
                    const size_t p = size_t{by * kBlock + dy} * kRes + bx * kBlock + dx;
                    clipped = clipped || ref.clipped[p];
                    for (int c = 0; c < 3; ++c) {
                        o[c] += ours.mean[3 * p + c];
                        r[c] += ref.value[3 * p + c];
                        z[c] += ours.half_difference[3 * p + c];
                    }
                }
            }
            if (clipped) continue;
            for (int c = 0; c < 3; ++c) {
                const double e = std::fabs(o[c] - r[c]) / r[c];
                const double zn = std::fabs(z[c]) / r[c];
                sum_e += e;
                sum_z += zn;
                sum_d += e - zn;
                sum_d2 += (e - zn) * (e - zn);
                ++m.blocks;
            }
        }
    }
    const double count = static_cast<double>(m.blocks);
    m.block_error = sum_e / count;
    m.block_noise = sum_z / count;
    const double mean_d = sum_d / count;
    m.block_sigma = std::sqrt(std::max(0.0, (sum_d2 / count - mean_d * mean_d) / (count - 1)));
    return m;
}

void print(const char* name, const Metrics& m) {
    std::cout << "[ reference ] " << name << ": mean ratio R " << m.ratio[0] << " G " << m.ratio[1]
              << " B " << m.ratio[2] << " (bound 1 +- " << m.ratio_bound(0) << ", "
              << m.ratio_bound(1) << ", " << m.ratio_bound(2) << "); 8x8 block rel. error "
              << m.block_error << " (noise alone " << m.block_noise << ", bound "
              << m.block_bound() << ", " << m.blocks << " block-channels)\n";
}

/// The acceptance test of every scene that should reproduce the reference: (a) and (b) above.
void expect_within_bounds(const Metrics& m) {
    for (int c = 0; c < 3; ++c) {
        EXPECT_LT(std::fabs(m.ratio[c] - 1.0), m.ratio_bound(c)) << "channel " << c;
    }
    EXPECT_LT(m.block_error, m.block_bound());
}

TEST(ReferenceImage, CornellMatchesCourseReference) {
    KILN_REQUIRE_ASSETS(assets);
    const auto ref_dir = assets / "seed-scenes/reference";
    Reference ref;
    ASSERT_TRUE(load_reference(ref_dir / "REFERENCE_cornell.5000samp.png", ref));
    const auto dir = test::temp_dir("reference-image");
    test::LoadedScene scene;
    const Status s = test::load_scene(ref_dir / "cornell_reference.json", dir, scene);
    ASSERT_TRUE(s.ok()) << s.message();
    ASSERT_EQ(scene.view.settings->width, kRefRes);
    ASSERT_EQ(scene.view.settings->height, kRefRes);

    const uint32_t depth = scene.view.settings->max_depth;
    Estimate ours;
    ASSERT_TRUE(render_batches(scene.view, depth, kBatches, ours).ok());
    const Metrics m = compare(ours, ref);
    print("ours", m);
    RecordProperty("mean_ratio_r", std::to_string(m.ratio[0]));
    RecordProperty("mean_ratio_g", std::to_string(m.ratio[1]));
    RecordProperty("mean_ratio_b", std::to_string(m.ratio[2]));
    RecordProperty("block_rel_error", std::to_string(m.block_error));
    RecordProperty("block_rel_error_noise", std::to_string(m.block_noise));
    expect_within_bounds(m);

    // The same metrics must reject a mirrored image, a wrong field of view and an extra bounce.
    const Metrics mirror = compare(mirrored(ours), ref);
    print("mirrored", mirror);
    EXPECT_GT(mirror.block_error, mirror.block_noise + kFarSigmas * mirror.block_sigma);

    format::SceneSettings wrong_fov = *scene.view.settings;
    wrong_fov.fovy_degrees = 40.0f;
    SceneView fov_view = scene.view;
    fov_view.settings = &wrong_fov;
    Estimate fov;
    ASSERT_TRUE(render_batches(fov_view, depth, 2, fov).ok());
    const Metrics f = compare(fov, ref);
    print("FOVY 40", f);
    EXPECT_GT(f.block_error, f.block_noise + kFarSigmas * f.block_sigma);

    Estimate deeper;
    ASSERT_TRUE(render_batches(scene.view, depth + 1, kBatches, deeper).ok());
    const Metrics d = compare(deeper, ref);
    print("DEPTH + 1", d);
    // Rejected by the same test ours passes: some channel outside its bound (the walls make
    // red and green gain most from the extra bounce).
    bool rejected = false;
    for (int c = 0; c < 3; ++c) rejected = rejected || std::fabs(d.ratio[c] - 1.0) > d.ratio_bound(c);
    EXPECT_TRUE(rejected) << "an extra bounce went unnoticed";
}

// The image was rendered from the 2015 starter's cornell.txt (reference/NOTES.md); compiled by the
// legacy .txt reader (compiler/scene_txt.h) it must pass the same test. Its lens (DOF_APER 0.001,
// DOF_DIST 6) is kept: the blur is far below a pixel.
TEST(ReferenceImage, LegacyTxtStarterCornellMatchesCourseReference) {
    KILN_REQUIRE_ASSETS(assets);
    Reference ref;
    ASSERT_TRUE(load_reference(assets / "seed-scenes/reference/REFERENCE_cornell.5000samp.png", ref));
    const auto dir = test::temp_dir("reference-image-txt");
    test::LoadedScene scene;
    const Status s = test::load_scene(assets / "seed-scenes/legacy-txt/2015-starter/cornell.txt", dir, scene);
    ASSERT_TRUE(s.ok()) << s.message();
    ASSERT_EQ(scene.view.settings->width, kRefRes);
    ASSERT_EQ(scene.view.settings->height, kRefRes);
    Estimate ours;
    ASSERT_TRUE(render_batches(scene.view, scene.view.settings->max_depth, kBatches, ours).ok());
    const Metrics m = compare(ours, ref);
    print("2015 starter cornell.txt", m);
    expect_within_bounds(m);
}

} // namespace
