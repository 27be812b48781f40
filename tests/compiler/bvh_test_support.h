#pragma once
/// \file
/// Helpers shared by the BVH build and traversal tests: scenes (real meshes, random soups, analytic
/// primitives), a SceneView over a build result, random rays and the brute-force reference.

#include "compiler/bvh_builder.h"
#include "compiler/mesh_import.h"
#include "compiler/scene_ir.h"
#include "compiler/transform.h"
#include "runtime/core/intersect.h"
#include "runtime/core/ray.h"
#include "runtime/core/scene_view.h"

#include <glm/glm.hpp>

#include <cstdint>
#include <random>
#include <string>
#include <vector>

namespace kiln::test {

/// Geometry in input order, as the builder takes it.
struct TestScene {
    std::vector<format::TrianglePositions> triangles;
    std::vector<format::TriangleAttributes> attributes;
    std::vector<format::AnalyticPrimitive> analytics;
};

inline format::TrianglePositions make_triangle(Vec3 a, Vec3 b, Vec3 c) {
    format::TrianglePositions t{};
    const Vec3 v[3] = {a, b, c};
    float* dst[3] = {t.p0, t.p1, t.p2};
    for (int i = 0; i < 3; ++i) {
        dst[i][0] = v[i].x;
        dst[i][1] = v[i].y;
        dst[i][2] = v[i].z;
    }
    return t;
}

/// A sphere or box with M = T * R * S (degrees).
inline format::AnalyticPrimitive make_analytic(format::AnalyticType type, glm::vec3 translation,
                                               glm::vec3 rotation_degrees, glm::vec3 scale,
                                               uint32_t material = 0) {
    format::AnalyticPrimitive p{};
    const glm::mat4 m = compiler::make_world_from_object(translation, rotation_degrees, scale);
    compiler::to_affine_3x4(m, p.world_from_object);
    compiler::to_affine_3x4(glm::inverse(m), p.object_from_world);
    if (type == format::AnalyticType::Sphere) {
        compiler::sphere_world_bounds(m, p.bounds_min, p.bounds_max);
    } else {
        compiler::box_world_bounds(m, p.bounds_min, p.bounds_max);
    }
    p.type = static_cast<uint32_t>(type);
    p.material = material;
    return p;
}

/// Imports a mesh from the shared assets with the identity transform.
inline bool load_mesh(const std::string& path, TestScene& out, std::string& error) {
    compiler::SceneIR ir;
    compiler::MaterialIR white;
    ir.materials.push_back(white);
    const Status s = compiler::import_mesh(path, glm::mat4(1.0f), 0, "test", ir);
    if (!s.ok()) {
        error = s.message();
        return false;
    }
    out.triangles = std::move(ir.triangle_positions);
    out.attributes = std::move(ir.triangle_attributes);
    return true;
}

/// `count` random triangles with vertices near random centres in [-1, 1]^3, edges up to `size`.
inline void add_random_triangles(TestScene& scene, uint32_t count, float size, uint32_t seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> u(-1.0f, 1.0f);
    for (uint32_t i = 0; i < count; ++i) {
        const Vec3 c{u(rng), u(rng), u(rng)};
        const Vec3 a = c + Vec3{u(rng), u(rng), u(rng)} * size;
        const Vec3 b = c + Vec3{u(rng), u(rng), u(rng)} * size;
        const Vec3 d = c + Vec3{u(rng), u(rng), u(rng)} * size;
        scene.triangles.push_back(make_triangle(a, b, d));
    }
}

/// `count` random spheres and boxes (random rotation and non-uniform scale) in [-1, 1]^3.
inline void add_random_analytics(TestScene& scene, uint32_t count, uint32_t seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> u(-1.0f, 1.0f);
    std::uniform_real_distribution<float> s(0.05f, 0.3f);
    std::uniform_real_distribution<float> deg(0.0f, 360.0f);
    for (uint32_t i = 0; i < count; ++i) {
        const auto type = (i % 2 == 0) ? format::AnalyticType::Sphere : format::AnalyticType::Box;
        scene.analytics.push_back(make_analytic(type, {u(rng), u(rng), u(rng)}, {deg(rng), deg(rng), deg(rng)},
                                                {s(rng), s(rng), s(rng)}));
    }
}

/// The scene's arrays in leaf order and a SceneView over them (valid while this object lives and
/// is not moved).
struct OrderedScene {
    std::vector<format::BvhNode> nodes;
    std::vector<format::TrianglePositions> triangles;
    std::vector<format::TriangleAttributes> attributes;
    std::vector<format::AnalyticPrimitive> analytics;
    SceneView view;

    OrderedScene(const TestScene& scene, const compiler::BvhBuildResult& bvh) : nodes(bvh.nodes) {
        for (uint32_t i : bvh.triangle_order) {
            triangles.push_back(scene.triangles[i]);
            if (!scene.attributes.empty()) attributes.push_back(scene.attributes[i]);
        }
        for (uint32_t i : bvh.analytic_order) analytics.push_back(scene.analytics[i]);
        view.nodes = nodes.data();
        view.node_count = static_cast<uint32_t>(nodes.size());
        view.triangle_positions = triangles.data();
        view.triangle_attributes = attributes.empty() ? nullptr : attributes.data();
        view.triangle_count = static_cast<uint32_t>(triangles.size());
        view.analytics = analytics.data();
        view.analytic_count = static_cast<uint32_t>(analytics.size());
    }
    OrderedScene(const OrderedScene&) = delete;
    OrderedScene& operator=(const OrderedScene&) = delete;
};

/// Closest hit by testing every primitive with the same routines traversal uses.
inline bool brute_force_closest(const SceneView& scene, const Ray& ray, Hit& hit) {
    const PreparedRay r = prepare_ray(ray);
    float closest = ray.t_max;
    bool found = false;
    for (uint32_t i = 0; i < scene.triangle_count; ++i) {
        float t, u, v;
        if (intersect_triangle(r, scene.triangle_positions[i], closest, t, u, v)) {
            closest = t;
            hit = Hit{t, static_cast<uint32_t>(HitKind::Triangle), i, u, v};
            found = true;
        }
    }
    for (uint32_t i = 0; i < scene.analytic_count; ++i) {
        float t;
        if (intersect_analytic(r, scene.analytics[i], closest, t)) {
            closest = t;
            hit = Hit{t, static_cast<uint32_t>(HitKind::Analytic), i, 0.0f, 0.0f};
            found = true;
        }
    }
    return found;
}

/// Bounds of the root node as two Vec3.
inline void root_bounds(const SceneView& scene, Vec3& lo, Vec3& hi) {
    lo = make_vec3(scene.nodes[0].bounds_min);
    hi = make_vec3(scene.nodes[0].bounds_max);
}

/// A uniformly distributed unit vector.
inline Vec3 random_direction(std::mt19937& rng) {
    std::normal_distribution<float> n(0.0f, 1.0f);
    for (;;) {
        const Vec3 d{n(rng), n(rng), n(rng)};
        const float l2 = length_squared(d);
        if (l2 > 1e-6f) return d * (1.0f / sqrtf(l2));
    }
}

} // namespace kiln::test
