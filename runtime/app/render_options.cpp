#include "runtime/app/render_options.h"

#include "format/kiln_format.h"
#include "runtime/app/backend.h"
#include "runtime/app/build_info.h"
#include "runtime/app/option_checks.h"
#include "runtime/app/tev_protocol.h"

#include <CLI/CLI.hpp>

namespace kiln::app {
namespace {

/// A CLI11 check from one of option_checks.h's (an empty string = good).
template <class Check> CLI::Validator check(Check fn, const std::string& description) {
    return CLI::Validator([fn](std::string& text) { return fn(text); }, description);
}

CLI::Validator integer(uint64_t min, uint64_t max, const char* note = nullptr) {
    return check([=](const std::string& t) { return check_integer(t, min, max, note); }, "");
}

CLI::Validator seconds(bool allow_zero) {
    return check([=](const std::string& t) { return check_seconds(t, allow_zero); }, "");
}

/// Options only the CUDA backend reads; given to a CPU render they are ignored (with a warning).
constexpr const char* kCudaOnlyOptions[] = {
    "--pipeline",     "--sort",    "--shade-kernels", "--compact",    "--samples-per-wave",
    "--gpu-textures", "--gpu-bvh", "--gpu-bvh-order", "--path-regen", "--spread-samples", "--gpus"};

/// --display-server and its companions (docs/kiln-render.md, "Live view in tev").
void add_display_options(CLI::App& cli, RenderOptions& opt) {
    cli.add_option("--display-server", opt.display_server,
                   "Stream the image to the tev viewer at HOST:PORT (HOST alone: tev's port 14158) "
                   "while rendering; a viewer absent or gone is retried, never waited for")
        ->check(check(
            [](const std::string& t) {
                DisplayAddress address;
                return parse_display_address(t, address);
            },
            ""));
    cli.add_option("--display-interval", opt.display_interval,
                   "Seconds between two updates of the viewer (default 2; the last image is "
                   "always sent)")
        ->check(seconds(false));
    cli.add_option("--display-aov", opt.display_aovs,
                   "AOVs sent to the viewer besides R, G, B: some of the --aov ones, or none "
                   "(default: all the --aov ones)")
        ->delimiter(',');
}

} // namespace

std::string version_text() {
    std::string s = std::string("kiln-render " KILN_VERSION " (commit ") + build_commit() + ")\n";
    s += ".kiln format " + std::to_string(format::kVersionMajor) + "." +
         std::to_string(format::kVersionMinor) + " (reads major " +
         std::to_string(format::kVersionMajor) + ", any minor)\n";
    s += "backends: " + built_backends();
    return s;
}

std::vector<std::string> cuda_only_options_given(const CLI::App& cli) {
    std::vector<std::string> given;
    for (const char* name : kCudaOnlyOptions) {
        if (cli.count(name) > 0)
            given.emplace_back(name);
    }
    return given;
}

void add_render_options(CLI::App& cli, RenderOptions& opt) {
    // Counts the EXR header stores as OpenEXR ints (signed 32-bit) stop at INT32_MAX.
    constexpr uint64_t kInt = INT32_MAX;
    cli.set_version_flag("--version", version_text());
    cli.add_option("scene", opt.scene, "Compiled scene (.kiln, written by kiln-compile)")
        ->required();
    cli.add_option("-o,--output", opt.output,
                   "Output image, .exr (linear, with AOV layers) or .png (default: FILE.png of "
                   "the scene, in the current directory)");
    cli.add_option("--spp", opt.spp, "Samples per pixel (default: the scene's ITERATIONS)")
        ->check(integer(1, kInt, "samples per pixel"));
    cli.add_option("--target-noise", opt.target_noise,
                   "Adaptive sampling to this relative error (two half-buffers, 3x3 window), "
                   "e.g. 0.01, of the image's mean or of every pixel (--adaptive-goal); --spp is "
                   "then the upper bound")
        ->check(check([](const std::string& t) { return check_relative_error(t); }, ""));
    cli.add_option("--min-spp", opt.min_spp,
                   "With --target-noise: samples every pixel takes before it may stop (default "
                   "max(16, spp/16))")
        ->check(integer(2, kInt, "samples before a pixel may stop"));
    cli.add_option("--adaptive-goal", opt.adaptive_goal,
                   "With --target-noise: mean (default: the image's mean relative error reaches "
                   "the target for the least cost, each pixel's cost per sample counted), "
                   "mean-samples (the same for the fewest samples) or pixel (every pixel's own "
                   "error does)")
        ->check(CLI::IsMember({"mean", "mean-samples", "pixel"}));
    cli.add_option("--depth", opt.depth,
                   "Ray-surface intersections per path, camera hit included (default: DEPTH)")
        ->check(integer(1, kInt, "intersections per path"));
    cli.add_option("--seed", opt.seed, "Random seed (default 0)")
        ->check(
            integer(0, kInt, "the random seed: each value gives the same image with other noise"));
    cli.add_option("--res", opt.res,
                   "Resolution WxH (default: the scene's RES; each side at most 65536)")
        ->check(check(
            [](const std::string& t) {
                uint32_t w = 0, h = 0;
                return parse_resolution(t, w, h);
            },
            ""));
    cli.add_option("--backend", opt.backend, "auto, cuda or cpu")
        ->check(CLI::IsMember({"auto", "cuda", "cpu"}));
    cli.add_option("--threads", opt.threads, "CPU threads (default: all cores)")
        ->check(integer(0, kMaxThreads, "CPU threads; 0 = all cores"));
    cli.add_option("--tile", opt.tile, "CPU tile edge in pixels (default 16)")
        ->check(integer(1, kMaxImageEdge, "tile edge in pixels"));
    cli.add_option("--cpu-bvh", opt.cpu_bvh,
                   "CPU: wide (default: the 8-wide tree derived at load, AVX2 when the CPU has it) "
                   "or reference (the scalar traversal of the file's binary BvhNodes); the same image")
        ->check(CLI::IsMember({"wide", "reference"}));
    cli.add_option("--time-limit", opt.time_limit,
                   "Stop after the sample pass that crosses this many seconds")
        ->check(seconds(true));
    cli.add_option("--aov", opt.aovs,
                   "AOVs to write: albedo, normal, depth, material_id, metal_rough, bvh_heat, all")
        ->delimiter(',');
    cli.add_flag("--stats", opt.stats, "Print statistics at the end");
    cli.add_option("--stats-json", opt.stats_json,
                   "Write the statistics as JSON to this file (- = standard output)");
    cli.add_flag("-q,--quiet", opt.quiet, "No progress display");
    cli.add_option("--png-encoding", opt.png_encoding,
                   "srgb (sRGB OETF) or linear (floor(255*clamp(v)), the CIS 565 base code)")
        ->check(CLI::IsMember({"srgb", "linear"}));
    cli.add_option("--exr-type", opt.exr_type, "EXR channel type: float or half")
        ->check(CLI::IsMember({"float", "half"}));
    cli.add_option("--rr", opt.rr, "Russian roulette: on or off")
        ->check(CLI::IsMember({"on", "off"}));
    cli.add_option("--pipeline", opt.pipeline,
                   "CUDA: megakernel (default: fastest on the bench, bench/results) or wavefront "
                   "(a kernel per stage over path queues)")
        ->check(CLI::IsMember({"wavefront", "megakernel"}));
    cli.add_option("--sort", opt.sort,
                   "CUDA wavefront: sort paths by material before shading (default off)")
        ->check(CLI::IsMember({"on", "off"}));
    cli.add_option("--shade-kernels", opt.shade_kernels,
                   "CUDA wavefront with --sort on: unified (one kernel, default) or per-class (one "
                   "per material class)")
        ->check(CLI::IsMember({"unified", "per-class"}));
    cli.add_option("--gpu-textures", opt.gpu_textures,
                   "CUDA: hardware (texture objects, default) or software (the CPU's sampler, "
                   "bit-exact with --backend cpu)")
        ->check(CLI::IsMember({"hardware", "software"}));
    cli.add_option("--gpu-bvh", opt.gpu_bvh,
                   "CUDA: trace (default: the binary tree in the GPU trace layout, TraceBvhNodes; "
                   "binary when absent), "
                   "binary (the reference traversal of BvhNodes) or wide (the 8-wide compressed "
                   "BVH; binary when absent)")
        ->check(CLI::IsMember({"trace", "binary", "wide"}));
    cli.add_option("--gpu-bvh-order", opt.gpu_bvh_order,
                   "CUDA with --gpu-bvh wide: octant (children by ray direction, default) or off "
                   "(stored order)")
        ->check(CLI::IsMember({"octant", "off"}));
    cli.add_option("--path-regen", opt.path_regen,
                   "CUDA megakernel: on (a lane starts its pixel's next sample as soon as its path "
                   "ends, default) or off "
                   "(each sample waits for the warp's longest path); the same image either way")
        ->check(CLI::IsMember({"on", "off"}));
    cli.add_option("--spread-samples", opt.spread_samples,
                   "CUDA megakernel: auto (trace a pixel's samples on several threads while fewer "
                   "pixels are sampling than the GPU holds threads, default), on or off (one thread "
                   "per pixel); the same image either way")
        ->check(CLI::IsMember({"auto", "on", "off"}));
    cli.add_option("--compact", opt.compact,
                   "CUDA wavefront: compact ended paths out of the queue (default on)")
        ->check(CLI::IsMember({"on", "off"}));
    cli.add_option("--samples-per-wave", opt.samples_per_wave,
                   "CUDA wavefront: most samples of every pixel per wave (default 4; fewer if "
                   "memory is short)")
        ->check(integer(1, 1024, "samples of every pixel per wave"));
    cli.add_option("--integrator", opt.integrator,
                   "path (next-event estimation + MIS, default) or bsdf (BSDF sampling only, the "
                   "reference)")
        ->check(CLI::IsMember({"path", "bsdf"}));
    cli.add_option(
        "--env", opt.env,
        "Environment map: a name or index of the file's maps (kiln-dump lists them), or none "
        "(default: the scene's own)");
    cli.add_option(
        "--checkpoint", opt.checkpoint,
        "Save the render state here (atomically) periodically, on SIGINT/SIGTERM, at the "
        "time limit and at the end; --resume FILE continues it");
    cli.add_option("--checkpoint-every", opt.checkpoint_every,
                   "Seconds between checkpoints (default 300)")
        ->check(seconds(false));
    cli.add_option(
        "--resume", opt.resume,
        "Continue the render saved in this checkpoint (same scene, settings and version)");
    cli.add_option("--write-partial-images", opt.partial_every,
                   "Also write the image so far every this many seconds (atomically)")
        ->check(seconds(false));
    cli.add_option(
           "--gpus", opt.gpus,
           "CUDA: all, or a count of devices to render on (one process: a thread each; MPI: the "
           "ranks of a machine share them; docs/multi-gpu.md)")
        ->check(check(
            [](const std::string& t) {
                return t == "all"
                           ? std::string()
                           : check_integer(t, 1, 1024, "or all: the CUDA devices to render on");
            },
            ""));
    add_display_options(cli, opt);
}

} // namespace kiln::app
