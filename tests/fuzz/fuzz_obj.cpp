/// \file
/// Fuzz target: the Wavefront OBJ importer (tinyobjloader + Kiln's face and material handling).

#include "tests/fuzz/fuzz_mesh.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    return kiln::fuzz::fuzz_mesh(data, size, ".obj");
}
