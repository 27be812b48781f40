#pragma once
/// \file
/// The course's legacy `.txt` scene format (CIS 565, 2012-2023): MATERIAL, CAMERA and OBJECT
/// blocks in three generations (v0 with 10-line materials and `frame` blocks, v1 with VIEW, v2
/// with LOOKAT). The reader translates a file into the equivalent course-dialect JSON document and
/// hands it to the JSON front end, so everything after parsing is shared. Errors name the file,
/// the line and the token (`scene.txt:12: REFRIOR: ...`). `docs/scene-format.md`, "Legacy .txt
/// scenes (2012-2023)", is the reference.

#include "compiler/scene_ir.h"
#include "format/status.h"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace kiln::compiler {

struct TxtSceneOptions {
    uint32_t frame = 0;   ///< `--frame K`: which `frame k` block of an animated (v0) scene to use
    bool lenient = false; ///< unknown keys and stray lines are warnings, not errors
    std::vector<std::string> search_paths; ///< `--search-path`: where mesh files are also looked for
};

/// A translated scene: the course JSON and where each of its values came from.
struct TxtTranslation {
    nlohmann::ordered_json document;
    /// (JSON pointer, "file:line: TOKEN") for every value written, so that a message of the JSON
    /// front end can be reported at the line it came from.
    std::vector<std::pair<std::string, std::string>> sources;
    std::vector<std::string> warnings;
};

/// True when `text` is a legacy scene: its first line that is not blank or a `//` comment opens a
/// MATERIAL, CAMERA or OBJECT block. JSON starts with `{`, so the two never overlap.
bool looks_like_txt_scene(const std::string& text);

/// True when the file at `path` is a legacy scene: its content says so (looks_like_txt_scene), or
/// it is named `.txt` and does not start like JSON. False when it cannot be read.
bool is_txt_scene_file(const std::string& path);

/// Reads the legacy scene `text` (named `path` in messages) into its course-JSON equivalent.
Status translate_txt_scene(const std::string& text, const std::string& path, const TxtSceneOptions& options,
                           TxtTranslation& out);

/// translate_txt_scene, then the JSON front end; its messages are moved back to source lines.
Status load_scene_txt_text(const std::string& text, const std::string& path, const TxtSceneOptions& options,
                           SceneIR& out);

/// load_scene_txt_text on a file.
Status load_scene_txt(const std::string& path, const TxtSceneOptions& options, SceneIR& out);

/// `kiln-compile --to-json`: writes the course JSON of the legacy scene `txt_path` to `json_path`.
/// Relative mesh paths are rewritten to stay valid from the JSON file's directory.
Status write_txt_scene_as_json(const std::string& txt_path, const std::string& json_path,
                               const TxtSceneOptions& options, uint64_t& bytes_written,
                               std::vector<std::string>& warnings);

} // namespace kiln::compiler
