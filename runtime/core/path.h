#pragma once
/// \file
/// One path's state and the stages that advance it by one intersection: the CPU megakernel
/// (render_pixel_sample) loops over them, a CUDA wavefront runs each stage as its own kernel over a
/// queue of PathStates. Every stage is a pure function of the state, the scene and the settings.
///
/// Conventions (docs/integrator.md): `depth` counts ray-surface intersections, the camera ray's hit
/// included; light found at intersection max_depth still counts and the path ends there. Russian
/// roulette from rr_start_depth intersections on (0 = off), survival min(1, max throughput), and
/// the survivors' throughput is divided by it (unbiased). Misses return the environment (black
/// without one). The default integrator adds next-event estimation with MIS (nee.h) at every
/// non-delta vertex; IntegratorMode::Bsdf finds light by BSDF sampling alone (the reference).

#include "format/kiln_format.h"
#include "format/platform.h"
#include "runtime/core/bsdf.h"
#include "runtime/core/camera.h"
#include "runtime/core/environment.h"
#include "runtime/core/light_sample.h"
#include "runtime/core/math.h"
#include "runtime/core/nee.h"
#include "runtime/core/ray.h"
#include "runtime/core/rng.h"
#include "runtime/core/scene_view.h"
#include "runtime/core/shading.h"
#include "runtime/core/surface.h"
#include "runtime/core/traverse.h"
#include "runtime/core/scene_query.h"

#include <cstdint>

namespace kiln {

/// RenderSettings::integrator values.
enum class IntegratorMode : uint32_t {
    Path = 0, ///< BSDF sampling plus next-event estimation, combined by MIS (default)
    Bsdf = 1, ///< BSDF sampling only: emitters and the environment are found by chance
};

/// Per-render parameters (from the scene's defaults and the command line).
struct RenderSettings {
    uint32_t width = 0;
    uint32_t height = 0;
    uint32_t max_depth = 8;      ///< DEPTH: intersections per path, camera hit included
    uint32_t seed = 0;
    uint32_t rr_start_depth = 3; ///< Russian roulette from this many intersections on; 0 = off
    uint32_t integrator = static_cast<uint32_t>(IntegratorMode::Path); ///< IntegratorMode
    /// Environments index, kEnvironmentSceneDefault (the scene's own map) or kNone (black).
    uint32_t environment = kEnvironmentSceneDefault;
};

/// PathState::flags bits.
enum PathFlags : uint32_t {
    kPathActive = 1u << 0,      ///< the path still has a ray to trace
    kPathEscaped = 1u << 1,     ///< ended: the ray missed the scene
    kPathEmitterHit = 1u << 2,  ///< ended: hit an Emitting material
    kPathTruncated = 1u << 3,   ///< ended: reached max_depth intersections
    kPathRoulette = 1u << 4,    ///< ended: killed by Russian roulette
    kPathAbsorbed = 1u << 5,    ///< ended: no BSDF sample (absorbed, below the horizon, black)
    kPathLastDelta = 1u << 6,   ///< the last scattering event was a delta lobe
};

/// Random dimensions of the camera ray: pixel jitter (2) and lens position (2).
inline constexpr uint32_t kCameraDimensions = 4;
/// Random dimensions of one shading event: roulette, lobe choice, direction (2), then the light
/// sample: light pick and point (2). Fixed, so a dimension index never depends on which branch an
/// earlier bounce took (the light dimensions are skipped where no light is sampled).
inline constexpr uint32_t kBounceDimensions = 7;

/// The state of one path between stages.
struct PathState {
    Ray ray;
    Vec3 throughput{1.0f, 1.0f, 1.0f};
    Vec3 radiance;
    uint32_t depth = 0;         ///< intersections found so far
    uint32_t pixel_x = 0;
    uint32_t pixel_y = 0;
    uint32_t sample_index = 0;
    uint32_t rng_dimension = 0; ///< next random dimension to draw
    uint32_t flags = 0;         ///< PathFlags
    RayCone cone;               ///< the ray's cone at its origin (texture level of detail)
    /// BSDF density of the direction of `ray` when the vertex it left also sampled a light (MIS
    /// weights the emission it finds); 0 after the camera, a delta lobe or in Bsdf mode.
    float prev_pdf = 0.0f;

