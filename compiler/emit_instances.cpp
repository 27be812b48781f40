#include "compiler/emit_instances.h"

#include "compiler/bvh_trace_layout.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <string>
#include <thread>

namespace kiln::compiler {

namespace {

void transform_point(const float* m, const float* p, float* out) {
    for (int r = 0; r < 3; ++r) out[r] = m[4 * r] * p[0] + m[4 * r + 1] * p[1] + m[4 * r + 2] * p[2] + m[4 * r + 3];
}

} // namespace

Status build_blas_trees(const SceneIR& scene, const BvhBuildConfig& config, std::vector<BvhBuildResult>& trees,
                        const std::vector<uint8_t>* have) {
    const size_t n = scene.meshes.size();
    std::vector<size_t> todo;
    for (size_t i = 0; i < n; ++i)
        if (have == nullptr || (*have)[i] == 0) todo.push_back(i);
    if (have == nullptr) trees.assign(n, BvhBuildResult{});
    if (todo.size() == 1) return build_bvh(scene.meshes[todo[0]].triangles.positions, {}, config, trees[todo[0]]);
    uint32_t threads = config.threads != 0 ? config.threads : std::thread::hardware_concurrency();
    threads = std::clamp<uint32_t>(threads, 1u, static_cast<uint32_t>(std::max<size_t>(todo.size(), 1)));
    std::vector<std::string> errors(n);
    std::atomic<size_t> next{0};
    auto work = [&] {
        BvhBuildConfig one = config;
        one.threads = 1; // meshes in parallel, each on one thread
        for (size_t j = next++; j < todo.size(); j = next++) {
            const size_t i = todo[j];
            const Status s = build_bvh(scene.meshes[i].triangles.positions, {}, one, trees[i]);
            if (!s.ok()) errors[i] = s.message();
        }
    };
    std::vector<std::thread> pool;
    for (uint32_t t = 1; t < threads; ++t) pool.emplace_back(work);
    work();
    for (std::thread& t : pool) t.join();
    for (size_t i = 0; i < n; ++i)
        if (!errors[i].empty()) return Status::error(scene.meshes[i].name + ": " + errors[i]);
    return Status::success();
}

TreeLayouts tree_layouts(const BvhBuildResult& tree, const WideBvhConfig& config, bool wide) {
    TreeLayouts out;
    out.trace = build_trace_nodes(tree.nodes);
    if (wide) {
        const Status s = build_wide_bvh(tree.nodes, config, out.wide);
        if (!s.ok()) {
            out.wide = WideBvhResult{};
            out.wide_error = s.message();
        }
    }
    return out;
}

float instance_triangle_area(const format::Instance& instance, const format::TrianglePositions& t) {
    float p[3][3];
    transform_point(instance.world_from_object, t.p0, p[0]);
    transform_point(instance.world_from_object, t.p1, p[1]);
    transform_point(instance.world_from_object, t.p2, p[2]);
    float e1[3], e2[3];
    for (int k = 0; k < 3; ++k) {
        e1[k] = p[1][k] - p[0][k];
        e2[k] = p[2][k] - p[0][k];
    }
    const float c[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]};
    return 0.5f * std::sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]);
}

} // namespace kiln::compiler
