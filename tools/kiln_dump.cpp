/// \file
/// kiln-dump: validates a `.kiln` file and prints what is in it (text, or JSON with --json).
/// docs/kiln-dump.md shows both outputs and the JSON schema.

#include "format/reader.h"
#include "tools/dump_report.h"

#include <CLI/CLI.hpp>

#include <iostream>
#include <string>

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
    CLI11_PARSE(app, argc, argv);

    kiln::format::KilnFile file;
    if (const kiln::Status status = kiln::format::KilnFile::open(path, file); !status.ok()) {
        std::cerr << "kiln-dump: invalid file: " << status.message() << '\n';
        return 1;
    }
    const nlohmann::ordered_json report = kiln::build_dump_report(file, options);
    if (json) {
        std::cout << report.dump(2) << '\n';
    } else {
        std::cout << kiln::render_dump_text(report);
    }
    return std::cout.good() ? 0 : 1;
}
