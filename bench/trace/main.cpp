/// \file
/// kiln-trace-bench: trace-only throughput of every traversal on the same rays (docs/bench.md,
/// "Trace-only benchmark"). For each .kiln: camera, diffuse and shadow ray sets (or a ray file),
/// traced by the CPU traversals and the CUDA trace kernels, every result checked against the CPU
/// reference traversal, one Markdown + JSON table out. `--baseline DIR` runs DIR/kiln-trace-bench
/// (a previous commit's build) with the same arguments first and adds the ratio to its rows.

#include "bench/trace/report.h"
#include "bench/trace/trace_gpu.h"
#include "bench/trace/trace_rays.h"
#include "format/reader.h"
#include "runtime/host/scene_loader.h"

#include <CLI/CLI.hpp>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <sstream>
#include <thread>

namespace kiln::bench {
namespace {

struct Options {
    std::vector<std::string> scenes;
    std::string rays = "primary,diffuse,shadow";
    bool peer_camera = false;
    std::string ray_file;
    std::string write_rays;
    std::string res;
    uint32_t spp = 1;
    uint32_t grid = 0;
    std::string backend = "both";
    std::string layouts = "reference,trace,trace-loose,wide";
    uint32_t threads = 0;
    int repeats = 5;
    uint64_t min_launch = uint64_t{1} << 22;
    float tolerance = 1e-5f;
    double max_mismatch = 1e-5;
    std::string out = "out/trace_bench";
    std::string baseline;
    bool cpu_reference_only = false;
};

bool listed(const std::string& list, const std::string& item) {
    std::stringstream ss(list);
    for (std::string s; std::getline(ss, s, ',');) {
        if (s == item) return true;
    }
    return false;
}

double median(std::vector<double> v) {
    if (v.empty()) return 0.0;
    std::sort(v.begin(), v.end());
    return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

/// The traversal variants: a CPU/CUDA layout, and for CUDA the register budget.
struct Variant {
    const char* name;
    int layout; ///< CpuLayout / GpuLayout value
    bool loose_registers;
    bool on_cpu;
};
constexpr Variant kVariants[] = {
    {"reference", 0, false, true},
    {"trace", 1, false, true},
    {"trace-loose", 1, true, false},
    {"wide", 2, false, true},
};

/// The ray sets of one scene: camera rays first (they seed the others through the oracle's hits).
Status make_sets(const Options& o, const SceneView& view, uint32_t threads, std::vector<RaySet>& sets) {
    uint32_t w = view.settings->width, h = view.settings->height;
    if (!o.res.empty() && std::sscanf(o.res.c_str(), "%ux%u", &w, &h) != 2) return Status::error("--res: expected WxH");
    if (!o.ray_file.empty()) {
        RaySet f;
        KILN_TRY(read_ray_file(o.ray_file, f));
        sets.push_back(std::move(f));
    }
    if (o.peer_camera) {
        const Vec3 eye = make_vec3(view.settings->eye), target = make_vec3(view.settings->lookat);
        auto d = [](float v) { return static_cast<double>(v); };
        std::printf("peer camera: TINYBVH_EYE=%.9g,%.9g,%.9g TINYBVH_TARGET=%.9g,%.9g,%.9g\n", d(eye.x), d(eye.y),
                    d(eye.z), d(target.x), d(target.y), d(target.z));
        sets.push_back(make_peer_camera_rays(eye, target));
    }
    if (!listed(o.rays, "primary") && !listed(o.rays, "diffuse") && !listed(o.rays, "shadow")) return Status::success();
    RaySet primary = make_camera_rays(view, w, h, o.spp, o.grid);
    std::vector<TraceHit> hits;
    std::vector<uint32_t> unused;
    trace_cpu(view, CpuLayout::Reference, primary, threads, hits, unused);
    if (listed(o.rays, "diffuse")) sets.push_back(make_diffuse_rays(view, primary.rays, hits));
    if (listed(o.rays, "shadow")) {
        RaySet s = make_shadow_rays(view, primary.rays, hits);
        if (!s.rays.empty()) sets.push_back(std::move(s));
    }
    if (listed(o.rays, "primary")) sets.insert(sets.begin(), std::move(primary));
    return Status::success();
}

Row base_row(const std::string& scene, const SceneView& v, const RaySet& set, const char* backend, const char* layout) {
    Row r;
    r.scene = scene;
    r.triangles = v.triangle_count;
    r.analytics = v.analytic_count;
    r.kind = set.kind;
    r.rays = set.rays.size();
    r.backend = backend;
    r.layout = layout;
    return r;
}

void set_agreement(Row& r, const HitAgreement& g) {
    r.hit_rate = g.rays ? static_cast<double>(g.hits) / static_cast<double>(g.rays) : 0.0;
    r.same = g.same;
    r.ties = g.ties;
    r.mismatches = g.mismatches;
    r.max_relative_t = g.max_relative_t;
}

Status bench_scene(const Options& o, const std::string& path, GpuTracer* gpu, std::vector<Row>& rows,
                   std::string& device) {
    format::KilnFile file;
    KILN_TRY(format::KilnFile::open(path, file));
    SceneView view;
    KILN_TRY(host::make_scene_view(file, view));
    const uint32_t threads = o.threads ? o.threads : std::max(1u, std::thread::hardware_concurrency());
    std::vector<RaySet> sets;
    KILN_TRY(make_sets(o, view, threads, sets));
    const std::string scene = std::filesystem::path(path).stem().string();
    const bool want_cpu = o.backend == "cpu" || o.backend == "both";
    const bool want_gpu = gpu != nullptr;
    if (want_gpu) {
        KILN_TRY(gpu->init(view));
        device = gpu->device_name();
    }
    for (const RaySet& set : sets) {
        if (!o.write_rays.empty()) {
            KILN_TRY(write_ray_file(o.write_rays + "/" + scene + "_" + set.kind + ".rays", set.rays));
        }
        std::vector<TraceHit> oracle_hits, hits;
        std::vector<uint32_t> oracle_occ, occ;
        const double oracle_s = trace_cpu(view, CpuLayout::Reference, set, threads, oracle_hits, oracle_occ);
        auto check = [&](Row& r, const std::vector<TraceHit>& h, const std::vector<uint32_t>& a) {
            set_agreement(r, set.any_hit ? compare_any(oracle_occ, a) : compare_closest(set.rays, oracle_hits, h, o.tolerance));
        };
        for (const Variant& v : kVariants) {
            const int l = v.layout;
            if (!listed(o.layouts, v.name)) continue;
            const bool present = l == 0 || (l == 1 ? view.trace_node_count != 0 : view.wide_node_count != 0);
            if (!present) continue;
            if (want_cpu && v.on_cpu && (l == 0 || !o.cpu_reference_only)) {
                Row r = base_row(scene, view, set, "cpu", v.name);
                double best = oracle_s;
                std::vector<double> all{oracle_s};
                if (l != 0) {
                    all.clear();
                    for (int k = 0; k < std::max(1, o.repeats / 2); ++k) {
                        all.push_back(trace_cpu(view, static_cast<CpuLayout>(l), set, threads, hits, occ));
                    }
                    best = *std::min_element(all.begin(), all.end());
                    check(r, hits, occ);
                } else {
                    check(r, oracle_hits, oracle_occ);
                }
                r.threads = threads;
                r.best_mrays = static_cast<double>(set.rays.size()) / best * 1e-6;
                r.median_mrays = static_cast<double>(set.rays.size()) / median(all) * 1e-6;
                rows.push_back(r);
            }
            if (want_gpu && gpu->has(static_cast<GpuLayout>(l))) {
                GpuRun run;
                KILN_TRY(gpu->run(static_cast<GpuLayout>(l), v.loose_registers, set, o.min_launch, o.repeats, run));
                Row r = base_row(scene, view, set, "cuda", v.name);
                check(r, run.hits, run.occluded);
                const double best_ms = *std::min_element(run.ms.begin(), run.ms.end());
                r.launch_rays = run.launch_rays;
                r.best_mrays = static_cast<double>(run.launch_rays) / (best_ms * 1e-3) * 1e-6;
                r.median_mrays = static_cast<double>(run.launch_rays) / (median(run.ms) * 1e-3) * 1e-6;
                r.registers = run.registers;
                r.local_bytes = run.local_bytes;
                r.warps_per_sm = run.warps_per_sm;
                r.max_warps_per_sm = run.max_warps_per_sm;
                rows.push_back(r);
            }
            std::fprintf(stderr, "%s %s %s done\n", scene.c_str(), set.kind.c_str(), v.name);
        }
    }
    return Status::success();
}

/// Runs the baseline binary with the same arguments, its table written beside ours.
Status run_baseline(const Options& o, int argc, char** argv, std::vector<Row>& rows) {
    const std::string exe = o.baseline + "/kiln-trace-bench";
    if (!std::filesystem::exists(exe)) return Status::error("--baseline: " + exe + " not found");
    std::string cmd = "'" + exe + "'";
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        if (a == "--baseline" || a == "--out") {
            ++i;
            continue;
        }
        cmd += " '" + a + "'";
    }
    const std::string prefix = o.out + ".baseline";
    cmd += " --out '" + prefix + "'";
    std::fprintf(stderr, "baseline: %s\n", cmd.c_str());
    if (std::system(cmd.c_str()) != 0) return Status::error("the baseline run failed: " + cmd);
    return read_rows_json(prefix + ".json", rows);
}

int run(int argc, char** argv) {
    Options o;
    CLI::App cli{"kiln-trace-bench: trace-only throughput of Kiln's traversals (docs/bench.md)"};
    cli.add_option("scenes", o.scenes, ".kiln files")->required()->check(CLI::ExistingFile);
    cli.add_option("--rays", o.rays, "ray sets: primary,diffuse,shadow (default all; 'none' for only --peer-camera / --ray-file)");
    cli.add_flag("--peer-camera", o.peer_camera,
                 "also trace tinybvh's speed-test rays (480x320 x 4x4 grid, its camera formulas) from the scene's eye "
                 "towards its lookat; prints the TINYBVH_EYE / TINYBVH_TARGET that give the peer the same rays");
    cli.add_option("--ray-file", o.ray_file, "also trace rays from FILE (float32 origin xyz, direction xyz, tmin, tmax per ray)");
    cli.add_option("--write-rays", o.write_rays, "write every ray set to DIR/<scene>_<kind>.rays (the --ray-file layout)");
    cli.add_option("--res", o.res, "camera ray resolution WxH (default: the scene's)");
    cli.add_option("--spp", o.spp, "jittered camera samples per pixel (default 1)");
    cli.add_option("--grid", o.grid, "camera rays on a regular NxN grid per pixel through the lens centre (overrides --spp)");
    cli.add_option("--backend", o.backend, "cpu, cuda or both (default both; cuda rows need a device)")
        ->check(CLI::IsMember({"cpu", "cuda", "both"}));
    cli.add_option("--layouts", o.layouts, "traversals: reference,trace,trace-loose,wide (default all the file has; "
                                           "trace-loose: the trace kernel with 128 instead of 64 registers, CUDA only)");
    cli.add_option("--threads", o.threads, "CPU threads (default all)");
    cli.add_option("--repeats", o.repeats, "timed CUDA launches after a warm-up (default 5)")->check(CLI::Range(1, 1000));
    cli.add_option("--min-launch", o.min_launch, "rays per CUDA launch at least (the set repeated; default 4194304)");
    cli.add_option("--tolerance", o.tolerance, "t difference accepted against the CPU reference, relative to t + |origin| / |direction| (default 1e-5)");
    cli.add_option("--max-mismatch", o.max_mismatch, "share of a set's rays that may disagree with the reference (default 1e-5)");
    cli.add_flag("--cpu-reference-only", o.cpu_reference_only, "on the CPU time only the reference traversal (the oracle)");
    cli.add_option("--out", o.out, "writes OUT.md and OUT.json (default out/trace_bench)");
    cli.add_option("--baseline", o.baseline, "DIR holding a previous build's kiln-trace-bench: run it first, add ratios");
    CLI11_PARSE(cli, argc, argv);

    std::vector<Row> baseline;
    if (!o.baseline.empty()) {
        if (Status s = run_baseline(o, argc, argv, baseline); !s.ok()) {
            std::fprintf(stderr, "kiln-trace-bench: %s\n", s.message().c_str());
            return 1;
        }
    }
    std::unique_ptr<GpuTracer> gpu;
    if (o.backend != "cpu") {
        gpu = std::make_unique<GpuTracer>();
        if (Status s = GpuTracer::probe(); !s.ok()) {
            if (o.backend == "cuda") {
                std::fprintf(stderr, "kiln-trace-bench: %s\n", s.message().c_str());
                return 1;
            }
            std::fprintf(stderr, "kiln-trace-bench: no CUDA rows (%s)\n", s.message().c_str());
            gpu.reset();
        }
    }
    std::vector<Row> rows;
    std::string device;
    for (const std::string& path : o.scenes) {
        if (Status s = bench_scene(o, path, gpu.get(), rows, device); !s.ok()) {
            std::fprintf(stderr, "kiln-trace-bench: %s\n", s.message().c_str());
            return 1;
        }
    }
    apply_baseline(baseline, rows);
    if (Status s = write_report(o.out, device, rows); !s.ok()) {
        std::fprintf(stderr, "kiln-trace-bench: %s\n", s.message().c_str());
        return 1;
    }
    std::fprintf(stderr, "wrote %s.md and %s.json\n", o.out.c_str(), o.out.c_str());
    // Device and host round differently (nvcc contracts to FMAs), which may move a hit across a
    // silhouette edge; more than o.max_mismatch of a set's rays disagreeing fails the run.
    int rc = 0;
    for (const Row& r : rows) {
        if (static_cast<double>(r.mismatches) > o.max_mismatch * static_cast<double>(r.rays)) {
            std::fprintf(stderr, "kiln-trace-bench: %s %s %s %s: %llu of %llu rays disagree with the reference\n",
                         r.scene.c_str(), r.kind.c_str(), r.backend.c_str(), r.layout.c_str(),
                         static_cast<unsigned long long>(r.mismatches), static_cast<unsigned long long>(r.rays));
            rc = 3;
        }
    }
    return rc;
}

} // namespace
} // namespace kiln::bench

int main(int argc, char** argv) { return kiln::bench::run(argc, argv); }
