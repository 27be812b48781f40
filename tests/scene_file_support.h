#pragma once
/// \file
/// Opening a compiled .kiln for a render test: the mapped file, its SceneView, and render settings
/// at the scene's own resolution and depth.

#include "format/reader.h"
#include "runtime/core/path.h"
#include "runtime/host/scene_loader.h"

#include <gtest/gtest.h>

#include <filesystem>

namespace kiln::test {

/// Opens `path` into `file` and `view` and sets `settings`' width, height and max_depth to the
/// scene's; a failure is a test failure with the reader's message (check HasFatalFailure after).
inline void open_scene_file(const std::filesystem::path& path, format::KilnFile& file, SceneView& view,
                            RenderSettings& settings) {
    Status s = format::KilnFile::open(path.string(), file);
    ASSERT_TRUE(s.ok()) << s.message();
    s = host::make_scene_view(file, view);
    ASSERT_TRUE(s.ok()) << s.message();
    settings.width = view.settings->width;
    settings.height = view.settings->height;
    settings.max_depth = view.settings->max_depth;
}

} // namespace kiln::test
