/// \file
/// Two-level traversal (runtime/core/instance.h and the three traversals) against brute force,
/// compiled as host code: a scene of world triangles and 40 placements of one random mesh (rotated,
/// non-uniformly scaled, every third mirrored) assembled here in the format-1.5 layout, from the
/// compiler's builders, independently of the compiler's own instancing. The reference, trace and
/// wide traversals must return brute force's closest hits (same t bits; the same triangle and
/// instance, or an equal-t tie) and any-hit answers; the world-space shading data of an instanced
/// hit must be the flattened triangle's; an instanced emissive triangle samples and weighs like the
/// world triangle it places.

#include "compiler/bvh_builder.h"
#include "compiler/bvh_trace_layout.h"
#include "compiler/bvh_wide.h"
#include "compiler/transform.h"
#include "runtime/core/light_sample.h"
#include "runtime/core/scene_query.h"
#include "runtime/core/surface.h"
#include "runtime/core/trace_bvh.h"
#include "runtime/core/traverse.h"
#include "runtime/core/traverse_wide.h"
#include "tests/compiler/bvh_test_support.h"
#include "tests/runtime/core/traversal_test_support.h"

#include <glm/glm.hpp>
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <random>
#include <vector>

namespace kiln {
namespace {

using test::TestScene;

constexpr uint32_t kInstances = 40;

/// World triangles, then one Blas's object-space triangles; trees in all three layouts.
struct TwoLevelScene {
    std::vector<format::BvhNode> nodes;
    std::vector<format::TraceNode> trace;
    std::vector<format::WideBvhNode> wide;
    std::vector<format::TrianglePositions> triangles;
    std::vector<format::TriangleAttributes> attributes;
    std::vector<format::Instance> instances;
    std::vector<format::Blas> blases;
    std::vector<format::Material> materials;
    uint32_t world_triangles = 0;
    SceneView view;
};

/// Flat shading normals: the triangle's own geometric normal at every corner.
format::TriangleAttributes flat_attributes(const format::TrianglePositions& t) {
    format::TriangleAttributes a{};
    const Vec3 n = normalize(cross(make_vec3(t.p1) - make_vec3(t.p0), make_vec3(t.p2) - make_vec3(t.p0)));
    for (float* dst : {a.n0, a.n1, a.n2}) {
        dst[0] = n.x;
        dst[1] = n.y;
        dst[2] = n.z;
    }
    return a;
}

format::Instance make_instance(const glm::mat4& m, const float lo[3], const float hi[3]) {
    format::Instance inst{};
    compiler::to_affine_3x4(m, inst.world_from_object);
    compiler::to_affine_3x4(glm::inverse(m), inst.object_from_world);
    for (int k = 0; k < 3; ++k) {
        inst.bounds_min[k] = std::numeric_limits<float>::max();
        inst.bounds_max[k] = -std::numeric_limits<float>::max();
    }
    for (int c = 0; c < 8; ++c) {
        const glm::vec4 p = m * glm::vec4((c & 1) ? hi[0] : lo[0], (c & 2) ? hi[1] : lo[1], (c & 4) ? hi[2] : lo[2], 1.0f);
        for (int k = 0; k < 3; ++k) {
            // Widened by a relative ulp-scale margin: the corners are transformed in float.
            inst.bounds_min[k] = std::min(inst.bounds_min[k], p[k] - 1e-5f * (1.0f + std::fabs(p[k])));
            inst.bounds_max[k] = std::max(inst.bounds_max[k], p[k] + 1e-5f * (1.0f + std::fabs(p[k])));
        }
    }
    inst.material = format::kNone;
    inst.flags = glm::determinant(glm::mat3(m)) < 0.0f ? format::kInstanceMirrored : 0u;
    return inst;
}

/// Moves the analytic-leaf bit of a world tree to the instance-leaf bit (the instances stood in
/// for analytic primitives of their bounds while the tree was built).
void analytic_leaves_to_instances(TwoLevelScene& s, size_t world_nodes, size_t world_trace, size_t world_wide) {
    for (size_t i = 0; i < world_nodes; ++i) {
        format::BvhNode& n = s.nodes[i];
        if ((n.count & format::kLeafAnalyticBit) != 0) n.count = (n.count & format::kLeafCountMask) | format::kLeafInstanceBit;
    }
    for (size_t i = 0; i < world_trace; ++i) {
        for (uint32_t& c : s.trace[i].count)
            if ((c & format::kLeafAnalyticBit) != 0) c = (c & format::kLeafCountMask) | format::kLeafInstanceBit;
    }
    for (size_t i = 0; i < world_wide; ++i) {
        uint32_t& b = s.wide[i].primitive_base;
        if ((b & format::kWideLeafAnalyticBit) != 0) b = (b & format::kWidePrimitiveBaseMask) | format::kWideLeafInstanceBit;
    }
}

/// Appends the Blas's trees, every index rebased onto the shared arrays.
void append_blas_trees(TwoLevelScene& s, const compiler::BvhBuildResult& bvh, const compiler::WideBvhResult& wide,
                       format::Blas& blas) {
    blas.node_root = static_cast<uint32_t>(s.nodes.size());
    blas.node_count = static_cast<uint32_t>(bvh.nodes.size());
    for (format::BvhNode n : bvh.nodes) {
        n.first += n.count == 0 ? blas.node_root : s.world_triangles;
        s.nodes.push_back(n);
    }
    blas.trace_root = static_cast<uint32_t>(s.trace.size());
    const std::vector<format::TraceNode> trace = compiler::build_trace_nodes(bvh.nodes);
    blas.trace_node_count = static_cast<uint32_t>(trace.size());
    for (format::TraceNode n : trace) {
        for (uint32_t& c : n.child) {
            c = (c & format::kTraceLeafBit) != 0 ? format::kTraceLeafBit | ((c & format::kTraceIndexMask) + s.world_triangles)
                                                 : c + blas.trace_root;
        }
        s.trace.push_back(n);
    }
    blas.wide_root = static_cast<uint32_t>(s.wide.size());
    blas.wide_node_count = static_cast<uint32_t>(wide.nodes.size());
    for (format::WideBvhNode n : wide.nodes) {
        n.child_base += blas.wide_root;
        n.primitive_base += s.world_triangles;
        s.wide.push_back(n);
    }
}

std::unique_ptr<TwoLevelScene> build_scene() {
    auto s = std::make_unique<TwoLevelScene>();
    TestScene world, mesh;
    test::add_random_triangles(world, 300, 0.3f, 21u);
    for (format::TrianglePositions& t : world.triangles) {
        for (float* p : {t.p0, t.p1, t.p2})
            for (int k = 0; k < 3; ++k) p[k] *= 5.0f;
    }
    test::add_random_triangles(mesh, 300, 0.25f, 22u);

    compiler::BvhBuildConfig config;
    compiler::BvhBuildResult mesh_bvh;
    EXPECT_TRUE(compiler::build_bvh(mesh.triangles, {}, config, mesh_bvh).ok());
    format::Blas blas{};
    for (int k = 0; k < 3; ++k) {
        blas.bounds_min[k] = mesh_bvh.nodes[0].bounds_min[k];
        blas.bounds_max[k] = mesh_bvh.nodes[0].bounds_max[k];
    }
    blas.depth = mesh_bvh.info.depth;
    blas.name = format::kNone;

    std::mt19937 rng(23u);
    std::uniform_real_distribution<float> pos(-4.0f, 4.0f), deg(0.0f, 360.0f), scale(0.3f, 1.2f);
    std::vector<format::Instance> placed;
    for (uint32_t i = 0; i < kInstances; ++i) {
        glm::vec3 sc{scale(rng), scale(rng), scale(rng)};
        if (i % 3 == 0) sc.x = -sc.x; // mirrored
        const glm::mat4 m = compiler::make_world_from_object({pos(rng), pos(rng), pos(rng)},
                                                             {deg(rng), deg(rng), deg(rng)}, sc);
        placed.push_back(make_instance(m, blas.bounds_min, blas.bounds_max));
    }
    // The world tree over the world triangles and box stand-ins with the instances' bounds.
    for (const format::Instance& inst : placed) {
        format::AnalyticPrimitive proxy{};
        std::copy(inst.bounds_min, inst.bounds_min + 3, proxy.bounds_min);
        std::copy(inst.bounds_max, inst.bounds_max + 3, proxy.bounds_max);
        proxy.type = static_cast<uint32_t>(format::AnalyticType::Box);
        world.analytics.push_back(proxy);
    }
    compiler::BvhBuildResult world_bvh;
    EXPECT_TRUE(compiler::build_bvh(world.triangles, world.analytics, config, world_bvh).ok());
    compiler::WideBvhResult world_wide, mesh_wide;
    EXPECT_TRUE(compiler::build_wide_bvh(world_bvh.nodes, {}, world_wide).ok());
    EXPECT_TRUE(compiler::build_wide_bvh(mesh_bvh.nodes, {}, mesh_wide).ok());

    for (uint32_t i : world_bvh.triangle_order) s->triangles.push_back(world.triangles[i]);
    s->world_triangles = static_cast<uint32_t>(s->triangles.size());
    for (uint32_t i : world_bvh.analytic_order) s->instances.push_back(placed[i]);
    s->nodes = world_bvh.nodes;
    s->trace = compiler::build_trace_nodes(world_bvh.nodes);
    s->wide = world_wide.nodes;
    analytic_leaves_to_instances(*s, s->nodes.size(), s->trace.size(), s->wide.size());
    blas.first_triangle = s->world_triangles;
    blas.triangle_count = static_cast<uint32_t>(mesh_bvh.triangle_order.size());
    for (uint32_t i : mesh_bvh.triangle_order) s->triangles.push_back(mesh.triangles[i]);
    append_blas_trees(*s, mesh_bvh, mesh_wide, blas);
    s->blases.push_back(blas);
    for (const format::TrianglePositions& t : s->triangles) s->attributes.push_back(flat_attributes(t));
    format::Material diffuse{};
    diffuse.base_color[0] = diffuse.base_color[1] = diffuse.base_color[2] = 0.5f;
    s->materials.push_back(diffuse);

    SceneView& v = s->view;
    v.materials = s->materials.data();
    v.material_count = 1;
    v.nodes = s->nodes.data();
    v.node_count = static_cast<uint32_t>(s->nodes.size());
    v.trace_nodes = s->trace.data();
    v.trace_node_count = static_cast<uint32_t>(s->trace.size());
    v.trace_depth = std::max({1u, world_bvh.info.depth, mesh_bvh.info.depth});
    v.wide_nodes = s->wide.data();
    v.wide_node_count = static_cast<uint32_t>(s->wide.size());
    v.triangle_positions = s->triangles.data();
    v.triangle_attributes = s->attributes.data();
    v.triangle_count = static_cast<uint32_t>(s->triangles.size());
    v.instances = s->instances.data();
    v.instance_count = static_cast<uint32_t>(s->instances.size());
    v.blases = s->blases.data();
    v.blas_count = 1;
    return s;
}

/// Closest hit by testing every world triangle and every triangle of every instance (the ray
/// carried into object space by instance_ray, as traversal does).
bool brute_force_closest(const TwoLevelScene& s, const Ray& ray, Hit& hit) {
    const PreparedRay r = prepare_ray(ray);
    float closest = ray.t_max;
    bool found = false;
    auto test = [&](const PreparedRay& pr, uint32_t first, uint32_t count, uint32_t instance) {
        for (uint32_t i = first; i < first + count; ++i) {
            float t, u, v;
            if (intersect_triangle(pr, s.triangles[i], closest, t, u, v)) {
                closest = t;
                hit = Hit{t, static_cast<uint32_t>(HitKind::Triangle), i, u, v, instance};
                found = true;
            }
        }
    };
    test(r, 0, s.world_triangles, kNoInstance);
    for (uint32_t i = 0; i < s.instances.size(); ++i) {
        const format::Blas& b = s.blases[s.instances[i].blas];
        test(prepare_ray(instance_ray(s.instances[i], r, closest)), b.first_triangle, b.triangle_count, i);
    }
    return found;
}

/// t of `hit`'s triangle (in its instance) along `ray`, or -1 when it is not hit.
float hit_t(const TwoLevelScene& s, const Ray& ray, const Hit& hit) {
    PreparedRay r = prepare_ray(ray);
    if (hit.instance != kNoInstance) r = prepare_ray(instance_ray(s.instances[hit.instance], r, kInfinity));
    float t, u, v;
    return intersect_triangle(r, s.triangles[hit.primitive], kInfinity, t, u, v) ? t : -1.0f;
}

std::vector<Ray> rays_for(const TwoLevelScene& s) {
    std::vector<Ray> rays = test::make_rays(s.view, 2000, 24u);
    // Rays from outside aimed at instance centres: most of them hit instanced triangles.
    std::mt19937 rng(25u);
    for (uint32_t i = 0; i < 1500; ++i) {
        const format::Instance& inst = s.instances[i % s.instances.size()];
        const Vec3 centre = (make_vec3(inst.bounds_min) + make_vec3(inst.bounds_max)) * 0.5f;
        Ray ray;
        ray.origin = centre + test::random_direction(rng) * 12.0f;
        ray.direction = (centre - ray.origin) * 0.37f + test::random_direction(rng) * 0.3f; // not unit length
        rays.push_back(ray);
    }
    return rays;
}

enum class Layout { Reference, Trace, Wide };

SceneView view_for(const TwoLevelScene& s, Layout layout) {
    SceneView v = s.view;
    v.flags = layout == Layout::Wide ? kSceneWideBvh : layout == Layout::Trace ? kSceneTraceBvh : 0u;
    return v;
}

class InstancedTraversal : public ::testing::TestWithParam<Layout> {};

TEST_P(InstancedTraversal, MatchesBruteForceClosestAndAnyHit) {
    const auto s = build_scene();
    const SceneView view = view_for(*s, GetParam());
    const std::vector<Ray> rays = rays_for(*s);
    uint32_t instanced_hits = 0, mirrored_hits = 0, hits = 0;
    for (size_t i = 0; i < rays.size(); ++i) {
        Hit expected, got;
        const bool e = brute_force_closest(*s, rays[i], expected);
        const bool g = scene_intersect_closest(view, rays[i], got);
        ASSERT_EQ(e, g) << "ray " << i;
        ASSERT_EQ(e, scene_intersect_any(view, rays[i])) << "ray " << i;
        if (!e) continue;
        ++hits;
        ASSERT_EQ(expected.t, got.t) << "ray " << i;
        if (expected.primitive != got.primitive || expected.instance != got.instance) {
            EXPECT_EQ(hit_t(*s, rays[i], got), expected.t) << "ray " << i << ": another triangle at another t";
        }
        if (got.instance != kNoInstance) {
            ++instanced_hits;
            if ((s->instances[got.instance].flags & format::kInstanceMirrored) != 0u) ++mirrored_hits;
        }
        // Any hit below the closest t is refused, just beyond it found.
        Ray shorter = rays[i];
        shorter.t_max = expected.t * 0.999f;
        Hit below;
        EXPECT_EQ(brute_force_closest(*s, shorter, below), scene_intersect_any(view, shorter)) << "ray " << i;
    }
    EXPECT_GT(instanced_hits, 700u) << "the rays must exercise the bottom level";
    EXPECT_GT(mirrored_hits, 200u);
    EXPECT_GT(hits - instanced_hits, 200u) << "and the world triangles";
    std::printf("%u hits, %u instanced, %u mirrored\n", hits, instanced_hits, mirrored_hits);
}

INSTANTIATE_TEST_SUITE_P(Layouts, InstancedTraversal, ::testing::Values(Layout::Reference, Layout::Trace, Layout::Wide),
                         [](const auto& param_info) {
                             return param_info.param == Layout::Reference ? std::string("Reference")
                                    : param_info.param == Layout::Trace  ? std::string("Trace")
                                                                   : std::string("Wide");
                         });

/// The world-space corners of triangle `prim` placed by instance `inst`, wound as the flattened
/// mesh is (a mirrored placement swaps two corners so the winding normal stays outward).
void flattened_triangle(const TwoLevelScene& s, uint32_t inst, uint32_t prim, Vec3 p[3]) {
    placed_triangle(s.view, inst, prim, p[0], p[1], p[2]);
    if ((s.instances[inst].flags & format::kInstanceMirrored) != 0u) std::swap(p[1], p[2]);
}

TEST(InstancedShading, SurfaceIsTheFlattenedTriangles) {
    const auto s = build_scene();
    const std::vector<Ray> rays = rays_for(*s);
    uint32_t checked = 0;
    for (size_t i = 0; i < rays.size(); ++i) {
        Hit hit;
        if (!intersect_closest(s->view, rays[i], hit) || hit.instance == kNoInstance) continue;
        const SurfacePoint sp = surface_point(s->view, rays[i], hit);
        Vec3 p[3];
        flattened_triangle(*s, hit.instance, hit.primitive, p);
        const Vec3 n = normalize(cross(p[1] - p[0], p[2] - p[0]));
        const Vec3 along = rays[i].origin + rays[i].direction * hit.t;
        const float scale = 1.0f + length(along);
        EXPECT_LT(length(sp.position - along), 1e-4f * scale) << "ray " << i;
        EXPECT_GT(dot(sp.geometric_normal, n), 0.9999f) << "ray " << i;
        EXPECT_GT(dot(sp.shading_normal, n), 0.9999f) << "ray " << i << " (flat normals)";
        EXPECT_LT(std::fabs(dot(sp.position - p[0], n)), 1e-4f * scale) << "ray " << i << ": off the plane";
        EXPECT_EQ(sp.instance, hit.instance);
        ++checked;
    }
    EXPECT_GT(checked, 700u);
}

TEST(InstancedShading, MaterialOverrideAppliesToThePlacement) {
    auto s = build_scene();
    s->materials.push_back(s->materials[0]);
    s->view.materials = s->materials.data();
    s->view.material_count = 2;
    s->instances[3].material = 1;
    Hit hit;
    hit.kind = static_cast<uint32_t>(HitKind::Triangle);
    hit.primitive = s->blases[0].first_triangle;
    hit.instance = 3;
    EXPECT_EQ(hit_material(s->view, hit), 1u);
    hit.instance = 4;
    EXPECT_EQ(hit_material(s->view, hit), 0u);
    hit.instance = kNoInstance;
    hit.primitive = 0;
    EXPECT_EQ(hit_material(s->view, hit), 0u);
}

TEST(InstancedLights, SampleAndDensityAreTheWorldTriangles) {
    const auto s = build_scene();
    const uint32_t prim = s->blases[0].first_triangle + 7;
    for (uint32_t inst : {0u, 1u, 5u}) { // 0 and 3k are mirrored
        format::Light light{format::instance_light_kind(inst), prim, 1.0f, 1.0f};
        EXPECT_EQ(light_instance(light), inst);
        Vec3 p[3];
        flattened_triangle(*s, inst, prim, p);
        const float area = 0.5f * length(cross(p[1] - p[0], p[2] - p[0]));
        const Vec3 ref{0.5f, 9.0f, -0.25f};
        std::mt19937 rng(inst);
        std::uniform_real_distribution<float> u01(0.0f, 1.0f);
        for (int k = 0; k < 64; ++k) {
            const LightPoint lp = light_sample_point(s->view, light, ref, u01(rng), u01(rng));
            ASSERT_TRUE(lp.valid);
            const Vec3 n = normalize(cross(p[1] - p[0], p[2] - p[0]));
            EXPECT_LT(std::fabs(dot(lp.position - p[0], n)), 1e-4f) << "the point lies on the placed triangle";
            const float expected = area_to_solid_angle(1.0f / area, ref, lp.position, n);
            EXPECT_NEAR(lp.pdf, expected, 1e-4f * expected);
            EXPECT_NEAR(light_point_pdf(s->view, light, ref, lp.position, lp.normal), lp.pdf, 1e-5f * lp.pdf);
        }
    }
}

} // namespace
} // namespace kiln
