#pragma once
/// \file
/// Checks, before rendering, that every file kiln-render will write can be written
/// (format::check_output_path: not a folder, in a folder that exists and is writable, not the
/// scene itself). A render that would fail only when it writes, after hours, fails in the first
/// second instead (exit 1).

#include "format/status.h"

#include <string>

namespace kiln::app {

/// The name that means standard output for --stats-json.
inline constexpr const char* kStdoutName = "-";

/// format::check_output_path of `path` against the scene `input`, its message led by `option`
/// ("--stats-json nope/s.json: the folder nope does not exist").
Status check_output_path(const std::string& option, const std::string& path,
                         const std::string& input);

} // namespace kiln::app
