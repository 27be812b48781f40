/// \file
/// bench/bvh: Kiln's BVH builders against Embree 3 on the same triangles. For every input (a mesh
/// file or a course-dialect scene, whose analytic primitives are left out: Embree gets triangles
/// only) and every builder it reports build time, triangles/s, SAH cost and End-Point Overlap
/// (both from format/bvh_stats with the same constants), and CPU traversal rates for coherent
/// primary and incoherent diffuse rays, checked against Embree's hits. docs/bvh.md explains the
/// rows. A benchmark, not a test: run it by hand (bench/bvh/run.sh).
///
/// Usage: bvh_embree_bench [--threads N] [--width W] [--height H] [--sbvh-max-tris N]
///                         [--only BUILDER,...] [--best-of N] [--cpu-clock] [--no-epo] [--commit SHA]
///                         [--json FILE] [--md FILE] input...
///        (--best-of: traversal runs per row, the fastest kept, default 2; --cpu-clock: rates per
///        thread-CPU second instead of per wall second, for a machine shared with other jobs)
///        (--only: the kiln-* / embree-tree-* rows to measure, e.g. kiln-binned,embree-tree-medium;
///        Embree's own scenes always run, they give the reference hits)
///        (--no-epo: no End-Point Overlap column, for quicker callgrind runs of the traversals)
///        bvh_embree_bench --chart results.json chart.png

#include "bench/bvh/chart.h"
#include "bench/bvh/embree_peer.h"
#include "bench/bvh/rays.h"
#include "bench/bvh/report.h"
#include "compiler/bvh_builder.h"
#include "compiler/mesh_import.h"
#include "compiler/scene_ir.h"
#include "compiler/scene_json.h"
#include "format/bvh_stats.h"
#include "runtime/cpu/cpu_bvh.h"

#include <glm/glm.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace {

using kiln::bench::BenchHit;
using kiln::bench::BenchRow;
using Json = nlohmann::ordered_json;

constexpr float kTraversalCost = 1.0f;
constexpr float kIntersectionCost = 1.0f;
constexpr uint32_t kMaxLeafSize = 4;
constexpr float kHitTolerance = 1e-4f;
/// Traversal runs per row (--best-of); the fastest is kept.
uint32_t g_best_of = 2;
/// Whether to compute the End-Point Overlap (--no-epo leaves it out: it is most of a callgrind
/// run's time, and the traversal counts do not need it).
bool g_epo = true;

struct Options {
    uint32_t threads = 0;
    uint32_t width = 480;
    uint32_t height = 360;
    uint64_t sbvh_max_tris = 2000000;
    std::string commit = "unknown";
    std::string json_path, md_path;
    std::vector<std::string> inputs;
    std::vector<std::string> only; ///< empty: every builder
    bool cpu_clock = false;

    bool wanted(const std::string& builder) const {
        return only.empty() || std::find(only.begin(), only.end(), builder) != only.end();
    }
};

/// A camera framing the triangles' bounds from +z, slightly above (for plain mesh files).
kiln::bench::BenchCamera frame_bounds(const std::vector<kiln::format::TrianglePositions>& tris) {
    float lo[3] = {3.4e38f, 3.4e38f, 3.4e38f}, hi[3] = {-3.4e38f, -3.4e38f, -3.4e38f};
    for (const auto& t : tris) {
        for (const float* p : {t.p0, t.p1, t.p2}) {
            for (int a = 0; a < 3; ++a) {
                lo[a] = std::min(lo[a], p[a]);
                hi[a] = std::max(hi[a], p[a]);
            }
        }
    }
    float c[3], diag = 0.0f;
    for (int a = 0; a < 3; ++a) {
        c[a] = 0.5f * (lo[a] + hi[a]);
        diag = std::max(diag, hi[a] - lo[a]);
    }
    return {{c[0], c[1] + 0.3f * diag, c[2] + 1.6f * diag}, {c[0], c[1], c[2]}, {0.0f, 1.0f, 0.0f}, 22.0f};
}

