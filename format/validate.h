#pragma once
/// \file
/// Validation of a mapped `.kiln` image. Runs in time linear in the file size and never reads out of
/// bounds, whatever the bytes are.

#include "format/kiln_format.h"
#include "format/status.h"

#include <cstdint>
#include <span>
#include <vector>

namespace kiln::format {

/// Checks the header, the section table and every section's placement and checksum.
/// `name` is used in messages.
Status validate_layout(std::span<const uint8_t> file, const std::string& name);

/// The sections a validated layout resolves to (uncompressed bytes), indexed like the table.
struct SectionViews {
    std::span<const SectionEntry> table;
    std::vector<std::span<const uint8_t>> bytes;
    const std::span<const uint8_t>* find(SectionKind kind) const;
};

/// Checks what the sections say: required sections present, strides, every index (BVH children,
/// leaf ranges, materials, objects, lights, strings), the node graph (a tree: no cycles, no node
/// reached twice, every primitive in exactly one leaf) and non-finite numbers.
Status validate_contents(const SectionViews& views, const std::string& name);

/// The environment and light-sampling sections (validate_environment.cpp), called by
/// validate_contents after the Lights check: every offset, size and count of Environments inside
/// EnvironmentData, finite texels, CDFs that start at 0, never decrease and end at 1, a light table
/// parallel to Lights with aliases in range, and Lights sorted by (kind, index) when it is present.
Status validate_environment_sections(const SectionViews& views, const std::string& name);

/// The WideBvhNodes section when present (validate_wide_bvh.cpp): every child index and leaf
/// range in bounds, a tree reaching every node exactly once from node 0 within kMaxBvhDepth
/// levels, and every primitive in exactly one leaf.
Status validate_wide_bvh(const SectionViews& views, const std::string& name);

/// The TraceBvhNodes section when present (validate_trace_bvh.cpp): every child index and leaf
/// range in bounds, children after their parent, a tree reaching every node exactly once from node
/// 0 with fewer levels than trace_depth_limit, finite boxes (empty children only with the empty
/// box), and every primitive in exactly one leaf.
Status validate_trace_bvh(const SectionViews& views, const std::string& name);

/// The depth a traversal stack of the trace tree must hold: BvhInfo::depth when the file records
/// one (1..kMaxBvhDepth), else kMaxBvhDepth. validate_trace_bvh checks the tree against it.
uint32_t trace_depth_limit(const SectionViews& views);

} // namespace kiln::format
