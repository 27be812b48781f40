// The inline minf/maxf (runtime/core/math.h) return the bits fminf/fmaxf return, so the CPU
// renderer's images did not change when they replaced the library calls.

#include "runtime/core/math.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <vector>

namespace kiln {
namespace {

uint32_t bits_of(float f) {
    uint32_t b;
    std::memcpy(&b, &f, sizeof(b));
    return b;
}

/// Zeros of both signs, NaNs of both signs, infinities, denormals, the float extremes and a few
/// ordinary values: every case where minss/maxss, IEEE minNum and a naive comparison can differ.
std::vector<float> edge_values() {
    const float nan = std::numeric_limits<float>::quiet_NaN();
    const float inf = std::numeric_limits<float>::infinity();
    const float denorm = std::numeric_limits<float>::denorm_min();
    const float big = std::numeric_limits<float>::max();
    return {0.0f, -0.0f, nan, -nan, inf, -inf, denorm, -denorm, big, -big, 1.0f, -1.0f, 0.5f, 3.0f, -256.0f};
}

TEST(MathMinMax, SecondOperandWhenEqualOtherOperandWhenNaN) {
    const float nan = std::numeric_limits<float>::quiet_NaN();
    EXPECT_EQ(bits_of(minf(-0.0f, 0.0f)), bits_of(0.0f));
    EXPECT_EQ(bits_of(minf(0.0f, -0.0f)), bits_of(-0.0f));
    EXPECT_EQ(bits_of(maxf(-0.0f, 0.0f)), bits_of(0.0f));
    EXPECT_EQ(bits_of(maxf(0.0f, -0.0f)), bits_of(-0.0f));
    EXPECT_EQ(minf(nan, 2.0f), 2.0f);
    EXPECT_EQ(minf(2.0f, nan), 2.0f);
    EXPECT_EQ(maxf(nan, 2.0f), 2.0f);
    EXPECT_EQ(maxf(2.0f, nan), 2.0f);
    EXPECT_TRUE(std::isnan(minf(nan, nan)));
    EXPECT_TRUE(std::isnan(maxf(nan, nan)));
    EXPECT_EQ(minf(1.0f, 2.0f), 1.0f);
    EXPECT_EQ(maxf(1.0f, 2.0f), 2.0f);
    // offset_ray_origin (ray.h) relies on a NaN normal clamping to the low end.
    EXPECT_EQ(clampf(nan, -256.0f, 256.0f), -256.0f);
}

#if defined(__GLIBC__) && defined(__x86_64__)
TEST(MathMinMax, SameBitsAsGlibcOnEveryPairOfEdgeValues) {
    // Called through volatile pointers so the compiler cannot fold the library calls itself.
    float (*volatile lib_min)(float, float) = ::fminf;
    float (*volatile lib_max)(float, float) = ::fmaxf;
    for (float a : edge_values()) {
        for (float b : edge_values()) {
            EXPECT_EQ(bits_of(minf(a, b)), bits_of(lib_min(a, b))) << "minf(" << a << ", " << b << ")";
            EXPECT_EQ(bits_of(maxf(a, b)), bits_of(lib_max(a, b))) << "maxf(" << a << ", " << b << ")";
        }
    }
}
#endif

} // namespace
} // namespace kiln
