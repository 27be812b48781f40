#pragma once
/// \file
/// A course-dialect scene that places one glTF file, for compiler tests of glTF features.

#include "compiler/compile.h"

#include <nlohmann/json.hpp>

#include <array>
#include <filesystem>
#include <fstream>

namespace kiln::test {

/// Writes `dir/scene.json` holding the glTF `input` (untransformed, no materials or objects of its
/// own, an 8x8 camera at `eye` looking at `lookat`) and returns options compiling it to
/// `dir/out.kiln` on two threads.
inline compiler::CompileOptions gltf_scene_options(const std::filesystem::path& input, const std::filesystem::path& dir,
                                                   std::array<double, 3> eye, std::array<double, 3> lookat) {
    const nlohmann::json scene = {
        {"Materials", nlohmann::json::object()},
        {"GLTF", {{{"Path", input.string()}, {"Rot", {0, 0, 0}}, {"Trans", {0, 0, 0}}, {"Scale", {1, 1, 1}}}}},
        {"Camera",
         {{"RES", {8, 8}}, {"FOVY", 45.0}, {"ITERATIONS", 1}, {"DEPTH", 2}, {"FILE", "t"}, {"EYE", eye},
          {"LOOKAT", lookat}, {"UP", {0, 1, 0}}}},
        {"Objects", nlohmann::json::array()}};
    std::ofstream(dir / "scene.json") << scene.dump(2);
    compiler::CompileOptions options;
    options.input = (dir / "scene.json").string();
    options.output = (dir / "out.kiln").string();
    options.threads = 2;
    return options;
}

} // namespace kiln::test
