# tools: kiln-dump and the BVH statistics it shares with the tests (and, for one SAH definition,
# with the compiler).
find_package(CLI11 REQUIRED)
find_package(nlohmann_json REQUIRED)

# BVH statistics over format::BvhNode arrays (no dependency beyond the format).
add_library(kiln_bvh_stats STATIC bvh_stats.cpp)
target_link_libraries(kiln_bvh_stats PUBLIC kiln_format)

add_executable(kiln-dump kiln_dump.cpp dump_report.cpp dump_text.cpp)
target_link_libraries(kiln-dump PRIVATE kiln_format_io kiln_bvh_stats nlohmann_json::nlohmann_json
                                        CLI11::CLI11)
