#pragma once
/// \file
/// Rays and hit records shared by traversal, shading and both backends.

#include "format/platform.h"
#include "runtime/core/math.h"

#include <cstdint>

namespace kiln {

struct Ray {
    Vec3 origin;
    float t_max = kInfinity;
    Vec3 direction; ///< not necessarily unit length
    /// Seeds the stochastic coverage test of alpha-blended surfaces (runtime/core/alpha.h): one value
    /// per ray, so a closest-hit and an any-hit query of the same ray agree on every surface.
    uint32_t alpha_seed = 0;
};

/// Hit::kind values.
enum class HitKind : uint32_t {
    None = 0,
    Triangle = 1,
    Analytic = 2,
};

/// Hit::instance of a primitive that is not in an instanced mesh.
inline constexpr uint32_t kNoInstance = 0xffffffffu;

/// The closest hit found by traversal; shading data is computed from it afterwards.
struct Hit {
    float t = kInfinity;
    uint32_t kind = static_cast<uint32_t>(HitKind::None);
    uint32_t primitive = 0; ///< index into TrianglePositions or AnalyticPrimitives
    float u = 0.0f;         ///< triangle barycentrics (weights of p1 and p2)
    float v = 0.0f;
    /// The Instances entry whose mesh holds the triangle (its positions are then object-space), or
    /// kNoInstance.
    uint32_t instance = kNoInstance;

    KILN_HD KILN_INLINE bool valid() const { return kind != static_cast<uint32_t>(HitKind::None); }
};

/// Traversal counters (for the BVH heat map and statistics).
struct TraversalStats {
    uint32_t nodes_visited = 0;
    uint32_t primitives_tested = 0;
};

} // namespace kiln

namespace kiln {

/// Moves a ray origin off a surface along the geometric normal by an amount that scales with the
/// magnitude of the position, so it works at every scene scale (Wächter and Binder, "A Fast and
/// Robust Method for Avoiding Self-Intersection", Ray Tracing Gems, 2019). `n` is the geometric
/// normal on the side the new ray leaves from.
KILN_HD KILN_INLINE Vec3 offset_ray_origin(Vec3 p, Vec3 n) {
    constexpr float kOrigin = 1.0f / 32.0f;
    constexpr float kFloatScale = 1.0f / 65536.0f;
    constexpr float kIntScale = 256.0f;
    // Clamped (a NaN becomes -256) so a degenerate normal from a hostile file cannot make the
    // float-to-int conversion undefined; a unit normal is unchanged.
    const int ix = static_cast<int>(clampf(kIntScale * n.x, -kIntScale, kIntScale));
    const int iy = static_cast<int>(clampf(kIntScale * n.y, -kIntScale, kIntScale));
    const int iz = static_cast<int>(clampf(kIntScale * n.z, -kIntScale, kIntScale));
    auto shift = [](float v, int i) {
        // Unsigned arithmetic: the same bits as the signed form where that is defined, and defined
        // wrap-around near the ends of the range (tiny negative denormals; the result is then unused).
        uint32_t bits;
        __builtin_memcpy(&bits, &v, sizeof(bits));
        bits += static_cast<uint32_t>((v < 0.0f) ? -i : i);
        float out;
        __builtin_memcpy(&out, &bits, sizeof(out));
        return out;
    };
    const Vec3 p_int{shift(p.x, ix), shift(p.y, iy), shift(p.z, iz)};
    return {fabsf(p.x) < kOrigin ? p.x + kFloatScale * n.x : p_int.x,
            fabsf(p.y) < kOrigin ? p.y + kFloatScale * n.y : p_int.y,
            fabsf(p.z) < kOrigin ? p.z + kFloatScale * n.z : p_int.z};
}

} // namespace kiln
