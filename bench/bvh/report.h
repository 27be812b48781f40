#pragma once
/// \file
/// Rows, JSON and Markdown of bench/bvh (bench/results/<date>-bvh-vs-embree.{json,md}).

#include "bench/bvh/rays.h"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace kiln::bench {

/// One builder on one input.
struct BenchRow {
    std::string builder;
    uint64_t triangles = 0;
    double build_seconds = 0.0;
    bool has_sah = false; ///< false for Embree's own BVH4 scenes (not walkable)
    double sah = 0.0, sah_interior = 0.0, sah_leaf = 0.0;
    uint64_t nodes = 0, leaves = 0, triangle_refs = 0;
    uint32_t max_depth = 0;
    bool has_epo = false;
    double epo = 0.0;
    bool has_traversal = false;
    double primary_rays_per_s = 0.0, diffuse_rays_per_s = 0.0;
    HitAgreement primary, diffuse; ///< against embree-scene-high
};

/// What every row shares.
struct BenchSetup {
    uint32_t threads;
    uint32_t width, height;
    uint32_t max_leaf_size;
    float traversal_cost, intersection_cost;
    float hit_tolerance;
    std::string commit;
    uint32_t best_of;  ///< traversal runs per row, the fastest kept
    bool cpu_clock;    ///< rates per thread-CPU second (TraceClock::ThreadCpu), else per wall second
};

nlohmann::ordered_json row_json(const BenchRow& row);

/// The whole document: setup, machine (CPU, cores, load average), date, commit, inputs.
nlohmann::ordered_json make_document(const BenchSetup& setup, nlohmann::ordered_json inputs);

/// Markdown: header (machine, date, commit, constants) and one table per input.
std::string render_markdown(const BenchSetup& setup, const nlohmann::ordered_json& doc,
                            const std::vector<std::pair<std::string, std::vector<BenchRow>>>& inputs);

/// Writes `text` to `path` (a message on stderr when it cannot).
void write_file(const std::string& path, const std::string& text);

} // namespace kiln::bench