/// Best of g_best_of runs of `rays` through `view`: rays per second, and the hits.
double rays_per_second(const kiln::SceneView& view, const std::vector<uint32_t>& order, const std::vector<kiln::Ray>& rays,
                       uint32_t threads, std::vector<BenchHit>& hits) {
    double best = 1e30;
    for (uint32_t r = 0; r < g_best_of; ++r) best = std::min(best, kiln::bench::trace_kiln(view, order, rays, threads, hits));
    return static_cast<double>(rays.size()) / best;
}

/// Best of g_best_of runs of `rays` through Embree's `scene` (rtcIntersect1): rays per second, and the hits.
double embree_rays_per_second(RTCScene scene, const std::vector<kiln::Ray>& rays, uint32_t threads,
                              std::vector<BenchHit>& hits) {
    double best = 1e30;
    for (uint32_t r = 0; r < g_best_of; ++r) best = std::min(best, kiln::bench::trace_embree(scene, rays, threads, hits));
    return static_cast<double>(rays.size()) / best;
}

/// Rays whose closest t differs between two Kiln traversals of the same tree (must be 0).
uint64_t t_differences(const std::vector<BenchHit>& a, const std::vector<BenchHit>& b) {
    uint64_t n = 0;
    for (size_t i = 0; i < a.size(); ++i) n += a[i].t == b[i].t ? 0u : 1u;
    return n;
}

/// Mean work per ray of the host traversal `view` points to: stack entries visited (wide nodes
/// and leaves) and primitives tested. Deterministic, unlike the rates, so tree changes can be
/// judged on a loaded machine.
struct WorkPerRay {
    double entries = 0.0, primitives = 0.0;
};

WorkPerRay work_per_ray(const kiln::SceneView& view, const std::vector<kiln::Ray>& rays) {
    uint64_t entries = 0, primitives = 0;
    for (const kiln::Ray& ray : rays) {
        kiln::TraversalStats stats;
        kiln::Hit hit;
        view.host_traversal->closest(view, ray, hit, &stats);
        entries += stats.nodes_visited;
        primitives += stats.primitives_tested;
    }
    const double n = rays.empty() ? 1.0 : static_cast<double>(rays.size());
    return {static_cast<double>(entries) / n, static_cast<double>(primitives) / n};
}

/// SAH costs of a wide tree (the world tree from node 0), relative to its root's surface area:
/// Ylitie, Karras and Laine's (HPG 2017: 1 per wide node, 0.3 per triangle) and the collapse's own
/// (cpu_bvh.h: kWideNodeCost per node, wide_leaf_cost per leaf).
struct WideSah {
    double paper = 0.0, collapse = 0.0;
};

double box_area(const float* lo, const float* hi) {
    const double dx = static_cast<double>(hi[0] - lo[0]), dy = static_cast<double>(hi[1] - lo[1]),
                 dz = static_cast<double>(hi[2] - lo[2]);
    return dx * dy + dy * dz + dz * dx;
}

WideSah wide_sah(const kiln::cpu::CpuWideBvh& wide) {
    using kiln::cpu::CpuWideNode;
    using kiln::cpu::kCpuWideWidth;
    auto used = [](const CpuWideNode& n, uint32_t s) { return s < kCpuWideWidth && !(n.box[0][s] > n.box[3][s]); };
    auto slot_area = [](const CpuWideNode& n, uint32_t s) {
        const float lo[3] = {n.box[0][s], n.box[1][s], n.box[2][s]}, hi[3] = {n.box[3][s], n.box[4][s], n.box[5][s]};
        return box_area(lo, hi);
    };
    WideSah sah;
    if (wide.empty()) return sah;
    const CpuWideNode& root = wide.nodes()[wide.world_root()];
    float lo[3] = {3.4e38f, 3.4e38f, 3.4e38f}, hi[3] = {-3.4e38f, -3.4e38f, -3.4e38f};
    for (uint32_t s = 0; used(root, s); ++s) {
        for (int a = 0; a < 3; ++a) {
            lo[a] = std::min(lo[a], root.box[a][s]);
            hi[a] = std::max(hi[a], root.box[3 + a][s]);
        }
    }
    const double root_area = box_area(lo, hi);
    std::vector<std::pair<uint32_t, double>> work{{wide.world_root(), root_area}};
    while (!work.empty()) {
        const auto [w, area] = work.back();
        work.pop_back();
        sah.paper += area;
        sah.collapse += area * static_cast<double>(kiln::cpu::kWideNodeCost);
        const CpuWideNode& n = wide.nodes()[w];
        for (uint32_t s = 0; used(n, s); ++s) {
            if (n.count[s] == 0) {
                work.emplace_back(n.child[s], slot_area(n, s));
                continue;
            }
            sah.paper += slot_area(n, s) * 0.3 * (n.count[s] & kiln::format::kLeafCountMask);
            sah.collapse += slot_area(n, s) * static_cast<double>(kiln::cpu::wide_leaf_cost(n.count[s]));
        }
    }
    sah.paper /= root_area;
    sah.collapse /= root_area;
    return sah;
}

