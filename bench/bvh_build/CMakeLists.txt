# bvh_build_bench: build time and SAH cost of the binned-SAH builder over the shared meshes for a
# sweep of bin counts and leaf sizes (docs/bvh.md). Not a test: run it by hand.
add_executable(bvh_build_bench main.cpp)
target_link_libraries(bvh_build_bench PRIVATE kiln_compiler kiln_options)
target_compile_definitions(bvh_build_bench PRIVATE KILN_SHARED_ASSETS_DIR="${KILN_SHARED_ASSETS_DIR}")