    KILN_HD KILN_INLINE bool active() const { return (flags & kPathActive) != 0u; }
};

/// Closest-hit rays a path traced, from its depth and flags at its end: one per intersection
/// found and the one that missed when it escaped. Equals PixelSample::ray_count of the megakernel
/// form (integrator.h) for every path of a validated file (tests check it): so depth counts the
/// surfaces found, what path_cost_units below weighs, in both pipelines.
KILN_HD KILN_INLINE uint32_t path_ray_count(uint32_t depth, uint32_t flags) {
    return depth + ((flags & kPathEscaped) != 0u ? 1u : 0u);
}

/// What one closest-hit ray that finds a surface weighs in a path's cost, against 1 for the ray
/// that escapes: a hit is shaded, samples a light and traces its shadow ray. Measured on the CPU
/// (1 thread, bench/adaptive_scenes/sky_object.json at 128x128, 256 spp, 2026-12-21): an escape
/// and its environment lookup take 0.19 us; a sample of one hit and one escape takes 1.27-1.29 us
/// on the diffuse and plastic objects, so a hit costs 5-6 escapes where traversal is nearly free.
/// 4 leaves room for scenes whose traversal makes every ray dearer.
inline constexpr uint32_t kHitCostUnits = 4;

/// A path's cost in the units above, from its depth and flags at its end (path_ray_count's rays,
/// each surface found counted kHitCostUnits): what adaptive sampling's mean goal weighs a pixel's
/// samples by (film.h cost_sum, runtime/app/adaptive.h).
KILN_HD KILN_INLINE uint32_t path_cost_units(uint32_t depth, uint32_t flags) {
    return depth * kHitCostUnits + ((flags & kPathEscaped) != 0u ? 1u : 0u);
}

/// The random-number key of a path.
KILN_HD KILN_INLINE RngKey path_rng_key(const RenderSettings& settings, const PathState& state) {
    return {settings.seed, state.pixel_y * settings.width + state.pixel_x, state.sample_index};
}

/// The alpha-coverage seed of the ray a bounce at dimension `dim` spawns (alpha.h). Only alpha-tested
/// scenes read it, so the others skip the hash: 0 there, never looked at.
KILN_HD KILN_INLINE uint32_t path_alpha_seed(const SceneView& scene, const RngKey& key, uint32_t dim) {
    if ((scene.flags & kSceneAlphaTested) == 0u) return 0u;
    return hash4(key.pixel, key.sample_index, key.seed, dim);
}

KILN_HD KILN_INLINE void path_end(PathState& state, uint32_t reason) {
    state.flags = (state.flags & ~kPathActive) | reason;
}

/// Stage 0: the camera ray of pixel (x, y), sample `sample_index`. `alpha_tested`: whether the
/// scene has kSceneAlphaTested; without it nothing reads the ray's alpha seed, which is left 0
/// (path_alpha_seed's rule for the bounces).
KILN_HD KILN_INLINE PathState path_begin(const Camera& camera, const RenderSettings& settings,
                                         uint32_t x, uint32_t y, uint32_t sample_index,
                                         bool alpha_tested = true) {
    PathState s;
    s.pixel_x = x;
    s.pixel_y = y;
    s.sample_index = sample_index;
    const RngKey key = path_rng_key(settings, s);
    const Sample2 jitter = rng_uniform2(key, 0u);
    // camera_ray reads the lens dimensions only through a lens: a pinhole skips their two hashes.
    const Sample2 lens = camera.lens_radius > 0.0f ? rng_uniform2(key, 2u) : Sample2{};
    s.ray = camera_ray(camera, x, y, jitter.x, jitter.y, lens.x, lens.y);
    s.ray.alpha_seed =
        alpha_tested ? hash4(key.pixel, key.sample_index, key.seed, 0x636f7665u) : 0u;
    s.cone.spread = camera.pixel_spread;
    s.rng_dimension = kCameraDimensions;
    s.flags = settings.max_depth > 0u ? kPathActive : kPathTruncated;
    return s;
}

/// Stage 1: closest intersection of the path's ray.
KILN_HD KILN_INLINE bool path_intersect(const SceneView& scene, const PathState& state, Hit& hit,
                                        TraversalStats* stats = nullptr) {
    hit = Hit{};
    return scene_intersect_closest(scene, state.ray, hit, stats); // the tree the scene flags pick (scene_query.h)
}

/// Stage 2 for a miss: adds the environment's radiance (MIS-weighted against its light sample
/// when the last vertex took one; camera rays read the mip level of their pixel footprint) and
/// ends the path.
KILN_HD inline void path_miss(const SceneView& scene, const RenderSettings& settings, PathState& state) {
    const format::EnvironmentMap* env = active_environment(scene, settings.environment);
    if (env != nullptr) {
        const Vec3 w = normalize(state.ray.direction);
        float lod = 0.0f;
        if (state.depth == 0u && scene.settings != nullptr && settings.height > 0u) {
            const float pixel_angle =
                2.0f * tanf(scene.settings->fovy_degrees * (kPi / 180.0f)) / static_cast<float>(settings.height);
            lod = environment_lod(*env, pixel_angle);
        }
        float weight = 1.0f;
        if (state.prev_pdf > 0.0f) {
            weight = power_heuristic(state.prev_pdf,
                                     nee_environment_pdf(scene, light_selection(scene, settings.environment), w));
        }
        state.radiance += state.throughput * environment_radiance(scene, *env, w, lod) * weight;
    }
    path_end(state, kPathEscaped);
}

/// Stage 2 for a hit: adds emission, applies the depth limit and Russian roulette, samples the BSDF
/// and spawns the next ray. `sp` is surface_point(scene, state.ray, hit). `kType` is the material's
/// type when the caller knows it (kAnyMaterialType: read it from the material; see bsdf.h).
/// The material and shading normal at a hit after textures, at the path's ray-cone level of detail.
struct ShadingPoint {
    format::Material material;
    Vec3 shading_normal;
    float distance = 0.0f; ///< from the ray origin to the hit
};

/// Evaluates the textured material of `sp` (a hit of state.ray). sp.material must be valid.
KILN_HD KILN_INLINE ShadingPoint shading_point(const SceneView& scene, const PathState& state,
                                               const SurfacePoint& sp) {
    ShadingPoint s;
    const format::Material& m = scene.materials[sp.material];
    s.distance = length(sp.position - state.ray.origin);
    if (scene.textures.count == 0u && scene.triangle_colors == nullptr) {
        s.material = m;
        s.shading_normal = sp.shading_normal;
        return s;
    }
    const float lod = cone_lod(sp, state.cone, s.distance, normalize(state.ray.direction));
    s.material = textured_material(scene, m, sp, lod, s.shading_normal);
    return s;
}

template <int kType = kAnyMaterialType>
KILN_HD inline void path_shade_at(const SceneView& scene, const RenderSettings& settings, PathState& state,
                                  const SurfacePoint& sp, const ShadingPoint& shading);

template <int kType = kAnyMaterialType>
KILN_HD inline void path_shade(const SceneView& scene, const RenderSettings& settings,
                               PathState& state, const SurfacePoint& sp) {
    if (sp.material >= scene.material_count) {
        path_end(state, kPathAbsorbed);
        return;
    }
    path_shade_at<kType>(scene, settings, state, sp, shading_point(scene, state, sp));
}

/// path_shade with the shading point already evaluated (the camera ray's first hit also feeds the
/// AOVs from it). sp.material is valid.
template <int kType>
KILN_HD inline void path_shade_at(const SceneView& scene, const RenderSettings& settings, PathState& state,
                                  const SurfacePoint& sp, const ShadingPoint& shading) {
    const format::Material& m = shading.material;
    const RngKey key = path_rng_key(settings, state);
    const uint32_t dim = state.rng_dimension;
    state.rng_dimension += kBounceDimensions;
    state.depth += 1u;

    // Emission counts on both faces, for every material; MIS-weighted against the light sample of
    // the previous vertex when it took one.
    const Vec3 emission = make_vec3(m.emission);
    if (!is_black(emission)) {
        float weight = 1.0f;
        if (state.prev_pdf > 0.0f) {
            const LightSelection sel = light_selection(scene, settings.environment);
            weight = power_heuristic(state.prev_pdf, nee_emitter_pdf(scene, sel, sp, state.ray.origin));
        }
        state.radiance += state.throughput * emission * weight;
    }
    if (material_type<kType>(m) == format::MaterialType::Emitting) {
        path_end(state, kPathEmitterHit);
        return;
    }
    if (state.depth >= settings.max_depth) {
        path_end(state, kPathTruncated);
        return;
    }
    if (settings.rr_start_depth > 0u && state.depth >= settings.rr_start_depth) {
        const float survive = minf(1.0f, max_component(state.throughput));
        if (!(rng_uniform(key, dim) < survive)) {
            path_end(state, kPathRoulette);
            return;
        }
        state.throughput = state.throughput / survive;
    }

    // Frames: opaque materials flip both normals towards wo (by the geometric side); dielectrics keep
    // the outward frame so the sign of wo.z tells inside from outside. A shading normal that
    // disagrees with the geometric side of wo is replaced by the geometric normal.
    const Vec3 wo = -normalize(state.ray.direction);
    Vec3 ng = normalize(sp.geometric_normal);
    Vec3 ns = normalize(shading.shading_normal);
    const bool dielectric = material_is_two_sided_dielectric<kType>(m);
    const bool front = dot(wo, ng) >= 0.0f;
    if (!dielectric && !front) {
        ng = -ng;
        ns = -ns;
    }
    const bool wo_above_ng = dot(wo, ng) >= 0.0f;
    if ((dot(wo, ns) > 0.0f) != wo_above_ng) ns = ng;

    const Frame frame = Frame::from_normal(ns);
    const Vec3 wo_local = frame.to_local(wo);
    const bool mis = settings.integrator == static_cast<uint32_t>(IntegratorMode::Path) && !material_is_delta(m);
    const float alpha = material_lobe_alpha<kType>(m);
    // The ray origin offset to wo's side of the surface: every shadow ray and every reflected ray
    // leaves from it, so it is found once.
    const Vec3 n_wo = wo_above_ng ? ng : -ng;
    const Vec3 origin_wo = offset_ray_origin(sp.position, n_wo);
    if (mis) {
        const LightSelection sel = light_selection(scene, settings.environment);
        // The pick's hash only where the pick can depend on it (one light, no environment: not).
        const float pick = light_pick_is_random(scene, sel) ? rng_uniform(key, dim + 4u) : 0.0f;
        const NeeRandom un{pick, rng_uniform(key, dim + 5u), rng_uniform(key, dim + 6u)};
        // The cone of a non-delta BSDF ray from here: the light sample reads emission textures as
        // that ray would (light_emission).
        const RayCone cone = cone_after_bounce(state.cone, shading.distance, false, alpha);
        const NeeVertex vertex{sp.position, n_wo, origin_wo, dielectric};
        const Vec3 direct = nee_sample(scene, sel, m, frame, wo_local, vertex, cone, un,
                                       path_alpha_seed(scene, key, dim + 4u));
        state.radiance += state.throughput * direct;
    }
    const BsdfRandom u{rng_uniform(key, dim + 1u), rng_uniform(key, dim + 2u),
                       rng_uniform(key, dim + 3u)};
    const BsdfSample bs = bsdf_sample<kType>(m, wo_local, u);
    if (!bs.valid) {
        path_end(state, kPathAbsorbed);
        return;
    }
    const Vec3 wi = normalize(frame.to_world(bs.wi));
    // The sampled side (same as wo or opposite) must agree with the geometric surface, or the ray
    // would leak through it.
    const float cos_g = dot(wi, ng);
    const bool same_side_shading = (bs.wi.z > 0.0f) == (wo_local.z > 0.0f);
    const bool same_side_geometric = (cos_g > 0.0f) == wo_above_ng;
    if (cos_g == 0.0f || same_side_shading != same_side_geometric) {
        path_end(state, kPathAbsorbed);
        return;
    }
    state.throughput *= bs.weight;
    if (is_black(state.throughput)) {
        path_end(state, kPathAbsorbed);
        return;
    }
    const bool wo_side = (cos_g > 0.0f) == wo_above_ng; // reflected (opaque always) or transmitted
    state.ray.origin = wo_side ? origin_wo : offset_ray_origin(sp.position, -n_wo);
    state.ray.direction = wi;
    state.ray.t_max = kInfinity;
    state.ray.alpha_seed = path_alpha_seed(scene, key, dim);
    state.cone = cone_after_bounce(state.cone, shading.distance, bs.is_delta, alpha);
    state.flags = bs.is_delta ? (state.flags | kPathLastDelta) : (state.flags & ~kPathLastDelta);
    state.prev_pdf = mis && !bs.is_delta ? bs.pdf : 0.0f;
}

/// Intersection and shading of one bounce (both stages); does nothing for an ended path.
KILN_HD inline void path_step(const SceneView& scene, const RenderSettings& settings,
                              PathState& state, TraversalStats* stats = nullptr) {
    if (!state.active()) return;
    Hit hit;
    if (!path_intersect(scene, state, hit, stats)) {
        path_miss(scene, settings, state);
        return;
    }
    path_shade(scene, settings, state, surface_point(scene, state.ray, hit));
}

} // namespace kiln
