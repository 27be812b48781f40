# kiln-trace-bench: trace-only throughput of every traversal, CPU and CUDA, on the same rays,
# checked against the CPU reference traversal (docs/bench.md, "Trace-only benchmark"). Not a test;
# its ray sets and device tracer (kiln_trace_bench_core) also serve tests/runtime/cuda.
find_package(CLI11 REQUIRED)
find_package(nlohmann_json REQUIRED)
set(_kiln_trace_gpu trace_gpu_stub.cpp)
if(KILN_HAVE_CUDA)
    set(_kiln_trace_gpu trace_gpu.cpp)
endif()
add_library(kiln_trace_bench_core STATIC trace_rays.cpp ${_kiln_trace_gpu})
target_link_libraries(kiln_trace_bench_core PUBLIC kiln_runtime_host kiln_runtime_cuda kiln_format_io Threads::Threads)
target_include_directories(kiln_trace_bench_core PUBLIC ${PROJECT_SOURCE_DIR})
if(KILN_HAVE_CUDA)
    find_package(CUDAToolkit REQUIRED)
    target_link_libraries(kiln_trace_bench_core PRIVATE CUDA::cudart_static)
endif()
add_executable(kiln-trace-bench main.cpp report.cpp)
target_link_libraries(kiln-trace-bench PRIVATE kiln_trace_bench_core CLI11::CLI11 nlohmann_json::nlohmann_json)
# One file for the GPU box: libstdc++ and libgcc static like kiln-render (cudart is static already).
target_link_options(kiln-trace-bench PRIVATE -static-libstdc++ -static-libgcc)
