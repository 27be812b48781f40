#pragma once
/// \file
/// One textured-material triangle (0,0,0), (1,0,0), (0,1,0) at z = 0 facing +z with uv = xy, in a
/// two-node BVH: the smallest SceneView that shading, alpha-coverage and uv tests can trace.

#include "format/kiln_format.h"
#include "runtime/core/ray.h"
#include "runtime/core/scene_view.h"

namespace kiln::test {

/// The scene; its view points into the members, so it is built in place and never copied.
struct OneTriangleScene {
    format::TrianglePositions tri{{0, 0, 0}, 0, {1, 0, 0}, 0, {0, 1, 0}, 0};
    format::TriangleAttributes attr{{0, 0, 1}, {0, 0, 1}, {0, 0, 1}, {0, 0}, {1, 0}, {0, 1}, 0};
    format::Material material{};
    format::BvhNode nodes[2]{};
    SceneView view;

    OneTriangleScene() {
        material.type = static_cast<uint32_t>(format::MaterialType::Pbr);
        material.base_color[0] = material.base_color[1] = material.base_color[2] = 1.0f;
        material.base_alpha = 1.0f;
        material.ior = 1.5f;
        material.base_color_texture = material.metal_rough_texture = format::kNone;
        material.normal_texture = material.emission_texture = format::kNone;
        material.normal_scale = 1.0f;
        nodes[0] = {{0, 0, 0}, 0, {1, 1, 0}, 1};
        view.materials = &material;
        view.material_count = 1;
        view.nodes = nodes;
        view.node_count = 2;
        view.triangle_positions = &tri;
        view.triangle_attributes = &attr;
        view.triangle_count = 1;
    }
    void set_alpha(format::AlphaMode mode, float alpha, float cutoff = 0.5f) {
        material.alpha_mode = static_cast<uint32_t>(mode);
        material.base_alpha = alpha;
        material.alpha_cutoff = cutoff;
        view.flags = mode == format::AlphaMode::Opaque ? 0u : kSceneAlphaTested;
    }
    Ray ray(float x, float y, uint32_t seed = 0) const {
        Ray r;
        r.origin = {x, y, 1.0f};
        r.direction = {0.0f, 0.0f, -1.0f};
        r.alpha_seed = seed;
        return r;
    }
};

} // namespace kiln::test
