/// \file
/// BVH build benchmark: for each mesh of the shared assets and each (bins, max leaf size) pair,
/// the best-of-N build time and the SAH cost. Prints a Markdown table (docs/bvh.md). Inputs are
/// mesh files or course-dialect JSON scenes (all their triangles and analytic primitives).
/// "build ms" is BvhInfo::build_seconds (conversion, build, emission; not the SAH cost after it),
/// "CPU ms" the process CPU time over the whole build_bvh call, "M tris/s" triangles / wall time,
/// "tree" an FNV-1a hash of the node array and both leaf orders (equal hashes: the same tree).
/// Usage: bvh_build_bench [--threads N] [--repeat N] [--bins 8,16,...] [--leaf 1,2,...]
///        [--builder binned|sweep|sbvh] [mesh-or-scene...]

#include "compiler/bvh_builder.h"
#include "compiler/mesh_import.h"
#include "compiler/scene_ir.h"
#include "compiler/scene_json.h"

#include <glm/glm.hpp>

#include <algorithm>
#include <cstdint>
#include <ctime>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

namespace {

std::vector<uint32_t> parse_list(const std::string& s) {
    std::vector<uint32_t> out;
    std::stringstream in(s);
    std::string item;
    while (std::getline(in, item, ',')) out.push_back(static_cast<uint32_t>(std::stoul(item)));
    return out;
}

double cpu_seconds() {
    timespec ts{};
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

/// FNV-1a over the bytes of the tree and both leaf orders.
uint64_t tree_hash(const kiln::compiler::BvhBuildResult& r) {
    uint64_t h = 1469598103934665603ull;
    auto mix = [&h](const void* p, size_t bytes) {
        const unsigned char* b = static_cast<const unsigned char*>(p);
        for (size_t i = 0; i < bytes; ++i) h = (h ^ b[i]) * 1099511628211ull;
    };
    mix(r.nodes.data(), r.nodes.size() * sizeof(r.nodes[0]));
    mix(r.triangle_order.data(), r.triangle_order.size() * sizeof(uint32_t));
    mix(r.analytic_order.data(), r.analytic_order.size() * sizeof(uint32_t));
    return h;
}

} // namespace

int main(int argc, char** argv) {
    uint32_t threads = 0, repeat = 3;
    std::vector<uint32_t> bins = {8, 16, 32, 64}, leaves = {1, 2, 4, 8};
    std::vector<std::string> meshes;
    kiln::compiler::BvhBuilder builder = kiln::compiler::BvhBuilder::Binned;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        if (a == "--threads" && i + 1 < argc) threads = static_cast<uint32_t>(std::stoul(argv[++i]));
        else if (a == "--repeat" && i + 1 < argc) repeat = static_cast<uint32_t>(std::stoul(argv[++i]));
        else if (a == "--bins" && i + 1 < argc) bins = parse_list(argv[++i]);
        else if (a == "--leaf" && i + 1 < argc) leaves = parse_list(argv[++i]);
        else if (a == "--builder" && i + 1 < argc) {
            const std::string b = argv[++i];
            builder = b == "sweep" ? kiln::compiler::BvhBuilder::Sweep
                      : b == "sbvh" ? kiln::compiler::BvhBuilder::Sbvh
                                    : kiln::compiler::BvhBuilder::Binned;
        }
        else meshes.push_back(a);
    }
    const std::filesystem::path assets = KILN_SHARED_ASSETS_DIR;
    if (meshes.empty()) {
        for (const char* rel : {"meshes/stanford-bunny/bun_zipper.ply", "meshes/armadillo/armadillo.obj",
                                "meshes/igea/igea.ply", "gltf/MetalRoughSpheresNoTextures/MetalRoughSpheresNoTextures.gltf"}) {
            meshes.push_back((assets / rel).string());
        }
    }
    std::printf("| mesh | triangles | bins | max leaf | SAH cost | nodes | depth | build ms (wall) | CPU ms | M tris/s | tree |\n");
    std::printf("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|\n");
    for (const std::string& path : meshes) {
        kiln::compiler::SceneIR scene;
        kiln::Status s;
        if (std::filesystem::path(path).extension() == ".json") {
            s = kiln::compiler::load_scene_json(path, scene);
        } else {
            scene.materials.emplace_back();
            s = kiln::compiler::import_mesh(path, glm::mat4(1.0f), 0, "bench", scene);
        }
        if (!s.ok()) {
            std::fprintf(stderr, "%s\n", s.message().c_str());
            return 1;
        }
        const std::string name = std::filesystem::path(path).filename().string();
        for (uint32_t b : bins) {
            for (uint32_t l : leaves) {
                kiln::compiler::BvhBuildConfig config;
                config.bin_count = b;
                config.builder = builder;
                config.max_leaf_size = l;
                config.threads = threads;
                float best = 1e30f;
                double best_cpu = 1e30;
                kiln::compiler::BvhBuildResult out;
                for (uint32_t r = 0; r < repeat; ++r) {
                    const double c0 = cpu_seconds();
                    const kiln::Status bs = kiln::compiler::build_bvh(scene.triangle_positions, scene.analytics, config, out);
                    if (!bs.ok()) {
                        std::fprintf(stderr, "%s\n", bs.message().c_str());
                        return 1;
                    }
                    best = std::min(best, out.info.build_seconds);
                    best_cpu = std::min(best_cpu, cpu_seconds() - c0);
                }
                const double tris = static_cast<double>(scene.triangle_positions.size());
                std::printf("| %s | %zu | %u | %u | %.3f | %zu | %u | %.1f | %.1f | %.2f | %016llx |\n", name.c_str(),
                            scene.triangle_positions.size(), b, l, static_cast<double>(out.info.sah_cost),
                            out.nodes.size(), kiln::compiler::bvh_depth(out.nodes),
                            1000.0 * static_cast<double>(best), 1000.0 * best_cpu,
                            1e-6 * tris / static_cast<double>(best),
                            static_cast<unsigned long long>(tree_hash(out)));
                std::fflush(stdout);
            }
        }
    }
    return 0;
}
