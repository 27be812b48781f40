#pragma once
/// \file
/// Comparisons of two RenderBackends' outputs for the app-level tests (checkpoint, multi-device).

#include "runtime/app/backend.h"
#include "runtime/host/aov.h"

#include <gtest/gtest.h>

#include <cstring>
#include <vector>

namespace kiln::test {

inline bool bit_identical(const std::vector<float>& a, const std::vector<float>& b) {
    return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0;
}

/// Radiance, every AOV, rays and samples of `a` and `b` are the same, bit for bit.
inline void expect_same_outputs(const app::RenderBackend& a, const app::RenderBackend& b) {
    std::vector<float> x, y;
    ASSERT_TRUE(a.mean_radiance(x).ok());
    ASSERT_TRUE(b.mean_radiance(y).ok());
    EXPECT_TRUE(bit_identical(x, y));
    for (uint32_t i = 0; i < host::kAovCount; ++i) {
        ASSERT_TRUE(a.mean_aov(static_cast<host::Aov>(i), x).ok());
        ASSERT_TRUE(b.mean_aov(static_cast<host::Aov>(i), y).ok());
        EXPECT_TRUE(bit_identical(x, y)) << host::kAovDescs[i].name;
    }
    EXPECT_EQ(a.rays_traced(), b.rays_traced());
    EXPECT_EQ(a.samples_traced(), b.samples_traced());
}

} // namespace kiln::test
