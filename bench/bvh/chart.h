#pragma once
/// \file
/// A bar chart of a bench/bvh results file (no plotting tool on the build machine): per input, the
/// SAH cost of every walkable tree and the build rate of every builder, drawn with a built-in 5x7
/// pixel font and written as PNG through runtime/image.

#include "format/status.h"

#include <string>

namespace kiln::bench {

/// Reads `json_path` (bvh_embree_bench --json) and writes the chart to `png_path`.
Status write_chart(const std::string& json_path, const std::string& png_path);

} // namespace kiln::bench
