# kiln-render: map, validate, render, write. Links only the runtime, format, zstd and the image
# writer; libstdc++ and libgcc statically so it runs on a bare machine.
add_executable(kiln-render render_main.cpp)
target_link_libraries(kiln-render PRIVATE kiln_runtime_cpu kiln_image kiln_format_io Threads::Threads)
target_link_options(kiln-render PRIVATE -static-libstdc++ -static-libgcc)
