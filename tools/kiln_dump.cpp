/// \file
/// kiln-dump: validates a `.kiln` file and prints what is in it (text, or JSON with --json).
/// docs/kiln-dump.md shows both outputs and the JSON schema.

#include "format/reader.h"
#include "tools/dump_report.h"

#include <CLI/CLI.hpp>

#include <cstdint>
#include <cstdio>
#include <fstream>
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
    const std::string tmp = out_path + ".partial";
    {
        std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
        out.write(reinterpret_cast<const char*>(&count), sizeof(count));
        out.write(reinterpret_cast<const char*>(v.data()), static_cast<std::streamsize>(v.size() * sizeof(float)));
        if (!out) return kiln::Status::error(out_path + ": write failed");
    }
    if (std::rename(tmp.c_str(), out_path.c_str()) != 0) return kiln::Status::error(out_path + ": cannot rename " + tmp);
    const size_t analytics = file.section<kiln::format::AnalyticPrimitive>(SectionKind::AnalyticPrimitives).size();
    std::cerr << "kiln-dump: wrote " << count << " triangles to " << out_path;
    if (analytics != 0) std::cerr << " (" << analytics << " analytic primitives left out)";
    std::cerr << '\n';
    return kiln::Status::success();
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
    CLI11_PARSE(app, argc, argv);

    kiln::format::KilnFile file;
    if (const kiln::Status status = kiln::format::KilnFile::open(path, file); !status.ok()) {
        std::cerr << "kiln-dump: invalid file: " << status.message() << '\n';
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
