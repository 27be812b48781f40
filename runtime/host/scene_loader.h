#pragma once
/// \file
/// Builds the SceneView a backend renders from a validated `.kiln` file: pointers straight into the
/// mapping (or into the reader's decompressed copies), nothing parsed or copied. The CPU backend
/// renders from it directly; the CUDA backend uploads the same sections.

#include "format/reader.h"
#include "format/status.h"
#include "runtime/core/scene_view.h"

#include <cstdint>

namespace kiln::host {

/// Points `out` at the sections of `file`, which must outlive it. Fails, naming the file and the
/// section, when a section the renderer needs is missing or inconsistent.
Status make_scene_view(const format::KilnFile& file, SceneView& out);

/// SceneViewFlags implied by the view's materials (kSceneAlphaTested when any is masked or blended).
uint32_t scene_view_flags(const SceneView& view);

/// Bytes of scene data `view` covers (every section it points at).
uint64_t scene_view_bytes(const SceneView& view);

} // namespace kiln::host
