#include "bench/bvh/embree_peer.h"

#include <algorithm>
#include <chrono>
#include <cstring>

namespace kiln::bench {
namespace {

/// Embree builder-API nodes, allocated from Embree's thread-local allocator. Both start with
/// `is_leaf` so the converter can tell them apart.
struct EmbreeInterior {
    uint32_t is_leaf;
    uint32_t child_count;
    void* children[2];
    RTCBounds bounds[2];
};

struct EmbreeLeaf {
    uint32_t is_leaf;
    uint32_t count;
    uint32_t ids[1]; ///< `count` entries (allocated past the struct)
};

struct BuildContext {
    std::span<const format::TrianglePositions> triangles;
};

void* create_node(RTCThreadLocalAllocator alloc, unsigned int child_count, void*) {
    void* mem = rtcThreadLocalAlloc(alloc, sizeof(EmbreeInterior), 16);
    auto* n = static_cast<EmbreeInterior*>(mem);
    n->is_leaf = 0;
    n->child_count = child_count;
    n->children[0] = n->children[1] = nullptr;
    return n;
}

void set_children(void* node, void** children, unsigned int count, void*) {
    auto* n = static_cast<EmbreeInterior*>(node);
    for (unsigned int i = 0; i < count && i < 2; ++i) n->children[i] = children[i];
}

void set_bounds(void* node, const RTCBounds** bounds, unsigned int count, void*) {
    auto* n = static_cast<EmbreeInterior*>(node);
    for (unsigned int i = 0; i < count && i < 2; ++i) n->bounds[i] = *bounds[i];
}

void* create_leaf(RTCThreadLocalAllocator alloc, const RTCBuildPrimitive* prims, size_t count, void*) {
    const size_t bytes = sizeof(EmbreeLeaf) + sizeof(uint32_t) * (count > 0 ? count - 1 : 0);
    auto* leaf = static_cast<EmbreeLeaf*>(rtcThreadLocalAlloc(alloc, bytes, 16));
    leaf->is_leaf = 1;
    leaf->count = static_cast<uint32_t>(count);
    for (size_t i = 0; i < count; ++i) leaf->ids[i] = prims[i].primID;
    return leaf;
}

/// Splits triangle prim->primID at `position` on axis `dim`: the bounds of the parts of the
/// triangle on each side (vertices plus edge crossings), each clipped to the reference's box.
void split_primitive(const RTCBuildPrimitive* prim, unsigned int dim, float position, RTCBounds* left,
                     RTCBounds* right, void* user) {
    const auto* ctx = static_cast<const BuildContext*>(user);
    const format::TrianglePositions& t = ctx->triangles[prim->primID];
    const float* v[3] = {t.p0, t.p1, t.p2};
    float lo[2][3], hi[2][3];
    for (int s = 0; s < 2; ++s) {
        for (int a = 0; a < 3; ++a) {
            lo[s][a] = 3.4e38f;
            hi[s][a] = -3.4e38f;
        }
    }
    auto grow = [&](int side, const float* p) {
        for (int a = 0; a < 3; ++a) {
            lo[side][a] = std::min(lo[side][a], p[a]);
            hi[side][a] = std::max(hi[side][a], p[a]);
        }
    };
    for (int i = 0; i < 3; ++i) {
        const float* a = v[i];
        const float* b = v[(i + 1) % 3];
        const float da = a[dim], db = b[dim];
        if (da <= position) grow(0, a);
        if (da >= position) grow(1, a);
        if ((da < position && db > position) || (da > position && db < position)) {
            const float s = (position - da) / (db - da);
            float p[3];
            for (int k = 0; k < 3; ++k) p[k] = a[k] + s * (b[k] - a[k]);
            p[dim] = position;
            grow(0, p);
            grow(1, p);
        }
    }
    const float plo[3] = {prim->lower_x, prim->lower_y, prim->lower_z};
    const float phi[3] = {prim->upper_x, prim->upper_y, prim->upper_z};
    RTCBounds* out[2] = {left, right};
    for (int s = 0; s < 2; ++s) {
        float l[3], h[3];
        for (int a = 0; a < 3; ++a) {
            l[a] = std::max(lo[s][a], plo[a]);
            h[a] = std::min(hi[s][a], phi[a]);
        }
        if (s == 0) h[dim] = std::min(h[dim], position);
        else l[dim] = std::max(l[dim], position);
        out[s]->lower_x = l[0];
        out[s]->lower_y = l[1];
        out[s]->lower_z = l[2];
        out[s]->upper_x = h[0];
        out[s]->upper_y = h[1];
        out[s]->upper_z = h[2];
        out[s]->align0 = out[s]->align1 = 0.0f;
    }
}

void set_box(format::BvhNode& n, const RTCBounds& b) {
    n.bounds_min[0] = b.lower_x;
    n.bounds_min[1] = b.lower_y;
    n.bounds_min[2] = b.lower_z;
    n.bounds_max[0] = b.upper_x;
    n.bounds_max[1] = b.upper_y;
    n.bounds_max[2] = b.upper_z;
}

/// Writes the subtree `src` into out.nodes[index] (its box already set), depth first.
void convert(const void* src, uint32_t index, EmbreeTree& out) {
    const auto* leaf = static_cast<const EmbreeLeaf*>(src);
    if (leaf->is_leaf != 0) {
        out.nodes[index].first = static_cast<uint32_t>(out.triangle_order.size());
        out.nodes[index].count = leaf->count;
        for (uint32_t i = 0; i < leaf->count; ++i) out.triangle_order.push_back(leaf->ids[i]);
        return;
    }
    const auto* n = static_cast<const EmbreeInterior*>(src);
    const uint32_t pair = static_cast<uint32_t>(out.nodes.size());
    out.nodes.resize(out.nodes.size() + 2);
    out.nodes[index].first = pair;
    out.nodes[index].count = 0;
    for (uint32_t c = 0; c < 2; ++c) set_box(out.nodes[pair + c], n->bounds[c]);
    for (uint32_t c = 0; c < 2; ++c) convert(n->children[c], pair + c, out);
}

} // namespace

Status build_embree_tree(RTCDevice device, std::span<const format::TrianglePositions> triangles,
                         RTCBuildQuality quality, uint32_t max_leaf_size, float traversal_cost,
                         float intersection_cost, float duplication, EmbreeTree& out) {
    if (triangles.empty()) return Status::error("embree tree: no triangles");
    const size_t count = triangles.size();
    const size_t capacity = quality == RTC_BUILD_QUALITY_HIGH
                                ? count + static_cast<size_t>(static_cast<double>(count) * static_cast<double>(duplication))
                                : count;
    std::vector<RTCBuildPrimitive> prims(capacity);
    RTCBounds root{3.4e38f, 3.4e38f, 3.4e38f, 0.0f, -3.4e38f, -3.4e38f, -3.4e38f, 0.0f};
    for (size_t i = 0; i < count; ++i) {
        const format::TrianglePositions& t = triangles[i];
        RTCBuildPrimitive& p = prims[i];
        p.lower_x = std::min({t.p0[0], t.p1[0], t.p2[0]});
        p.lower_y = std::min({t.p0[1], t.p1[1], t.p2[1]});
        p.lower_z = std::min({t.p0[2], t.p1[2], t.p2[2]});
        p.upper_x = std::max({t.p0[0], t.p1[0], t.p2[0]});
        p.upper_y = std::max({t.p0[1], t.p1[1], t.p2[1]});
        p.upper_z = std::max({t.p0[2], t.p1[2], t.p2[2]});
        p.geomID = 0;
        p.primID = static_cast<unsigned int>(i);
        root.lower_x = std::min(root.lower_x, p.lower_x);
        root.lower_y = std::min(root.lower_y, p.lower_y);
        root.lower_z = std::min(root.lower_z, p.lower_z);
        root.upper_x = std::max(root.upper_x, p.upper_x);
        root.upper_y = std::max(root.upper_y, p.upper_y);
        root.upper_z = std::max(root.upper_z, p.upper_z);
    }
    BuildContext ctx{triangles};
    RTCBVH bvh = rtcNewBVH(device);
    RTCBuildArguments args = rtcDefaultBuildArguments();
    args.buildQuality = quality;
    args.maxBranchingFactor = 2;
    args.maxDepth = format::kMaxBvhDepth - 4;
    args.minLeafSize = 1;
    args.maxLeafSize = max_leaf_size;
    args.traversalCost = traversal_cost;
    args.intersectionCost = intersection_cost;
    args.bvh = bvh;
    args.primitives = prims.data();
    args.primitiveCount = count;
    args.primitiveArrayCapacity = capacity;
    args.createNode = create_node;
    args.setNodeChildren = set_children;
    args.setNodeBounds = set_bounds;
    args.createLeaf = create_leaf;
    args.splitPrimitive = split_primitive;
    args.userPtr = &ctx;
    const auto t0 = std::chrono::steady_clock::now();
    void* root_node = rtcBuildBVH(&args);
    out.build_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (root_node == nullptr) {
        rtcReleaseBVH(bvh);
        return Status::error("embree tree: rtcBuildBVH failed (error " +
                             std::to_string(static_cast<int>(rtcGetDeviceError(device))) + ")");
    }
    out.nodes.assign(2, format::BvhNode{});
    out.triangle_order.clear();
    out.triangle_order.reserve(capacity);
    set_box(out.nodes[0], root);
    convert(root_node, 0, out);
    rtcReleaseBVH(bvh);
    return Status();
}

Status build_embree_scene(RTCDevice device, std::span<const format::TrianglePositions> triangles,
                          RTCBuildQuality quality, EmbreeScene& out) {
    RTCScene scene = rtcNewScene(device);
    rtcSetSceneFlags(scene, RTC_SCENE_FLAG_ROBUST);
    rtcSetSceneBuildQuality(scene, quality);
    RTCGeometry geom = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
    rtcSetGeometryBuildQuality(geom, quality);
    const size_t count = triangles.size();
    auto* vertices = static_cast<float*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                                 3 * sizeof(float), 3 * count));
    auto* indices = static_cast<unsigned int*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                                       3 * sizeof(unsigned int), count));
    if (vertices == nullptr || indices == nullptr) {
        rtcReleaseGeometry(geom);
        rtcReleaseScene(scene);
        return Status::error("embree scene: buffer allocation failed");
    }
    for (size_t i = 0; i < count; ++i) {
        std::memcpy(vertices + 9 * i + 0, triangles[i].p0, 3 * sizeof(float));
        std::memcpy(vertices + 9 * i + 3, triangles[i].p1, 3 * sizeof(float));
        std::memcpy(vertices + 9 * i + 6, triangles[i].p2, 3 * sizeof(float));
        for (unsigned int k = 0; k < 3; ++k) indices[3 * i + k] = static_cast<unsigned int>(3 * i + k);
    }
    const auto t0 = std::chrono::steady_clock::now();
    rtcCommitGeometry(geom);
    rtcAttachGeometry(scene, geom);
    rtcReleaseGeometry(geom);
    rtcCommitScene(scene);
    out.build_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const RTCError err = rtcGetDeviceError(device);
    if (err != RTC_ERROR_NONE) {
        rtcReleaseScene(scene);
        return Status::error("embree scene: commit failed (error " + std::to_string(static_cast<int>(err)) + ")");
    }
    out.scene = scene;
    return Status();
}

} // namespace kiln::bench
