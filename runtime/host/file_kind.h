#pragma once
/// \file
/// What to tell a kiln-render user whose scene file is not a `.kiln`: the kind of file it is
/// (format::detect_file_kind, by content) and which tool takes it ("JSON text (a scene ...):
/// compile it with kiln-compile first") instead of "bad magic".

#include "format/file_kind.h"

#include <string>

namespace kiln::host {

/// The explanation for a file of `kind`: "" for a .kiln file and for Unknown (the open that
/// follows reports those: truncated, bad magic, unreadable).
std::string explain_non_kiln(format::FileKind kind);

/// explain_non_kiln of the kind of `path`.
std::string describe_non_kiln_file(const std::string& path);

} // namespace kiln::host
