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

} // namespace kiln::format
