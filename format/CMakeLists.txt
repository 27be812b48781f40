# format: the file layout (header-only, no dependency beyond the standard library, usable in device
# code) and format_io: mapping, validation and writing of .kiln files (xxHash64, zstd).
add_library(kiln_format INTERFACE)
target_link_libraries(kiln_format INTERFACE kiln_options)

add_library(kiln_format_io STATIC
    bvh_stats.cpp
    checksum.cpp
    file_kind.cpp
    output_file.cpp
    reader.cpp
    validate.cpp
    validate_environment.cpp
    validate_instances.cpp
    validate_shading.cpp
    validate_trace_bvh.cpp
    validate_trees.cpp
    validate_wide_bvh.cpp
    writer.cpp
)
target_link_libraries(kiln_format_io PUBLIC kiln_format PRIVATE kiln_zstd)
