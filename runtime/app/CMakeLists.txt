# kiln-render: map, validate, render, write. Links only the runtime, format, zstd and the image
# writer; libstdc++ and libgcc statically so it runs on a bare machine.
find_package(CLI11 REQUIRED)

# Output assembly, progress and statistics, apart from main() so the tests can use them.
add_library(kiln_render_app STATIC
    outputs.cpp
    progress.cpp
    stats.cpp
    backend.cpp
)
target_link_libraries(kiln_render_app PUBLIC kiln_runtime_host kiln_runtime_cpu kiln_runtime_cuda kiln_image kiln_format_io)

add_executable(kiln-render render_main.cpp)
target_link_libraries(kiln-render PRIVATE kiln_render_app kiln_runtime_cpu kiln_runtime_host
                                          kiln_image kiln_format_io CLI11::CLI11 Threads::Threads)
target_link_options(kiln-render PRIVATE -static-libstdc++ -static-libgcc)
