#pragma once
/// \file
/// Course-dialect materials: Kiln's six TYPEs plus the TYPE names and parameter keys that CIS 565
/// students' loaders accept (docs/scene-format.md, "Aliases"). Internal to compiler/scene_json.cpp.

#include "compiler/json_reader.h"
#include "format/kiln_format.h"
#include "format/status.h"

#include <string>

namespace kiln::compiler {

/// Reads the material object `v` at JSON pointer `ptr` into `out`. An alias TYPE or key is read
/// into Kiln's model with one warning naming the mapping. A material Kiln cannot render as its
/// author's loader would (an unknown TYPE, a clear-coat, a thin sheet, ...) is an error, or with
/// `lenient` a black Diffuse material (what the course's loader makes of a TYPE it does not know)
/// and a warning. Values out of range are errors either way.
Status read_course_material(const json::Context& ctx, const json::Json& v, const std::string& ptr, bool lenient,
                            format::Material& out);

} // namespace kiln::compiler
