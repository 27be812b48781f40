#pragma once
/// \file
/// Sampling points on the emitters of the Lights section, and the densities of those samples as
/// seen from a reference point: triangles uniformly by area, uniformly scaled spheres by the solid
/// angle of their cone (area sampling from inside or for ellipsoids), boxes by area (a face picked
/// by its area, uniform on it). A light is picked from the LightSampling alias table (Walker's alias
/// method; the table is built at compile time with Vose's method). Densities are solid-angle
/// densities at the reference point, so next-event estimation and the MIS weight of an emitter
/// found by BSDF sampling use the same function.

#include "format/kiln_format.h"
#include "format/platform.h"
#include "runtime/core/environment.h"
#include "runtime/core/instance.h"
#include "runtime/core/math.h"
#include "runtime/core/sampling.h"
#include "runtime/core/scene_view.h"

#include <cstdint>

namespace kiln {

/// What next-event estimation may sample for one render: the active environment (or nullptr),
/// the probability of sampling it rather than a light, and whether lights can be sampled.
struct LightSelection {
    const format::EnvironmentMap* env = nullptr;
    float env_probability = 0.0f;
    bool lights = false;
};

KILN_HD KILN_INLINE LightSelection light_selection(const SceneView& scene, uint32_t environment) {
    LightSelection s;
    s.env = active_environment(scene, environment);
    s.lights = scene.light_count > 0u && scene.light_alias != nullptr;
    s.env_probability = s.env == nullptr ? 0.0f : (s.lights ? s.env->select_probability : 1.0f);
    return s;
}

/// Picks a light from the alias table with one uniform number; `pmf` receives its probability.
KILN_HD KILN_INLINE uint32_t light_pick(const SceneView& scene, float u, float& pmf) {
    const uint32_t n = scene.light_count;
    const float scaled = u * static_cast<float>(n);
    uint32_t column = static_cast<uint32_t>(scaled);
    if (column >= n) column = n - 1u;
    const float remainder = scaled - static_cast<float>(column);
    const format::LightAlias& a = scene.light_alias[column];
    const uint32_t picked = remainder < a.threshold ? column : a.alias;
    pmf = scene.light_alias[picked].pmf;
    return picked;
}

/// Whether light_pick's random number can change what next-event estimation samples: not where
/// the environment is never picked and the one light's alias entry is its own, which light_pick
/// then returns for every number (path.h skips the hash there).
KILN_HD KILN_INLINE bool light_pick_is_random(const SceneView& scene, const LightSelection& sel) {
    if (sel.env_probability > 0.0f || !sel.lights)
        return true;
    return scene.light_count != 1u || scene.light_alias[0].alias != 0u;
}

/// The index in Lights of primitive (kind, index), or kNone: Lights is sorted by (kind, index)
/// whenever LightSampling is present.
KILN_HD KILN_INLINE uint32_t light_find(const SceneView& scene, uint32_t kind, uint32_t index) {
    uint32_t lo = 0, hi = scene.light_count;
    while (lo < hi) {
        const uint32_t mid = lo + (hi - lo) / 2u;
        const format::Light& l = scene.lights[mid];
        if (l.kind < kind || (l.kind == kind && l.index < index)) lo = mid + 1u;
        else hi = mid;
    }
    if (lo < scene.light_count && scene.lights[lo].kind == kind && scene.lights[lo].index == index) return lo;
    return format::kNone;
}

/// A point on a light as seen from a reference point.
struct LightPoint {
    Vec3 position;
    Vec3 normal;       ///< unit geometric normal (outward)
    float pdf = 0.0f;  ///< solid-angle density at the reference point (light pick not included)
    float u = 0.0f;    ///< triangles: barycentrics of p1 and p2 (alpha coverage of the point)
    float v = 0.0f;
    bool valid = false;
};

/// |det| of the linear part of a 3x4 matrix.
KILN_HD KILN_INLINE float linear_abs_det(const float* m) {
    return fabsf(m[0] * (m[5] * m[10] - m[6] * m[9]) - m[1] * (m[4] * m[10] - m[6] * m[8]) +
                 m[2] * (m[4] * m[9] - m[5] * m[8]));
}

/// Area scale of the world_from_object map at an object-space unit normal: |det M| |M^-T n|.
KILN_HD KILN_INLINE float analytic_area_scale(const format::AnalyticPrimitive& prim, Vec3 n_object) {
    return linear_abs_det(prim.world_from_object) * length(transform_normal(prim.object_from_world, n_object));
}

/// Centre and radius of a sphere primitive whose three axes have the same length (within 1e-5);
/// false for ellipsoids, which are sampled by area.
KILN_HD KILN_INLINE bool uniform_sphere(const format::AnalyticPrimitive& prim, Vec3& centre, float& radius) {
    const float* m = prim.world_from_object;
    const float a = length(Vec3{m[0], m[4], m[8]});
    const float b = length(Vec3{m[1], m[5], m[9]});
    const float c = length(Vec3{m[2], m[6], m[10]});
    centre = {m[3], m[7], m[11]};
    radius = 0.5f * a;
    return fabsf(a - b) <= 1e-5f * a && fabsf(a - c) <= 1e-5f * a;
}

/// 1 - cos(theta_max) of the cone a sphere subtends from `ref`, or 0 when `ref` is inside (or on)
/// it; computed as sin^2 / (1 + cos) to keep small cones accurate.
KILN_HD KILN_INLINE float sphere_cone_one_minus_cos(Vec3 centre, float radius, Vec3 ref) {
    const float d2 = length_squared(centre - ref);
    const float r2 = radius * radius;
    if (!(d2 > r2 * 1.0001f)) return 0.0f;
    const float sin2 = r2 / d2;
    const float cos_max = safe_sqrt(1.0f - sin2);
    return sin2 / (1.0f + cos_max);
}

/// World-space areas of the faces of a box primitive whose object-space normals are +-x, +-y and
/// +-z: analytic_area_scale at each axis, |det M| |M^-T e_k|. M^-T e_k is row k of the inverse
/// (transform_normal of a unit axis only adds products with 0, which for the finite matrices of a
/// valid file leave the length's bits alone), so the determinant is taken once and no matrix
/// product is formed: the same floats for a third of the work.
KILN_HD KILN_INLINE void box_face_areas(const format::AnalyticPrimitive& prim, float areas[3]) {
    const float det = linear_abs_det(prim.world_from_object);
    const float* inv = prim.object_from_world;
    for (int k = 0; k < 3; ++k) areas[k] = det * length(make_vec3(inv + 4 * k));
}

/// Converts an area density at `p` (normal `n`) to a solid-angle density at `ref`.
KILN_HD KILN_INLINE float area_to_solid_angle(float pdf_area, Vec3 ref, Vec3 p, Vec3 n) {
    const Vec3 d = p - ref;
    const float d2 = length_squared(d);
    const float cos_l = fabsf(dot(n, d)) / sqrtf(d2);
    return cos_l > 0.0f ? pdf_area * d2 / cos_l : 0.0f;
}

/// Samples a point of light `light` as seen from `ref` with uniforms (u0, u1); a box reuses the
/// remainder of u0 after picking its face.
KILN_HD KILN_INLINE LightPoint light_sample_point(const SceneView& scene, const format::Light& light, Vec3 ref,
                                             float u0, float u1) {
    LightPoint s;
    if (light_is_triangle(light)) {
        Vec3 p0, p1, p2;
        placed_triangle(scene, light_instance(light), light.index, p0, p1, p2);
        const Vec3 c = cross(p1 - p0, p2 - p0);
        const float area = 0.5f * length(c);
        if (!(area > 0.0f)) return s;
        // Uniform barycentrics (Osada et al., "Shape Distributions", 2002).
        const float r = sqrtf(u0);
        s.u = r * (1.0f - u1);
        s.v = r * u1;
        s.position = p0 * (1.0f - r) + p1 * s.u + p2 * s.v;
        // A mirrored placement reverses the winding; the pdf uses |cos| and the emission counts on
        // both faces, so the normal's sign does not matter here.
        s.normal = c * (1.0f / (2.0f * area));
        s.pdf = area_to_solid_angle(1.0f / area, ref, s.position, s.normal);
        s.valid = s.pdf > 0.0f;
        return s;
    }
    const format::AnalyticPrimitive& prim = scene.analytics[light.index];
    if (prim.type == static_cast<uint32_t>(format::AnalyticType::Sphere)) {
        Vec3 centre;
        float radius;
        const float omc = uniform_sphere(prim, centre, radius) ? sphere_cone_one_minus_cos(centre, radius, ref) : 0.0f;
        if (omc > 0.0f) {
            // Cone sampling (pbrt 4th ed., sec. 6.2.4): a direction in the cone, then the nearer
            // intersection with the sphere.
            const Vec3 to_centre = centre - ref;
            const float dc = length(to_centre);
            const Frame frame = Frame::from_normal(to_centre * (1.0f / dc));
            const float cos_theta = 1.0f - u0 * omc;
            const float sin2_theta = maxf(0.0f, u0 * omc * (2.0f - u0 * omc));
            const float sin_theta = sqrtf(sin2_theta);
            const float phi = kTwoPi * u1;
            const Vec3 w = frame.to_world({sin_theta * cosf(phi), sin_theta * sinf(phi), cos_theta});
            const float ds = dc * cos_theta - safe_sqrt(radius * radius - dc * dc * sin2_theta);
            s.position = ref + w * ds;
            s.normal = normalize(s.position - centre);
            s.pdf = 1.0f / (kTwoPi * omc);
            s.valid = true;
            return s;
        }
        // Area sampling: a uniform point of the object-space sphere, density corrected by the
        // area scale of the transform at that point.
        const Vec3 n_object = sample_uniform_sphere(u0, u1);
        s.position = transform_point(prim.world_from_object, n_object * 0.5f);
        s.normal = normalize(transform_normal(prim.object_from_world, n_object));
        const float pdf_area = 1.0f / (kPi * analytic_area_scale(prim, n_object));
        s.pdf = area_to_solid_angle(pdf_area, ref, s.position, s.normal);
        s.valid = s.pdf > 0.0f && isfinite(s.pdf);
        return s;
    }
    // Box: a face by its area, then uniform on the face.
    float areas[3];
    box_face_areas(prim, areas);
    const float total = 2.0f * (areas[0] + areas[1] + areas[2]);
    if (!(total > 0.0f)) return s;
    float pick = u0 * total;
    int face = 5;
    for (int f = 0; f < 6; ++f) {
        const float a = areas[f >> 1];
        if (pick < a) {
            face = f;
            break;
        }
        pick -= a;
    }
    const float a = areas[face >> 1];
    const float v0 = a > 0.0f ? clampf(pick / a, 0.0f, kOneMinusEpsilon) : 0.5f;
    const int axis = face >> 1;
    const float sign = (face & 1) != 0 ? -1.0f : 1.0f;
    Vec3 p{}, n{};
    p[axis] = 0.5f * sign;
    n[axis] = sign;
    p[axis == 0 ? 1 : 0] = v0 - 0.5f;
    p[axis == 2 ? 1 : 2] = u1 - 0.5f;
    s.position = transform_point(prim.world_from_object, p);
    s.normal = normalize(transform_normal(prim.object_from_world, n));
    s.pdf = area_to_solid_angle(1.0f / total, ref, s.position, s.normal);
    s.valid = s.pdf > 0.0f && isfinite(s.pdf);
    return s;
}

/// Solid-angle density at `ref` with which light_sample_point returns the point `p` (normal `n`)
/// of light `light`: the density an emitter found by BSDF sampling gets in the MIS weight.
KILN_HD inline float light_point_pdf(const SceneView& scene, const format::Light& light, Vec3 ref, Vec3 p, Vec3 n) {
    if (light_is_triangle(light)) {
        Vec3 p0, p1, p2;
        placed_triangle(scene, light_instance(light), light.index, p0, p1, p2);
        const float area = 0.5f * length(cross(p1 - p0, p2 - p0));
        return area > 0.0f ? area_to_solid_angle(1.0f / area, ref, p, n) : 0.0f;
    }
    const format::AnalyticPrimitive& prim = scene.analytics[light.index];
    if (prim.type == static_cast<uint32_t>(format::AnalyticType::Sphere)) {
        Vec3 centre;
        float radius;
        const float omc = uniform_sphere(prim, centre, radius) ? sphere_cone_one_minus_cos(centre, radius, ref) : 0.0f;
        if (omc > 0.0f) return 1.0f / (kTwoPi * omc);
        const Vec3 n_object = normalize(transform_point(prim.object_from_world, p));
        const float pdf_area = 1.0f / (kPi * analytic_area_scale(prim, n_object));
        return area_to_solid_angle(pdf_area, ref, p, n);
    }
    float areas[3];
    box_face_areas(prim, areas);
    const float total = 2.0f * (areas[0] + areas[1] + areas[2]);
    return total > 0.0f ? area_to_solid_angle(1.0f / total, ref, p, n) : 0.0f;
}

} // namespace kiln
