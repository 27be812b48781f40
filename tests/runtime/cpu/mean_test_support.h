#pragma once
/// \file
/// Comparing two renders in mean: per-pixel luminance estimators of a kStatRes x kStatRes render
/// and z-scores of the difference of their means over blocks of pixels, with bounds from the
/// per-pixel sample variance (test_nee: NEE+MIS against BSDF sampling; test_instanced_render: an
/// instanced scene against the same scene flattened).

#include "runtime/core/integrator.h"
#include "tests/runtime/core/stat_test_support.h"
#include "tests/runtime/cpu/render_test_support.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

namespace kiln::test {

inline constexpr uint32_t kStatRes = 16;

/// Per-pixel estimators of the luminance of one render at kStatRes x kStatRes.
inline std::vector<MeanEstimator> render_stats(const LoadedScene& scene, IntegratorMode mode, uint32_t spp,
                                               uint32_t depth, uint32_t seed) {
    RenderSettings rs;
    rs.width = kStatRes;
    rs.height = kStatRes;
    rs.max_depth = depth;
    rs.seed = seed;
    rs.integrator = static_cast<uint32_t>(mode);
    const Camera camera = make_camera(*scene.view.settings, kStatRes, kStatRes);
    std::vector<MeanEstimator> px(kStatRes * kStatRes);
    for (uint32_t y = 0; y < kStatRes; ++y)
        for (uint32_t x = 0; x < kStatRes; ++x)
            for (uint32_t s = 0; s < spp; ++s) {
                const PixelSample p = render_pixel_sample(scene.view, camera, rs, x, y, s);
                px[y * kStatRes + x].add(double(luminance(p.radiance)));
            }
    return px;
}

/// z-score of the difference of the means over pixels [x0, x1) x [y0, y1).
inline double block_z(const std::vector<MeanEstimator>& a, const std::vector<MeanEstimator>& b, uint32_t x0, uint32_t x1,
                      uint32_t y0, uint32_t y1, double& mean_a, double& mean_b) {
    double ma = 0.0, mb = 0.0, va = 0.0, vb = 0.0;
    double n = 0.0;
    for (uint32_t y = y0; y < y1; ++y)
        for (uint32_t x = x0; x < x1; ++x) {
            const MeanEstimator& pa = a[y * kStatRes + x];
            const MeanEstimator& pb = b[y * kStatRes + x];
            ma += pa.mean();
            mb += pb.mean();
            va += pa.variance() / double(pa.count());
            vb += pb.variance() / double(pb.count());
            n += 1.0;
        }
    mean_a = ma / n;
    mean_b = mb / n;
    const double se = std::sqrt(va + vb) / n;
    return se > 0.0 ? (mean_a - mean_b) / se : (mean_a == mean_b ? 0.0 : 1e9);
}

/// 16 blocks of 4 x 4 pixels and the whole image: 17 comparisons, each at |z| < 4.5 (two-sided
/// p = 7e-6, so about 1e-4 for the set). `ma` and `mb` receive the whole-image means.
inline void expect_means_agree(const std::vector<MeanEstimator>& nee, const std::vector<MeanEstimator>& bsdf,
                               const std::string& name, double& ma, double& mb) {
    for (uint32_t by = 0; by < 4; ++by)
        for (uint32_t bx = 0; bx < 4; ++bx) {
            const double z = block_z(nee, bsdf, bx * 4, bx * 4 + 4, by * 4, by * 4 + 4, ma, mb);
            EXPECT_LT(std::fabs(z), 4.5) << name << " block (" << bx << ", " << by << "): NEE " << ma << " BSDF " << mb;
        }
    const double z = block_z(nee, bsdf, 0, kStatRes, 0, kStatRes, ma, mb);
    EXPECT_LT(std::fabs(z), 4.5) << name << ": NEE mean " << ma << ", BSDF mean " << mb;
    EXPECT_GT(ma, 0.0);
}

} // namespace kiln::test
