/// \file
/// Fuzz target: the glTF importer (tinygltf + Kiln's accessor, node and material handling). Input
/// starting with the GLB magic is imported as .glb, anything else as .gltf (JSON).

#include "tests/fuzz/fuzz_mesh.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const bool glb = size >= 4 && std::memcmp(data, "glTF", 4) == 0;
    return kiln::fuzz::fuzz_mesh(data, size, glb ? ".glb" : ".gltf");
}
