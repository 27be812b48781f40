add_executable(kiln-dump kiln_dump.cpp bvh_stats.cpp)
target_link_libraries(kiln-dump PRIVATE kiln_format_io kiln_runtime_core)
