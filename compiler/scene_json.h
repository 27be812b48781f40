#pragma once
/// \file
/// The course-dialect JSON scene front end (CIS 565 CUDA path tracer base code, plus the seed
/// project's GLTF list and Kiln's extensions). `docs/scene-format.md` is the reference.

#include "compiler/scene_ir.h"
#include "format/status.h"

#include <string>
#include <vector>

namespace kiln::compiler {

/// How forgiving the JSON front end is (kiln-compile --lenient, --search-path).
struct SceneLoadOptions {
    /// A material Kiln cannot render as its author's loader does, and an object TYPE it does not
    /// know, become what the course's loader makes of them (black; a sphere) with a warning
    /// instead of an error.
    bool lenient = false;
    /// Folders searched, in order, after the JSON's own folder (docs/scene-format.md, "Asset paths").
    std::vector<std::string> search_paths;
};

/// Parses a course-dialect JSON scene and imports every mesh it names into `out` (world space).
/// Errors name the file and either line:column (JSON syntax) or the JSON pointer of the value and
/// what was expected; warnings (unknown keys, unsupported features) go to out.warnings.
Status load_scene_json(const std::string& path, SceneIR& out, const SceneLoadOptions& options = {});

/// load_scene_json on text already in memory; `path` names it in messages and anchors relative
/// mesh paths (its directory).
Status load_scene_json_text(const std::string& text, const std::string& path, SceneIR& out,
                            const SceneLoadOptions& options = {});

} // namespace kiln::compiler
