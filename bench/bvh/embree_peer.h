#pragma once
/// \file
/// The Embree 3 side of bench/bvh: an Embree-built binary tree over the benchmark's triangles,
/// converted into Kiln's traversal layout (so format/bvh_stats measures SAH and EPO with Kiln's
/// constants), and an Embree scene for rtcIntersect1 timing.

#include "format/kiln_format.h"
#include "format/status.h"

#include <embree3/rtcore.h>

#include <cstdint>
#include <span>
#include <vector>

namespace kiln::bench {

/// A binary tree made by Embree's builder API (rtcBuildBVH), in Kiln's layout.
struct EmbreeTree {
    std::vector<format::BvhNode> nodes;   ///< node 0 root, node 1 padding, sibling pairs after
    std::vector<uint32_t> triangle_order; ///< leaf-order triangle i is input triangle triangle_order[i]
    double build_seconds = 0.0;           ///< rtcBuildBVH alone (not the conversion)
};

/// Builds a binary tree with rtcBuildBVH over `triangles`: `quality` MEDIUM is Embree's binned SAH,
/// HIGH adds spatial splits (triangles clipped exactly; up to `duplication` extra references per
/// input triangle). Leaves hold at most `max_leaf_size` triangles, the SAH uses C_t and C_i.
Status build_embree_tree(RTCDevice device, std::span<const format::TrianglePositions> triangles,
                         RTCBuildQuality quality, uint32_t max_leaf_size, float traversal_cost,
                         float intersection_cost, float duplication, EmbreeTree& out);

/// An Embree scene of one triangle geometry (primID = input triangle index).
struct EmbreeScene {
    RTCScene scene = nullptr;
    double build_seconds = 0.0; ///< rtcCommitScene (buffers filled before the clock starts)
};

/// Creates and commits an Embree scene with RTC_GEOMETRY_TYPE_TRIANGLE at `quality`
/// (RTC_SCENE_FLAG_ROBUST, so edges are watertight as Kiln's test is). Release with rtcReleaseScene.
Status build_embree_scene(RTCDevice device, std::span<const format::TrianglePositions> triangles,
                          RTCBuildQuality quality, EmbreeScene& out);

} // namespace kiln::bench
