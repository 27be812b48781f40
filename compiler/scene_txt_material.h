#pragma once
/// \file
/// A legacy MATERIAL block as a course-JSON material. Internal to compiler/scene_txt*.cpp.

#include "compiler/scene_txt_lines.h"

#include <nlohmann/json.hpp>

#include <string>
#include <utility>
#include <vector>

namespace kiln::compiler::txt {

/// (JSON pointer, "file:line: TOKEN"), as in TxtTranslation::sources.
using SourceMap = std::vector<std::pair<std::string, std::string>>;

/// The block of `MATERIAL <id>` at lines[open], its body lines[open + 1, end).
struct Block {
    const std::vector<Line>& lines;
    size_t open;
    size_t end;
};

/// Reads a MATERIAL block. `course_lines` is how many lines after the MATERIAL line the course's
/// loader read (10 in v0, 7 later): comments and stray lines use up one each, and a course key
/// past them is ignored with a warning, as the course ignored it. Student extension keys (TYPE,
/// IOR, ROUGHNESS, ...) are read wherever they are in the block. `pointer` is the material's JSON
/// pointer (for `sources`).
Status read_material(const Source& src, const Block& block, size_t course_lines, const std::string& pointer,
                     nlohmann::ordered_json& out, SourceMap& sources);

} // namespace kiln::compiler::txt
