#pragma once
/// \file
/// Equirectangular environment maps baked by kiln-compile (format::EnvironmentMap): radiance
/// lookup (bilinear, trilinear over the mip chain for camera rays), and importance sampling of the
/// baked piecewise-constant distribution over level 0 with its solid-angle density. The layout and
/// conventions are in format/SPEC.md ("Environments"); the method is the 2D piecewise-constant
/// sampling of Pharr, Jakob and Humphreys, "Physically Based Rendering", 4th ed., sec. A.5.2 with
/// the sin(theta) factor of the equirectangular map (sec. 12.5.2).

#include "format/kiln_format.h"
#include "format/platform.h"
#include "runtime/core/math.h"
#include "runtime/core/scene_view.h"

#include <cstdint>

namespace kiln {

/// RenderSettings::environment value meaning "the map flagged kEnvironmentDefault, if any".
inline constexpr uint32_t kEnvironmentSceneDefault = 0xfffffffeu;

/// The map a render uses: `index` is an Environments index, kEnvironmentSceneDefault or
/// format::kNone (no environment). nullptr when there is none.
KILN_HD KILN_INLINE const format::EnvironmentMap* active_environment(const SceneView& scene, uint32_t index) {
    if (index == kEnvironmentSceneDefault) index = scene.default_environment;
    if (scene.environments == nullptr || index >= scene.environment_count) return nullptr;
    return &scene.environments[index];
}

/// Map-frame direction of a world direction (the rotation is orthonormal: its inverse is its
/// transpose).
KILN_HD KILN_INLINE Vec3 environment_from_world(const format::EnvironmentMap& env, Vec3 w) {
    const float* m = env.world_from_env;
    return {m[0] * w.x + m[3] * w.y + m[6] * w.z, m[1] * w.x + m[4] * w.y + m[7] * w.z,
            m[2] * w.x + m[5] * w.y + m[8] * w.z};
}

KILN_HD KILN_INLINE Vec3 world_from_environment(const format::EnvironmentMap& env, Vec3 d) {
    const float* m = env.world_from_env;
    return {m[0] * d.x + m[1] * d.y + m[2] * d.z, m[3] * d.x + m[4] * d.y + m[5] * d.z,
            m[6] * d.x + m[7] * d.y + m[8] * d.z};
}

/// (u, v) in [0, 1]^2 of a unit map-frame direction: u = phi / 2pi, v = theta / pi.
KILN_HD KILN_INLINE Vec2 environment_uv(Vec3 d) {
    float phi = atan2f(d.z, d.x);
    if (phi < 0.0f) phi += kTwoPi;
    const float theta = acosf(clampf(d.y, -1.0f, 1.0f));
    return {clampf(phi * (1.0f / kTwoPi), 0.0f, 1.0f), clampf(theta * kInvPi, 0.0f, 1.0f)};
}

/// The unit map-frame direction of (u, v); `sin_theta` receives sin(pi v).
KILN_HD KILN_INLINE Vec3 environment_direction(Vec2 uv, float& sin_theta) {
    const float theta = uv.y * kPi;
    const float phi = uv.x * kTwoPi;
    sin_theta = sinf(theta);
    return {sin_theta * cosf(phi), cosf(theta), sin_theta * sinf(phi)};
}

KILN_HD KILN_INLINE const float* environment_floats(const SceneView& scene, uint64_t offset) {
    return reinterpret_cast<const float*>(scene.environment_data + offset);
}

/// Texel (x, y) of mip level `level` (no intensity applied); x wraps, y clamps.
KILN_HD KILN_INLINE Vec3 environment_texel(const SceneView& scene, const format::EnvironmentMap& env,
                                           uint32_t level, int x, int y) {
    const int w = static_cast<int>(format::mip_extent(env.width, level));
    const int h = static_cast<int>(format::mip_extent(env.height, level));
    x %= w;
    if (x < 0) x += w;
    y = y < 0 ? 0 : (y >= h ? h - 1 : y);
    const float* p = environment_floats(scene, env.mip_offsets[level]) + 3 * (y * w + x);
    return {p[0], p[1], p[2]};
}

/// Bilinear lookup of level `level` at (u, v), texel centres at ((i + 0.5) / w, (j + 0.5) / h).
KILN_HD KILN_INLINE Vec3 environment_bilinear(const SceneView& scene, const format::EnvironmentMap& env,
                                              uint32_t level, Vec2 uv) {
    const float x = uv.x * static_cast<float>(format::mip_extent(env.width, level)) - 0.5f;
    const float y = uv.y * static_cast<float>(format::mip_extent(env.height, level)) - 0.5f;
    const float fx0 = floorf(x), fy0 = floorf(y);
    const float tx = x - fx0, ty = y - fy0;
    const int x0 = static_cast<int>(fx0), y0 = static_cast<int>(fy0);
    const Vec3 a = lerp(environment_texel(scene, env, level, x0, y0), environment_texel(scene, env, level, x0 + 1, y0), tx);
    const Vec3 b = lerp(environment_texel(scene, env, level, x0, y0 + 1),
                        environment_texel(scene, env, level, x0 + 1, y0 + 1), tx);
    return lerp(a, b, ty);
}

/// Radiance arriving from world direction `w` (unit), intensity applied. `lod` selects the mip
/// level (0 = full resolution; fractional values blend two levels).
KILN_HD KILN_INLINE Vec3 environment_radiance(const SceneView& scene, const format::EnvironmentMap& env, Vec3 w,
                                              float lod = 0.0f) {
    const Vec2 uv = environment_uv(environment_from_world(env, w));
    const float max_level = static_cast<float>(env.mip_count - 1u);
    const float l = clampf(lod, 0.0f, max_level);
    const uint32_t l0 = static_cast<uint32_t>(l);
    const float t = l - static_cast<float>(l0);
    Vec3 c = environment_bilinear(scene, env, l0, uv);
    if (t > 0.0f && l0 + 1u < env.mip_count) c = lerp(c, environment_bilinear(scene, env, l0 + 1u, uv), t);
    return c * env.intensity;
}

/// The mip level whose texels match a pixel of `pixel_angle` radians (at the equator).
KILN_HD KILN_INLINE float environment_lod(const format::EnvironmentMap& env, float pixel_angle) {
    const float texel_angle = kTwoPi / static_cast<float>(env.width);
    return pixel_angle > texel_angle ? log2f(pixel_angle / texel_angle) : 0.0f;
}

/// Index i in [0, n) with cdf[i] <= u < cdf[i + 1], for cdf[0] = 0 <= u < cdf[n] = 1. Never returns
/// a cell of zero width.
KILN_HD KILN_INLINE uint32_t cdf_find(const float* cdf, uint32_t n, float u) {
    uint32_t lo = 0, hi = n;
    while (hi - lo > 1u) {
        const uint32_t mid = lo + (hi - lo) / 2u;
        if (cdf[mid] <= u) lo = mid;
        else hi = mid;
    }
    return lo;
}

/// A direction drawn from the baked distribution.
struct EnvironmentSample {
    Vec3 wi;          ///< world space, unit
    float pdf = 0.0f; ///< solid-angle density of the map's distribution (selection not included)
    bool valid = false;
};

/// Solid-angle density of environment_sample for world direction `w` (unit).
KILN_HD KILN_INLINE float environment_pdf(const SceneView& scene, const format::EnvironmentMap& env, Vec3 w) {
    const Vec3 d = environment_from_world(env, w);
    const Vec2 uv = environment_uv(d);
    const float sin_theta = sqrtf(maxf(0.0f, d.x * d.x + d.z * d.z));
    if (!(sin_theta > 0.0f)) return 0.0f;
    const uint32_t i = static_cast<uint32_t>(minf(uv.x * static_cast<float>(env.width), static_cast<float>(env.width - 1u)));
    const uint32_t j = static_cast<uint32_t>(minf(uv.y * static_cast<float>(env.height), static_cast<float>(env.height - 1u)));
    const float* marginal = environment_floats(scene, env.marginal_offset);
    const float* row = environment_floats(scene, env.conditional_offset) + uint64_t{j} * (env.width + 1u);
    const float p_cell = (marginal[j + 1u] - marginal[j]) * (row[i + 1u] - row[i]);
    return p_cell * static_cast<float>(env.width) * static_cast<float>(env.height) / (2.0f * kPi * kPi * sin_theta);
}

/// Draws a direction with density environment_pdf: a row by the marginal CDF, a column by the
/// row's conditional CDF, uniform within the cell in (u, v).
KILN_HD KILN_INLINE EnvironmentSample environment_sample(const SceneView& scene, const format::EnvironmentMap& env,
                                                         float u0, float u1) {
    EnvironmentSample s;
    const float* marginal = environment_floats(scene, env.marginal_offset);
    const uint32_t j = cdf_find(marginal, env.height, u1);
    const float* row = environment_floats(scene, env.conditional_offset) + uint64_t{j} * (env.width + 1u);
    const uint32_t i = cdf_find(row, env.width, u0);
    const float pm = marginal[j + 1u] - marginal[j];
    const float pc = row[i + 1u] - row[i];
    if (!(pm > 0.0f) || !(pc > 0.0f)) return s;
    const float fv = clampf((u1 - marginal[j]) / pm, 0.0f, kOneMinusEpsilon);
    const float fu = clampf((u0 - row[i]) / pc, 0.0f, kOneMinusEpsilon);
    const Vec2 uv{(static_cast<float>(i) + fu) / static_cast<float>(env.width),
                  (static_cast<float>(j) + fv) / static_cast<float>(env.height)};
    float sin_theta;
    const Vec3 d = environment_direction(uv, sin_theta);
    if (!(sin_theta > 0.0f)) return s;
    s.wi = normalize(world_from_environment(env, d));
    // The density of the direction the integrator evaluates (environment_pdf) rather than of the
    // cell drawn, so both agree even where float rounding moves a point across a cell edge.
    s.pdf = environment_pdf(scene, env, s.wi);
    s.valid = s.pdf > 0.0f;
    return s;
}

} // namespace kiln
