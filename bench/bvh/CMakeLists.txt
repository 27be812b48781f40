# bvh_embree_bench: Kiln's BVH builders against Embree 3 (docs/bvh.md, bench/bvh/run.sh). Optional:
# configured only when Embree 3 is found, and left out of the default build (EXCLUDE_FROM_ALL) unless
# KILN_BUILD_BENCH_EMBREE is ON; `cmake --build <dir> --target bvh_embree_bench` builds it either way.
# Not a test.
option(KILN_BUILD_BENCH_EMBREE "Build bench/bvh (Kiln vs Embree) with the default target" OFF)
find_package(embree 3 QUIET)
find_package(nlohmann_json QUIET)
if(NOT embree_FOUND OR NOT nlohmann_json_FOUND)
    message(STATUS "bench/bvh: Embree 3 or nlohmann_json not found, bvh_embree_bench not configured")
    return()
endif()
set(_kiln_bench_exclude EXCLUDE_FROM_ALL)
if(KILN_BUILD_BENCH_EMBREE)
    set(_kiln_bench_exclude "")
endif()
add_executable(bvh_embree_bench ${_kiln_bench_exclude} main.cpp embree_peer.cpp rays.cpp report.cpp chart.cpp)
target_link_libraries(bvh_embree_bench PRIVATE kiln_compiler kiln_runtime_core kiln_runtime_cpu kiln_image kiln_options embree
                                               nlohmann_json::nlohmann_json Threads::Threads)
