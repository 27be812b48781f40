# The CPU backend: a tile-parallel thread pool running the runtime/core integrator, tracing the wide
# BVH derived at load time (cpu_bvh.h).
add_library(kiln_runtime_cpu STATIC
    cpu_renderer.cpp
    cpu_bvh.cpp
    cpu_traverse_scalar.cpp
)
# The render loop (cpu_renderer.cpp inlines the runtime/core integrator) without errno for the math
# functions: sqrtf is then one instruction instead of one plus a test and a call for negative
# input, and sinf/cosf/atan2f calls need no errno bookkeeping. Results are the same bits; nothing
# in Kiln reads errno.
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
    set_source_files_properties(cpu_renderer.cpp PROPERTIES COMPILE_OPTIONS "-fno-math-errno")
endif()
# The AVX2 traversal: its own file compiled for AVX2 + FMA, called only when the CPU has them.
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$" AND CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
    target_sources(kiln_runtime_cpu PRIVATE cpu_traverse_avx2.cpp)
    set_source_files_properties(cpu_traverse_avx2.cpp PROPERTIES COMPILE_OPTIONS "-mavx2;-mfma;-ffp-contract=off")
    target_compile_definitions(kiln_runtime_cpu PRIVATE KILN_CPU_HAVE_AVX2=1)
endif()
target_link_libraries(kiln_runtime_cpu PUBLIC kiln_runtime_core kiln_runtime_host kiln_format_io
                                       PRIVATE Threads::Threads)