/// The CPU backend's wide BVH (runtime/cpu/cpu_bvh.h) derived from `view`'s binary tree, on the
/// same rays: "build" is the collapse at load time; hits are checked against Embree and, exactly,
/// against the reference traversal's (`ref_*_kiln`).
BenchRow measure_cpu_wide(const std::string& name, const kiln::SceneView& binary, const std::vector<uint32_t>& order,
                          size_t triangles, const std::vector<kiln::Ray>& primary, const std::vector<BenchHit>& ref_primary,
                          const std::vector<BenchHit>& kiln_primary, const std::vector<kiln::Ray>& diffuse,
                          const std::vector<BenchHit>& ref_diffuse, const std::vector<BenchHit>& kiln_diffuse,
                          uint32_t threads) {
    BenchRow row;
    row.builder = name + "+cpu-wide-" + (kiln::cpu::cpu_has_avx2() ? "avx2" : "scalar");
    row.triangles = triangles;
    kiln::SceneView view = binary;
    kiln::cpu::CpuWideBvh wide;
    const auto start = std::chrono::steady_clock::now();
    if (!wide.build(view).ok() || !wide.attach(view, kiln::cpu::CpuIsa::Auto).ok()) return row;
    row.build_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::vector<BenchHit> hits;
    row.primary_rays_per_s = rays_per_second(view, order, primary, threads, hits);
    row.primary = kiln::bench::compare_hits(hits, ref_primary, kHitTolerance);
    const uint64_t primary_diff = t_differences(hits, kiln_primary);
    row.diffuse_rays_per_s = rays_per_second(view, order, diffuse, threads, hits);
    row.diffuse = kiln::bench::compare_hits(hits, ref_diffuse, kHitTolerance);
    std::fprintf(stderr, "  %s: %zu wide nodes (%.1f MB), collapse %.1f ms, t differs from the reference traversal on %llu primary / %llu diffuse rays\n",
                 row.builder.c_str(), wide.nodes().size(), wide.nodes().size() * sizeof(kiln::cpu::CpuWideNode) / 1e6,
                 row.build_seconds * 1e3, static_cast<unsigned long long>(primary_diff),
                 static_cast<unsigned long long>(t_differences(hits, kiln_diffuse)));
    const WideSah sah = wide_sah(wide);
    std::fprintf(stderr, "  %s: wide SAH %.3f (1 per node, 0.3 per triangle), %.3f (the collapse's costs)\n",
                 row.builder.c_str(), sah.paper, sah.collapse);
    const WorkPerRay wp = work_per_ray(view, primary), wd = work_per_ray(view, diffuse);
    std::fprintf(stderr, "  %s: per ray %.2f entries, %.2f primitives tested (primary); %.2f, %.2f (diffuse); %zu triangle blocks (%.1f MB)\n",
                 row.builder.c_str(), wp.entries, wp.primitives, wd.entries, wd.primitives, wide.triangle_blocks().size(),
                 wide.triangle_blocks().size() * sizeof(kiln::cpu::TriangleBlock4) / 1e6);
    row.has_traversal = true;
    return row;
}

