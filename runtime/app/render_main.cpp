// kiln-render: maps a .kiln file, validates it, path traces it and writes the image.
// Exit status: 0 success, 1 bad input file / render or write failure, 2 bad command line,
// 128 + N stopped by signal N (SIGINT, SIGTERM) after writing the checkpoint and the partial image.

#include "format/checksum.h"
#include "format/kiln_format.h"
#include "format/reader.h"
#include "format/writer.h"
#include "runtime/app/adaptive.h"
#include "runtime/app/backend.h"
#include "runtime/app/build_info.h"
#include "runtime/app/checkpoint.h"
#include "runtime/app/display_client.h"
#include "runtime/app/environment_choice.h"
#include "runtime/app/memory_check.h"
#include "runtime/app/option_checks.h"
#include "runtime/app/output_paths.h"
#include "runtime/app/outputs.h"
#include "runtime/app/progress.h"
#include "runtime/app/render_group.h"
#include "runtime/app/render_options.h"
#include "runtime/app/stats.h"
#include "runtime/core/environment.h"
#include "runtime/host/file_kind.h"
#include "runtime/host/scene_loader.h"

#include <CLI/CLI.hpp>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <exception>
#include <filesystem>
#include <memory>
#include <new>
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

int fail(const std::string& message, int code = 1) {
    const app::RenderGroup* group = app::current_render_group();
    std::fprintf(stderr, "kiln-render: %s%s\n", group ? group->message_prefix().c_str() : "",
                 message.c_str());
    if (group != nullptr)
        group->abort_if_distributed(code); // no rank waits for this one forever
    return code;
}

/// Parses the command line into `opt`. Returns -1 to go on, else the exit status: 0 after --help
/// or --version, 2 for a bad command line (CLI11's own codes, 105/106/109..., all become 2).
int parse_command_line(int argc, char** argv, app::RenderOptions& opt,
                       std::vector<std::string>& cuda_only) {
    CLI::App cli{"kiln-render: path traces a compiled .kiln scene", "kiln-render"};
    app::add_render_options(cli, opt);
    try {
        cli.parse(argc, argv);
    } catch (const CLI::CallForHelp& e) {
        return cli.exit(e);
    } catch (const CLI::CallForAllHelp& e) {
        return cli.exit(e);
    } catch (const CLI::CallForVersion& e) {
        return cli.exit(e);
    } catch (const CLI::ParseError& e) {
        std::fprintf(stderr, "kiln-render: %s\nRun kiln-render --help for the options.\n",
                     e.what());
        return 2;
    }
    cuda_only = app::cuda_only_options_given(cli);
    return -1;
}

/// Every file the render will write, checked before rendering (--stats-json - is stdout).
Status check_output_paths(const app::RenderOptions& opt, const std::string& output,
                          uint32_t aov_mask) {
    KILN_TRY(app::check_output_path("-o", output, opt.scene));
    if (!app::is_exr_path(output)) {
        for (uint32_t i = 0; i < host::kAovCount; ++i) {
            if (aov_mask & (1u << i))
                KILN_TRY(app::check_output_path(
                    "-o", app::aov_png_path(output, static_cast<host::Aov>(i)), opt.scene));
        }
    }
    if (!opt.stats_json.empty() && opt.stats_json != app::kStdoutName) {
        KILN_TRY(app::check_output_path("--stats-json", opt.stats_json, opt.scene));
    }
    if (!opt.checkpoint.empty())
        KILN_TRY(app::check_output_path("--checkpoint", opt.checkpoint, opt.scene));
    return Status::success();
}

/// The name of the environment map a render uses, or "none".
std::string environment_name(const format::KilnFile& file, const SceneView& scene,
                             uint32_t choice) {
    const format::EnvironmentMap* env = active_environment(scene, choice);
    return env != nullptr ? file.string(env->name) : "none";
}

/// Floats per pixel of the AOVs in `mask`.
uint32_t aov_floats(uint32_t mask) {
    uint32_t n = 0;
    for (uint32_t i = 0; i < host::kAovCount; ++i)
        n += (mask & (1u << i)) ? host::kAovDescs[i].channels : 0;
    return n;
}

