#pragma once
/// \file
/// The whole compile: read a scene, build the BVH, write the `.kiln`.

#include "format/status.h"

#include <cstdint>
#include <string>
#include <vector>

namespace kiln::compiler {

struct CompileOptions {
    std::string input;            ///< scene JSON (mesh files are named from it)
    std::string output;           ///< .kiln path; empty = next to the input with extension .kiln
    uint32_t bvh_bins = 0;        ///< 0 = builder default
    uint32_t bvh_max_leaf_size = 0; ///< 0 = builder default
    uint32_t threads = 0;         ///< 0 = all cores
    bool compress = false;        ///< zstd-compress the cold sections
    int zstd_level = 3;
};

/// What a compile did, for `-v`.
struct CompileReport {
    std::string output;
    uint64_t triangles = 0;
    uint64_t analytics = 0;
    uint64_t materials = 0;
    uint64_t lights = 0;
    uint64_t dropped_triangles = 0;
    uint64_t bvh_nodes = 0;
    float sah_cost = 0.0f;
    uint64_t file_bytes = 0;
    std::vector<std::string> warnings;
    /// (stage name, seconds) in order.
    std::vector<std::pair<std::string, double>> stage_seconds;
};

Status compile_scene(const CompileOptions& options, CompileReport& report);

} // namespace kiln::compiler