/// Stats, EPO and traversal of one tree in Kiln's layout.
BenchRow measure_tree(const std::string& name, const std::vector<kiln::format::BvhNode>& nodes,
                      const std::vector<uint32_t>& order, std::span<const kiln::format::TrianglePositions> tris,
                      double build_seconds, const std::vector<kiln::Ray>& primary, const std::vector<BenchHit>& ref_primary,
                      const std::vector<kiln::Ray>& diffuse, const std::vector<BenchHit>& ref_diffuse, uint32_t threads,
                      BenchRow& wide_out) {
    BenchRow row;
    row.builder = name;
    row.build_seconds = build_seconds;
    row.triangles = tris.size();
    kiln::BvhStats st;
    if (kiln::compute_bvh_stats(nodes, kTraversalCost, kIntersectionCost, st).ok()) {
        row.has_sah = true;
        row.sah = st.sah_cost;
        row.sah_interior = st.sah_interior_term;
        row.sah_leaf = st.sah_leaf_term;
        row.nodes = st.reachable_nodes;
        row.leaves = st.leaf_nodes;
        row.max_depth = st.max_depth;
        row.triangle_refs = st.triangle_refs;
    }
    kiln::BvhEpo epo;
    if (g_epo && kiln::compute_bvh_epo(nodes, tris, order, kTraversalCost, kIntersectionCost, threads, epo).ok()) {
        row.has_epo = true;
        row.epo = epo.epo_cost;
    }
    std::vector<kiln::format::TrianglePositions> leaf_tris(order.size());
    for (size_t i = 0; i < order.size(); ++i) leaf_tris[i] = tris[order[i]];
    kiln::SceneView view;
    view.nodes = nodes.data();
    view.node_count = static_cast<uint32_t>(nodes.size());
    view.triangle_positions = leaf_tris.data();
    view.triangle_count = static_cast<uint32_t>(leaf_tris.size());
    std::vector<BenchHit> kiln_primary, kiln_diffuse;
    row.primary_rays_per_s = rays_per_second(view, order, primary, threads, kiln_primary);
    row.primary = kiln::bench::compare_hits(kiln_primary, ref_primary, kHitTolerance);
    row.diffuse_rays_per_s = rays_per_second(view, order, diffuse, threads, kiln_diffuse);
    row.diffuse = kiln::bench::compare_hits(kiln_diffuse, ref_diffuse, kHitTolerance);
    row.has_traversal = true;
    wide_out = measure_cpu_wide(name, view, order, tris.size(), primary, ref_primary, kiln_primary, diffuse,
                                ref_diffuse, kiln_diffuse, threads);
    return row;
}

