/// kiln-compile: course-dialect JSON scene (+ glTF/OBJ/PLY meshes) -> one packed .kiln file.

#include "compiler/compile.h"
#include "compiler/compile_cache.h"
#include "compiler/compile_summary.h"
#include "format/file_kind.h"
#include "format/kiln_format.h"
#include "format/output_file.h"

#include <CLI/CLI.hpp>

#include <cerrno>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <iostream>
#include <string>
#include <sys/resource.h>

namespace {

/// The --json document as text; invalid UTF-8 in a message (a path or token from the input) becomes
/// U+FFFD rather than an exception.
std::string json_text(const nlohmann::ordered_json& doc) {
    return doc.dump(2, ' ', false, nlohmann::ordered_json::error_handler_t::replace);
}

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

/// Refuses, by content whatever the name, a scene input that is another kind of file: a .kiln,
/// a mesh, an image. JSON and unrecognised text go on to the scene parser, which locates errors.
kiln::Status check_scene_input(const std::string& path) {
    using kiln::format::FileKind;
    const FileKind kind = kiln::format::detect_file_kind(path);
    const std::string what = kiln::format::file_kind_description(kind);
    if (kind == FileKind::Kiln) {
        return kiln::Status::error(path + ": this is " + what +
                                   "; render it with kiln-render or inspect it with kiln-dump");
    }
    if (kiln::format::is_mesh_kind(kind)) {
        return kiln::Status::error(path + ": this is a mesh file (" + what +
                                   "); kiln-compile takes a scene JSON that names it (an Objects entry with "
                                   "TYPE mesh, or a GLTF entry; docs/scene-format.md)");
    }
    if (kind == FileKind::Png || kind == FileKind::Jpeg || kind == FileKind::RadianceHdr || kind == FileKind::OpenExr) {
        return kiln::Status::error(path + ": this is " + what +
                                   ", not a scene; kiln-compile takes a scene JSON (docs/scene-format.md), which "
                                   "uses images as textures; an environment map can also be added with --env");
    }
    return kiln::Status::success();
}

/// The output path compile_scene will write: -o, else the input's name with .kiln (.json for --to-json).
std::string output_path(const kiln::compiler::CompileOptions& options) {
    if (!options.output.empty()) return options.output;
    return std::filesystem::path(options.input).replace_extension(options.to_json ? ".json" : ".kiln").string();
}

/// True when `path` is this process's standard output (/dev/stdout, /dev/fd/1).
bool is_stdout(const std::string& path) {
    kiln::format::OutputTarget target;
    return kiln::format::resolve_output(path, target).ok() &&
           target.kind == kiln::format::OutputTarget::Kind::Descriptor && target.descriptor == 1;
}

/// The checks made before any work, so a mistyped input or output fails in the first millisecond:
/// the input is a scene, the output can be written (not a folder) and is not an input.
kiln::Status check_paths(const kiln::compiler::CompileOptions& options) {
    KILN_TRY(check_scene_input(options.input));
    const std::string output = output_path(options);
    for (const std::string& input : options.environments) {
        if (kiln::Status s = kiln::format::check_output_path(output, input); !s.ok()) {
            return kiln::Status::error("-o " + s.message());
        }
    }
    if (kiln::Status s = kiln::format::check_output_path(output, options.input); !s.ok()) {
        return kiln::Status::error("-o " + s.message());
    }
    return kiln::Status::success();
}

/// `--cache-info`: the cache folder's entries by kind, sizes and limit, on `out`.
int print_cache_info(const std::string& dir, uint64_t size_limit, std::FILE* out) {
    using namespace kiln::compiler;
    if (dir.empty()) {
        std::fprintf(stderr, "kiln-compile: --cache-info: no cache folder (set --cache DIR, KILN_CACHE_DIR or HOME)\n");
        return 1;
    }
    CacheInfo info;
    if (const kiln::Status s = read_cache_info(dir, info); !s.ok()) {
        std::fprintf(stderr, "error: %s\n", s.message().c_str());
        return 1;
    }
    const auto mib = [](uint64_t b) { return static_cast<double>(b) / (1024.0 * 1024.0); };
    std::fprintf(out, "compile cache %s (format v%u)\n", dir.c_str(), kCacheFormatVersion);
    std::fprintf(out, "  %llu entries, %.1f MiB of a %.1f MiB limit\n",
                 static_cast<unsigned long long>(info.total_entries), mib(info.total_bytes), mib(size_limit));
    for (size_t k = 0; k < static_cast<size_t>(CacheKind::Count); ++k)
        std::fprintf(out, "  %-14s %6llu entries %10.1f MiB\n", cache_kind_name(static_cast<CacheKind>(k)),
                     static_cast<unsigned long long>(info.entries[k]), mib(info.bytes[k]));
    if (info.total_entries > 0) {
        const auto age = [](int64_t unix_seconds) {
            return static_cast<double>(std::time(nullptr) - unix_seconds) / 3600.0;
        };
        std::fprintf(out, "  last used %.1f h ago (newest) to %.1f h ago (oldest)\n", age(info.newest_unix),
                     age(info.oldest_unix));
    }
    if (info.temporary_files > 0)
        std::fprintf(out, "  %llu temporary files (compiles running, or killed ones: removed after an hour)\n",
                     static_cast<unsigned long long>(info.temporary_files));
    if (info.other_versions > 0)
        std::fprintf(out, "  %llu folders of other cache format versions (not used; safe to delete)\n",
                     static_cast<unsigned long long>(info.other_versions));
    return 0;
}

} // namespace

