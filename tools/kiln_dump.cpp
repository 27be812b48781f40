/// \file
/// kiln-dump: validates a `.kiln` file and prints what is in it (text, or JSON with --json).
/// docs/kiln-dump.md shows both outputs and the JSON schema.

#include "format/file_kind.h"
#include "format/output_file.h"
#include "format/reader.h"
#include "tools/dump_report.h"

#include <CLI/CLI.hpp>

#include <cstdint>
#include <iostream>
#include <string>
#include <vector>

namespace {

/// Writes the file's triangles as a plain soup for other ray tracers' benchmarks: a uint32
/// triangle count, then per triangle its three vertices as float4 (x, y, z, 0), little-endian, in
/// the file's (BVH-leaf) order: the layout tinybvh's speed test reads. Analytic primitives have no
/// triangles and are left out (counted on stderr).
kiln::Status export_triangles(const kiln::format::KilnFile& file, const std::string& out_path) {
    using kiln::format::SectionKind;
    const auto tris = file.section<kiln::format::TrianglePositions>(SectionKind::TrianglePositions);
    if (tris.size() > 0xffffffffull) return kiln::Status::error("too many triangles for a 32-bit count");
    std::vector<float> v;
    v.reserve(tris.size() * 12);
    for (const kiln::format::TrianglePositions& t : tris) {
        for (const float* p : {t.p0, t.p1, t.p2}) v.insert(v.end(), {p[0], p[1], p[2], 0.0f});
    }
    const auto count = static_cast<uint32_t>(tris.size());
    kiln::format::AtomicFile out;
    KILN_TRY(out.open(out_path));
    KILN_TRY(out.write({reinterpret_cast<const uint8_t*>(&count), sizeof(count)}));
    KILN_TRY(out.write({reinterpret_cast<const uint8_t*>(v.data()), v.size() * sizeof(float)}));
    KILN_TRY(out.commit());
    const size_t analytics = file.section<kiln::format::AnalyticPrimitive>(SectionKind::AnalyticPrimitives).size();
    std::cerr << "kiln-dump: wrote " << count << " triangles to " << out_path;
    if (analytics != 0) std::cerr << " (" << analytics << " analytic primitives left out)";
    std::cerr << '\n';
    return kiln::Status::success();
}

/// For a file that is not a .kiln: what it is and which tool takes it; "" for a .kiln, or for
/// content nobody recognises (the reader then says what is wrong with it).
std::string explain_other_kind(const std::string& path) {
    using kiln::format::FileKind;
    const FileKind kind = kiln::format::detect_file_kind(path);
    if (kind == FileKind::Kiln || kind == FileKind::Unknown) return {};
    const std::string what = path + ": this is " + kiln::format::file_kind_description(kind) + ", not a .kiln file; ";
    if (kind == FileKind::Json) return what + "compile the scene first: kiln-compile SCENE.json -o SCENE.kiln";
    if (kiln::format::is_mesh_kind(kind)) {
        return what + "name the mesh in a scene JSON (docs/scene-format.md) and compile that with kiln-compile";
    }
    return what + "kiln-dump reads the files kiln-compile writes";
}

} // namespace

int main(int argc, char** argv) {
    CLI::App app{"kiln-dump: validate a .kiln scene file and print its sections, scene summary and "
                 "BVH statistics (kiln " KILN_VERSION ")"};
    std::string path;
    bool json = false;
    kiln::DumpOptions options;
    app.add_option("scene", path, "the .kiln file")->required();
    app.add_flag("--json", json, "print the report as JSON (schema kiln-dump/1, docs/kiln-dump.md)");
    app.add_flag("--sections", options.sections_only,
                 "only the header and the section table (no scene summary, no BVH walk)");
    app.add_flag("--materials", options.materials, "also list every material");
    app.add_flag("--objects", options.objects, "also list every object");
    app.add_flag("--epo", options.epo, "recompute the BVH's End-Point Overlap (slow on big scenes)");
    std::string export_path;
    app.add_option("--export-triangles", export_path,
                   "write the triangles to FILE (uint32 count, then 3 float4 vertices per triangle: the soup "
                   "tinybvh's speed test reads) instead of printing a report");
    app.set_version_flag("--version", std::string("kiln-dump ") + KILN_VERSION + " (reads .kiln format " +
                                          std::to_string(kiln::format::kVersionMajor) + ".x, knows up to " +
                                          std::to_string(kiln::format::kVersionMajor) + "." +
                                          std::to_string(kiln::format::kVersionMinor) + ")");
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        return app.exit(e) == 0 ? 0 : 2; // --help, --version: 0; every command-line error: 2
    }

    if (!export_path.empty()) { // before the work: a folder, or the input itself, is refused
        if (const kiln::Status s = kiln::format::check_output_path(export_path, path); !s.ok()) {
            std::cerr << "kiln-dump: --export-triangles " << s.message() << '\n';
            return 1;
        }
    }
    kiln::format::KilnFile file;
    if (const kiln::Status status = kiln::format::KilnFile::open(path, file); !status.ok()) {
        // Only a refused file is sniffed: say what it is and which tool takes it, not "bad magic".
        const std::string other = explain_other_kind(path);
        std::cerr << "kiln-dump: " << (other.empty() ? "invalid file: " + status.message() : other) << '\n';
        return 1;
    }
    if (!export_path.empty()) {
        const kiln::Status s = export_triangles(file, export_path);
        if (!s.ok()) std::cerr << "kiln-dump: " << s.message() << '\n';
        return s.ok() ? 0 : 1;
    }
    const nlohmann::ordered_json report = kiln::build_dump_report(file, options);
    if (json) {
        std::cout << report.dump(2) << '\n';
    } else {
        std::cout << kiln::render_dump_text(report);
    }
    return std::cout.good() ? 0 : 1;
}
