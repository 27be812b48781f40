#pragma once
/// \file
/// kiln-dump's instancing block (format 1.5, issue 16): instances, unique meshes (Blas), stored
/// against effective triangles, and per-Blas tree statistics. Gathered into the report
/// (dump_report.cpp) and rendered as text (dump_text.cpp) from it.

#include "format/reader.h"

#include <nlohmann/json.hpp>

#include <ostream>

namespace kiln {

/// Triangles of the world part: before the first Blas's range (all of them in a single-level file).
uint64_t world_triangle_count(const format::KilnFile& file);

/// The instancing block, or null for a file without Instances and Blas. `largest` caps the Blas
/// listed one by one (largest triangle counts first); the totals cover every Blas.
nlohmann::ordered_json instancing_block(const format::KilnFile& file, float traversal_cost, float intersection_cost,
                                        size_t largest = 5);

/// Text of the block (nothing when it is null).
void render_instancing_text(std::ostream& o, const nlohmann::ordered_json& report);

} // namespace kiln
