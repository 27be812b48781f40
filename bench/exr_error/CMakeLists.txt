# kiln-exr-error: the adaptive bench's error metric (bench/adaptive_bench.py) without OpenImageIO,
# so a GPU machine can score its renders where they are made and send back numbers, not images.
add_executable(kiln-exr-error main.cpp)
target_link_libraries(kiln-exr-error PRIVATE kiln_image)
target_link_options(kiln-exr-error PRIVATE -static-libstdc++ -static-libgcc)
