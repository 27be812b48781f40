/// kiln-compile: course-dialect JSON scene (+ glTF/OBJ/PLY meshes) -> one packed .kiln file.

#include "compiler/compile.h"
#include "format/kiln_format.h"

#include <CLI/CLI.hpp>

#include <cerrno>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>
#include <sys/resource.h>

namespace {

/// "512M", "4G", "1500000000": bytes; 0 when the text is not a size.
uint64_t parse_size(const std::string& text) {
    size_t used = 0;
    uint64_t value = 0;
    try {
        value = std::stoull(text, &used);
    } catch (const std::exception&) {
        return 0;
    }
    const std::string unit = text.substr(used);
    const uint64_t scale = unit.empty() ? 1 : unit == "K" ? uint64_t{1} << 10 : unit == "M" ? uint64_t{1} << 20
                         : unit == "G" ? uint64_t{1} << 30 : 0;
    return value > UINT64_MAX / (scale == 0 ? 1 : scale) ? 0 : value * scale;
}

double peak_rss_mib() {
    rusage usage{}; // Linux: kilobytes
    return getrusage(RUSAGE_SELF, &usage) == 0 ? static_cast<double>(usage.ru_maxrss) / 1024.0 : 0.0;
}

} // namespace

int main(int argc, char** argv) {
    CLI::App app{"kiln-compile: compiles a scene (CIS 565 JSON dialect, glTF/OBJ/PLY meshes) into a .kiln file"};
    kiln::compiler::CompileOptions options;
    bool verbose = false;
    bool version = false;
    app.add_option("scene", options.input, "scene JSON file")->check(CLI::ExistingFile);
    app.add_option("-o,--output", options.output, "output .kiln (default: next to the input)");
    app.add_option("--bvh-bins", options.bvh_bins, "binned-SAH bins per axis (default: builder's)")
        ->check(CLI::Range(2u, 256u));
    app.add_option("--max-leaf-size", options.bvh_max_leaf_size, "most primitives per BVH leaf")
        ->check(CLI::Range(1u, 255u));
    app.add_option("--threads", options.threads, "build threads (default: all cores)");
    app.add_option("--bvh", options.bvh_builder, "BVH builder: binned (default), sweep (full-sweep SAH) or sbvh (spatial splits)")
        ->check(CLI::IsMember({"binned", "sweep", "sbvh"}));
    app.add_flag("--epo", options.bvh_epo,
                 "also compute the End-Point Overlap metric into BvhInfo (seconds per million triangles)");
    app.add_flag("--compress", options.compress, "zstd-compress the cold sections");
    bool no_wide_bvh = false;
    app.add_flag("--no-wide-bvh", no_wide_bvh, "do not write the 8-wide compressed BVH for the GPU (WideBvhNodes)");
    app.add_option("--env", options.environments,
                   "extra environment map(s) (.hdr, .exr) stored after the scene's own; kiln-render --env picks one")
        ->check(CLI::ExistingFile);
    std::string max_memory;
    app.add_option("--max-memory", max_memory,
                   "host memory bound, e.g. 4G or 512M (RLIMIT_DATA): past it the compile fails cleanly");
    app.add_flag("-v,--verbose", verbose, "print stage timings and counts");
    app.add_flag("--version", version, "print the version");
    CLI11_PARSE(app, argc, argv);
    options.wide_bvh = !no_wide_bvh;

    if (version) {
        std::printf("kiln-compile %s (writes .kiln format %u.%u)\n", KILN_VERSION,
                    unsigned{kiln::format::kVersionMajor}, unsigned{kiln::format::kVersionMinor});
        return 0;
    }
    if (options.input.empty()) {
        std::fprintf(stderr, "kiln-compile: no scene given (see --help)\n");
        return 2;
    }

    // Past RLIMIT_FSIZE, fail the write with EFBIG (clear error, temporary file removed) rather
    // than be killed by SIGXFSZ half-way through the atomic write.
    std::signal(SIGXFSZ, SIG_IGN);
    uint64_t memory_bound = 0;
    if (!max_memory.empty()) {
        memory_bound = parse_size(max_memory);
        const rlimit limit{memory_bound, memory_bound};
        if (memory_bound == 0) {
            std::fprintf(stderr, "kiln-compile: --max-memory %s: not a size (e.g. 4G, 512M, 1000000)\n",
                         max_memory.c_str());
            return 2;
        }
        if (setrlimit(RLIMIT_DATA, &limit) != 0) {
            std::fprintf(stderr, "kiln-compile: --max-memory: setrlimit failed: %s\n", std::strerror(errno));
            return 2;
        }
    }
    kiln::compiler::CompileReport report;
    kiln::Status status = kiln::Status::success();
    try {
        status = kiln::compiler::compile_scene(options, report);
    } catch (const std::exception& e) { // bad_alloc, or a thread that could not get its stack
        // The output is written through a temporary file, removed on unwind.
        status = kiln::Status::error(
            options.input + ": out of host memory while compiling (" + e.what() + ")" +
            (memory_bound != 0 ? " with --max-memory " + max_memory : std::string()) + "; peak RSS " +
            std::to_string(static_cast<long long>(peak_rss_mib())) + " MiB; no output written");
    }
    for (const std::string& w : report.warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());
    if (!status.ok()) {
        std::fprintf(stderr, "error: %s\n", status.message().c_str());
        return 1;
    }
    if (verbose) {
        double total = 0.0;
        for (const auto& [stage, seconds] : report.stage_seconds) {
            std::printf("  %-16s %9.3f s\n", stage.c_str(), seconds);
            total += seconds;
        }
        std::printf("  %-16s %9.3f s\n", "total", total);
        std::printf("  environment maps %llu\n", static_cast<unsigned long long>(report.environments));
    std::printf("  triangles %llu (dropped %llu degenerate), analytic %llu, materials %llu, lights %llu\n",
                    static_cast<unsigned long long>(report.triangles),
                    static_cast<unsigned long long>(report.dropped_triangles),
                    static_cast<unsigned long long>(report.analytics),
                    static_cast<unsigned long long>(report.materials),
                    static_cast<unsigned long long>(report.lights));
        const double build = report.stage_seconds.size() > 1 ? report.stage_seconds[1].second : 0.0;
        (void)build;
        const double builder = report.bvh_build_seconds;
        std::printf("  bvh (%s): %llu nodes, %llu triangle references, SAH cost %.3f, EPO %.3f, "
                    "%.2f M primitives/s (builder %.3f s)\n",
                    options.bvh_builder.c_str(), static_cast<unsigned long long>(report.bvh_nodes),
                    static_cast<unsigned long long>(report.bvh_triangle_refs), static_cast<double>(report.sah_cost),
                    static_cast<double>(report.epo_cost),
                    builder > 0.0 ? static_cast<double>(report.triangles + report.analytics) / builder * 1e-6 : 0.0,
                    builder);
        std::printf("  wide bvh: %llu nodes\n", static_cast<unsigned long long>(report.wide_bvh_nodes));
        std::printf("  peak RSS %.1f MiB\n", peak_rss_mib()); // the compiler's host memory high-water mark
    }
    std::printf("wrote %s (%.2f MiB)\n", report.output.c_str(),
                static_cast<double>(report.file_bytes) / (1024.0 * 1024.0));
    return 0;
}
