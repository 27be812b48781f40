// kiln-render: maps a .kiln file, validates it, path traces it and writes the image.
// Exit status: 0 success, 1 bad input file / render or write failure, 2 bad command line,
// 128 + N stopped by signal N (SIGINT, SIGTERM) after writing the checkpoint and the partial image.

#include "format/kiln_format.h"
#include "format/reader.h"
#include "format/writer.h"
#include "runtime/app/outputs.h"
#include "runtime/app/progress.h"
#include "runtime/app/stats.h"
#include "runtime/app/backend.h"
#include "runtime/app/checkpoint.h"
#include "format/checksum.h"
#include "runtime/app/environment_choice.h"
#include "runtime/app/render_group.h"
#include "runtime/host/scene_loader.h"

#include <CLI/CLI.hpp>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <unistd.h>
#include <vector>

namespace {

using Clock = std::chrono::steady_clock;
using namespace kiln;

double seconds_since(Clock::time_point t0) {
    return std::chrono::duration<double>(Clock::now() - t0).count();
}

struct Options {
    std::string scene;
    std::string output;
    uint32_t spp = 0;   // 0 = scene ITERATIONS
    uint32_t depth = 0; // 0 = scene DEPTH
    uint32_t seed = 0;
    std::string res;
    std::string backend = "auto";
    uint32_t threads = 0;
    uint32_t tile = 16;
    double time_limit = 0.0;
    std::vector<std::string> aovs;
    bool stats = false;
    std::string stats_json;
    bool quiet = false;
    std::string png_encoding = "srgb";
    std::string exr_type = "float";
    std::string rr = "on";
    std::string pipeline = "megakernel";
    std::string sort = "off";
    std::string shade_kernels = "unified";
    std::string gpu_textures = "hardware";
    std::string gpu_bvh = "trace";
    std::string path_regen = "on";
    std::string gpu_bvh_order = "octant";
    std::string compact = "on";
    uint32_t samples_per_wave = 4;
    std::string integrator = "path";
    std::string env; // empty = the scene's own map
    std::string checkpoint;
    double checkpoint_every = 300.0;
    std::string resume;
    double partial_every = 0.0;
    std::string gpus; // empty: one device
};

std::string version_text() {
    std::string s = "kiln-render " KILN_VERSION "\n";
    s += ".kiln format " + std::to_string(format::kVersionMajor) + "." +
         std::to_string(format::kVersionMinor) + " (reads major " +
         std::to_string(format::kVersionMajor) + ", any minor)\n";
    s += "backends: " + app::built_backends();
    return s;
}

bool parse_resolution(const std::string& text, uint32_t& w, uint32_t& h) {
    unsigned long a = 0, b = 0;
    char x = 0, rest = 0;
    if (std::sscanf(text.c_str(), "%lu%c%lu%c", &a, &x, &b, &rest) != 3) return false;
    if ((x != 'x' && x != 'X') || a == 0 || b == 0 || a > 65536 || b > 65536) return false;
    w = static_cast<uint32_t>(a);
    h = static_cast<uint32_t>(b);
    return true;
}

int fail(const std::string& message, int code = 1) {
    const app::RenderGroup* group = app::current_render_group();
    std::fprintf(stderr, "kiln-render: %s%s\n", group ? group->message_prefix().c_str() : "", message.c_str());
    if (group != nullptr) group->abort_if_distributed(code); // no rank waits for this one forever
    return code;
}

} // namespace