/// Refuses, before any film is allocated, a render whose host buffers do not fit in memory.
Status check_memory(const app::RenderOptions& opt, const RenderSettings& rs, uint32_t aov_mask,
                    const std::string& output) {
    const bool cpu_film = app::backend_resolves_to_cpu(opt.backend) && opt.gpus.empty();
    const uint32_t state_copies =
        (opt.checkpoint.empty() ? 0u : 1u) + (opt.resume.empty() ? 0u : 2u);
    const uint32_t adaptive_floats = opt.target_noise > 0.0 ? app::kAdaptiveHostFloats : 0u;
    const app::HostMemoryNeed need =
        app::host_memory_need(rs.width, rs.height, aov_floats(aov_mask) + adaptive_floats,
                              cpu_film, app::is_exr_path(output), state_copies);
    std::string source;
    const uint64_t available = app::available_host_memory(source);
    const std::string what =
        "a " + std::to_string(rs.width) + "x" + std::to_string(rs.height) + " render" +
        (aov_mask ? " with " + std::to_string(aov_floats(aov_mask)) + " AOV floats per pixel"
                  : "") +
        (cpu_film ? " on the CPU" : "");
    return app::check_host_memory(need, available, source, what);
}

/// Writes the statistics JSON to `path`, or to standard output for "-" (the shared writer writes
/// /dev/stdout directly; the --stats text already in stdio's buffer goes first).
Status write_stats_json(const std::string& path, const app::RenderStats& stats) {
    const std::string json = app::stats_json(stats);
    const std::span<const uint8_t> bytes(reinterpret_cast<const uint8_t*>(json.data()),
                                         json.size());
    if (path != app::kStdoutName)
        return format::write_file_atomically(path, bytes);
    std::fflush(stdout);
    const Status s = format::write_file_atomically("/dev/stdout", bytes);
    return s.ok() ? s : Status::error("--stats-json -: " + s.message());
}