int run_input(const std::string& path, const Options& opt, RTCDevice device, Json& out_rows,
              std::vector<std::pair<std::string, std::vector<BenchRow>>>& md) {
    kiln::compiler::SceneIR scene;
    kiln::bench::BenchCamera camera{};
    const bool is_scene = std::filesystem::path(path).extension() == ".json";
    kiln::Status s;
    if (is_scene) {
        s = kiln::compiler::load_scene_json(path, scene);
    } else {
        scene.materials.emplace_back();
        s = kiln::compiler::import_mesh(path, glm::mat4(1.0f), 0, "bench", scene);
    }
    if (!s.ok() || scene.triangle_positions.empty()) {
        std::fprintf(stderr, "%s: %s\n", path.c_str(), s.ok() ? "no triangles" : s.message().c_str());
        return 1;
    }
    const auto& tris = scene.triangle_positions;
    if (is_scene) {
        const auto& st = scene.settings;
        camera = {{st.eye[0], st.eye[1], st.eye[2]}, {st.lookat[0], st.lookat[1], st.lookat[2]},
                  {st.up[0], st.up[1], st.up[2]}, st.fovy_degrees};
    } else {
        camera = frame_bounds(tris);
    }
    // Inputs named like "drone/scene.gltf" keep their folder's name.
    const std::filesystem::path fs_path(path);
    const std::string name = fs_path.stem() == "scene" ? (fs_path.parent_path().filename() / fs_path.filename()).string()
                                                        : fs_path.filename().string();
    std::fprintf(stderr, "%s: %zu triangles (%zu analytic primitives left out)\n", name.c_str(), tris.size(),
                 scene.analytics.size());

    // Embree's own scene (BVH4, the peer's real build), HIGH for the reference hits.
    std::vector<BenchRow> rows;
    kiln::bench::EmbreeScene high, medium;
    if (!kiln::bench::build_embree_scene(device, tris, RTC_BUILD_QUALITY_MEDIUM, medium).ok() ||
        !kiln::bench::build_embree_scene(device, tris, RTC_BUILD_QUALITY_HIGH, high).ok()) {
        std::fprintf(stderr, "%s: embree scene failed\n", name.c_str());
        return 1;
    }
    const std::vector<kiln::Ray> primary = kiln::bench::make_primary_rays(camera, opt.width, opt.height);
    std::vector<BenchHit> ref_primary, ref_diffuse;
    const double high_primary = embree_rays_per_second(high.scene, primary, opt.threads, ref_primary);
    const std::vector<kiln::Ray> diffuse = kiln::bench::make_diffuse_rays(primary, ref_primary, tris);
    BenchRow eh;
    eh.builder = "embree-scene-high";
    eh.build_seconds = high.build_seconds;
    eh.triangles = tris.size();
    eh.primary_rays_per_s = high_primary;
    eh.primary = kiln::bench::compare_hits(ref_primary, ref_primary, kHitTolerance);
    eh.diffuse_rays_per_s = embree_rays_per_second(high.scene, diffuse, opt.threads, ref_diffuse);
    eh.diffuse = kiln::bench::compare_hits(ref_diffuse, ref_diffuse, kHitTolerance);
    eh.has_traversal = true;
    // MEDIUM has no spatial splits (HIGH does), so it is the like-for-like peer of Kiln's binned
    // and sweep trees; traced on the same rays, checked against HIGH's hits.
    BenchRow em;
    em.builder = "embree-scene-medium";
    em.build_seconds = medium.build_seconds;
    em.triangles = tris.size();
    std::vector<BenchHit> medium_hits;
    em.primary_rays_per_s = embree_rays_per_second(medium.scene, primary, opt.threads, medium_hits);
    em.primary = kiln::bench::compare_hits(medium_hits, ref_primary, kHitTolerance);
    em.diffuse_rays_per_s = embree_rays_per_second(medium.scene, diffuse, opt.threads, medium_hits);
    em.diffuse = kiln::bench::compare_hits(medium_hits, ref_diffuse, kHitTolerance);
    em.has_traversal = true;
    rtcReleaseScene(medium.scene);
    rtcReleaseScene(high.scene);

    // Kiln's builders.
    const struct { const char* name; kiln::compiler::BvhBuilder builder; } kiln_builders[] = {
        {"kiln-binned", kiln::compiler::BvhBuilder::Binned},
        {"kiln-sweep", kiln::compiler::BvhBuilder::Sweep},
        {"kiln-sbvh", kiln::compiler::BvhBuilder::Sbvh},
    };
    for (const auto& kb : kiln_builders) {
        if (!opt.wanted(kb.name)) continue;
        if (kb.builder == kiln::compiler::BvhBuilder::Sbvh && tris.size() > opt.sbvh_max_tris) {
            std::fprintf(stderr, "  %s skipped (> %llu triangles)\n", kb.name,
                         static_cast<unsigned long long>(opt.sbvh_max_tris));
            continue;
        }
        kiln::compiler::BvhBuildConfig config;
        config.builder = kb.builder;
        config.max_leaf_size = kMaxLeafSize;
        config.traversal_cost = kTraversalCost;
        config.intersection_cost = kIntersectionCost;
        config.threads = opt.threads;
        kiln::compiler::BvhBuildResult built;
        const kiln::Status bs = kiln::compiler::build_bvh(tris, {}, config, built);
        if (!bs.ok()) {
            std::fprintf(stderr, "  %s: %s\n", kb.name, bs.message().c_str());
            continue;
        }
        BenchRow wide;
        rows.push_back(measure_tree(kb.name, built.nodes, built.triangle_order, tris, built.info.build_seconds,
                                    primary, ref_primary, diffuse, ref_diffuse, opt.threads, wide));
        rows.push_back(wide);
        std::fprintf(stderr, "  %s done\n", kb.name);
    }
    // Embree's builder API: binary trees converted into Kiln's layout.
    for (const RTCBuildQuality q : {RTC_BUILD_QUALITY_HIGH, RTC_BUILD_QUALITY_MEDIUM}) {
        const char* tname = q == RTC_BUILD_QUALITY_HIGH ? "embree-tree-high" : "embree-tree-medium";
        if (!opt.wanted(tname)) continue;
        kiln::bench::EmbreeTree tree;
        const kiln::Status es = kiln::bench::build_embree_tree(device, tris, q, kMaxLeafSize, kTraversalCost,
                                                               kIntersectionCost, 0.5f, tree);
        if (!es.ok()) {
            std::fprintf(stderr, "  %s: %s\n", tname, es.message().c_str());
            continue;
        }
        BenchRow wide;
        rows.push_back(measure_tree(tname, tree.nodes, tree.triangle_order, tris, tree.build_seconds, primary,
                                    ref_primary, diffuse, ref_diffuse, opt.threads, wide));
        rows.push_back(wide);
        std::fprintf(stderr, "  %s done\n", tname);
    }
    rows.push_back(eh);
    rows.push_back(em);
    Json entry;
    entry["input"] = name;
    entry["path"] = path;
    entry["triangles"] = tris.size();
    entry["analytic_primitives_left_out"] = scene.analytics.size();
    entry["primary_rays"] = primary.size();
    entry["diffuse_rays"] = diffuse.size();
    entry["rows"] = Json::array();
    for (const BenchRow& r : rows) entry["rows"].push_back(kiln::bench::row_json(r));
    out_rows.push_back(std::move(entry));
    md.emplace_back(name + " (" + std::to_string(tris.size()) + " triangles)", rows);
    return 0;
}

} // namespace

