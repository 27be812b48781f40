/// kiln-compile: course-dialect JSON scene (+ glTF/OBJ/PLY meshes) -> one packed .kiln file.

#include "compiler/compile.h"
#include "format/kiln_format.h"

#include <CLI/CLI.hpp>

#include <cstdio>
#include <string>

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
    app.add_flag("--compress", options.compress, "zstd-compress the cold sections");
    app.add_flag("-v,--verbose", verbose, "print stage timings and counts");
    app.add_flag("--version", version, "print the version");
    CLI11_PARSE(app, argc, argv);

    if (version) {
        std::printf("kiln-compile %s (writes .kiln format %u.%u)\n", KILN_VERSION,
                    unsigned{kiln::format::kVersionMajor}, unsigned{kiln::format::kVersionMinor});
        return 0;
    }
    if (options.input.empty()) {
        std::fprintf(stderr, "kiln-compile: no scene given (see --help)\n");
        return 2;
    }

    kiln::compiler::CompileReport report;
    const kiln::Status status = kiln::compiler::compile_scene(options, report);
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
        std::printf("  triangles %llu (dropped %llu degenerate), analytic %llu, materials %llu, lights %llu\n",
                    static_cast<unsigned long long>(report.triangles),
                    static_cast<unsigned long long>(report.dropped_triangles),
                    static_cast<unsigned long long>(report.analytics),
                    static_cast<unsigned long long>(report.materials),
                    static_cast<unsigned long long>(report.lights));
        const double build = report.stage_seconds.size() > 1 ? report.stage_seconds[1].second : 0.0;
        std::printf("  bvh: %llu nodes, SAH cost %.3f, %.2f M triangles/s\n",
                    static_cast<unsigned long long>(report.bvh_nodes), static_cast<double>(report.sah_cost),
                    build > 0.0 ? static_cast<double>(report.triangles + report.analytics) / build * 1e-6 : 0.0);
    }
    std::printf("wrote %s (%.2f MiB)\n", report.output.c_str(),
                static_cast<double>(report.file_bytes) / (1024.0 * 1024.0));
    return 0;
}
