#pragma once
/// \file
/// Where an asset path written in a scene JSON (mesh, environment map) is looked for: the JSON's
/// folder, each `--search-path`, then a case-insensitive match, then the working directory and the
/// JSON folder's ancestors (students' paths are often relative to their repository root or build
/// folder). docs/scene-format.md, "Asset paths", gives the order. Internal to compiler/scene_json.cpp.

#include <string>
#include <vector>

namespace kiln::compiler {

struct AssetSearch {
    std::string scene_dir;                 ///< the JSON file's folder
    std::vector<std::string> search_paths; ///< `--search-path` folders, in order
};

/// Where a written path was found. `note` is empty when it is where the JSON says (relative to its
/// folder, or absolute); otherwise it says where it was found instead, for a warning.
struct FoundAsset {
    std::string path;
    std::string note;
};

/// Looks for `written` (backslashes read as '/'). When it has no extension, each of `extensions`
/// (".obj", ...) is tried too. False when nothing matches.
bool find_asset(const AssetSearch& search, const std::string& written, const std::vector<std::string>& extensions,
                FoundAsset& found);

/// "not found (looked in ...); files of that name: a, b" for an error about `written`: up to three
/// files with the same name (any letter case) under the scene's folder tree, its ancestors and the
/// search paths, nearest first. The walk is bounded, so a huge tree cannot make it hang.
std::string describe_missing_asset(const AssetSearch& search, const std::string& written);

} // namespace kiln::compiler