int main(int argc, char** argv) {
    const Clock::time_point start = Clock::now();
    app::RenderGroup group(argc, argv); // kiln-render-mpi: the MPI job (docs/multi-gpu.md)
    Options opt;
    CLI::App cli{"kiln-render: path traces a compiled .kiln scene", "kiln-render"};
    cli.set_version_flag("--version", version_text());
    cli.add_option("scene", opt.scene, "Compiled scene (.kiln)")->required();
    cli.add_option("-o,--output", opt.output,
                   "Output image, .exr (linear, with AOV layers) or .png (default: FILE.png of "
                   "the scene, in the current directory)");
    cli.add_option("--spp", opt.spp, "Samples per pixel (default: the scene's ITERATIONS)")
        ->check(CLI::PositiveNumber);
    cli.add_option("--depth", opt.depth,
                   "Ray-surface intersections per path, camera hit included (default: DEPTH)")
        ->check(CLI::PositiveNumber);
    cli.add_option("--seed", opt.seed, "Random seed (default 0)");
    cli.add_option("--res", opt.res, "Resolution WxH (default: the scene's RES)");
    cli.add_option("--backend", opt.backend, "auto, cuda or cpu")
        ->check(CLI::IsMember({"auto", "cuda", "cpu"}));
    cli.add_option("--threads", opt.threads, "CPU threads (default: all cores)");
    cli.add_option("--tile", opt.tile, "CPU tile edge in pixels (default 16)")
        ->check(CLI::PositiveNumber);
    cli.add_option("--time-limit", opt.time_limit,
                   "Stop after the sample pass that crosses this many seconds")
        ->check(CLI::NonNegativeNumber);
    cli.add_option("--aov", opt.aovs,
                   "AOVs to write: albedo, normal, depth, material_id, metal_rough, bvh_heat, all")
        ->delimiter(',');
    cli.add_flag("--stats", opt.stats, "Print statistics at the end");
    cli.add_option("--stats-json", opt.stats_json, "Write the statistics as JSON to this file");
    cli.add_flag("-q,--quiet", opt.quiet, "No progress display");
    cli.add_option("--png-encoding", opt.png_encoding,
                   "srgb (sRGB OETF) or linear (floor(255*clamp(v)), the CIS 565 base code)")
        ->check(CLI::IsMember({"srgb", "linear"}));
    cli.add_option("--exr-type", opt.exr_type, "EXR channel type: float or half")
        ->check(CLI::IsMember({"float", "half"}));
    cli.add_option("--rr", opt.rr, "Russian roulette: on or off")
        ->check(CLI::IsMember({"on", "off"}));
    cli.add_option("--pipeline", opt.pipeline,
                   "CUDA: megakernel (default: fastest on the bench, bench/results) or wavefront (a kernel per stage over path queues)")
        ->check(CLI::IsMember({"wavefront", "megakernel"}));
    cli.add_option("--sort", opt.sort, "CUDA wavefront: sort paths by material before shading (default off)")
        ->check(CLI::IsMember({"on", "off"}));
    cli.add_option("--shade-kernels", opt.shade_kernels,
                   "CUDA wavefront with --sort on: unified (one kernel, default) or per-class (one per material class)")
        ->check(CLI::IsMember({"unified", "per-class"}));
    cli.add_option("--gpu-textures", opt.gpu_textures,
                   "CUDA: hardware (texture objects, default) or software (the CPU's sampler, bit-exact with --backend cpu)")
        ->check(CLI::IsMember({"hardware", "software"}));
    cli.add_option("--gpu-bvh", opt.gpu_bvh,
                   "CUDA: trace (default: the binary tree in the GPU trace layout, TraceBvhNodes; binary when absent), "
                   "binary (the reference traversal of BvhNodes) or wide (the 8-wide compressed BVH; binary when absent)")
        ->check(CLI::IsMember({"trace", "binary", "wide"}));
    cli.add_option("--gpu-bvh-order", opt.gpu_bvh_order,
                   "CUDA with --gpu-bvh wide: octant (children by ray direction, default) or off (stored order)")
        ->check(CLI::IsMember({"octant", "off"}));
    cli.add_option("--path-regen", opt.path_regen,
                   "CUDA megakernel: on (a lane starts its pixel's next sample as soon as its path ends, default) or off "
                   "(each sample waits for the warp's longest path); the same image either way")
        ->check(CLI::IsMember({"on", "off"}));
    cli.add_option("--compact", opt.compact, "CUDA wavefront: compact ended paths out of the queue (default on)")
        ->check(CLI::IsMember({"on", "off"}));
    cli.add_option("--samples-per-wave", opt.samples_per_wave,
                   "CUDA wavefront: most samples of every pixel per wave (default 4; fewer if memory is short)")
        ->check(CLI::Range(1u, 1024u));
    cli.add_option("--integrator", opt.integrator,
                   "path (next-event estimation + MIS, default) or bsdf (BSDF sampling only, the reference)")
        ->check(CLI::IsMember({"path", "bsdf"}));
    cli.add_option("--env", opt.env,
                   "Environment map: a name or index of the file's maps (kiln-dump lists them), or none "
                   "(default: the scene's own)");
    cli.add_option("--checkpoint", opt.checkpoint,
                   "Save the render state here (atomically) periodically, on SIGINT/SIGTERM, at the "
                   "time limit and at the end; --resume FILE continues it");
    cli.add_option("--checkpoint-every", opt.checkpoint_every,
                   "Seconds between checkpoints (default 300)")
        ->check(CLI::PositiveNumber);
    cli.add_option("--resume", opt.resume,
                   "Continue the render saved in this checkpoint (same scene, settings and version)");
    cli.add_option("--write-partial-images", opt.partial_every,
                   "Also write the image so far every this many seconds (atomically)")
        ->check(CLI::PositiveNumber);
    cli.add_option("--gpus", opt.gpus,
                   "CUDA: all, or a count of devices to render on (one process: a thread each; MPI: the "
                   "ranks of a machine share them; docs/multi-gpu.md)");
    try {
        cli.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        const int code = cli.exit(e);
        return code == 0 ? 0 : 2;
    }

    uint32_t aov_mask = 0;
    for (const std::string& name : opt.aovs) {
        host::Aov aov;
        if (name == "all") {
            aov_mask = host::kAllAovs;
        } else if (host::aov_from_name(name, aov)) {
            aov_mask |= host::aov_bit(aov);
        } else {
            return fail("--aov: unknown AOV '" + name + "'", 2);
        }
    }
    uint32_t res_w = 0, res_h = 0;
    if (!opt.res.empty() && !parse_resolution(opt.res, res_w, res_h)) {
        return fail("--res: expected WxH with positive integers, got '" + opt.res + "'", 2);
    }
    if (!opt.output.empty() && !app::is_exr_path(opt.output) &&
        std::filesystem::path(opt.output).extension() != ".png") {
        return fail("-o: the output must end in .exr or .png: " + opt.output, 2);
    }
    const bool progress_on = !opt.quiet;

    // Open: map + validate. No parsing.
    app::RenderStats stats;
    stats.scene = opt.scene;
    // The CUDA context (~0.25 s) is created on a thread of its own while the file is mapped and
    // validated (one device, one process; several devices and MPI ranks create theirs in the backend).
    std::optional<cuda::ContextPrewarm> prewarm;
    if (opt.backend != "cpu" && opt.gpus.empty() && group.size() == 1 && cuda::built()) prewarm.emplace(0);
    Clock::time_point t = Clock::now();
    format::KilnFile file;
    if (Status s = format::KilnFile::open(opt.scene, file); !s.ok()) return fail(s.message());
    stats.map_validate_s = seconds_since(t);
    if (prewarm) stats.context_prewarm_s = prewarm->join();
    stats.file_bytes = file.file_bytes().size();

    t = Clock::now();
    SceneView scene;
    if (Status s = host::make_scene_view(file, scene); !s.ok()) return fail(s.message());
    stats.scene_view_s = seconds_since(t);
    stats.scene_bytes = host::scene_view_bytes(scene);

    const format::SceneSettings& ss = *scene.settings;
    RenderSettings rs;
    rs.width = res_w ? res_w : ss.width;
    rs.height = res_h ? res_h : ss.height;
    rs.max_depth = opt.depth ? opt.depth : ss.max_depth;
    rs.seed = opt.seed;
    if (opt.rr == "off") rs.rr_start_depth = 0;
    rs.integrator = static_cast<uint32_t>(opt.integrator == "bsdf" ? IntegratorMode::Bsdf : IntegratorMode::Path);
    if (!opt.env.empty()) {
        if (Status s = app::resolve_environment(file, scene, opt.env, rs.environment); !s.ok()) {
            return fail(s.message(), 2);
        }
    }
    const uint32_t spp = opt.spp ? opt.spp : ss.samples_per_pixel;
    if (spp == 0) return fail(opt.scene + ": the scene asks for 0 samples per pixel; pass --spp");

    std::string output = opt.output;
    if (output.empty()) {
        std::string base = std::filesystem::path(file.string(ss.output_name)).filename().string();
        if (base.empty()) base = std::filesystem::path(opt.scene).stem().string();
        output = base + ".png";
    }

    app::BackendOptions bo;
    bo.kind = opt.backend;
    bo.threads = opt.threads;
    bo.tile_size = opt.tile;
    bo.aov_mask = aov_mask;
    bo.verbose = progress_on;
    bo.pipeline = opt.pipeline;
    bo.sort = opt.sort == "on";
    bo.per_class = opt.shade_kernels == "per-class";
    bo.compact = opt.compact == "on";
    bo.hardware_textures = opt.gpu_textures == "hardware";
    bo.wide_bvh = opt.gpu_bvh == "wide";
    bo.trace_bvh = opt.gpu_bvh == "trace";
    bo.path_regen = opt.path_regen == "on";
    bo.wide_ordered = opt.gpu_bvh_order == "octant";
    bo.samples_per_wave = opt.samples_per_wave;
    std::unique_ptr<app::RenderBackend> backend;
    if (Status s = group.make_backend(scene, rs, bo, opt.gpus, backend); !s.ok()) return fail(s.message());
    if (!group.root()) return group.serve(*backend); // MPI ranks 1..N-1: rank 0 drives the render
    app::RenderBackend& renderer = *backend;
    stats.backend = renderer.name();

    // Checkpoints: what identifies this render, and the state of the one being resumed.
    app::Checkpoint ckpt;
    ckpt.width = rs.width;
    ckpt.height = rs.height;
    ckpt.spp_target = spp;
    ckpt.tool_version = KILN_VERSION;
    if (!opt.checkpoint.empty() || !opt.resume.empty()) {
        ckpt.scene_bytes = file.file_bytes().size();
        ckpt.scene_hash = format::xxhash64(file.file_bytes().data(), file.file_bytes().size());
        const bool cuda = std::string(renderer.name()) == "cuda";
        ckpt.settings = app::render_settings_key(
            {{"resolution", std::to_string(rs.width) + "x" + std::to_string(rs.height)},
             {"depth", std::to_string(rs.max_depth)},
             {"seed", std::to_string(rs.seed)},
             {"rr_start_depth", std::to_string(rs.rr_start_depth)},
             {"integrator", opt.integrator},
             {"env", opt.env},
             {"aov_mask", std::to_string(aov_mask)},
             {"backend", cuda ? "cuda/" + opt.pipeline + "/textures-" + opt.gpu_textures : std::string(renderer.name())}});
    }
    app::install_stop_handlers(); // SIGINT/SIGTERM: finish the pass, save, write the image, exit
    app::install_mapping_fault_handler(opt.scene);
    double resumed_seconds = 0.0;
    if (!opt.resume.empty()) {
        app::Checkpoint saved;
        if (Status s = app::read_checkpoint(opt.resume, saved); !s.ok()) return fail(s.message());
        if (Status s = app::check_checkpoint_matches(saved, opt.resume, ckpt.scene_hash, ckpt.scene_bytes,
                                                     ckpt.settings);
            !s.ok()) {
            return fail(s.message());
        }
        if (saved.state.samples_done > spp) {
            return fail(opt.resume + ": the checkpoint already holds " + std::to_string(saved.state.samples_done) +
                        " spp, more than the " + std::to_string(spp) + " asked for");
        }
        if (Status s = renderer.load_state(saved.state); !s.ok()) return fail(opt.resume + ": " + s.message());
        resumed_seconds = saved.render_seconds;
        if (progress_on) {
            std::fprintf(stderr, "kiln-render: resuming %s at %u of %u spp\n", opt.resume.c_str(),
                         saved.state.samples_done, spp);
        }
    }
    const auto save_checkpoint = [&](double render_s) -> Status {
        ckpt.render_seconds = resumed_seconds + render_s;
        KILN_TRY(renderer.save_state(ckpt.state));
        return app::write_checkpoint(opt.checkpoint, ckpt);
    };
    // The image so far (means), written atomically: the final image, and partial ones.
    const auto write_image = [&](double render_s, std::vector<std::string>& written) -> Status {
        app::RenderedImage image;
        image.width = rs.width;
        image.height = rs.height;
        KILN_TRY(renderer.mean_radiance(image.rgb));
        for (uint32_t i = 0; i < host::kAovCount; ++i) {
            if ((aov_mask & (1u << i)) == 0) continue;
            KILN_TRY(renderer.mean_aov(static_cast<host::Aov>(i), image.aovs[i]));
        }
        app::OutputOptions out;
        out.path = output;
        out.exr_type = opt.exr_type == "half" ? image::ExrPixelType::Half : image::ExrPixelType::Float;
        out.png_encoding = opt.png_encoding == "linear" ? image::PngEncoding::Linear
                                                        : image::PngEncoding::Srgb;
        char seconds[32];
        std::snprintf(seconds, sizeof(seconds), "%.3f", resumed_seconds + render_s);
        out.metadata = {{"kiln:spp", std::to_string(renderer.samples_done())},
                        {"kiln:seed", std::to_string(rs.seed)},
                        {"kiln:depth", std::to_string(rs.max_depth)},
                        {"kiln:render_seconds", seconds},
                        {"kiln:version", KILN_VERSION},
                        {"kiln:backend", renderer.name()},
                        {"kiln:scene", opt.scene}};
        return app::write_outputs(image, out, written);
    };

    // Progressive passes: one sample first, then passes sized to about kPassSeconds each, so
    // progress and the time limit are checked a few times a second.
    constexpr double kPassSeconds = 0.25;
    const bool terminal = isatty(STDERR_FILENO) != 0;
    app::ProgressReporter progress(progress_on, terminal, spp, opt.time_limit);
    const Clock::time_point render_start = Clock::now();
    // Fail now, not after hours, when the outputs cannot be written: the output directory must be
    // writable, and the first checkpoint (the state we start from) is written right away.
    {
        const std::filesystem::path dir = std::filesystem::path(output).has_parent_path()
                                              ? std::filesystem::path(output).parent_path()
                                              : std::filesystem::path(".");
        if (::access(dir.c_str(), W_OK) != 0) {
            return fail(output + ": cannot write to the directory " + dir.string() + ": " + std::strerror(errno));
        }
    }
    if (!opt.checkpoint.empty()) {
        if (Status s = save_checkpoint(0.0); !s.ok()) return fail(s.message());
    }
    app::PeriodicTimer checkpoint_timer(opt.checkpoint.empty() ? 0.0 : opt.checkpoint_every);
    app::PeriodicTimer partial_timer(opt.partial_every);
    checkpoint_timer.start(0.0);
    partial_timer.start(0.0);
    int stopped_by = 0;
    const uint64_t rays_before = renderer.rays_traced(); // a resumed render's earlier rays
    uint32_t pass = 1;
    while (renderer.samples_done() < spp) {
        const uint32_t first = renderer.samples_done();
        const uint32_t end = std::min<uint64_t>(spp, uint64_t{first} + pass);
        const Clock::time_point pass_start = Clock::now();
        if (Status s = renderer.render_samples(end); !s.ok()) return fail(s.message());
        const double pass_s = seconds_since(pass_start);
        const double elapsed = seconds_since(render_start);
        if (first == 0) stats.time_to_first_sample_s = seconds_since(start);
        const double rate =
            elapsed > 0.0 ? static_cast<double>(renderer.rays_traced() - rays_before) / elapsed : 0.0;
        progress.update(renderer.samples_done(), elapsed, rate);
        if (renderer.samples_done() < spp && (stopped_by = app::stop_signal()) != 0) break;
        if (opt.time_limit > 0.0 && elapsed >= opt.time_limit && renderer.samples_done() < spp) {
            stats.time_limit_hit = true;
            break;
        }
        if (renderer.samples_done() < spp && checkpoint_timer.due(elapsed)) {
            if (Status s = save_checkpoint(elapsed); !s.ok()) return fail(s.message());
        }
        if (renderer.samples_done() < spp && partial_timer.due(elapsed)) {
            std::vector<std::string> written;
            if (Status s = write_image(elapsed, written); !s.ok()) return fail(s.message());
        }
        const double per_sample = pass_s / (end - first);
        double next = per_sample > 0.0 ? kPassSeconds / per_sample : 1024.0;
        if (opt.time_limit > 0.0 && per_sample > 0.0) {
            // Passes never plan past the limit: it is overrun by at most one pass of one sample.
            next = std::min(next, (opt.time_limit - elapsed) / per_sample);
        }
        pass = static_cast<uint32_t>(std::clamp(next, 1.0, 1024.0));
    }
    stats.render_s = seconds_since(render_start);
    renderer.fill_stats(stats);
    stats.samples = renderer.samples_traced();
    stats.rays = renderer.rays_traced();
    stats.nonfinite_samples = renderer.nonfinite_samples();
    progress.finish(renderer.samples_done(), stats.render_s, stats.rays_per_second());
    if (stats.time_limit_hit && progress_on) {
        std::fprintf(stderr, "kiln-render: time limit of %g s reached after %u of %u spp\n",
                     opt.time_limit, renderer.samples_done(), spp);
    }
    if (stats.nonfinite_samples) {
        std::fprintf(stderr, "kiln-render: warning: %llu samples had non-finite radiance\n",
                     static_cast<unsigned long long>(stats.nonfinite_samples));
    }

    if (stopped_by != 0 && progress_on) {
        std::fprintf(stderr, "kiln-render: stopped by signal %d after %u of %u spp\n", stopped_by,
                     renderer.samples_done(), spp);
    }
    if (!opt.checkpoint.empty()) {
        if (Status s = save_checkpoint(stats.render_s); !s.ok()) return fail(s.message());
    }

    // Write.
    t = Clock::now();
    if (Status s = write_image(stats.render_s, stats.outputs); !s.ok()) return fail(s.message());
    stats.write_s = seconds_since(t);
    stats.total_s = seconds_since(start);

    stats.threads = renderer.thread_count();
    stats.width = rs.width;
    stats.height = rs.height;
    stats.spp_requested = spp;
    stats.spp_rendered = renderer.samples_done();
    stats.max_depth = rs.max_depth;
    stats.seed = rs.seed;
    stats.russian_roulette = rs.rr_start_depth != 0;
    stats.peak_rss_bytes = app::peak_rss_bytes();
    if (progress_on) {
        for (const std::string& p : stats.outputs) std::fprintf(stderr, "wrote %s\n", p.c_str());
    }
    if (opt.stats) std::fputs(app::format_stats(stats).c_str(), stdout);
    if (!opt.stats_json.empty()) {
        const std::string json = app::stats_json(stats);
        const std::span<const uint8_t> bytes(reinterpret_cast<const uint8_t*>(json.data()),
                                             json.size());
        if (Status s = format::write_file_atomically(opt.stats_json, bytes); !s.ok()) {
            return fail(s.message());
        }
    }
    return stopped_by != 0 ? 128 + stopped_by : 0;
}
