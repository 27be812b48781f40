/// \file
/// Fuzz target: the legacy .txt scene reader on arbitrary text, once strict and once --lenient,
/// at frame 0 and at frame 1. A scene that loads goes through the rest of the compiler in memory
/// and must validate and render (tests/fuzz/fuzz_compile.h).

#include "compiler/scene_txt.h"
#include "tests/fuzz/fuzz_compile.h"

#include <string>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    using namespace kiln;
    const std::string text(reinterpret_cast<const char*>(data), size);
    // Relative mesh paths resolve inside the scratch directory, where no mesh files are.
    const std::string path = (fuzz::scratch_dir() / "scene.txt").string();
    for (const bool lenient : {false, true}) {
        compiler::TxtSceneOptions options;
        options.lenient = lenient;
        options.frame = lenient ? 1 : 0;
        compiler::SceneIR scene;
        if (compiler::load_scene_txt_text(text, path, options, scene).ok()) fuzz::compile_validate_render(scene);
    }
    return 0;
}
