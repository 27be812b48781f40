#pragma once
/// \file
/// What kiln-dump reports about a validated `.kiln` file, gathered once into a JSON document
/// (schema "kiln-dump/1", docs/kiln-dump.md). The `--json` output prints the document; the text
/// output is rendered from the same document, so the two never disagree.

#include "format/reader.h"

#include <nlohmann/json.hpp>

namespace kiln {

/// Which blocks of the report to gather.
struct DumpOptions {
    /// Only the file header and the section table (no scene summary, no BVH walk).
    bool sections_only = false;
    /// Add the per-material listing.
    bool materials = false;
    /// Add the per-object listing.
    bool objects = false;
    /// Recompute End-Point Overlap (bvh.epo.recomputed; O(triangles x overlapping nodes)).
    bool epo = false;
};

/// Builds the report of `file` (already validated by KilnFile::open). Keys keep insertion order.
nlohmann::ordered_json build_dump_report(const format::KilnFile& file, const DumpOptions& options);

/// Renders a report built by build_dump_report as human-readable text.
std::string render_dump_text(const nlohmann::ordered_json& report);

} // namespace kiln