int run(int argc, char** argv) {
    const Clock::time_point start = Clock::now();
    app::RenderGroup group(argc, argv); // kiln-render-mpi: the MPI job (docs/multi-gpu.md)
    app::RenderOptions opt;
    std::vector<std::string> cuda_only;
    if (const int code = parse_command_line(argc, argv, opt, cuda_only); code >= 0)
        return code;

    uint32_t aov_mask = 0;
    for (const std::string& name : opt.aovs) {
        host::Aov aov;
        if (name == "all") {
            aov_mask = host::kAllAovs;
        } else if (host::aov_from_name(name, aov)) {
            aov_mask |= host::aov_bit(aov);
        } else {
            std::string names;
            for (const host::AovDesc& d : host::kAovDescs) names += std::string(d.name) + ", ";
            return fail("--aov: unknown AOV '" + name + "' (" + names + "or all)", 2);
        }
    }
    const bool adaptive = opt.target_noise > 0.0;
    if (opt.min_spp != 0 && !adaptive)
        return fail("--min-spp applies only with --target-noise (adaptive sampling)", 2);
    if (!opt.adaptive_goal.empty() && !adaptive)
        return fail("--adaptive-goal applies only with --target-noise (adaptive sampling)", 2);
    app::AdaptiveGoal goal = app::kDefaultAdaptiveGoal;
    if (!opt.adaptive_goal.empty() && !app::adaptive_goal_from_name(opt.adaptive_goal, goal))
        return fail("--adaptive-goal: expected mean, mean-samples or pixel, got '" + opt.adaptive_goal + "'", 2);
    if (adaptive && (!opt.gpus.empty() || group.size() > 1)) {
        return fail("--target-noise: adaptive sampling runs on one device in one process; drop "
                    "--gpus, or use kiln-render instead of kiln-render-mpi",
                    2);
    }
    uint32_t display_mask = 0; // the AOVs the live view shows (--display-server)
    if (const std::string e = app::display_aov_mask(opt.display_aovs, aov_mask, display_mask);
        !e.empty()) {
        return fail("--display-aov: " + e, 2);
    }
    uint32_t res_w = 0, res_h = 0;
    if (!opt.res.empty()) {
        if (const std::string e = app::parse_resolution(opt.res, res_w, res_h); !e.empty()) {
            return fail("--res: " + e, 2); // checked by the parser already; kept for safety
        }
    }
    if (!opt.output.empty() && std::filesystem::is_directory(opt.output)) {
        return fail(app::check_output_path("-o", opt.output, opt.scene)
                        .message()); // before the extension check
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
    // validated (one device, one process; several devices and MPI ranks create theirs in the
    // backend).
    std::optional<cuda::ContextPrewarm> prewarm;
    if (opt.backend != "cpu" && opt.gpus.empty() && group.size() == 1 && cuda::built())
        prewarm.emplace(0);
    Clock::time_point t = Clock::now();
    format::KilnFile file;
    if (Status s = format::KilnFile::open(opt.scene, file); !s.ok()) {
        // Only a refused file is sniffed: say what it is and which tool takes it, not "bad magic".
        const std::string what = host::describe_non_kiln_file(opt.scene);
        return fail(what.empty() ? s.message() : opt.scene + ": " + what);
    }
    stats.map_validate_s = seconds_since(t);
    if (prewarm)
        stats.context_prewarm_s = prewarm->join();
    stats.file_bytes = file.file_bytes().size();

    t = Clock::now();
    SceneView scene;
    if (Status s = host::make_scene_view(file, scene); !s.ok())
        return fail(s.message());
    stats.scene_view_s = seconds_since(t);
    stats.scene_bytes = host::scene_view_bytes(scene);

    const format::SceneSettings& ss = *scene.settings;
    RenderSettings rs;
    rs.width = res_w ? res_w : ss.width;
    rs.height = res_h ? res_h : ss.height;
    rs.max_depth = opt.depth ? opt.depth : ss.max_depth;
    rs.seed = opt.seed;
    if (opt.rr == "off")
        rs.rr_start_depth = 0;
    rs.integrator = static_cast<uint32_t>(opt.integrator == "bsdf" ? IntegratorMode::Bsdf
                                                                   : IntegratorMode::Path);
    if (!opt.env.empty()) {
        if (Status s = app::resolve_environment(file, scene, opt.env, rs.environment); !s.ok()) {
            return fail(s.message(), 2);
        }
    }
    const uint32_t spp = opt.spp ? opt.spp : ss.samples_per_pixel;
    if (spp == 0)
        return fail(opt.scene + ": the scene asks for 0 samples per pixel; pass --spp");
    const uint32_t min_spp = opt.min_spp ? opt.min_spp : app::default_min_spp(spp);
    if (min_spp > spp) {
        return fail("--min-spp " + std::to_string(min_spp) + " is more than the " +
                        std::to_string(spp) + " spp upper bound (--spp)",
                    2);
    }
    app::AdaptiveSampler sampler(opt.target_noise, min_spp, rs.width, rs.height, goal);

    std::string output = opt.output;
    if (output.empty()) {
        std::string base = std::filesystem::path(file.string(ss.output_name)).filename().string();
        if (base.empty())
            base = std::filesystem::path(opt.scene).stem().string();
        output = base + ".png";
    }

    if (Status s = check_output_paths(opt, output, aov_mask); !s.ok())
        return fail(s.message());
    if (Status s = check_memory(opt, rs, aov_mask, output); !s.ok())
        return fail(s.message());

    app::BackendOptions bo;
    bo.kind = opt.backend;
    bo.threads = opt.threads;
    bo.tile_size = opt.tile;
    bo.aov_mask = aov_mask & ~host::aov_bit(host::Aov::Spp); // counts come from the stop words
    bo.adaptive = adaptive;
    bo.verbose = progress_on;
    bo.pipeline = opt.pipeline;
    bo.sort = opt.sort == "on";
    bo.per_class = opt.shade_kernels == "per-class";
    bo.compact = opt.compact == "on";
    bo.hardware_textures = opt.gpu_textures == "hardware";
    bo.wide_bvh = opt.gpu_bvh == "wide";
    bo.trace_bvh = opt.gpu_bvh == "trace";
    bo.path_regen = opt.path_regen == "on";
    bo.spread_samples = opt.spread_samples;
    bo.wide_ordered = opt.gpu_bvh_order == "octant";
    bo.cpu_wide_bvh = opt.cpu_bvh == "wide";
    bo.samples_per_wave = opt.samples_per_wave;
    std::unique_ptr<app::RenderBackend> backend;
    if (Status s = group.make_backend(scene, rs, bo, opt.gpus, backend); !s.ok())
        return fail(s.message());
    if (!group.root())
        return group.serve(*backend); // MPI ranks 1..N-1: rank 0 drives the render
    app::RenderBackend& renderer = *backend;
    stats.backend = renderer.name();
    if (std::string(renderer.name()) == "cpu" && !cuda_only.empty()) {
        std::string names;
        for (const std::string& n : cuda_only)
            names += (names.empty() ? "" : ", ") + n;
        std::fprintf(stderr,
                     "kiln-render: warning: %s %s only to the CUDA backend; ignored on the CPU\n",
                     names.c_str(), cuda_only.size() == 1 ? "applies" : "apply");
    }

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
             {"adaptive", adaptive ? app::adaptive_settings_text(opt.target_noise, min_spp, goal)
                                   : std::string("off")},
             {"backend", cuda ? "cuda/" + opt.pipeline + "/textures-" + opt.gpu_textures
                              : std::string(renderer.name())}});
    }
    app::install_stop_handlers(); // SIGINT/SIGTERM: finish the pass, save, write the image, exit
    app::install_mapping_fault_handler(opt.scene);
    double resumed_seconds = 0.0;
    if (!opt.resume.empty()) {
        app::Checkpoint saved;
        if (Status s = app::read_checkpoint(opt.resume, saved); !s.ok())
            return fail(s.message());
        if (Status s = app::check_checkpoint_matches(saved, opt.resume, ckpt.scene_hash,
                                                     ckpt.scene_bytes, ckpt.settings);
            !s.ok()) {
            return fail(s.message());
        }
        if (saved.state.samples_done > spp) {
            return fail(opt.resume + ": the checkpoint already holds " +
                        std::to_string(saved.state.samples_done) + " spp, more than the " +
                        std::to_string(spp) + " asked for");
        }
        if (Status s = renderer.load_state(saved.state); !s.ok())
            return fail(opt.resume + ": " + s.message());
        sampler.restore(saved.state.stopped_at);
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
    // The means so far of the radiance and the AOVs of `mask`: what the outputs and the live view
    // hold.
    const auto snapshot = [&](uint32_t mask, app::RenderedImage& image) -> Status {
        image.width = rs.width;
        image.height = rs.height;
        KILN_TRY(renderer.mean_radiance(image.rgb));
        for (uint32_t i = 0; i < host::kAovCount; ++i) {
            if ((mask & (1u << i)) == 0)
                continue;
            KILN_TRY(renderer.mean_aov(static_cast<host::Aov>(i), image.aovs[i]));
        }
        return Status::success();
    };
    // The image so far, written atomically: the final image, and partial ones.
    const auto write_image = [&](double render_s, std::vector<std::string>& written) -> Status {
        app::RenderedImage image;
        KILN_TRY(snapshot(aov_mask, image));
        app::OutputOptions out;
        out.path = output;
        out.exr_type =
            opt.exr_type == "half" ? image::ExrPixelType::Half : image::ExrPixelType::Float;
        out.png_encoding =
            opt.png_encoding == "linear" ? image::PngEncoding::Linear : image::PngEncoding::Srgb;
        app::RenderMetadata meta;
        meta.spp = renderer.samples_done();
        meta.spp_requested = spp;
        meta.seed = rs.seed;
        meta.depth = rs.max_depth;
        meta.rr_start_depth = rs.rr_start_depth;
        meta.render_seconds = resumed_seconds + render_s;
        meta.integrator = opt.integrator;
        meta.environment = environment_name(file, scene, rs.environment);
        meta.backend = renderer.name();
        meta.scene = opt.scene;
        meta.version = KILN_VERSION;
        meta.commit = app::build_commit();
        out.metadata = app::exr_attributes(meta);
        return app::write_outputs(image, out, written);
    };

    // Progressive passes: one sample first, then passes sized to about kPassSeconds each, so
    // progress and the time limit are checked a few times a second.
    constexpr double kPassSeconds = 0.25;
    const bool terminal = isatty(STDERR_FILENO) != 0;
    app::ProgressReporter progress(progress_on, terminal, spp, opt.time_limit);
    // The live view sends from a thread of its own; the render only fills its copy when it is due.
    const std::unique_ptr<app::DisplayClient> display = app::start_display(
        opt.display_server, opt.display_interval, output, rs.width, rs.height, display_mask);
    const app::DisplayClient::Fill display_fill = [&](app::RenderedImage& image) {
        return snapshot(display_mask, image);
    };
    const Clock::time_point render_start = Clock::now();
    // The first checkpoint (the state we start from) is written right away, so a checkpoint that
    // cannot be written fails now, not at the first period (the paths were checked above).
    if (!opt.checkpoint.empty()) {
        if (Status s = save_checkpoint(0.0); !s.ok())
            return fail(s.message());
    }
    app::PeriodicTimer checkpoint_timer(opt.checkpoint.empty() ? 0.0 : opt.checkpoint_every);
    app::PeriodicTimer partial_timer(opt.partial_every);
    checkpoint_timer.start(0.0);
    partial_timer.start(0.0);
    int stopped_by = 0;
    const uint64_t rays_before = renderer.rays_traced(); // a resumed render's earlier rays
    uint32_t pass = 1;
    // Adaptive renders stop at --spp or once every pixel has stopped; their passes end at the
    // stopping rule's decision points, where it runs before anything else (so a checkpoint or a
    // stop always holds the decision of the samples it has).
    while (renderer.samples_done() < spp && !sampler.all_stopped()) {
        const uint32_t first = renderer.samples_done();
        const uint32_t end =
            sampler.clip_pass(first, std::min<uint64_t>(spp, uint64_t{first} + pass));
        const Clock::time_point pass_start = Clock::now();
        if (Status s = renderer.render_samples(end); !s.ok())
            return fail(s.message());
        if (Status s = sampler.after_pass(renderer, end); !s.ok())
            return fail(s.message());
        const double pass_s = seconds_since(pass_start);
        const double elapsed = seconds_since(render_start);
        if (first == 0)
            stats.time_to_first_sample_s = seconds_since(start);
        const double rate =
            elapsed > 0.0 ? static_cast<double>(renderer.rays_traced() - rays_before) / elapsed
                          : 0.0;
        progress.update(renderer.samples_done(), elapsed, rate);
        if (display && renderer.samples_done() < spp) { // the last image goes through finish()
            if (Status s = display->offer(display_fill); !s.ok())
                return fail(s.message());
        }
        if (renderer.samples_done() < spp && (stopped_by = app::stop_signal()) != 0)
            break;
        if (opt.time_limit > 0.0 && elapsed >= opt.time_limit && renderer.samples_done() < spp) {
            stats.time_limit_hit = true;
            break;
        }
        if (renderer.samples_done() < spp && checkpoint_timer.due(elapsed)) {
            if (Status s = save_checkpoint(elapsed); !s.ok())
                return fail(s.message());
        }
        if (renderer.samples_done() < spp && partial_timer.due(elapsed)) {
            std::vector<std::string> written;
            if (Status s = write_image(elapsed, written); !s.ok())
                return fail(s.message());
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
        if (Status s = save_checkpoint(stats.render_s); !s.ok())
            return fail(s.message());
    }

    // Write.
    t = Clock::now();
    if (Status s = write_image(stats.render_s, stats.outputs); !s.ok())
        return fail(s.message());
    stats.write_s = seconds_since(t);
    if (display) {
        if (Status s = display->finish(display_fill); !s.ok()) // after the files: they come first
            return fail(s.message());
        if (progress_on)
            std::fprintf(stderr, "kiln-render: %s\n", display->summary().c_str());
    }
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
    if (adaptive) {
        stats.target_noise = opt.target_noise;
        stats.min_spp = min_spp;
        stats.adaptive_goal = app::adaptive_goal_name(goal);
        if (Status s = sampler.sync_stop_words(renderer); !s.ok()) return fail(s.message());
        stats.spp = app::spp_distribution(sampler.stopped_at(), uint64_t{rs.width} * rs.height,
                                          renderer.samples_done(), spp);
        stats.spp.timing = sampler.decision_times();
        if (progress_on && sampler.all_stopped()) {
            std::fprintf(stderr, "kiln-render: every pixel stopped (%s noise %g) by %u spp\n",
                         goal == app::AdaptiveGoal::Mean ? "image mean" : "per pixel",
                         opt.target_noise, renderer.samples_done());
        }
    }
    if (progress_on) {
        for (const std::string& p : stats.outputs)
            std::fprintf(stderr, "wrote %s\n", p.c_str());
    }
    if (opt.stats)
        std::fputs(app::format_stats(stats).c_str(), stdout);
    if (!opt.stats_json.empty()) {
        if (Status s = write_stats_json(opt.stats_json, stats); !s.ok())
            return fail(s.message());
    }
    return stopped_by != 0 ? 128 + stopped_by : 0;
}

} // namespace

int main(int argc, char** argv) {
    // Sizes are checked before the big allocations (check_memory); this catches what is left (a
    // checkpoint read, an encoder) so the process never aborts with a core dump.
    try {
        return run(argc, argv);
    } catch (const std::bad_alloc&) {
        std::string source;
        const uint64_t available = app::available_host_memory(source);
        return fail("out of host memory (std::bad_alloc); " + app::format_bytes(available) +
                    " available (" + source + "); lower --res or drop AOVs");
    } catch (const std::exception& e) {
        return fail(std::string("internal error: ") + e.what());
    }
}
