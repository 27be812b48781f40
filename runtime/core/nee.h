#pragma once
/// \file
/// Next-event estimation with multiple importance sampling: at every non-delta vertex one light
/// sample (an emitter of the Lights section or the environment) is connected by an any-hit shadow
/// ray, and both it and the BSDF sample that finds an emitter by chance are weighted with the power
/// heuristic (beta = 2) of Veach and Guibas, "Optimally Combining Sampling Techniques for Monte
/// Carlo Rendering" (SIGGRAPH 1995). The emission found by BSDF sampling is weighted in path.h with
/// nee_emitter_pdf / nee_environment_pdf against the BSDF density stored in PathState::prev_pdf.
/// Formulas: docs/integrator.md ("Next-event estimation").

#include "format/kiln_format.h"
#include "format/platform.h"
#include "runtime/core/alpha.h"
#include "runtime/core/bsdf.h"
#include "runtime/core/environment.h"
#include "runtime/core/light_sample.h"
#include "runtime/core/math.h"
#include "runtime/core/ray.h"
#include "runtime/core/scene_view.h"
#include "runtime/core/shading.h"
#include "runtime/core/surface.h"
#include "runtime/core/traverse.h"
#include "runtime/core/scene_query.h"

#include <cstdint>

namespace kiln {

/// Power heuristic weight of a strategy with density `a` against one with density `b`.
KILN_HD KILN_INLINE float power_heuristic(float a, float b) {
    if (!(a > 0.0f)) return 0.0f;
    if (!isfinite(a)) return 1.0f;
    const float a2 = a * a, b2 = b * b;
    return a2 / (a2 + b2);
}

/// Density (solid angle at `ref`, light selection included) with which next-event estimation
/// samples the emitter point `sp` found by a ray from `ref`. 0 when the primitive is no light or
/// lights are not sampled.
KILN_HD inline float nee_emitter_pdf(const SceneView& scene, const LightSelection& sel, const SurfacePoint& sp, Vec3 ref) {
    if (!sel.lights) return 0.0f;
    const uint32_t kind = sp.hit_kind == static_cast<uint32_t>(HitKind::Analytic)
                              ? static_cast<uint32_t>(format::LightKind::Analytic)
                          : sp.instance != kNoInstance ? format::instance_light_kind(sp.instance)
                                                       : static_cast<uint32_t>(format::LightKind::Triangle);
    const uint32_t i = light_find(scene, kind, sp.primitive);
    if (i == format::kNone) return 0.0f;
    const float pmf = (1.0f - sel.env_probability) * scene.light_alias[i].pmf;
    if (!(pmf > 0.0f)) return 0.0f;
    return pmf * light_point_pdf(scene, scene.lights[i], ref, sp.position, sp.geometric_normal);
}

/// Density with which next-event estimation samples world direction `w` of the environment.
KILN_HD KILN_INLINE float nee_environment_pdf(const SceneView& scene, const LightSelection& sel, Vec3 w) {
    if (sel.env == nullptr || !(sel.env_probability > 0.0f)) return 0.0f;
    return sel.env_probability * environment_pdf(scene, *sel.env, w);
}

/// light_emission of a triangle light (below).
KILN_HD inline Vec3 triangle_light_emission(const SceneView& scene, const format::Light& light,
                                            const LightPoint& lp, Vec3 origin, RayCone cone) {
    const uint32_t instance = light_instance(light);
    const format::Material& m =
        scene.materials[placed_material(scene, instance, scene.triangle_attributes[light.index].material)];
    if (m.emission_texture >= scene.textures.count) return make_vec3(m.emission);
    Hit hit;
    hit.kind = static_cast<uint32_t>(HitKind::Triangle);
    hit.primitive = light.index;
    hit.instance = instance;
    hit.u = lp.u;
    hit.v = lp.v;
    const SurfacePoint sp = triangle_surface_point(scene, hit);
    const Vec3 d = sp.position - origin;
    const float distance = length(d);
    if (!(distance > 0.0f)) return {};
    const float lod = cone_lod(sp, cone, distance, d * (1.0f / distance));
    Vec3 n;
    return make_vec3(textured_material(scene, m, sp, lod, n).emission);
}

/// Emitted radiance at a sampled light point, exactly as path_shade finds it when a BSDF ray from
/// `origin` along the same segment hits the point: the material's emission, times its emission
/// texture for triangles read at that ray's cone level of detail (`cone` is the cone leaving the
/// vertex after a non-delta bounce, path.h). Both MIS strategies must estimate the same integrand:
/// a filtered level's value is not the finest level's value at a point (and under alpha cut-outs
/// not even its mean over the covered area), so reading another level biases the combination.
/// Inline for the analytic lights (a material lookup), out of line for triangles.
KILN_HD KILN_INLINE Vec3 light_emission(const SceneView& scene, const format::Light& light,
                                        const LightPoint& lp, Vec3 origin, RayCone cone) {
    if (!light_is_triangle(light))
        return make_vec3(scene.materials[scene.analytics[light.index].material].emission);
    return triangle_light_emission(scene, light, lp, origin, cone);
}

/// Random numbers one light sample consumes: the light (or environment) pick and a 2D point.
struct NeeRandom {
    float pick = 0.0f;
    float u0 = 0.0f;
    float u1 = 0.0f;
};

/// Where a light is sampled from: the surface point, its geometric normal on wo's side, and whether
/// the material also transmits (lights behind the surface count; an opaque BSDF reflects only to
/// the side of `ng`).
struct NeeVertex {
    Vec3 position;
    Vec3 ng;
    Vec3 origin; ///< offset_ray_origin(position, ng): where shadow rays to ng's side leave
    bool transmits = false;
};

/// The MIS-weighted contribution of one light sample at a non-delta vertex (not yet multiplied by
/// the path throughput). The shadow ray starts at the vertex offset to the side the light is on
/// (offset_ray_origin), `frame` is the shading frame and `wo_local` the outgoing direction in it.
/// A direction whose side by the shading frame differs from its side by the geometric normal
/// contributes nothing (the BSDF sample is refused there too, path.h). `cone` is the ray cone a non-delta BSDF sample would
/// leave the vertex with (emission textures are read at its level of detail, light_emission).
/// `alpha_seed` decides stochastic alpha coverage of the light point and along the shadow ray
/// (alpha.h). Counts one shadow ray in `shadow_rays`.
KILN_HD inline Vec3 nee_sample(const SceneView& scene, const LightSelection& sel, const format::Material& m,
                               const Frame& frame, Vec3 wo_local, const NeeVertex& vertex, RayCone cone, NeeRandom u,
                               uint32_t alpha_seed, uint32_t* shadow_rays = nullptr) {
    if (sel.env == nullptr && !sel.lights) return {};
    const Vec3 ng = vertex.ng;
    const Vec3 origin = vertex.origin;
    Vec3 wi, radiance, light_end;
    bool to_point = false; // a light point (else the environment, at infinity)
    float pdf = 0.0f;
    Ray shadow;
    shadow.origin = origin;
    shadow.alpha_seed = alpha_seed;
    if (u.pick < sel.env_probability) {
        const EnvironmentSample es = environment_sample(scene, *sel.env, u.u0, u.u1);
        if (!es.valid) return {};
        wi = es.wi;
        pdf = sel.env_probability * es.pdf;
        radiance = environment_radiance(scene, *sel.env, wi);
        shadow.direction = wi;
        shadow.t_max = kInfinity;
    } else {
        const float p_lights = 1.0f - sel.env_probability;
        const float u_light = clampf((u.pick - sel.env_probability) / p_lights, 0.0f, kOneMinusEpsilon);
        float pmf;
        const uint32_t i = light_pick(scene, u_light, pmf);
        const format::Light& light = scene.lights[i];
        const LightPoint lp = light_sample_point(scene, light, origin, u.u0, u.u1);
        if (!lp.valid || !(pmf > 0.0f)) return {};
        // An alpha-masked emitter emits only where it is covered (where a ray would hit it).
        if (light_is_triangle(light) && (scene.flags & kSceneAlphaTested) != 0u &&
            !triangle_covers(scene, light.index, lp.u, lp.v, hash4(alpha_seed, light.index, 0x6c696768u, 1u),
                             light_instance(light)))
            return {};
        const Vec3 to_light = lp.position - origin;
        const float d2 = length_squared(to_light);
        if (!(d2 > 0.0f)) return {};
        wi = to_light * (1.0f / sqrtf(d2));
        pdf = p_lights * pmf * lp.pdf;
        // Emission counts on both faces (path.h).
        radiance = light_emission(scene, light, lp, origin, cone);
        // Stop just short of the light: offset its end towards the vertex, then t < 1.
        const Vec3 n_towards = dot(lp.normal, to_light) < 0.0f ? lp.normal : -lp.normal;
        light_end = offset_ray_origin(lp.position, n_towards);
        to_point = true;
        shadow.direction = light_end - origin;
        shadow.t_max = 1.0f;
    }
    const float cos_g = dot(wi, ng);
    if (cos_g == 0.0f || (cos_g < 0.0f && !vertex.transmits)) return {};
    if (is_black(radiance) || !(pdf > 0.0f) || !isfinite(pdf)) return {};
    const Vec3 wi_local = frame.to_local(wi);
    const bool crosses_shading = (wi_local.z > 0.0f) != (wo_local.z > 0.0f);
    if (crosses_shading != (cos_g < 0.0f)) return {};
    const Vec3 f = bsdf_eval(m, wo_local, wi_local);
    if (is_black(f)) return {};
    if (cos_g < 0.0f) {
        // Behind the surface: the shadow ray leaves from the other side.
        shadow.origin = offset_ray_origin(vertex.position, -ng);
        if (to_point) shadow.direction = light_end - shadow.origin;
    }
    if (shadow_rays != nullptr) ++*shadow_rays;
    if (scene_intersect_any(scene, shadow)) return {};
    const float w = power_heuristic(pdf, bsdf_pdf(m, wo_local, wi_local));
    return f * radiance * (w / pdf);
}

} // namespace kiln
