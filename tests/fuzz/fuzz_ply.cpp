/// \file
/// Fuzz target: Kiln's own PLY reader (ascii and binary, lists, tristrips).

#include "tests/fuzz/fuzz_mesh.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    return kiln::fuzz::fuzz_mesh(data, size, ".ply");
}
