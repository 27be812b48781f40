#pragma once
/// \file
/// `kiln-render --env NAME|INDEX|none`: picks one of the environment maps compiled into a file.

#include "format/reader.h"
#include "format/status.h"
#include "runtime/core/scene_view.h"

#include <cstdint>
#include <string>

namespace kiln::app {

/// Resolves `choice` against the maps of `file` (`view` is its SceneView): "none" gives kNone (a
/// black background), a decimal number an Environments index, anything else the map whose name
/// (the file's base name) or source file equals it. Fails with the list of maps otherwise.
Status resolve_environment(const format::KilnFile& file, const SceneView& view, const std::string& choice,
                           uint32_t& index);

} // namespace kiln::app