int main(int argc, char** argv) {
    Options opt;
    if (argc == 4 && std::string(argv[1]) == "--chart") {
        const kiln::Status s = kiln::bench::write_chart(argv[2], argv[3]);
        if (!s.ok()) std::fprintf(stderr, "%s\n", s.message().c_str());
        return s.ok() ? 0 : 1;
    }
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        auto next = [&]() { return std::string(i + 1 < argc ? argv[++i] : ""); };
        if (a == "--threads") opt.threads = static_cast<uint32_t>(std::stoul(next()));
        else if (a == "--width") opt.width = static_cast<uint32_t>(std::stoul(next()));
        else if (a == "--height") opt.height = static_cast<uint32_t>(std::stoul(next()));
        else if (a == "--sbvh-max-tris") opt.sbvh_max_tris = std::stoull(next());
        else if (a == "--commit") opt.commit = next();
        else if (a == "--best-of") g_best_of = std::max(1u, static_cast<uint32_t>(std::stoul(next())));
        else if (a == "--cpu-clock") opt.cpu_clock = true;
        else if (a == "--no-epo") g_epo = false;
        else if (a == "--only") {
            std::stringstream list(next());
            for (std::string item; std::getline(list, item, ',');) opt.only.push_back(item);
        }
        else if (a == "--json") opt.json_path = next();
        else if (a == "--md") opt.md_path = next();
        else opt.inputs.push_back(a);
    }
    if (opt.threads == 0) opt.threads = std::max(1u, std::thread::hardware_concurrency());
    if (opt.inputs.empty()) {
        std::fprintf(stderr, "usage: bvh_embree_bench [options] mesh-or-scene...\n");
        return 2;
    }
    if (opt.cpu_clock) kiln::bench::set_trace_clock(kiln::bench::TraceClock::ThreadCpu);
    const std::string config = "threads=" + std::to_string(opt.threads);
    RTCDevice device = rtcNewDevice(config.c_str());
    if (device == nullptr) {
        std::fprintf(stderr, "rtcNewDevice failed\n");
        return 1;
    }
    Json results = Json::array();
    std::vector<std::pair<std::string, std::vector<BenchRow>>> md;
    int rc = 0;
    for (const std::string& in : opt.inputs) rc |= run_input(in, opt, device, results, md);
    rtcReleaseDevice(device);
    kiln::bench::BenchSetup setup{opt.threads, opt.width, opt.height, kMaxLeafSize, kTraversalCost,
                                  kIntersectionCost, kHitTolerance, opt.commit, g_best_of, opt.cpu_clock};
    const Json doc = kiln::bench::make_document(setup, std::move(results));
    const std::string text = kiln::bench::render_markdown(setup, doc, md);
    std::fputs(text.c_str(), stdout);
    if (!opt.json_path.empty()) kiln::bench::write_file(opt.json_path, doc.dump(2) + "\n");
    if (!opt.md_path.empty()) kiln::bench::write_file(opt.md_path, text);
    return rc;
}
