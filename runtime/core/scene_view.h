#pragma once
/// \file
/// Read-only views of a loaded scene's sections: plain pointers and counts over memory that lives
/// elsewhere (a file mapping on the CPU, device buffers on the GPU). Built once at startup.

#include "format/kiln_format.h"
#include "format/platform.h"

#include <cstdint>

namespace kiln {

/// All textures of a scene (runtime/core/texture.h samples them). `objects` holds one CUDA texture
/// object per texture when the CUDA backend samples with the texture units; null on the CPU and on
/// the CUDA software path.
struct TextureSet {
    const format::TextureInfo* infos = nullptr;
    uint32_t count = 0;
    const uint8_t* pixels = nullptr;
    uint64_t pixel_bytes = 0; ///< size of TexturePixels
    const unsigned long long* objects = nullptr;
};

struct Ray;
struct Hit;
struct TraversalStats;
struct SceneView;

/// A host-only traversal a CPU backend installs in SceneView::host_traversal (runtime/cpu/cpu_bvh.h:
/// the wide tree derived at load time). Plain function pointers, so runtime/core does not depend
/// on the backend; never read in device code (scene_query.h).
struct HostTraversal {
    bool (*closest)(const SceneView& scene, const Ray& ray, Hit& hit, TraversalStats* stats) = nullptr;
    bool (*any)(const SceneView& scene, const Ray& ray, TraversalStats* stats) = nullptr;
    const void* context = nullptr; ///< the backend's tree, read back by the two functions
};

/// SceneView::flags bits.
enum SceneViewFlags : uint32_t {
    kSceneAlphaTested = 1u << 0, ///< some material has alpha_mode Mask or Blend: traversal tests coverage
    kSceneWideBvh = 1u << 1,     ///< path_intersect traverses wide_nodes (set by a backend, e.g. --gpu-bvh wide)
    kSceneWideUnordered = 1u << 2, ///< wide traversal visits slots in stored order, not by ray octant (measurement)
    kSceneTraceBvh = 1u << 3,      ///< path_intersect traverses trace_nodes (set by a backend: the CUDA default)
};

struct SceneView {
    const format::SceneSettings* settings = nullptr;
    const format::Material* materials = nullptr;
    uint32_t material_count = 0;
    const format::BvhNode* nodes = nullptr;
    uint32_t node_count = 0;
    const format::TrianglePositions* triangle_positions = nullptr;
    const format::TriangleAttributes* triangle_attributes = nullptr;
    uint32_t triangle_count = 0;
    const format::AnalyticPrimitive* analytics = nullptr;
    uint32_t analytic_count = 0;
    const format::Light* lights = nullptr;
    uint32_t light_count = 0;
    /// LightSampling, parallel to `lights` (light_count entries), or nullptr: no light sampling.
    const format::LightAlias* light_alias = nullptr;
    const format::EnvironmentMap* environments = nullptr;
    uint32_t environment_count = 0;
    uint32_t default_environment = format::kNone; ///< the map flagged kEnvironmentDefault, or kNone
    const uint8_t* environment_data = nullptr;    ///< EnvironmentData bytes
    TextureSet textures;
    /// TriangleTangents / TriangleColors parallel to triangle_attributes, or nullptr when absent.
    const format::TriangleTangents* triangle_tangents = nullptr;
    const format::TriangleColors* triangle_colors = nullptr;
    /// TriangleUvSet1 (the second uv set, glTF TEXCOORD_1) parallel to triangle_attributes, or nullptr.
    const format::TriangleUvSet1* triangle_uv1 = nullptr;
    uint32_t flags = 0; ///< SceneViewFlags
    uint64_t environment_data_size = 0;
    /// WideBvhNodes (an 8-wide compressed tree over the same leaves as `nodes`), or nullptr.
    const format::WideBvhNode* wide_nodes = nullptr;
    uint32_t wide_node_count = 0;
    /// TraceBvhNodes (the binary tree in the GPU trace layout, same leaves as `nodes`), or nullptr.
    const format::TraceNode* trace_nodes = nullptr;
    uint32_t trace_node_count = 0;
    /// Levels of the tree its traversal stack must hold (format::trace_depth_limit: BvhInfo::depth,
    /// or kMaxBvhDepth when the file does not record it).
    uint32_t trace_depth = format::kMaxBvhDepth;
    /// Instancing (format minor 5): the placements the world tree's instance leaves index, and the
    /// bottom-level trees they place (roots into nodes / trace_nodes / wide_nodes). Null and 0 in a
    /// single-level scene.
    const format::Instance* instances = nullptr;
    uint32_t instance_count = 0;
    const format::Blas* blases = nullptr;
    uint32_t blas_count = 0;
    /// Set by the CPU backend: host queries go to this traversal instead of the trees above. Null
    /// on the GPU and for the reference traversal.
    const HostTraversal* host_traversal = nullptr;
};

} // namespace kiln
