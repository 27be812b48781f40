# tools: kiln-dump (the BVH statistics it prints live in format/bvh_stats.h, shared with the
# compiler and the tests).
find_package(CLI11 REQUIRED)
find_package(nlohmann_json REQUIRED)

add_executable(kiln-dump kiln_dump.cpp dump_report.cpp dump_text.cpp dump_environment.cpp dump_instancing.cpp)
target_link_libraries(kiln-dump PRIVATE kiln_format_io nlohmann_json::nlohmann_json
                                        CLI11::CLI11)
