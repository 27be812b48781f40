/// \file
/// Fuzz target: the course-dialect JSON front end on arbitrary text. A scene that loads is taken
/// through the rest of the compiler in memory (bounds, BVH build, emit, serialise), and the bytes
/// must then pass the .kiln validator and render: the compiler never writes a file the runtime
/// refuses.

#include "compiler/scene_json.h"
#include "tests/fuzz/fuzz_compile.h"

#include <string>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    using namespace kiln;
    const std::string text(reinterpret_cast<const char*>(data), size);
    compiler::SceneIR scene;
    // Relative mesh paths resolve inside the scratch directory, where no mesh files are.
    const std::string path = (fuzz::scratch_dir() / "scene.json").string();
    if (!compiler::load_scene_json_text(text, path, scene).ok()) return 0;
    fuzz::compile_validate_render(scene);
    return 0;
}
