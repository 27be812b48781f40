# runtime/core: the header-only integrator shared by the CPU backend and the CUDA kernels.
add_library(kiln_runtime_core INTERFACE)
target_link_libraries(kiln_runtime_core INTERFACE kiln_format)

add_subdirectory(host)
add_subdirectory(cpu)
add_subdirectory(cuda)
add_subdirectory(image)
add_subdirectory(app)
