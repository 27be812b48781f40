#pragma once
/// \file
/// kiln-dump's environment-map and light-sampling blocks (format 1.2): gathered into the report
/// (dump_report.cpp) and rendered as text (dump_text.cpp) from it.

#include "format/reader.h"

#include <nlohmann/json.hpp>

#include <ostream>

namespace kiln {

/// Every environment map: index, name, source, size, levels, intensity, default flag, sampling odds,
/// luminance integral and rotation.
nlohmann::ordered_json environments_block(const format::KilnFile& file);

/// The light table: every light (kind, primitive, power, area) with its selection pmf when the
/// file has LightSampling; `max_rows` caps the listed rows (the totals cover all).
nlohmann::ordered_json light_sampling_block(const format::KilnFile& file, size_t max_rows = 32);

/// Text of both blocks (nothing for a file without maps and lights).
void render_environment_text(std::ostream& o, const nlohmann::ordered_json& report);

} // namespace kiln
