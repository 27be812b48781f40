#pragma once
/// \file
/// Small float vector math shared by host and device code. No double, no STL containers.

#include "format/platform.h"

#include <cmath>
#include <math.h> // the unqualified isfinite/fabsf/sqrtf used below (also what nvcc provides)
#include <cstdint>

namespace kiln {

inline constexpr float kPi = 3.14159265358979323846f;
inline constexpr float kInvPi = 0.31830988618379067154f;
inline constexpr float kTwoPi = 6.28318530717958647692f;
inline constexpr float kInfinity = __builtin_huge_valf();
/// Largest float strictly below 1: keeps sample values in [0, 1).
inline constexpr float kOneMinusEpsilon = 0x1.fffffep-1f;

struct Vec2 {
    float x = 0.0f, y = 0.0f;
};

struct Vec3 {
    float x = 0.0f, y = 0.0f, z = 0.0f;

    KILN_HD KILN_INLINE float operator[](int i) const { return i == 0 ? x : (i == 1 ? y : z); }
    KILN_HD KILN_INLINE float& operator[](int i) { return i == 0 ? x : (i == 1 ? y : z); }
};

KILN_HD KILN_INLINE Vec3 make_vec3(const float* p) { return {p[0], p[1], p[2]}; }
KILN_HD KILN_INLINE Vec3 operator+(Vec3 a, Vec3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
KILN_HD KILN_INLINE Vec3 operator-(Vec3 a, Vec3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
KILN_HD KILN_INLINE Vec3 operator-(Vec3 a) { return {-a.x, -a.y, -a.z}; }
KILN_HD KILN_INLINE Vec3 operator*(Vec3 a, Vec3 b) { return {a.x * b.x, a.y * b.y, a.z * b.z}; }
KILN_HD KILN_INLINE Vec3 operator*(Vec3 a, float s) { return {a.x * s, a.y * s, a.z * s}; }
KILN_HD KILN_INLINE Vec3 operator*(float s, Vec3 a) { return {a.x * s, a.y * s, a.z * s}; }
KILN_HD KILN_INLINE Vec3 operator/(Vec3 a, float s) { return a * (1.0f / s); }
KILN_HD KILN_INLINE Vec3 operator/(Vec3 a, Vec3 b) { return {a.x / b.x, a.y / b.y, a.z / b.z}; }
KILN_HD KILN_INLINE Vec3& operator+=(Vec3& a, Vec3 b) { return a = a + b; }
KILN_HD KILN_INLINE Vec3& operator-=(Vec3& a, Vec3 b) { return a = a - b; }
KILN_HD KILN_INLINE Vec3& operator*=(Vec3& a, Vec3 b) { return a = a * b; }
KILN_HD KILN_INLINE Vec3& operator*=(Vec3& a, float s) { return a = a * s; }

KILN_HD KILN_INLINE float dot(Vec3 a, Vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
KILN_HD KILN_INLINE Vec3 cross(Vec3 a, Vec3 b) {
    return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
KILN_HD KILN_INLINE float length_squared(Vec3 a) { return dot(a, a); }
KILN_HD KILN_INLINE float length(Vec3 a) { return sqrtf(dot(a, a)); }
KILN_HD KILN_INLINE Vec3 normalize(Vec3 a) { return a * (1.0f / sqrtf(dot(a, a))); }

/// fminf and fmaxf, inline on the host. glibc's are out-of-line calls on x86-64 (GCC may not expand
/// them while NaNs and signed zeros count), and each call makes its caller spill every live float
/// register: 700 call sites in the CPU renderer. These return what glibc's x86-64 versions return
/// (`minss`/`maxss` on ordered operands, so the second operand when they compare equal, -0 and +0
/// included; the other operand when one is NaN), so CPU images keep their bits; only a signalling
/// NaN operand, which no arithmetic makes, comes back unquieted. Device code keeps the CUDA
/// instructions.
KILN_HD KILN_INLINE float minf(float a, float b) {
#if defined(__CUDA_ARCH__)
    return fminf(a, b);
#else
    return (a < b || b != b) ? a : b;
#endif
}
KILN_HD KILN_INLINE float maxf(float a, float b) {
#if defined(__CUDA_ARCH__)
    return fmaxf(a, b);
#else
    return (a > b || b != b) ? a : b;
#endif
}
KILN_HD KILN_INLINE Vec3 vmin(Vec3 a, Vec3 b) { return {minf(a.x, b.x), minf(a.y, b.y), minf(a.z, b.z)}; }
KILN_HD KILN_INLINE Vec3 vmax(Vec3 a, Vec3 b) { return {maxf(a.x, b.x), maxf(a.y, b.y), maxf(a.z, b.z)}; }
KILN_HD KILN_INLINE Vec3 vabs(Vec3 a) { return {fabsf(a.x), fabsf(a.y), fabsf(a.z)}; }
KILN_HD KILN_INLINE float max_component(Vec3 a) { return maxf(a.x, maxf(a.y, a.z)); }
KILN_HD KILN_INLINE float min_component(Vec3 a) { return minf(a.x, minf(a.y, a.z)); }
KILN_HD KILN_INLINE int max_dimension(Vec3 a) {
    return (a.x > a.y) ? (a.x > a.z ? 0 : 2) : (a.y > a.z ? 1 : 2);
}
KILN_HD KILN_INLINE Vec3 lerp(Vec3 a, Vec3 b, float t) { return a + (b - a) * t; }
KILN_HD KILN_INLINE float luminance(Vec3 c) { return 0.2126f * c.x + 0.7152f * c.y + 0.0722f * c.z; }
KILN_HD KILN_INLINE bool is_black(Vec3 c) { return c.x == 0.0f && c.y == 0.0f && c.z == 0.0f; }
KILN_HD KILN_INLINE bool is_finite(Vec3 c) { return isfinite(c.x) && isfinite(c.y) && isfinite(c.z); }
KILN_HD KILN_INLINE float clampf(float v, float lo, float hi) { return minf(maxf(v, lo), hi); }
KILN_HD KILN_INLINE float saturate(float v) { return clampf(v, 0.0f, 1.0f); }
KILN_HD KILN_INLINE float sqr(float v) { return v * v; }
KILN_HD KILN_INLINE float safe_sqrt(float v) { return sqrtf(maxf(v, 0.0f)); }

/// Reflects v about n (both pointing away from the surface).
KILN_HD KILN_INLINE Vec3 reflect(Vec3 wo, Vec3 n) { return 2.0f * dot(wo, n) * n - wo; }

/// An orthonormal basis around a unit normal (Duff et al. 2017, "Building an Orthonormal Basis,
/// Revisited").
struct Frame {
    Vec3 s, t, n;

    KILN_HD static KILN_INLINE Frame from_normal(Vec3 n) {
        const float sign = copysignf(1.0f, n.z);
        const float a = -1.0f / (sign + n.z);
        const float b = n.x * n.y * a;
        return {{1.0f + sign * n.x * n.x * a, sign * b, -sign * n.x}, {b, sign + n.y * n.y * a, -n.y},
                n};
    }
    KILN_HD KILN_INLINE Vec3 to_local(Vec3 v) const { return {dot(v, s), dot(v, t), dot(v, n)}; }
    KILN_HD KILN_INLINE Vec3 to_world(Vec3 v) const { return s * v.x + t * v.y + n * v.z; }
};

/// Applies a 3x4 row-major affine matrix (format::AnalyticPrimitive layout) to a point.
KILN_HD KILN_INLINE Vec3 transform_point(const float* m, Vec3 p) {
    return {m[0] * p.x + m[1] * p.y + m[2] * p.z + m[3], m[4] * p.x + m[5] * p.y + m[6] * p.z + m[7],
            m[8] * p.x + m[9] * p.y + m[10] * p.z + m[11]};
}
/// Applies the linear part of a 3x4 row-major matrix to a direction.
KILN_HD KILN_INLINE Vec3 transform_vector(const float* m, Vec3 v) {
    return {m[0] * v.x + m[1] * v.y + m[2] * v.z, m[4] * v.x + m[5] * v.y + m[6] * v.z,
            m[8] * v.x + m[9] * v.y + m[10] * v.z};
}
/// Transforms a normal with the inverse-transpose: pass the *inverse* matrix (object_from_world).
KILN_HD KILN_INLINE Vec3 transform_normal(const float* inverse, Vec3 n) {
    return {inverse[0] * n.x + inverse[4] * n.y + inverse[8] * n.z,
            inverse[1] * n.x + inverse[5] * n.y + inverse[9] * n.z,
            inverse[2] * n.x + inverse[6] * n.y + inverse[10] * n.z};
}

} // namespace kiln
