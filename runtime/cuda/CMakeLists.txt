# The CUDA backend (kiln_runtime_cuda). Without nvcc the same library holds a stub that reports
# "not built", so kiln-render links either way. cudart is linked statically: the binary needs only
# the CUDA driver on the machine it runs on.
if(KILN_HAVE_CUDA)
    add_library(kiln_runtime_cuda STATIC adaptive_decisions.cu cuda_renderer.cu cuda_textures.cu trace_kernels.cu
                                         wavefront.cu)
    set_target_properties(kiln_runtime_cuda PROPERTIES CUDA_RUNTIME_LIBRARY Static)
    target_compile_definitions(kiln_runtime_cuda PUBLIC KILN_HAVE_CUDA=1)
    find_package(CUDAToolkit REQUIRED)
    target_link_libraries(kiln_runtime_cuda PUBLIC kiln_runtime_core kiln_format PRIVATE CUDA::cudart_static)
else()
    add_library(kiln_runtime_cuda STATIC cuda_stub.cpp)
    target_link_libraries(kiln_runtime_cuda PUBLIC kiln_runtime_core kiln_format)
endif()
target_include_directories(kiln_runtime_cuda PUBLIC ${PROJECT_SOURCE_DIR})
