#pragma once
/// \file
/// bench/trace's table: one row per (scene, ray set, backend, traversal), written as Markdown and
/// JSON, read back from a baseline run's JSON to add before/after ratios.

#include "format/status.h"

#include <cstdint>
#include <string>
#include <vector>

namespace kiln::bench {

struct Row {
    std::string scene;
    uint64_t triangles = 0;
    uint64_t analytics = 0;
    std::string kind;    ///< ray set
    uint64_t rays = 0;   ///< rays in the set (checked against the reference)
    std::string backend; ///< cpu or cuda
    std::string layout;  ///< reference, trace or wide
    uint64_t launch_rays = 0; ///< cuda: rays per timed launch (the set repeated)
    uint32_t threads = 0;     ///< cpu: threads
    double best_mrays = 0.0;
    double median_mrays = 0.0;
    double hit_rate = 0.0;
    uint64_t same = 0, ties = 0, mismatches = 0;
    double max_relative_t = 0.0;
    int registers = 0, local_bytes = 0, warps_per_sm = 0, max_warps_per_sm = 0;
    double baseline_ratio = 0.0; ///< best_mrays / the baseline row's (0: no baseline row)
};

/// Writes PREFIX.md and PREFIX.json; `device` names the GPU (empty: none).
Status write_report(const std::string& prefix, const std::string& device, const std::vector<Row>& rows);

/// Reads the rows of a JSON table write_report wrote.
Status read_rows_json(const std::string& path, std::vector<Row>& rows);

/// Sets baseline_ratio of every row that has a row of the same scene, set, backend and layout.
void apply_baseline(const std::vector<Row>& baseline, std::vector<Row>& rows);

} // namespace kiln::bench