int main(int argc, char** argv) {
    CLI::App app{"kiln-compile: compiles a scene (CIS 565 JSON dialect, glTF/OBJ/PLY meshes) into a .kiln file"};
    kiln::compiler::CompileOptions options;
    bool verbose = false;
    bool json = false;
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
    std::string instancing = "auto";
    app.add_option("--instancing", instancing,
                   "auto (default): a mesh placed twice or more is stored once (Blas + Instances); off: every "
                   "placement flattened into world-space triangles")
        ->check(CLI::IsMember({"auto", "off"}));
    bool no_wide_bvh = false;
    app.add_flag("--no-wide-bvh", no_wide_bvh, "do not write the 8-wide compressed BVH for the GPU (WideBvhNodes)");
    app.add_option("--env", options.environments,
                   "extra environment map(s) (.hdr, .exr) stored after the scene's own; kiln-render --env picks one")
        ->check(CLI::ExistingFile);
    app.add_flag("--lenient", options.lenient,
                 "forgiving reading: unknown keys and lines warn; a material Kiln cannot render faithfully is black and an unknown object TYPE a sphere (as the course loader does), with a warning");
    app.add_option("--search-path", options.search_paths,
                   "folder to look for a scene's meshes and environment maps in after the scene's own (repeatable)")
        ->allow_extra_args(false) // one folder per --search-path, so the scene after it stays positional
        ->check(CLI::ExistingDirectory);
    app.add_option("--frame", options.frame, "legacy .txt scenes: the animation frame (`frame K` blocks) to compile (default 0)");
    app.add_flag("--to-json", options.to_json,
                 "legacy .txt scenes: write the equivalent course JSON (to -o, default next to the input) instead of compiling");
    std::string max_memory;
    app.add_option("--max-memory", max_memory,
                   "host memory bound, e.g. 4G or 512M (RLIMIT_DATA): past it the compile fails cleanly");
    std::string cache_dir;
    bool no_cache = false;
    bool cache_info = false;
    std::string cache_size;
    app.add_option("--cache", cache_dir,
                   "compile cache folder: imported images, mip chains, environment tables and BVH trees are "
                   "reused from it (default: $KILN_CACHE_DIR, else $XDG_CACHE_HOME/kiln, else ~/.cache/kiln)");
    app.add_flag("--no-cache", no_cache, "compute everything; read and write no compile cache");
    app.add_option("--cache-size", cache_size,
                   "compile cache size limit, e.g. 4G (default) or 500M: least recently used entries go first");
    app.add_flag("--cache-info", cache_info, "print what the compile cache folder holds, compile nothing");
    app.add_flag("-v,--verbose", verbose, "print stage timings and counts");
    app.add_flag("--json", json,
                 "print a JSON summary (schema kiln-compile/1, docs/kiln-compile.md) on stdout, also on failure");
    app.set_version_flag("--version", std::string("kiln-compile ") + KILN_VERSION + " (writes .kiln format " +
                                          std::to_string(kiln::format::kVersionMajor) + "." +
                                          std::to_string(kiln::format::kVersionMinor) + ")");
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        return app.exit(e) == 0 ? 0 : 2; // --help, --version: 0; every command-line error: 2
    }
    options.wide_bvh = !no_wide_bvh;
    options.instancing = instancing == "auto";
    if (!cache_size.empty()) {
        options.cache_size_limit = parse_size(cache_size);
        if (options.cache_size_limit == 0) {
            std::fprintf(stderr, "kiln-compile: --cache-size %s: not a size (e.g. 4G, 500M, 1000000)\n",
                         cache_size.c_str());
            return 2;
        }
    }
    if (no_cache && (!cache_dir.empty() || cache_info)) {
        std::fprintf(stderr, "kiln-compile: --no-cache contradicts --cache and --cache-info\n");
        return 2;
    }
    options.cache_dir = no_cache ? std::string() : !cache_dir.empty() ? cache_dir : kiln::compiler::default_cache_dir();
    if (cache_info) {
        if (!options.input.empty()) {
            std::fprintf(stderr, "kiln-compile: --cache-info compiles nothing; give no scene\n");
            return 2;
        }
        return print_cache_info(options.cache_dir, options.cache_size_limit, stdout);
    }
    if (options.input.empty()) {
        std::fprintf(stderr, "kiln-compile: no scene given (see --help)\n");
        return 2;
    }
    // The .kiln on stdout leaves room for nothing else there: -v and the "wrote" line go to stderr.
    const bool kiln_on_stdout = is_stdout(output_path(options));
    if (json && kiln_on_stdout) {
        std::fprintf(stderr, "kiln-compile: --json prints on stdout, where -o %s would write the .kiln; "
                             "name an output file\n", output_path(options).c_str());
        return 2;
    }
    std::FILE* const text_out = json || kiln_on_stdout ? stderr : stdout;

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
    kiln::Status status = check_paths(options);
    try {
        if (status.ok()) status = kiln::compiler::compile_scene(options, report);
    } catch (const std::exception& e) { // bad_alloc, or a thread that could not get its stack
        // The output is written through a temporary file, removed on unwind.
        status = kiln::Status::error(
            options.input + ": out of host memory while compiling (" + e.what() + ")" +
            (memory_bound != 0 ? " with --max-memory " + max_memory : std::string()) + "; peak RSS " +
            std::to_string(static_cast<long long>(kiln::compiler::peak_rss_mib())) + " MiB; no output written");
    }
    for (const std::string& w : report.warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());
    if (!status.ok()) {
        std::fprintf(stderr, "error: %s\n", status.message().c_str());
        if (json) std::cout << json_text(kiln::compiler::compile_failure_json(options, report, status.message())) << '\n';
        return 1;
    }
    if (verbose) kiln::compiler::print_compile_details(options, report, text_out);
    if (json) std::cout << json_text(kiln::compiler::compile_summary_json(options, report)) << '\n';
    std::fprintf(text_out, "wrote %s (%.2f MiB)\n", report.output.c_str(),
                 static_cast<double>(report.file_bytes) / (1024.0 * 1024.0));
    if (json && !std::cout.good()) return 1;
    return 0;
}
