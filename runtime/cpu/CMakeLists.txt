# The CPU backend: a tile-parallel thread pool running the runtime/core integrator.
add_library(kiln_runtime_cpu STATIC
    cpu_renderer.cpp
)
target_link_libraries(kiln_runtime_cpu PUBLIC kiln_runtime_core kiln_runtime_host kiln_format_io
                                       PRIVATE Threads::Threads)
